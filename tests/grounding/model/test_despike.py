"""Despiking: window medians and the outlier mask equal their direct definitions."""

from __future__ import annotations

import numpy as np
import pytest

from grounding.model.despike import spike_mask, window_medians


@pytest.mark.parametrize("window", [1, 2, 3, 5, 6, 7])
def test_window_medians_are_the_medians_of_each_window(window: int) -> None:
    values = np.random.default_rng(window).normal(size=(60, 2))
    before = values.copy()
    want = np.array([np.median(values[s : s + window], axis=0) for s in range(61 - window)])
    np.testing.assert_array_equal(window_medians(values, window), want)
    np.testing.assert_array_equal(values, before)  # the input is left alone


def test_spike_mask_is_its_definition_sample_by_sample() -> None:
    rng = np.random.default_rng(1)
    xy = np.cumsum(rng.normal(0.0, 0.004, (400, 2)), axis=0)
    spikes = rng.random(400) < 0.05
    xy[spikes] += rng.normal(0.0, 0.1, (int(spikes.sum()), 2))
    want = np.zeros(400, dtype=bool)
    for i in range(6, 400 - 6):
        before = np.median(xy[i - 6 : i], axis=0)
        after = np.median(xy[i + 1 : i + 7], axis=0)
        want[i] = (
            np.linalg.norm(xy[i] - before) > 0.05
            and np.linalg.norm(xy[i] - after) > 0.05
            and np.linalg.norm(before - after) < 0.025
        )
    got = spike_mask(xy)
    assert want.sum() > 5  # the demo has spikes to find
    np.testing.assert_array_equal(got, want)
