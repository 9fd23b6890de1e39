"""The fixation program inference runs on: resampled to the model's rate, then despiked."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from grounding.model.despike import spike_mask
from grounding.model.params import ModelParams
from grounding.model.resample import resample
from perception.fixations.program import FixationProgram

#: Rounds of despiking (each on what the rounds before kept).
DESPIKE_ROUNDS = 3


def prepare(program: FixationProgram, params: ModelParams) -> FixationProgram:
    """The program inference runs on: resampled, then despiked.

    With ``params.resample_hz``, binned to that rate (:mod:`grounding.model.resample`); then,
    with ``params.despike``, outliers removed.
    """
    if params.resample_hz is not None:
        program = resample(program, params.resample_hz)
    if not params.despike:
        return program
    # A burst longer than half the window is removed from its middle outwards: once
    # its middle is gone, its edges lie between agreeing medians too.
    keep = np.ones(len(program), dtype=bool)
    for _ in range(DESPIKE_ROUNDS):
        idx = np.flatnonzero(keep)
        spikes = spike_mask(program.table_xy_m[idx])
        if not spikes.any():
            break
        keep[idx[spikes]] = False
    if keep.all():
        return program
    return replace(program, t_s=program.t_s[keep], table_xy_m=program.table_xy_m[keep])
