"""Known places: a prior on where some plan symbols are, used by the plan posterior.

A task may know where some of its instances are: GAIPAT's assembly slots are drawn
on the instruction slides, a robot knows its bins. A ``places.toml`` file beside the
problem gives, per symbol, a position in the table frame (metres) and its
uncertainty::

    # places.toml: where some plan symbols are (table frame, metres)
    [d1]
    xy_m = [0.395, 0.171]
    sigma_m = 0.01                          # standard deviation per axis (m), or
    # cov_m2 = [[1e-4, 0.0], [0.0, 1e-4]]   # a full covariance (m²)

Without a known place, the instance evidence integrates the instance position over
a uniform prior on the table (:class:`~grounding.posterior.plan_posterior.GroupEvidence`); with
one, over the Gaussian prior instead, in closed form (:class:`KnownPlaceEvidence`).
Plans that put things in different known places then stop tying.

A known place is for a symbol that no plan moves (a slot, a bin, a location): its
one instance is where the file says. The file of a problem is
``<problem stem>.places.toml`` beside it, else ``places.toml`` beside it.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Iterable
from pathlib import Path

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from grounding.model.instances import SegmentSummary
from grounding.model.plan_protocol import PlanSet, edge_steps
from grounding.posterior.plan_posterior import GroupEvidence
from perception.errors import InputFileError, OptionError
from perception.io.json_toml import load_toml
from perception.io.validation import MAX_COORD_M, CoordM, LengthM

logger = logging.getLogger(__name__)

PLACES_FILENAME = "places.toml"


class KnownPlace(BaseModel):
    """Where one symbol is: a Gaussian in the table frame.

    Exactly one of ``sigma_m`` (isotropic standard deviation) and ``cov_m2`` (a
    symmetric positive definite 2 x 2 covariance) is given.
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    xy_m: tuple[CoordM, CoordM] = Field(description="position [x, y] in the table frame (m)")
    sigma_m: LengthM | None = Field(None, description="standard deviation per axis (m)")
    cov_m2: tuple[tuple[float, float], tuple[float, float]] | None = Field(
        None, description="covariance [[xx, xy], [xy, yy]] (m²)"
    )
    level: int | None = Field(
        None,
        ge=0,
        le=1000,
        description="stack level of what is put there (0: on the table), for the gaze "
        "drift of a stack seen at an angle (instances.level_drift_m)",
    )

    @model_validator(mode="after")
    def _one_spread(self) -> KnownPlace:
        if not all(math.isfinite(v) for v in self.xy_m):
            raise ValueError("xy_m must be two finite numbers (metres)")
        if (self.sigma_m is None) == (self.cov_m2 is None):
            raise ValueError("give exactly one of sigma_m (m) and cov_m2 (m²)")
        if self.sigma_m is not None and not math.isfinite(self.sigma_m):
            raise ValueError("sigma_m must be finite")
        if self.cov_m2 is not None:
            c = np.asarray(self.cov_m2, dtype=float)
            if not np.isfinite(c).all() or abs(c[0, 1] - c[1, 0]) > 1e-12:
                raise ValueError("cov_m2 must be a finite symmetric 2 x 2 matrix")
            if np.abs(c).max() > MAX_COORD_M**2:
                raise ValueError(f"cov_m2 entries must be at most {MAX_COORD_M**2:g} m²")
            if c[0, 0] <= 0 or np.linalg.det(c) <= 0:
                raise ValueError("cov_m2 must be positive definite")
        return self

    def covariance_m2(self) -> np.ndarray:
        """The covariance, shape ``(2, 2)``, m²."""
        if self.cov_m2 is not None:
            return np.asarray(self.cov_m2, dtype=float)
        assert self.sigma_m is not None  # the validator guarantees one of the two
        return np.eye(2) * self.sigma_m**2


