"""Figures: the paper's Fig. 6 (a grounded fixation program) and Fig. 7 (errors)."""

from __future__ import annotations

import io
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from grounding.instances import key_name
from grounding.method import Grounding
from perception.files import atomic_write_bytes
from perception.table import CircleTable


def _figure_bytes(fig: object) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120, bbox_inches="tight")  # type: ignore[attr-defined]
    return buf.getvalue()


def plot_grounding(grounding: Grounding, path: str | Path, title: str = "") -> None:
    """Draw a grounding (:func:`grounding_png`) into a PNG file, written atomically."""
    atomic_write_bytes(path, grounding_png(grounding, title))


def grounding_png(grounding: Grounding, title: str = "") -> bytes:
    """Fixations coloured by segment and a 1-sigma ellipse per instance (Fig. 6), as PNG.

    Transition fixations are grey; locations (items looked at while placing) are
    drawn with a thick dashed ellipse.

    Args:
        grounding: the result to draw.
        title: optional title.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, Ellipse, Rectangle

    program = grounding.program
    xy = program.table_xy_m
    fig, ax = plt.subplots(figsize=(7, 7))
    table = program.table
    if isinstance(table, CircleTable):
        ax.add_patch(Circle((0, 0), table.radius_m, fill=False, color="0.6", lw=1))
    else:
        xmin, ymin, xmax, ymax = table.bounds_m
        ax.add_patch(Rectangle((xmin, ymin), xmax - xmin, ymax - ymin, fill=False, color="0.6"))
    labels = grounding.labels
    trans = labels % 2 == 1
    ax.plot(xy[:, 0], xy[:, 1], "-", color="0.85", lw=0.5, zorder=1)
    ax.scatter(xy[trans, 0], xy[trans, 1], s=6, c="0.6", label="transition", zorder=2)
    cmap = plt.get_cmap("tab10")
    keys = list(grounding.instances)
    colour_of = {k: cmap(i % 10) for i, k in enumerate(keys)}
    for j, key in enumerate(grounding.step_keys):
        w = grounding.summary.weights[j] > 0
        ax.scatter(xy[w, 0], xy[w, 1], s=8, color=colour_of[key], zorder=3)
    for key, belief in grounding.instances.items():
        sd = np.sqrt(np.diag(belief.cov_m2))
        place = all(grounding.plan[j].looks_at == "location" for j in belief.steps)
        ax.add_patch(
            Ellipse(
                tuple(belief.mean_m),
                2 * sd[0],
                2 * sd[1],
                fill=False,
                color="purple" if place else "black",
                lw=2.5 if place else 1.2,
                ls="--" if place else "-",
                zorder=4,
            )
        )
        ax.annotate(
            key_name(key),
            tuple(belief.mean_m),
            xytext=(6, 6),
            textcoords="offset points",
            fontsize=8,
            color=colour_of[key],
        )
    ax.set_aspect("equal")
    ax.set_xlabel("x (m, table frame)")
    ax.set_ylabel("y (m, table frame)")
    ax.set_title(title or f"{grounding.method}: {len(grounding.plan)} steps, {len(xy)} fixations")
    ax.legend(loc="lower right", fontsize=8)
    data = _figure_bytes(fig)
    plt.close(fig)
    return data


def plot_error_histogram(
    errors_m: Sequence[float], path: str | Path, title: str = "", threshold_m: float = 0.10
) -> None:
    """A probability mass histogram of localisation errors (the paper's Fig. 7).

    Args:
        errors_m: one error per localised object (metres).
        path: the PNG file (written atomically).
        title: optional title.
        threshold_m: drawn as a vertical line (10 cm in the paper).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    e_cm = np.asarray(errors_m, dtype=float) * 100
    fig, ax = plt.subplots(figsize=(6, 4))
    bins = np.arange(0, max(30.0, float(np.nanmax(e_cm)) + 2.5) if e_cm.size else 30.0, 2.5)
    weights = np.full(e_cm.shape, 1.0 / max(e_cm.size, 1))
    ax.hist(
        np.minimum(e_cm, bins[-1] - 0.01), bins=bins.tolist(), weights=weights, color="tab:blue"
    )
    ax.axvline(threshold_m * 100, color="k", ls="--", lw=1)
    within = float(np.mean(e_cm < threshold_m * 100)) if e_cm.size else float("nan")
    ax.set_xlabel("localisation error (cm)")
    ax.set_ylabel("probability mass")
    ax.set_title(title or f"{e_cm.size} objects, {within:.0%} within {threshold_m * 100:.0f} cm")
    data = _figure_bytes(fig)
    plt.close(fig)
    atomic_write_bytes(path, data)
