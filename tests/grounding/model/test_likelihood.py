"""The per-pair likelihood: the paper's eqs. 3-5 and the robust model's mixture terms."""

from __future__ import annotations

import numpy as np
import pytest

from grounding.model.likelihood import pair_loglik, per_second
from grounding.model.params import LikelihoodParams

D_MAX = 1.2
XY = np.array([[0.0, 0.0], [0.004, 0.0], [0.30, 0.0], [0.302, 0.003], [0.0, 0.5]])
D = np.hypot(*np.diff(XY, axis=0).T)


def exp_density(d: np.ndarray, mean: float) -> np.ndarray:
    return np.asarray(np.exp(-d / mean) / mean)


def test_paper_likelihood_is_eqs_3_to_5() -> None:
    p = LikelihoodParams(kind="paper")
    pl = pair_loglik(XY, D_MAX, p)
    np.testing.assert_allclose(pl.item, np.log(exp_density(D, p.lambda_m_m)))
    np.testing.assert_allclose(pl.trans, np.log(exp_density(D_MAX - D, p.lambda_s_m)))
    # a pair that straddles a boundary has likelihood 1
    np.testing.assert_array_equal(pl.enters_item, 0.0)
    np.testing.assert_array_equal(pl.enters_trans, 0.0)


@pytest.mark.parametrize("weight", [0.005, 0.2])
def test_outlier_weight_mixes_a_uniform_jump_into_item_pairs(weight: float) -> None:
    p = LikelihoodParams(kind="step", outlier_weight=weight)
    pl = pair_loglik(XY, D_MAX, p)
    expected = (1 - weight) * exp_density(D, p.lambda_m_m) + weight / D_MAX
    np.testing.assert_allclose(pl.item, np.log(expected))
    # what it buys: a 30 cm jump inside a dwell costs a bounded amount, not -37 nats
    plain = pair_loglik(XY, D_MAX, LikelihoodParams(kind="step"))
    assert plain.item[1] < -30 and pl.item[1] > np.log(weight / D_MAX) - 1e-9


@pytest.mark.parametrize("weight", [0.05, 0.5])
def test_glance_weight_lets_transitions_hold_item_like_steps(weight: float) -> None:
    p = LikelihoodParams(kind="step", glance_weight=weight)
    pl = pair_loglik(XY, D_MAX, p)
    expected = (1 - weight) * exp_density(D, p.lambda_s_m) + weight * exp_density(D, p.lambda_m_m)
    np.testing.assert_allclose(pl.trans, np.log(expected))
    plain = pair_loglik(XY, D_MAX, LikelihoodParams(kind="step"))
    # a 2 mm step (a glance's dwell) inside a transition scores higher with the term
    small = int(np.argmin(D))
    assert pl.trans[small] > plain.trans[small]
    # the pairs entering a segment are emitted by the transition density
    np.testing.assert_array_equal(pl.enters_item, pl.trans)


def test_jump_weight_mixes_a_uniform_jump_into_transition_steps() -> None:
    p = LikelihoodParams(kind="step", outlier_weight=0.005, jump_weight=0.1)
    pl = pair_loglik(XY, D_MAX, p)
    expected = 0.9 * exp_density(D, p.lambda_s_m) + 0.1 / D_MAX
    np.testing.assert_allclose(pl.trans, np.log(expected))
    # what it buys: a 50 cm saccade in one sample (a low rate) costs less as a
    # transition than inside a look; without it, less inside the look (its outliers)
    plain = pair_loglik(XY, D_MAX, LikelihoodParams(kind="step", outlier_weight=0.005))
    far = int(np.argmax(D))
    assert plain.trans[far] < plain.item[far] and pl.trans[far] > pl.item[far] + 2


def test_per_second_weights_pairs_by_the_sampling_interval() -> None:
    pl = pair_loglik(XY, D_MAX, LikelihoodParams(kind="step"))
    at_30 = per_second(pl, np.arange(5) / 30.0, 60.0)
    for got, raw in zip(
        (at_30.item, at_30.trans, at_30.enters_item, at_30.enters_trans),
        (pl.item, pl.trans, pl.enters_item, pl.enters_trans),
        strict=True,
    ):
        np.testing.assert_allclose(got, 2.0 * raw)
    # at the model's rate, with timing jitter or a gap of missing samples: unchanged
    jittered = np.array([0.0, 0.0169, 0.0333, 0.0834, 0.1])
    assert per_second(pl, jittered, 60.0) is pl
