"""A demonstration's own look at an object against where the other demonstrations put it.

Several demonstrations of one scene each look at an object before picking it. Each
look lands off the object by that demonstration's look error: what is left of its gaze
calibration after the known places removed its offset, where on the block the person
looked, the block's height seen at an angle. The error is about the same size for every
demonstration of a scene, and it does not shrink with the number of fixations (they
share it). The other demonstrations' looks, fused, place the object with a standard
deviation of about that error over the square root of their number.

Two hypotheses explain this demonstration's look at the instance the plan names:

* **same** (prior :data:`SCENE_SAME_PRIOR`: the scene is shared): the object is at the
  map's place; the look falls about it at the map's error plus the look error
  (a Gaussian of variance ``sigma_map^2 + sigma_look^2`` per axis), except for this
  demonstration's share of slipped looks (measured on its other looks: how often they
  disagree with the map), which fall anywhere on the table;
* **other**: the object is somewhere else, anywhere on the table, the look about it
  (density ``1 / area``).

If *same* is the more probable, the instance is the product of the two Gaussians (the
look's own estimate at ``sigma_look`` and the map's place at ``sigma_map``): close to
the map when the map rests on several demonstrations; or, if the look more probably
slipped, the map's place itself. Otherwise the look contradicts
the map (a demonstration whose looks agree with the map, looking far from it) and the
instance stays where this demonstration's own gaze put it. Every instance is then
moved onto the table if it lies off it (the table supports every object).

Which object a pick took is decided before that, in the plan posterior
(:class:`MapPlaceEvidence`): each look at a moved object's start is weighed against
the map's place of the object the plan names, so the order of the picks comes from
this demonstration's looks and the places from the map.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace

import numpy as np

from grounding.model.instances import InstanceBelief, InstanceKey, SegmentSummary, key_name
from grounding.posterior.grounding_result import Grounding
from grounding.posterior.plan_posterior import InstanceEvidence
from perception.geometry.table import TableOutline

#: Variance of a look with no supporting fixation (a step the segmentation left empty).
EMPTY_LOOK_VAR_M2 = 0.1**2


@dataclass(frozen=True)
class SharedPlace:
    """Where the other demonstrations of a scene put one instance.

    Attributes:
        xy_m: the fused place (table frame, metres).
        sigma_m: its standard deviation per axis (m).
        n_demos: how many demonstrations agree on it.
    """

    xy_m: tuple[float, float]
    sigma_m: float
    n_demos: int


@dataclass(frozen=True)
class LookError:
    """How far one demonstration's look at an object falls from the object, in a scene.

    Attributes:
        sigma_m: standard deviation per axis of a look about the place (m).
    """

    sigma_m: float


#: Prior that an object stood where the other demonstrations of the scene saw it (the
#: scene is shared: an object moved between demonstrations is the exception).
SCENE_SAME_PRIOR = 0.95
#: A look this far from a place or farther disagrees with it (m).
AGREE_RADIUS_M = 0.05


#: Share of a demonstration's looks at an object that fall anywhere on the table rather
#: than about the map's place, in the plan posterior (a slipped look, a block that stood
#: elsewhere in this demonstration).
MAP_LOOK_SLIP = 0.1


class MapPlaceEvidence:
    """Instance evidence that weighs each look against the map's place of its object.

    Which block a demonstration picked at a step is what the plan posterior decides;
    without the map every block's start is uniform over the table, so the pick looks
    cannot tell the blocks apart. With the other demonstrations' places, the steps
    ``group`` looking at the start-of-task instance of ``symbol`` (those with fixations)
    have their evidence
    under *same* (the object at the map's place: the looks' weighted mean ``c`` falls
    about it at ``sigma_map^2 + sigma_look^2 + 1 / W`` per axis, ``W`` the looks'
    summed precision) with probability ``1 - slip``, and under the uniform prior
    otherwise: the base evidence gains
    ``log((1 - slip) * area * N(c; place, var I) + slip)``. The order of the picks then
    comes from this demonstration's own looks, the places from the map.

    Only symbols that no plan looks at after moving them may be given
    (:func:`~grounding.model.plan_protocol.start_looked_symbols`): every group of their
    steps looks at their start.

    Args:
        base: the segmentation's instance evidence (uniform or known places).
        summary: the segmentation's item segments.
        places: per symbol, the other demonstrations' place of its start.
        error: the scene's look error.
        revisit_sigma_m: ``instances.revisit_sigma_m`` of the model (m).
        area_m2: the table's area (m²).
        slip: share of looks that fall anywhere (0..1).
    """

    def __init__(
        self,
        base: InstanceEvidence,
        summary: SegmentSummary,
        places: Mapping[str, SharedPlace],
        error: LookError,
        revisit_sigma_m: float,
        area_m2: float,
        slip: float = MAP_LOOK_SLIP,
    ) -> None:
        self._base = base
        self._places = dict(places)
        self._look_var = error.sigma_m**2
        v = revisit_sigma_m**2 + summary.var_m2 / np.maximum(summary.n_eff, 1.0)
        # an empty segment (no fixation) says nothing of where its object is
        self._w = np.where(summary.n_eff > 0, 1.0 / v, 0.0).tolist()
        self._mean = summary.mean_m.tolist()
        self._area = area_m2
        self._slip = slip
        self._gain: dict[tuple[str, tuple[int, ...]], float] = {}

    def __call__(self, symbol: str, group: tuple[int, ...]) -> float:
        """Log marginal of the steps in ``group`` looking at one instance of ``symbol``."""
        value = self._base(symbol, group)
        place = self._places.get(symbol)
        if place is None or not group:
            return value
        key = (symbol, group)
        gain = self._gain.get(key)
        if gain is None:
            gain = self._group_gain(place, group)
            self._gain[key] = gain
        return value + gain

    def _group_gain(self, place: SharedPlace, group: tuple[int, ...]) -> float:
        total = sum(self._w[j] for j in group)
        if total <= 0:
            return 0.0
        cx = sum(self._w[j] * self._mean[j][0] for j in group) / total
        cy = sum(self._w[j] * self._mean[j][1] for j in group) / total
        var = place.sigma_m**2 + self._look_var + 1.0 / total
        d2 = (cx - place.xy_m[0]) ** 2 + (cy - place.xy_m[1]) ** 2
        near = math.exp(-d2 / (2 * var)) / (2 * math.pi * var)
        return math.log((1.0 - self._slip) * self._area * near + self._slip)


def p_same_look(
    own_xy_m: np.ndarray,
    own_var_m2: float,
    place: SharedPlace,
    error: LookError,
    slip: float,
    area_m2: float,
    prior: float = SCENE_SAME_PRIOR,
) -> float:
    """Posterior probability that the object is at the shared place, given this look.

    *Same*: the object is at the place; this demonstration's look at it falls about it
    at the look error with probability ``1 - slip``, anywhere on the table with
    probability ``slip`` (a miscalibrated or slipped look). *Other*: the object is
    anywhere on the table, the look about it: density ``1 / area``.

    Args:
        own_xy_m: the look's estimate, shape ``(2,)`` (m).
        own_var_m2: the variance per axis of that estimate from its fixations (m²).
        place: where the other demonstrations put the object.
        error: the scene's look error.
        slip: this demonstration's share of looks anywhere (0..1).
        area_m2: the table's area (m²).
        prior: prior probability of *same*.
    """
    var = error.sigma_m**2 + own_var_m2 + place.sigma_m**2
    d2 = float(np.sum((np.asarray(own_xy_m) - np.asarray(place.xy_m)) ** 2))
    near = math.exp(-d2 / (2 * var)) / (2 * math.pi * var)
    same = prior * ((1.0 - slip) * near + slip / area_m2)
    other = (1.0 - prior) / area_m2
    return same / (same + other)


def slipped_look(
    own_xy_m: np.ndarray,
    own_var_m2: float,
    place: SharedPlace,
    error: LookError,
    slip: float,
    area_m2: float,
) -> bool:
    """Given *same*, whether the look more probably slipped than fell about the place.

    Arguments as :func:`p_same_look`.
    """
    var = error.sigma_m**2 + own_var_m2 + place.sigma_m**2
    d2 = float(np.sum((np.asarray(own_xy_m) - np.asarray(place.xy_m)) ** 2))
    near = math.exp(-d2 / (2 * var)) / (2 * math.pi * var)
    return slip / area_m2 > (1.0 - slip) * near


def bind_to_map(
    grounding: Grounding,
    shared: Mapping[InstanceKey, SharedPlace],
    error: LookError,
    keep: frozenset[str] = frozenset(),
    radius_m: float = AGREE_RADIUS_M,
    prior: float = SCENE_SAME_PRIOR,
) -> Grounding:
    """The grounding's start-of-task instances given the other demonstrations' places.

    Each instance ``(symbol, 0)`` with a shared place (``symbol`` not in ``keep``)
    becomes the product of its own estimate (at the look error) and the shared place
    when its look does not contradict the place (:func:`p_same_look` at least 1/2);
    then every instance is moved onto the table (:meth:`nearest`). A look ``radius_m``
    or farther from a place only one other demonstration supports is kept (of two
    demonstrations that disagree, either may have slipped). The
    demonstration's slip share is measured on its other such instances: the share
    whose estimate lies ``radius_m`` or farther from the shared place (with half a
    look of each kind added, so that a few looks give a share between 0 and 1).
    ``details`` gains ``"map_bound"``: per instance name, the posterior of *same* and
    whether it was bound.

    Args:
        grounding: one demonstration's grounding.
        shared: the other demonstrations' places of start-of-task instances.
        error: the scene's look error.
        keep: symbols whose instances stay as grounded (e.g. the task's known places,
            already priors of the grounding).
        radius_m: a look this far from its place or farther disagrees with it (m).
        prior: prior probability that an object stood where the others saw it.
    """
    table = grounding.program.table
    candidates = {
        key: (belief, shared[key])
        for key, belief in grounding.instances.items()
        if key[1] == 0 and key in shared and key[0] not in keep
    }
    far = {
        key: bool(np.linalg.norm(b.mean_m - np.asarray(place.xy_m)) >= radius_m)
        for key, (b, place) in candidates.items()
    }
    n_far = sum(far.values())
    out: dict[InstanceKey, InstanceBelief] = {}
    report: dict[str, dict[str, float | bool]] = {}
    for key, belief in grounding.instances.items():
        if key not in candidates:
            out[key] = _on_table(belief, table)
            continue
        place = shared[key]
        slip = (n_far - far[key] + 0.5) / (len(candidates) - 1 + 1.0)
        own_var = _estimate_var(belief)
        p = p_same_look(belief.mean_m, own_var, place, error, slip, table.area_m2, prior)
        # one other demonstration cannot outvote this one: of two that disagree, either
        # may have slipped, so a far look is replaced only by a place two or more agree on
        bound = p >= 0.5 and (place.n_demos >= 2 or not far[key])
        slipped = bound and slipped_look(belief.mean_m, own_var, place, error, slip, table.area_m2)
        if slipped:  # the look tells nothing of where the object is: the map's place
            var = place.sigma_m**2
            belief = replace(belief, mean_m=np.asarray(place.xy_m), cov_m2=np.diag([var, var]))
        elif bound:
            look_var = error.sigma_m**2 + own_var
            map_var = place.sigma_m**2
            var = 1.0 / (1.0 / look_var + 1.0 / map_var)
            mean = var * (belief.mean_m / look_var + np.asarray(place.xy_m) / map_var)
            belief = replace(belief, mean_m=mean, cov_m2=np.diag([var, var]))
        out[key] = _on_table(belief, table)
        report[key_name(key)] = {
            "p_same": round(float(p), 4),
            "slip": round(float(slip), 3),
            "bound": bool(bound),
            "slipped": bool(slipped),
        }
    return replace(grounding, instances=out, details={**grounding.details, "map_bound": report})


def on_table(grounding: Grounding) -> Grounding:
    """The grounding with every instance that lies off the table moved onto its edge."""
    table = grounding.program.table
    moved = {k: _on_table(b, table) for k, b in grounding.instances.items()}
    return replace(grounding, instances=moved)


def _estimate_var(belief: InstanceBelief) -> float:
    """Variance per axis of an instance's estimate from its own fixations (m²)."""
    if belief.n_fixations <= 0:
        return EMPTY_LOOK_VAR_M2
    return float(np.trace(belief.cov_m2) / 2 / max(belief.n_fixations, 1.0))


def _on_table(belief: InstanceBelief, table: TableOutline) -> InstanceBelief:
    if not np.isfinite(belief.mean_m).all() or bool(table.contains(belief.mean_m[None])[0]):
        return belief
    return replace(belief, mean_m=table.nearest(belief.mean_m[None])[0])
