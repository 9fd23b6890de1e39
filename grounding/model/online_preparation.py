"""The program inference runs on, one sample at a time: resampled, then despiked.

The same samples :func:`grounding.model.preparation.prepare` keeps, decided as they
come. Binning to ``resample_hz`` (:mod:`grounding.model.resample`) closes an interval
when a sample falls in a later one; each of the despike rounds
(:mod:`grounding.model.despike`) decides a sample once the ``window`` samples after it
in its own input are known, so a sample leaves the last round ``3 x window`` kept samples
after it arrived (0.3 s at 60 Hz), and at the end of the stream the rest are released
as the offline rounds release them (a sample within ``window`` of the end is never a
spike). Each round runs on what the rounds before kept, as offline.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from grounding.model.preparation import DESPIKE_ROUNDS

#: One prepared sample: time (s), x and y (m).
Sample = tuple[float, float, float]

#: What the binning and despike rounds pass on: a sample, with its number after it.
_Row = tuple[float, ...]

#: The despike test's defaults (:func:`grounding.model.despike.spike_mask`).
_WINDOW = 6
_JUMP_M = 0.05
_SAME_M = 0.025


def _median(values: list[float]) -> float:
    """The median of an even-length window, as the sorting network gives it."""
    s = sorted(values)
    n = len(s)
    return 0.5 * (s[(n - 1) // 2] + s[n // 2])


def _distance(ax: float, ay: float, bx: float, by: float) -> float:
    dx, dy = ax - bx, ay - by
    return math.sqrt(dx * dx + dy * dy)


class _DespikeRound:
    """One despike round on a stream: a sample is decided once ``window`` follow it."""

    def __init__(self, window: int = _WINDOW) -> None:
        self.window = window
        self.seen = 0  # samples of this round's input so far
        self.buffer: deque[_Row] = deque(maxlen=2 * window + 1)

    def push(self, sample: _Row) -> list[_Row]:
        """Add one sample; return the samples now decided to be kept (0 or 1)."""
        self.buffer.append(sample)
        self.seen += 1
        w = self.window
        position = self.seen - 1 - w  # the sample that now has w after it
        if position < 0:
            return []
        if position < w:  # among the first w: never a spike
            return [self.buffer[position]]
        mid = self.buffer[w]
        before = [self.buffer[i] for i in range(w)]
        after = [self.buffer[i] for i in range(w + 1, 2 * w + 1)]
        bx, by = _median([s[1] for s in before]), _median([s[2] for s in before])
        ax, ay = _median([s[1] for s in after]), _median([s[2] for s in after])
        spike = (
            _distance(mid[1], mid[2], bx, by) > _JUMP_M
            and _distance(mid[1], mid[2], ax, ay) > _JUMP_M
            and _distance(bx, by, ax, ay) < _SAME_M
        )
        return [] if spike else [mid]

    def flush(self) -> list[_Row]:
        """The end of the stream: the undecided samples (the last ``window``) are kept."""
        w = self.window
        undecided = min(self.seen, w)
        return list(self.buffer)[len(self.buffer) - undecided :] if undecided else []


class _Binner:
    """Binning to ``rate_hz`` as :func:`grounding.model.resample.bin_medians` does."""

    def __init__(self, rate_hz: float) -> None:
        self.rate_hz = rate_hz
        self.t0_s: float | None = None
        self.bin = -1
        self.open: list[Sample] = []

    def push(self, sample: Sample) -> list[Sample]:
        if self.t0_s is None:
            self.t0_s = sample[0]
        b = math.floor((sample[0] - self.t0_s) * self.rate_hz + 0.5)
        out = self.close() if b != self.bin else []
        self.bin = b
        self.open.append(sample)
        return out

    def close(self) -> list[Sample]:
        """The open interval as one sample (mean time, per-axis median), if any."""
        if not self.open:
            return []
        members, self.open = self.open, []
        if len(members) == 1:
            return members
        # summed as np.add.reduceat sums an interval (the same rounding)
        t = float(np.add.reduceat(np.array([s[0] for s in members]), [0])[0]) / len(members)
        xs = sorted(s[1] for s in members)
        ys = sorted(s[2] for s in members)
        n = len(members)
        return [(t, 0.5 * (xs[(n - 1) // 2] + xs[n // 2]), 0.5 * (ys[(n - 1) // 2] + ys[n // 2]))]


class OnlinePreparation:
    """Resample and despike a stream of table samples as they come.

    Args:
        resample_hz: bin to this rate (``None``: as recorded).
        despike: run the despike rounds.

    Feed usable samples (finite, on the table) in time order with :meth:`push`; it
    returns the prepared samples that are now final. :meth:`flush` ends the stream.
    Together they give exactly the samples
    :func:`~grounding.model.preparation.prepare` keeps, bit for bit.

    A consumer that cannot wait for the despike rounds takes each binned sample as it
    comes (:attr:`binned`, numbered in order) and, later, which of them are final
    (:attr:`final_ids`): the numbers it did not get back were spikes.

    Attributes:
        binned: the samples the last :meth:`push` or :meth:`flush` binned, as
            ``(number, sample)``, before despiking.
        final_ids: the numbers of the samples the last call returned as final.
    """

    def __init__(self, resample_hz: float | None, despike: bool) -> None:
        self._binner = _Binner(resample_hz) if resample_hz is not None else None
        self._rounds = [_DespikeRound() for _ in range(DESPIKE_ROUNDS)] if despike else []
        self._count = 0
        self.binned: list[tuple[int, Sample]] = []
        self.final_ids: list[int] = []

    @property
    def delay(self) -> int:
        """How many prepared samples a sample waits for before it is final."""
        return sum(r.window for r in self._rounds)

    def _through(self, samples: list[_Row], first_round: int) -> list[_Row]:
        for r in self._rounds[first_round:]:
            out: list[_Row] = []
            for s in samples:
                out.extend(r.push(s))
            samples = out
        return samples

    def _tag(self, samples: list[Sample]) -> list[_Row]:
        tagged: list[_Row] = []
        for t, x, y in samples:
            tagged.append((t, x, y, self._count))
            self._count += 1
        self.binned = [(int(s[3]), (s[0], s[1], s[2])) for s in tagged]
        return tagged

    def _final(self, tagged: list[_Row]) -> list[Sample]:
        self.final_ids = [int(s[3]) for s in tagged]
        return [(s[0], s[1], s[2]) for s in tagged]

    def push(self, t_s: float, x_m: float, y_m: float) -> list[Sample]:
        """Add one usable sample; return the prepared samples now final (time order)."""
        sample = (t_s, x_m, y_m)
        binned = self._binner.push(sample) if self._binner is not None else [sample]
        return self._final(self._through(self._tag(binned), 0))

    def flush(self) -> list[Sample]:
        """End the stream: every prepared sample not yet returned, in time order."""
        pending = self._tag(self._binner.close() if self._binner is not None else [])
        out = self._through(pending, 0)
        for i, r in enumerate(self._rounds):
            # what round i still holds is kept; it goes through the rounds after it
            out.extend(self._through(r.flush(), i + 1))
        return self._final(out)
