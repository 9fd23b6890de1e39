"""The blocked cumulative log-sum-exp equals numpy's sequential ``logaddexp.accumulate``."""

from __future__ import annotations

import numpy as np
import pytest

from grounding.segmentation.log_cumsum import BLOCK, SEQUENTIAL_BELOW, log_cumsum_exp


def _rows(seed: int) -> list[np.ndarray]:
    """Rows like a segment graph's: random walks, steep rises, -inf runs, one spike."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(SEQUENTIAL_BELOW, SEQUENTIAL_BELOW + 5 * BLOCK))
    walk = np.cumsum(rng.normal(0.0, 5.0, n))
    steep = np.cumsum(rng.normal(4.0, 3.0, n)) * 100.0  # rises far past exp's range
    holes = np.cumsum(rng.normal(0.0, 50.0, n))
    holes[rng.random(n) < 0.3] = -np.inf
    holes[: n // 3] = -np.inf  # whole blocks empty
    spike = np.full(n, -np.inf)
    spike[rng.integers(0, n)] = 1e6
    falling = -np.arange(n) * 7.0 + 2.4e6  # a large carry dominates the later blocks
    return [walk, steep, holes, spike, falling]


@pytest.mark.parametrize("seed", range(8))
@pytest.mark.parametrize("block", [1, 3, BLOCK])
def test_equals_the_sequential_accumulate(seed: int, block: int) -> None:
    for x in _rows(seed):
        want = np.logaddexp.accumulate(x)
        got = log_cumsum_exp(x, np.empty_like(x), block)
        np.testing.assert_array_equal(np.isfinite(got), np.isfinite(want))
        finite = np.isfinite(want)
        # as accurate as the sequential pass: a few units in the last place
        np.testing.assert_allclose(got[finite], want[finite], rtol=1e-13, atol=1e-12)


def test_short_rows_are_the_sequential_accumulate() -> None:
    x = np.cumsum(np.random.default_rng(1).normal(0.0, 3.0, SEQUENTIAL_BELOW - 1))
    np.testing.assert_array_equal(log_cumsum_exp(x, np.empty_like(x)), np.logaddexp.accumulate(x))


def test_leaves_its_input_alone_and_writes_out() -> None:
    x = np.cumsum(np.random.default_rng(0).normal(0.0, 3.0, SEQUENTIAL_BELOW + 3 * BLOCK + 7))
    before = x.copy()
    out = np.full_like(x, np.nan)
    assert log_cumsum_exp(x, out) is out
    np.testing.assert_array_equal(x, before)
    assert np.isfinite(out).all()


def test_an_empty_row_and_all_minus_inf() -> None:
    assert log_cumsum_exp(np.empty(0), np.empty(0)).shape == (0,)
    x = np.full(SEQUENTIAL_BELOW + 2 * BLOCK + 1, -np.inf)
    np.testing.assert_array_equal(log_cumsum_exp(x, np.empty_like(x)), x)


@pytest.mark.parametrize("block", [0, -4, 8192])
def test_a_block_size_out_of_range_is_refused(block: int) -> None:
    x = np.zeros(4096)
    with pytest.raises(ValueError, match="block must be 1 to 4,096 elements"):
        log_cumsum_exp(x, np.empty_like(x), block)
