"""The instance-learning figure (the paper's Fig. 8).

Left: crops per instance (the ones learnt from, a few per instance); middle: each
instance's mean appearance with its colour class and size; right: the goal's
appearance: every object drawn with its mean appearance at the place the plan
leaves it, stacked objects drawn above the one they stand on (a side-on offset of
one object size per level), on the table outline.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from glide_plan.learn import LearnJob

logger = logging.getLogger(__name__)

#: Crops shown per instance.
CROPS_SHOWN = 6


def plot_learnt(job: LearnJob, path: str | Path) -> None:
    """Draw the learning figure to a PNG file.

    Args:
        job: the finished learning job.
        path: the PNG to write.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, Rectangle

    keys = list(job.appearances)
    n = max(len(keys), 1)
    fig = plt.figure(figsize=(14, max(4.0, 0.9 * n + 1)))
    grid = fig.add_gridspec(n, CROPS_SHOWN + 1 + 6, wspace=0.08, hspace=0.15)
    for row, key in enumerate(keys):
        app = job.appearances[key]
        used = [c for c in app.crops if c.used]
        pick = np.linspace(0, len(used) - 1, min(CROPS_SHOWN, len(used))).round().astype(int)
        for col in range(CROPS_SHOWN):
            ax = fig.add_subplot(grid[row, col])
            ax.set_xticks([])
            ax.set_yticks([])
            if col < len(pick):
                c = used[pick[col]]
                x0, y0, x1, y1 = c.box_xyxy
                ax.imshow(job.views[c.view].image_bgr[y0:y1, x0:x1, ::-1])
            else:
                ax.set_frame_on(False)
                if col == 0:
                    ax.text(0.0, 0.5, "no crop shows an object", fontsize=7, va="center")
            if col == 0:
                ax.set_ylabel(key, rotation=0, ha="right", va="center", fontsize=8)
        ax = fig.add_subplot(grid[row, CROPS_SHOWN])
        ax.set_xticks([])
        ax.set_yticks([])
        inst = job.model.instances[key]
        if app.status == "learnt":
            ax.imshow(app.mean_crop_bgr[:, :, ::-1])
            size = f"{inst.size_m * 100:.1f} cm" if inst.size_m is not None else "?"
            ax.set_title(f"{inst.colour} {size}", fontsize=7, pad=2)
        else:
            ax.text(0.5, 0.5, "no object", ha="center", va="center", fontsize=7)
        if row == 0:
            fig.text(0.08, 0.97, "crops (learnt from)", fontsize=10)
    ax = fig.add_subplot(grid[:, CROPS_SHOWN + 1 :])
    table = job.grounded.table
    radius = table.get("radius_m")
    if radius is not None:
        ax.add_patch(Circle((0, 0), radius, facecolor="#d9c6a5", edgecolor="k", lw=0.8))
        lim = (-radius * 1.05, radius * 1.05)
        ax.set_xlim(*lim)
        ax.set_ylim(*lim)
    else:
        xmin, ymin, xmax, ymax = table["rect_m"]
        ax.add_patch(
            Rectangle((xmin, ymin), xmax - xmin, ymax - ymin, facecolor="#d9c6a5", edgecolor="k")
        )
        ax.set_xlim(xmin, xmax)
        ax.set_ylim(ymin, ymax)
    sizes = {i.symbol: i.size_m for i in job.model.instances.values() if i.size_m is not None}
    drawn = 0
    for g in sorted(job.model.goal, key=lambda g: (g.level, -g.table_xy_m[1])):
        goal_app = job.appearances.get(g.symbol)
        s = sizes.get(g.symbol, 0.065)
        x, y = g.table_xy_m
        y = y + g.level * s  # side-on: a stack grows upwards in the drawing
        extent = (x - s / 2, x + s / 2, y - s / 2, y + s / 2)
        if goal_app is not None and goal_app.status == "learnt":
            ax.imshow(goal_app.mean_crop_bgr[:, :, ::-1], extent=extent, zorder=3 + g.level)
            drawn += 1
        else:
            ax.add_patch(
                Rectangle((extent[0], extent[2]), s, s, facecolor="0.6", hatch="//", zorder=3)
            )
        ax.text(x, extent[2] - 0.01, g.symbol, ha="center", va="top", fontsize=6, zorder=10)
    ax.set_aspect("equal")
    ax.set_title(
        f"goal appearance: {drawn} of {len(job.model.goal)} objects drawn from their learnt "
        "appearance\n(hatched: not learnt; a stacked object one size higher per level)",
        fontsize=9,
    )
    ax.set_xlabel("x (m, table frame)")
    ax.set_ylabel("y (m)")
    ax.yaxis.set_label_position("right")
    ax.yaxis.tick_right()
    fig.suptitle(
        f"instance learning: {sum(a.status == 'learnt' for a in job.appearances.values())} of "
        f"{len(keys)} instances learnt from {len(job.views)} image(s); middle: mean appearances",
        fontsize=11,
    )
    fig.savefig(str(path), dpi=110, bbox_inches="tight")
    plt.close(fig)
