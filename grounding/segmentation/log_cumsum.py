"""Cumulative log-sum-exp in blocks: vectorised ``exp``, ``cumsum`` and ``log``.

``np.logaddexp.accumulate`` runs one scalar ``exp`` and ``log1p`` per element, one
after the other (about 17 ns per element here). The same running sum in blocks of
``block`` elements takes each block's largest value as its reference, exponentiates
the block relative to it, sums it cumulatively and takes the log, all in numpy's
vectorised (SIMD) ``exp``, ``cumsum`` and ``log``; the blocks' totals are chained by
a short ``np.logaddexp.accumulate`` over one value per block. About 2.5x faster on
long rows, and as accurate: every term is within ``exp(0)`` of its block's
reference, so the cumulative sums keep full relative precision (the sequential
accumulate rounds at the magnitude of the running value at every step; the two
agree to a few units in the last place of the values).

Where a block's running value lies far below its reference (the values rise by
more than ``_UNDERFLOW`` within the block, so its first terms would underflow), that
prefix is recomputed by the sequential accumulate, exactly. Blocks whose carry
dominates every term are set to the carry (their terms change nothing in double
precision).
"""

from __future__ import annotations

import numpy as np

_NEG = -np.inf

#: A running value this far (in log units) below its block's reference is recomputed
#: sequentially: ``exp(-600)`` is still a normal double, ``exp(-745)`` is zero.
_UNDERFLOW = 600.0

#: A carry this far above every term of a block is the block's value: the terms sum
#: to at most ``block * exp(-_DOMINATES)``, below half an ulp for blocks up to 2**12.
_DOMINATES = 45.0

#: Rows shorter than this go through the sequential accumulate: the blocks' fixed cost
#: (about 20 numpy calls) outweighs their speed below about 2,000 elements.
SEQUENTIAL_BELOW = 2048

#: Elements per block: short enough that sampled log-likelihoods (a few log units per
#: sample, twice that at 30 Hz with per-second weights) rarely rise by ``_UNDERFLOW``
#: within one, long enough to amortise the per-block work. Where many blocks do, the
#: row is done again in blocks a quarter as long, down to ``_SHORTEST``.
BLOCK = 128
_SHORTEST = 16


def log_cumsum_exp(x: np.ndarray, out: np.ndarray, block: int = BLOCK) -> np.ndarray:
    """``out[i] = log(sum(exp(x[: i + 1])))``, as ``np.logaddexp.accumulate(x)``.

    Rows shorter than :data:`SEQUENTIAL_BELOW` are the sequential accumulate's.

    Args:
        x: shape ``(T,)``, float64, finite or ``-inf`` (not ``+inf`` or NaN); not
            modified.
        out: shape ``(T,)``, float64, written; must not overlap ``x``.
        block: elements per block (at most 4,096).

    Returns:
        ``out``.
    """
    if not 1 <= block <= 4096:
        raise ValueError(f"block must be 1 to 4,096 elements, got {block}")
    n = x.shape[0]
    if n < SEQUENTIAL_BELOW:
        return np.logaddexp.accumulate(x, out=out)
    rows = n // block
    main = rows * block
    carry = _NEG
    if rows:
        X = x[:main].reshape(rows, block)
        Y = out[:main].reshape(rows, block)
        ref = X.max(axis=1)
        empty = ref == _NEG
        if empty.any():
            ref[empty] = 0.0
        np.subtract(X, ref[:, None], out=Y)
        np.exp(Y, out=Y)
        np.cumsum(Y, axis=1, out=Y)
        with np.errstate(divide="ignore"):
            totals = np.log(Y[:, -1]) + ref
        # the carry into each block: the log-sum of the blocks before it
        carry_in = np.empty(rows)
        carry_in[0] = _NEG
        if rows > 1:
            np.logaddexp.accumulate(totals[:-1], out=carry_in[1:])
        if empty.any():  # a block of -inf only: the carry passes through it
            ref[empty] = np.where(carry_in[empty] > _NEG, carry_in[empty], 0.0)
        rel = carry_in - ref
        dominated = rel > _DOMINATES
        np.minimum(rel, _DOMINATES, out=rel)
        Y += np.exp(rel)[:, None]
        with np.errstate(divide="ignore"):
            np.log(Y, out=Y)
        Y += ref[:, None]
        if dominated.any():
            Y[dominated] = carry_in[dominated][:, None]
        # a prefix far below the reference (its terms underflowed): sequentially, or,
        # when many blocks have one (steeply rising values), all in shorter blocks
        low = (Y[:, 0] - ref < -_UNDERFLOW) & ~dominated & (Y[:, -1] > _NEG)
        if block > _SHORTEST and int(low.sum()) > max(8, rows // 20):
            return log_cumsum_exp(x, out, max(_SHORTEST, block // 4))
        for k in np.flatnonzero(low):
            first_ok = int(np.searchsorted(Y[k] - ref[k], -_UNDERFLOW))
            seq = np.logaddexp.accumulate(np.concatenate([[carry_in[k]], X[k, :first_ok]]))
            Y[k, :first_ok] = seq[1:]
        carry = float(Y[-1, -1])
    if main < n:
        seq = np.logaddexp.accumulate(np.concatenate([[carry], x[main:]]))
        out[main:] = seq[1:]
    return out
