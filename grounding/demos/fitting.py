"""Learning the model's parameters from demonstrations with labelled segments."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from grounding.model.params import ModelParams, RolePrior, with_values
from perception.errors import GlideError
from perception.fixations.labels import FixationLabel


@dataclass(frozen=True)
class LabelledProgram:
    """A fixation program with a label per fixation.

    Attributes:
        t_s: shape ``(T,)``, seconds.
        table_xy_m: shape ``(T, 2)``, metres.
        labels: shape ``(T,)``: step index of an item dwell, -1 transition,
            -2 glance, -3 outlier (other negative codes are ignored).
        d_max_m: the table's D_max.
        targets_m: true position of each step's item, shape ``(L, 2)``, or None.
        roles: what each step looks at (``object`` or ``location``), or None.
        extent_m: the table's bounding box ``(xmin, ymin, xmax, ymax)``, or None.
        start_s: when the recording started (s), or None (the first fixation).
    """

    t_s: np.ndarray
    table_xy_m: np.ndarray
    labels: np.ndarray
    d_max_m: float
    targets_m: np.ndarray | None = None
    roles: list[str] | None = None
    extent_m: tuple[float, float, float, float] | None = None
    start_s: float | None = None


@dataclass(frozen=True)
class FitReport:
    """Fitted parameters and the data behind them."""

    params: ModelParams
    n_item_pairs: int
    n_transition_pairs: int
    n_dwells: int


def _em_exp_uniform(d: np.ndarray, d_max: float, iters: int = 100) -> tuple[float, float]:
    """Fit ``(1-w) Exp(mean) + w U(0, d_max)`` to distances; returns (mean, w)."""
    mean = float(np.mean(d))
    w = 0.01
    for _ in range(iters):
        p_exp = (1 - w) * np.exp(-d / mean) / mean
        p_uni = w / d_max
        r = p_uni / (p_exp + p_uni)
        w = float(np.clip(r.mean(), 1e-6, 0.5))
        mean = float(np.sum((1 - r) * d) / max(np.sum(1 - r), 1e-12))
    return mean, w


def fit_role_prior(
    programs: Sequence[LabelledProgram], shape: tuple[int, int] = (12, 24), pseudo: float = 1.0
) -> RolePrior:
    """Histogram densities of item fixations by role and of transitions (see RolePrior).

    Args:
        programs: labelled programs with ``roles`` and ``extent_m``.
        shape: grid rows (along y) and columns (along x).
        pseudo: count added to every cell (smoothing).

    Raises:
        GlideError: no program has roles and an extent.
    """
    usable = [p for p in programs if p.roles is not None and p.extent_m is not None]
    if not usable:
        raise GlideError("no labelled demonstration says what its steps look at")
    extent = usable[0].extent_m
    assert extent is not None
    xmin, ymin, xmax, ymax = extent
    ny, nx = shape
    counts = {r: np.full(shape, pseudo) for r in ("object", "location", "transition")}
    for p in usable:
        assert p.roles is not None
        for role in ("object", "location", "transition"):
            if role == "transition":
                sel = p.labels == FixationLabel.TRANSITION
            else:
                steps = [j for j, r in enumerate(p.roles) if r == role]
                sel = np.isin(p.labels, steps)
            xy = p.table_xy_m[sel]
            h, _, _ = np.histogram2d(
                xy[:, 1], xy[:, 0], bins=shape, range=[[ymin, ymax], [xmin, xmax]]
            )
            counts[role] += h
    cell = (xmax - xmin) / nx * (ymax - ymin) / ny
    logs = {r: np.log(c / c.sum() / cell).tolist() for r, c in counts.items()}
    return RolePrior(
        extent_m=extent,
        object=logs["object"],
        location=logs["location"],
        transition=logs["transition"],
    )


def fit_params(
    programs: Sequence[LabelledProgram],
    base: ModelParams,
    min_item_quantile: float = 0.05,
    role_prior: bool = False,
) -> FitReport:
    """Learn the model's parameters from labelled programs.

    It fits lambda_m, lambda_s, the outlier and glance weights, the shortest item
    look, the shortest look-around before the first step and the revisit spread.

    lambda_m is the mean step inside labelled item dwells (with an outlier component
    fitted by EM when the base has an outlier weight); lambda_s the mean step inside
    transitions (of ``D_max - d`` for the paper's likelihood, matching eq. 5);
    ``glance_weight`` the share of glance steps among the steps between two items;
    ``min_item_s`` 80% of the ``min_item_quantile`` quantile of dwell durations;
    ``min_head_s`` (when ``base`` uses it) half that quantile of the time from the
    recording's start to the first labelled look (a labelled look may start after the
    gaze reached the item); with ``segmentation.durations``, the step-duration prior's
    means and spreads (:func:`~grounding.priors.durations.fit_durations`, from the ends of
    consecutive labelled looks).

    Args:
        programs: labelled demonstrations.
        base: the model whose switches (likelihood, despike, ...) are kept.
        min_item_quantile: quantile of dwell durations that sets ``min_item_s``.
        role_prior: also learn where each role's fixations fall (:func:`fit_role_prior`).

    Raises:
        GlideError: no labelled item or transition steps.
    """
    item_d, trans_d, trans_dmax, between, glance = [], [], [], 0, 0
    durations: list[float] = []
    first_looks: list[float] = []
    deviations: list[np.ndarray] = []
    for prog in programs:
        lab, xy, t = prog.labels, prog.table_xy_m, prog.t_s
        d = np.linalg.norm(np.diff(xy, axis=0), axis=1)
        same = lab[1:] == lab[:-1]
        item_d.append(d[same & (lab[1:] >= 0)])
        tr = same & (lab[1:] == FixationLabel.TRANSITION)
        trans_d.append(d[tr])
        trans_dmax.append(np.maximum(prog.d_max_m - d[tr], 0.0))
        between_codes = (FixationLabel.TRANSITION, FixationLabel.GLANCE)
        in_between = np.isin(lab[1:], between_codes) & np.isin(lab[:-1], between_codes)
        between += int(in_between.sum())
        is_glance = lab == FixationLabel.GLANCE
        glance += int((in_between & is_glance[1:] & is_glance[:-1]).sum())
        if (lab >= 0).any():
            start = float(t[0]) if prog.start_s is None else prog.start_s
            first_looks.append(float(t[np.argmax(lab >= 0)]) - start)
        for step in np.unique(lab[lab >= 0]):
            idx = np.flatnonzero(lab == step)
            durations.append(float(t[idx[-1]] - t[idx[0]]))
            if prog.targets_m is not None and step < len(prog.targets_m):
                deviations.append(xy[idx].mean(axis=0) - prog.targets_m[int(step)])
    items = np.concatenate(item_d) if item_d else np.zeros(0)
    trans = np.concatenate(trans_d) if trans_d else np.zeros(0)
    if items.size < 2:
        raise GlideError("no labelled item dwells to fit lambda_m (labels >= 0)")
    if trans.size < 2:
        raise GlideError("no labelled transitions to fit lambda_s (label -1)")
    d_max = float(np.median([p.d_max_m for p in programs]))
    lik, seg = base.likelihood, base.segmentation
    update: dict[str, object] = {}
    if lik.outlier_weight > 0:
        lam_m, w = _em_exp_uniform(items, d_max)
        update["likelihood.outlier_weight"] = w
    else:
        lam_m = float(items.mean())
    update["likelihood.lambda_m_m"] = max(lam_m, 1e-4)
    if lik.kind == "paper":
        update["likelihood.lambda_s_m"] = float(np.concatenate(trans_dmax).mean())
    else:
        update["likelihood.lambda_s_m"] = float(trans.mean())
    if lik.glance_weight > 0 and between:
        update["likelihood.glance_weight"] = float(np.clip(glance / between, 1e-3, 0.9))
    if seg.min_item_s > 0 and durations:
        update["segmentation.min_item_s"] = float(0.8 * np.quantile(durations, min_item_quantile))
    if seg.free_ends is not None and seg.free_ends.min_head_s > 0 and first_looks:
        update["segmentation.free_ends.min_head_s"] = float(
            0.5 * np.quantile(first_looks, min_item_quantile)
        )
    if deviations:
        dev = np.asarray(deviations)
        update["instances.revisit_sigma_m"] = float(max(np.sqrt(np.mean(dev**2)), 1e-3))
    if role_prior:
        update["role_prior"] = fit_role_prior(programs)
    if seg.durations is not None:
        from grounding.priors.durations import fit_durations, interval_samples

        update["segmentation.durations"] = fit_durations(
            [interval_samples(p.t_s, p.labels, p.roles or []) for p in programs],
            seg.durations,
        )
    params = with_values(base, update)
    return FitReport(params, int(items.size), int(trans.size), len(durations))
