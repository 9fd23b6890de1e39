"""Figures: the paper's Fig. 6 (a grounded fixation program) and Fig. 7 (errors)."""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from grounding.model.instances import key_name
from grounding.posterior.grounding_result import Grounding
from perception.appearance.colour_names import NAMED_RGBA, colour_in_name
from perception.geometry.table import CircleTable
from perception.io.output_files import atomic_write_bytes


def _figure_bytes(fig: object, tight: bool = True) -> bytes:
    """PNG bytes at 120 dpi; ``tight`` crops to the drawn content (one more draw pass)."""
    buf = io.BytesIO()
    crop = "tight" if tight else None
    fig.savefig(buf, format="png", dpi=120, bbox_inches=crop)  # type: ignore[attr-defined]
    return buf.getvalue()


def plot_grounding(
    grounding: Grounding,
    path: str | Path,
    title: str = "",
    colours: Mapping[str, str] | None = None,
) -> None:
    """Draw a grounding (:func:`grounding_png`) into a PNG file, written atomically."""
    atomic_write_bytes(path, grounding_png(grounding, title, colours))


def symbol_colours(
    symbols: Sequence[str], colours: Mapping[str, str] | None = None
) -> dict[str, tuple[float, float, float, float]]:
    """The colour each symbol is drawn in: declared or learnt, else its name's, else a cycle.

    Args:
        symbols: the plan symbols.
        colours: symbol -> colour name (declared attributes, learnt appearances);
            names not in :data:`~perception.appearance.colour_names.NAMED_RGBA` are ignored.

    Returns:
        symbol -> RGBA. Symbols without a colour get matplotlib's ``tab10`` colours
        in order (without its grey, the transitions' colour).
    """
    import matplotlib

    given = dict(colours or {})
    out: dict[str, tuple[float, float, float, float]] = {}
    for s in symbols:
        name = given.get(s) or colour_in_name(s)
        if name in NAMED_RGBA:
            out[s] = NAMED_RGBA[name]
    tab10 = matplotlib.colormaps["tab10"]
    cycle = [tab10(i) for i in range(10) if i != 7]  # tab10's 7 is grey: the transitions'

    k = 0
    for s in symbols:
        if s not in out:
            r, g, b, a = cycle[k % len(cycle)]
            out[s] = (float(r), float(g), float(b), float(a))
            k += 1
    return out


