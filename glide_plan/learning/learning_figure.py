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
    from glide_plan.learning.learnt_file import LearnJob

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
    import cv2
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, Rectangle

    keys = list(job.appearances)
    n = max(len(keys), 1)
    tile, gap = 64, 6
    width = CROPS_SHOWN * (tile + 2) + gap + tile
    montage = np.full((n * (tile + 14), width, 3), 255, np.uint8)
    for row, key in enumerate(keys):
        app = job.appearances[key]
        used = [c for c in app.crops if c.used]
        pick = np.linspace(0, len(used) - 1, min(CROPS_SHOWN, len(used))).round().astype(int)
        top = row * (tile + 14) + 12
        for col, k in enumerate(pick):
            c = used[int(k)]
            x0, y0, x1, y1 = c.box_xyxy
            patch = cv2.resize(job.views[c.view].image_bgr[y0:y1, x0:x1], (tile, tile))
            left = col * (tile + 2)
            montage[top : top + tile, left : left + tile] = patch[:, :, ::-1]
        if app.status == "learnt":
            left = CROPS_SHOWN * (tile + 2) + gap
            montage[top : top + tile, left : left + tile] = app.mean_crop_bgr[:, :, ::-1]
    fig, (ax_crops, ax) = plt.subplots(
        1, 2, figsize=(14, max(4.5, 0.75 * n + 1.5)), gridspec_kw={"width_ratios": [1.1, 1]}
    )
    ax_crops.imshow(montage)
    ax_crops.set_xticks([])
    ax_crops.set_yticks([])
    for side in ax_crops.spines.values():
        side.set_visible(False)
    for row, key in enumerate(keys):
        app = job.appearances[key]
        inst = job.model.instances[key]
        top = row * (tile + 14) + 12
        ax_crops.text(-4, top + tile / 2, key, ha="right", va="center", fontsize=8)
        n_used = sum(c.used for c in app.crops)
        note = f"{n_used} of {len(app.crops)} crops agree"
        if app.status == "learnt":
            size = f"{inst.size_m * 100:.1f} cm" if inst.size_m is not None else "size ?"
            note = f"{inst.colour}, {size}; {note}"
        else:
            note = f"no object in any crop ({len(app.crops)} crops)"
        ax_crops.text(0, top - 2, note, fontsize=7, va="bottom")
    ax_crops.set_title(
        f"left: crops around the grounded fixations ({CROPS_SHOWN} shown per instance); "
        "right column: mean appearance",
        fontsize=9,
    )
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
    if job.model.goal:  # zoom on the arrangement (the whole table makes it tiny)
        xy = np.array([g.table_xy_m for g in job.model.goal])
        stack_m = max(g.level for g in job.model.goal) * max(sizes.values(), default=0.065)
        lo, hi = xy.min(axis=0) - 0.12, xy.max(axis=0) + 0.12
        hi[1] += stack_m
        half = max(hi - lo) / 2
        mid = (lo + hi) / 2
        ax.set_xlim(mid[0] - half, mid[0] + half)
        ax.set_ylim(mid[1] - half, mid[1] + half)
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
        f"{len(keys)} instances learnt from {len(job.views)} image(s)",
        fontsize=11,
    )
    fig.savefig(str(path), dpi=110, bbox_inches="tight")
    plt.close(fig)