class KnownPlaces(BaseModel):
    """Known places of plan symbols, keyed by symbol."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    places: dict[str, KnownPlace] = Field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.places)

    def get(self, symbol: str) -> KnownPlace | None:
        """The known place of ``symbol``, if any."""
        return self.places.get(symbol)

    def merged(self, other: KnownPlaces) -> KnownPlaces:
        """These places with ``other``'s added (``other`` wins on a shared symbol)."""
        return KnownPlaces(places={**self.places, **other.places})

    def to_toml(self, header: str = "") -> str:
        """The ``places.toml`` text of these places (``header``: a comment line)."""
        lines = [f"# {header}"] if header else []
        lines.append("# Known places of plan symbols: table frame, metres (GLIDE README).")
        for symbol, place in sorted(self.places.items()):
            lines += ["", f"[{symbol}]", f"xy_m = [{place.xy_m[0]:.6g}, {place.xy_m[1]:.6g}]"]
            if place.level is not None:
                lines.append(f"level = {place.level}")
            if place.sigma_m is not None:
                lines.append(f"sigma_m = {place.sigma_m:.6g}")
            else:
                assert place.cov_m2 is not None
                (a, b), (c, d) = place.cov_m2
                lines.append(f"cov_m2 = [[{a:.6g}, {b:.6g}], [{c:.6g}, {d:.6g}]]")
        return "\n".join(lines) + "\n"


def read_places(path: str | Path) -> KnownPlaces:
    """Read a known-places file.

    Args:
        path: the ``places.toml`` file.

    Raises:
        InputFileError: missing or not UTF-8, TOML syntax error, an entry that is not a
            table, or a bad field (named with its symbol).
    """
    p = Path(path)
    raw = load_toml(p, "known-places file")  # a regular file, bounded, finite numbers
    places = {}
    for symbol, entry in raw.items():
        if not isinstance(entry, dict):
            raise InputFileError(
                f"'{symbol}': expected a table [{symbol}] with xy_m and sigma_m or cov_m2", p
            )
        try:
            places[symbol] = KnownPlace.model_validate(entry)
        except ValidationError as err:
            first = err.errors()[0]
            loc = ".".join(str(x) for x in first["loc"])
            msg = str(first["msg"]).removeprefix("Value error, ")
            raise InputFileError(f"[{symbol}]{' ' + loc if loc else ''}: {msg}", p) from err
    if not places:
        raise InputFileError("no known places in the file (one [symbol] table per place)", p)
    return KnownPlaces(places=places)


def places_path(problem: str | Path) -> Path | None:
    """The known-places file of a problem, if there is one.

    ``<stem>.places.toml`` beside the problem, else ``places.toml`` beside it.
    """
    problem = Path(problem)
    for candidate in (problem.with_name(f"{problem.stem}.{PLACES_FILENAME}"),
                      problem.with_name(PLACES_FILENAME)):  # fmt: skip
        if candidate.is_file():
            return candidate
    return None


def plan_set_symbols(plan_set: PlanSet) -> tuple[set[str], set[str]]:
    """The symbols the plan set's steps look at or take from, and those its steps move.

    A one-action move's source (``tray`` in ``(move cup-1 tray seat-1)``) counts as used:
    its known place is where the robot finds the object the person never looked at.
    """
    looked: set[str] = set()
    moved: set[str] = set()
    for step in edge_steps(plan_set):
        looked.add(step.item)
        if step.source:
            looked.add(step.source)
        if step.moves:
            moved.add(step.object)
    return looked, moved


def check_places(places: KnownPlaces, plan_set: PlanSet, path: str | Path | None) -> None:
    """Refuse known places the plan set cannot use.

    Raises:
        InputFileError: a symbol no step looks at, or one that some plan moves (a
            known place is for a thing that stays put).
    """
    looked, moved = plan_set_symbols(plan_set)
    for symbol in places.places:
        if symbol in moved:
            raise InputFileError(
                f"[{symbol}]: the plans move '{symbol}'; a known place is for a symbol that "
                "stays put (a slot, a bin, a location)",
                path,
            )
        if symbol not in looked:
            raise InputFileError(
                f"[{symbol}]: no plan step looks at '{symbol}' (symbols looked at: "
                f"{', '.join(sorted(looked))})",
                path,
            )