def grounding_png(
    grounding: Grounding, title: str = "", colours: Mapping[str, str] | None = None
) -> bytes:
    """Fixations coloured by segment and a 1-sigma ellipse per instance (Fig. 6), as PNG.

    Each symbol is drawn in its own colour where one is known (``colours``, else its
    name: ``red-1`` in red); symbols of one colour differ by their marker. Transition
    fixations are grey; objects' instances are solid ellipses, locations (items
    looked at while placing) thick dashed ones. The legend names every mark.

    Args:
        grounding: the result to draw.
        title: optional title.
        colours: symbol -> colour name (declared attributes, learnt appearances).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, Ellipse, Rectangle

    program = grounding.program
    xy = program.table_xy_m
    # a fixed layout with room for the legend on the right: cropping to the drawn
    # content ("tight") draws the figure twice, half of --figure's time
    fig, ax = plt.subplots(figsize=(9.2, 7))
    fig.subplots_adjust(left=0.08, right=0.72, bottom=0.08, top=0.94)
    table = program.table
    if isinstance(table, CircleTable):
        ax.add_patch(Circle((0, 0), table.radius_m, fill=False, color="0.6", lw=1))
    else:
        xmin, ymin, xmax, ymax = table.bounds_m
        ax.add_patch(Rectangle((xmin, ymin), xmax - xmin, ymax - ymin, fill=False, color="0.6"))
    from matplotlib.lines import Line2D

    labels = grounding.labels
    trans = labels % 2 == 1
    ax.plot(xy[:, 0], xy[:, 1], "-", color="0.85", lw=0.5, zorder=1)
    ax.scatter(xy[trans, 0], xy[trans, 1], s=6, c="0.6", zorder=2)
    keys = list(grounding.instances)
    rgba = symbol_colours(sorted({k[0] for k in keys}), colours)
    markers = "os^Dvp*Xh<>"
    used: dict[tuple[float, ...], int] = {}
    marker_of = {}
    for k in keys:
        c = rgba[k[0]]
        marker_of[k] = markers[used.get(c, 0) % len(markers)]
        used[c] = used.get(c, 0) + 1
    for j, key in enumerate(grounding.step_keys):
        w = grounding.summary.weights[j] > 0
        ax.scatter(
            xy[w, 0], xy[w, 1], s=9, color=rgba[key[0]], marker=marker_of[key], zorder=3, lw=0
        )
    places = set()
    for key, belief in grounding.instances.items():
        sd = np.sqrt(np.diag(belief.cov_m2))
        place = all(grounding.plan[j].looks_at == "location" for j in belief.steps)
        if place:
            places.add(key)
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
            color=rgba[key[0]],
        )
    handles = [
        Line2D(
            [], [], ls="", marker=marker_of[k], color=rgba[k[0]], label=f"{key_name(k)} fixations"
        )
        for k in keys
    ]
    handles += [
        Line2D([], [], ls="", marker="o", color="0.6", ms=4, label="transition fixations"),
        Line2D([], [], color="0.85", lw=0.8, label="gaze path"),
        Line2D([], [], color="black", lw=1.2, label="object instance (1-sigma)"),
    ]
    if places:
        handles.append(Line2D([], [], color="purple", lw=2.5, ls="--", label="place (1-sigma)"))
    handles.append(Line2D([], [], color="0.6", lw=1, label="table"))
    ax.set_aspect("equal")
    ax.set_xlabel("x (m, table frame)")
    ax.set_ylabel("y (m, table frame)")
    ax.set_title(title or f"{grounding.method}: {len(grounding.plan)} steps, {len(xy)} fixations")
    ax.legend(
        handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, frameon=False
    )
    data = _figure_bytes(fig, tight=False)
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
    fig, ax = plt.subplots(figsize=(6.5, 4))
    bins = np.arange(0, max(30.0, float(np.nanmax(e_cm)) + 2.5) if e_cm.size else 30.0, 2.5)
    weights = np.full(e_cm.shape, 1.0 / max(e_cm.size, 1))
    ax.hist(
        np.minimum(e_cm, bins[-1] - 0.01),
        bins=bins.tolist(),
        weights=weights,
        color="tab:blue",
        label=f"objects (N = {e_cm.size}; the last bin holds all beyond)",
    )

    def share(limit_cm: float) -> float:
        return float(np.mean(e_cm < limit_cm)) if e_cm.size else float("nan")

    ax.axvline(5.0, color="0.4", ls=":", lw=1, label=f"5 cm: {share(5.0):.0%} within")
    ax.axvline(
        threshold_m * 100,
        color="k",
        ls="--",
        lw=1,
        label=f"{threshold_m * 100:.0f} cm: {share(threshold_m * 100):.0%} within",
    )
    ax.set_xlabel("localisation error (cm)")
    ax.set_ylabel("probability mass")
    ax.legend(fontsize=8, frameon=False)
    ax.set_title(
        title
        or f"N = {e_cm.size} objects: {share(5.0):.0%} within 5 cm, "
        f"{share(threshold_m * 100):.0%} within {threshold_m * 100:.0f} cm"
    )
    if title:
        ax.text(
            0.99,
            0.8,
            f"N = {e_cm.size}\n{share(5.0):.0%} within 5 cm\n"
            f"{share(threshold_m * 100):.0%} within {threshold_m * 100:.0f} cm",
            transform=ax.transAxes,
            ha="right",
            va="top",
            fontsize=9,
        )
    data = _figure_bytes(fig)
    plt.close(fig)
    atomic_write_bytes(path, data)


def plot_step_probability(
    t_s: Sequence[float],
    step: Sequence[int],
    step_p: Sequence[float],
    truth: Sequence[tuple[int, float, float]],
    path: str | Path,
    title: str = "",
) -> None:
    """The step under way over time, as online grounding reported it, against the truth.

    Args:
        t_s: each update's time (s).
        step: the step under way it reported (-1: none yet).
        step_p: its probability.
        truth: ``(step, t_start_s, t_end_s)`` of each step's look (labelled or simulated).
        path: the PNG file (written atomically).
        title: optional title.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.asarray(t_s, dtype=float)
    fig, (ax, bx) = plt.subplots(
        2, 1, figsize=(8, 4.8), sharex=True, gridspec_kw={"height_ratios": [2, 1]}
    )
    for j, start, end in truth:
        ax.axvspan(start, end, color="tab:green", alpha=0.15, lw=0)
        ax.text(0.5 * (start + end), j + 0.35, str(j), ha="center", fontsize=7, color="tab:green")
    starts = sorted((s, j) for j, s, _ in truth)
    if starts:
        true_t = [starts[0][0], *[s for s, _ in starts], t[-1] if t.size else starts[-1][0]]
        true_j = [-1, *[j for _, j in starts], starts[-1][1]]
        ax.step(true_t, true_j, where="post", color="tab:green", lw=1, label="truth (look begun)")
    ax.step(t, step, where="post", color="tab:blue", lw=1.2, label="reported step under way")
    ax.set_ylabel("step")
    ax.legend(fontsize=8, frameon=False, loc="upper left")
    bx.plot(t, step_p, color="tab:orange", lw=1)
    bx.set_ylim(-0.02, 1.02)
    bx.set_ylabel("step_p")
    bx.set_xlabel("time (s)")
    ax.set_title(title or "online grounding: the step under way")
    data = _figure_bytes(fig)
    plt.close(fig)
    atomic_write_bytes(path, data)