def places_for(
    problem: str | Path,
    plan_set: PlanSet,
    places: str | Path | None = None,
    used: bool = True,
) -> KnownPlaces | None:
    """The known places a grounding of ``problem`` uses: ``places``, else the problem's own.

    Args:
        problem: the PDDL problem file (its known-places file is beside it, see
            :func:`places_path`).
        plan_set: its P_T (the places are checked against it).
        places: a known-places file to use instead.
        used: whether the inference method grounds with known places (the exact
            method does); ``False``: none are read, and a file the problem has is
            named in a warning.

    Raises:
        InputFileError: a bad known-places file (one line naming it).
        OptionError: ``places`` given while ``used`` is ``False``.
    """
    path = Path(places) if places is not None else places_path(problem)
    if path is None:
        return None
    if not used:
        if places is not None:
            raise OptionError("{param} is not used by this method", parameter="places")
        logger.warning("%s: known places are used by the exact method only", path)
        return None
    known = read_places(path)
    check_places(known, plan_set, path)
    logger.info("known places of %d symbols from %s", len(known), path)
    return known


def as_seen(places: KnownPlaces, level_drift_m: tuple[float, float] | None) -> KnownPlaces:
    """Where gaze lands on each known place: moved by its level times ``level_drift_m``.

    Places without a level, or no drift, are unchanged.
    """
    if level_drift_m is None or not any(p.level for p in places.places.values()):
        return places
    dx, dy = level_drift_m
    return KnownPlaces(
        places={
            s: p
            if not p.level
            else p.model_copy(update={"xy_m": (p.xy_m[0] + p.level * dx, p.xy_m[1] + p.level * dy)})
            for s, p in places.places.items()
        }
    )


def fit_level_drift(
    offsets_m: np.ndarray, levels: np.ndarray, demo: np.ndarray
) -> tuple[float, float]:
    """The gaze drift per stack level, from labelled looks at known places.

    Each look's offset (look minus place) is taken relative to the median offset of its
    demonstration's level-0 looks (a demo's own calibration offset), then the drift is
    the least-squares slope through the origin against the level.

    Args:
        offsets_m: shape ``(N, 2)``: look minus place, metres.
        levels: shape ``(N,)``: the places' stack levels.
        demo: shape ``(N,)``: which demonstration each look is from (any labels).

    Raises:
        GlideError: no look above level 0 in a demonstration with level-0 looks.
    """
    from perception.errors import GlideError

    rel, lev = [], []
    for name in np.unique(demo):
        mine = demo == name
        ground = mine & (levels == 0)
        if not ground.any():
            continue
        base = np.median(offsets_m[ground], axis=0)
        up = mine & (levels > 0)
        rel.append(offsets_m[up] - base)
        lev.append(levels[up])
    if not rel or not np.concatenate(lev).size:
        raise GlideError("no labelled look at a known place above level 0 to fit level_drift_m")
    r, k = np.concatenate(rel), np.concatenate(lev).astype(float)
    slope = (k[:, None] * r).sum(axis=0) / (k**2).sum()
    return (float(slope[0]), float(slope[1]))


def log_gaussian2(x: np.ndarray, mean: np.ndarray, cov: np.ndarray) -> float:
    """``log N(x; mean, cov)`` in two dimensions (``x``, ``mean``: shape ``(2,)``)."""
    d = x - mean
    det = cov[0, 0] * cov[1, 1] - cov[0, 1] * cov[1, 0]
    quad = (cov[1, 1] * d[0] ** 2 - 2 * cov[0, 1] * d[0] * d[1] + cov[0, 0] * d[1] ** 2) / det
    return float(-math.log(2 * math.pi) - 0.5 * math.log(det) - 0.5 * quad)


class KnownPlaceEvidence(GroupEvidence):
    """:class:`GroupEvidence` with a Gaussian prior on the instances of known places.

    For a symbol with a known place ``N(p, S)``, the looks ``m_j ~ N(mu, v_j I)`` are
    integrated over ``mu ~ N(p, S)`` instead of a uniform prior on the table. With
    ``W = sum_j 1/v_j`` and ``c`` the ``1/v_j``-weighted mean of the looks,
    ``prod_j N(m_j; mu, v_j I) = K * N(mu; c, I / W)``, and the integral of
    ``N(mu; p, S) N(mu; c, I / W)`` is ``N(c; p, S + I / W)``: the log marginal is
    ``log K + log N(c; p, S + I / W)``. Other symbols keep the uniform prior.
    """

    def __init__(
        self,
        summary: SegmentSummary,
        revisit_sigma_m: float,
        area_m2: float,
        places: KnownPlaces,
    ) -> None:
        super().__init__(summary, revisit_sigma_m, area_m2)
        self._places = {
            s: (np.asarray(p.xy_m), p.covariance_m2()) for s, p in places.places.items()
        }
        self._known: dict[tuple[str, tuple[int, ...]], float] = {}

    def __call__(self, symbol: str, group: tuple[int, ...]) -> float:
        """Log marginal of the steps in ``group`` looking at one instance of ``symbol``."""
        place = self._places.get(symbol)
        if place is None or not group:
            return super().__call__(symbol, group)
        key = (symbol, group)
        found = self._known.get(key)
        if found is not None:
            return found
        total = sum(self._w[j] for j in group)
        sx = sum(self._wx[j] for j in group)
        sy = sum(self._wy[j] for j in group)
        sq = sum(self._wsq[j] for j in group) - (sx * sx + sy * sy) / total
        centre = np.array([sx / total, sy / total])
        value = (
            -sum(self._lognorm[j] for j in group)
            + math.log(2 * math.pi / total)
            - 0.5 * max(sq, 0.0)
            + log_gaussian2(centre, place[0], place[1] + np.eye(2) / total)
        )
        self._known[key] = value
        return value


def instance_evidence(
    summary: SegmentSummary,
    revisit_sigma_m: float,
    area_m2: float,
    places: KnownPlaces | None,
) -> GroupEvidence:
    """The instance evidence of a segmentation: with known places if there are any."""
    if places is None or not len(places):
        return GroupEvidence(summary, revisit_sigma_m, area_m2)
    return KnownPlaceEvidence(summary, revisit_sigma_m, area_m2, places)


def look_log_ratio(
    table_xy_m: np.ndarray,
    places: Iterable[KnownPlace | None],
    look_sigma_m: float,
    weight: float,
    area_m2: float,
) -> list[np.ndarray]:
    """Per-step, per-fixation log ratio of a look at a known place against anywhere.

    For a step whose item has a known place ``N(p, S)``, a fixation of its look is
    drawn from ``weight * N(p, S + look_sigma_m² I) + (1 - weight) / area`` instead of
    the uniform ``1 / area``; the log ratio of the two is the per-fixation bonus the
    segmentation adds inside that step's item segment (0 for steps without one).

    Args:
        table_xy_m: fixations, shape ``(T, 2)``, metres.
        places: per plan step, its item's known place or None.
        look_sigma_m: spread of a look's fixations about the place (gaze error, m).
        weight: share of a look's fixations near the place, in ``(0, 1]``.
        area_m2: the table's area (m²).

    Returns:
        One array of shape ``(T,)`` per step.
    """
    out = []
    zero = np.zeros(table_xy_m.shape[0])
    for place in places:
        if place is None:
            out.append(zero)
            continue
        cov = place.covariance_m2() + np.eye(2) * look_sigma_m**2
        inv = np.linalg.inv(cov)
        d = table_xy_m - np.asarray(place.xy_m)
        quad = np.einsum("ni,ij,nj->n", d, inv, d)
        dens = np.exp(-0.5 * quad) / (2 * math.pi * math.sqrt(np.linalg.det(cov)))
        out.append(np.log(weight * dens * area_m2 + (1.0 - weight)))
    return out
