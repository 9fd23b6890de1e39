"""Head-motion-compensated I-VT, with the steps and parameters of Pupil Labs' detector.

Neon and Pupil Invisible mark fixations with a velocity threshold on the gaze's motion
*relative to the scene*: while the head turns and the eye counter-rotates to hold a
target (the vestibulo-ocular reflex), the gaze sweeps across the scene camera's image
but stays on the target, and that is a fixation. Pupil Labs measure the scene's motion
as the optic flow of the scene video (Drews & Dierkes 2024, "Strategies for enhancing
automatic fixation detection in head-mounted eye tracking", Behav. Res. Methods; the
detector of their open recording exporter ``pupil-labs/pl-rec-export``,
``fixation_detector/neon.py`` and ``invisible.py``, read for reference). Without the
video, :func:`detect_ivat` measures the same motion from the IMU gyroscope
(:mod:`perception.fixations.imu`): where a world-fixed direction at the gaze moves in the image
between two samples when the camera turns as the gyroscope says.

The steps (Pupil Labs' order):

1. gaze in recorded (distorted) scene pixels is resampled linearly to 200 Hz and
   smoothed with a Savitzky-Golay filter (11 samples, order 3);
2. the corrected velocity of each sample is the distance, in pixels per second, from
   the next gaze sample to where the head's rotation carried the current one;
3. a sample is a fixation sample when that velocity is at most the threshold:
   ``velocity_threshold_px_s + adaptive_gain * rms_flow_px_s``, the RMS over a centred
   window of ``adaptive_window_samples`` of the image's own motion (here: of the image
   centre under the head's rotation; Pupil Labs average the optic flow over the image);
4. runs of alike samples form alternating fixation and gap events; a gap no longer
   than ``microsaccade_max_duration_s`` whose gaze moved at most
   ``microsaccade_max_amplitude_deg`` (head frame, start to end) is a microsaccade and
   joins its neighbouring fixations into one;
5. fixations no longer than ``min_duration_s`` are dropped.

Event times are those of the 200 Hz grid, each mapped to the nearest recorded sample.
Where the IMU gives nothing (no IMU, or outside its time span) step 2 uses no
correction, as Pupil Labs' detector does without optic flow. Samples a reader dropped
(blinks, not worn) leave holes: a grid point inside a hole longer than three sample
periods is a gap sample, so a blink ends a fixation (Pupil Labs: "the fixation
detector does not compensate for blinks").

Pupil Labs' published Invisible code path computes the uncorrected velocity whenever
optic flow is available (``invisible.py``: the corrected one only without flow); the
docs say head motion is compensated. This module compensates on both devices;
``benchmarks/bench_fixation_detection.py`` measures both ways.
"""

from __future__ import annotations

import logging
from dataclasses import asdict, dataclass, replace

import numpy as np
from scipy.signal import savgol_filter

from perception.fixations.detection import FixationEvents, _unit, angle_deg
from perception.fixations.imu import ImuSamples, rotations_between
from perception.geometry.camera import CameraModel

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class IvatParameters:
    """Parameters of the head-motion-compensated I-VT (Pupil Labs' names in brackets).

    Attributes:
        velocity_threshold_px_s: base velocity threshold, distorted scene pixels per
            second (``thr0`` / ``vel_thr``).
        adaptive_gain: threshold increase per px/s of RMS image motion (``gain``).
        adaptive_window_samples: window of that RMS, samples at ``rate_hz`` (``window_size``).
        microsaccade_max_amplitude_deg: largest gap amplitude bridged, degrees (``ang_thr``).
        microsaccade_max_duration_s: longest gap bridged, seconds (``time_thr``).
        min_duration_s: fixations this short or shorter are dropped, seconds (``min_len``).
        rate_hz: the resampling rate, Hz.
        smoothing_window: Savitzky-Golay window, samples.
        smoothing_order: Savitzky-Golay polynomial order.
    """

    velocity_threshold_px_s: float
    adaptive_gain: float
    adaptive_window_samples: int
    microsaccade_max_amplitude_deg: float
    microsaccade_max_duration_s: float
    min_duration_s: float
    rate_hz: float = 200.0
    smoothing_window: int = 11
    smoothing_order: int = 3

    def as_dict(self) -> dict[str, float]:
        """The parameters by name (for ``recording.json``)."""
        return {k: float(v) for k, v in asdict(self).items()}


#: Neon: Pupil Labs' "optimized standard values" of its adaptive I-VT (I-VAT).
NEON_IVAT = IvatParameters(
    velocity_threshold_px_s=1200.0,
    adaptive_gain=0.8,
    adaptive_window_samples=41,
    microsaccade_max_amplitude_deg=2.0,
    microsaccade_max_duration_s=0.02,
    min_duration_s=0.07,
)
#: Pupil Invisible: Pupil Labs' standard values (a fixed threshold, no adaptive term).
INVISIBLE_IVT = IvatParameters(
    velocity_threshold_px_s=900.0,
    adaptive_gain=0.0,
    adaptive_window_samples=41,
    microsaccade_max_amplitude_deg=1.5,
    microsaccade_max_duration_s=0.06,
    min_duration_s=0.06,
)


#: Neon Companion app (the fixations a native recording holds, detected on the phone in
#: real time): Neon's standard values, except that only gaps of at most 10 ms are bridged
#: as microsaccades. Pupil Labs publish no parameters of the Companion's detector; its own
#: event files say this much: they list fixations *and* the saccades between them, and in
#: the two native recordings of ``tests/data/recordings`` none of the 82 saccades is
#: shorter than 15 ms (three grid samples at 200 Hz), while 10 saccades of 15-20 ms and
#: under 2 deg are kept (2 in one recording, 8 in the other; 3 of them 15 ms long), which
#: the Cloud's 20 ms / 2 deg rule would have bridged. Any limit from 10 ms to just under
#: 15 ms bridges the same gaps on a 200 Hz grid; 10 ms is used.
NEON_COMPANION_IVAT = replace(NEON_IVAT, microsaccade_max_duration_s=0.01)


def parameters_for(device: str, source_format: str = "") -> IvatParameters:
    """Pupil Labs' parameters for a device and the software that detected its fixations.

    Args:
        device: ``"Pupil Invisible"``, ``"Neon"``, ...
        source_format: the reader's format name; ``"neon-native"`` (a recording straight
            from the Neon Companion app, whose fixations the app detected) selects
            :data:`NEON_COMPANION_IVAT`.

    Returns:
        Pupil Invisible's values for it; the Companion's for a native Neon recording;
        else Neon's standard (Pupil Cloud) values.
    """
    if device == "Pupil Invisible":
        return INVISIBLE_IVT
    return NEON_COMPANION_IVAT if source_format == "neon-native" else NEON_IVAT


def _runs(labels: np.ndarray) -> list[list[int]]:
    """Runs of equal labels as ``[label, first, end_exclusive]``."""
    n = labels.shape[0]
    if n == 0:
        return []
    cut = np.flatnonzero(labels[1:] != labels[:-1]) + 1
    starts = np.concatenate([[0], cut])
    ends = np.concatenate([cut, [n]])
    return [[int(labels[a]), int(a), int(b)] for a, b in zip(starts, ends, strict=True)]


def _merge(runs: list[list[int]]) -> list[list[int]]:
    out: list[list[int]] = []
    for r in runs:
        if out and out[-1][0] == r[0]:
            out[-1][2] = r[2]
        else:
            out.append(list(r))
    return out


def _window_rms(values: np.ndarray, window: int) -> np.ndarray:
    """Centred moving RMS over ``window`` samples, edges padded with the end values."""
    half = window // 2
    padded = np.pad(values**2, (half, half), mode="edge")
    kernel = np.ones(window) / window
    return np.asarray(np.sqrt(np.convolve(padded, kernel, mode="valid")))


def corrected_velocity_px_s(
    gaze_px: np.ndarray,
    camera: CameraModel,
    camera_i_from_next: np.ndarray,
    rate_hz: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Gaze velocity relative to the scene, and the image centre's own motion.

    Args:
        gaze_px: gaze on a uniform time grid, distorted pixels, shape ``(N, 2)``.
        camera: the scene camera.
        camera_i_from_next: per step, the rotation from the camera frame at the next
            grid time to the one at this one, shape ``(N - 1, 3, 3)``
            (:func:`perception.fixations.imu.rotations_between`).
        rate_hz: the grid's rate, Hz.

    Returns:
        ``(velocity_px_s, centre_flow_px_s)``: shape ``(N,)``, the distance from the next
        gaze sample to where the head's rotation moved this one, times the rate (NaN
        for the last sample); and shape ``(N, 2)``, the image velocity of the principal
        point under the same rotation (zero for the last sample).
    """
    n = gaze_px.shape[0]
    vel = np.full(n, np.nan)
    flow = np.zeros((n, 2))
    if n < 2:
        return vel, flow
    rt = np.transpose(camera_i_from_next, (0, 2, 1))
    rays = camera.pixels_to_rays(gaze_px[:-1])
    moved = camera.rays_to_pixels(np.einsum("kij,kj->ki", rt, rays))
    vel[:-1] = np.linalg.norm(gaze_px[1:] - moved, axis=1) * rate_hz
    centre = camera.camera_matrix[:2, 2]
    axis = np.array([0.0, 0.0, 1.0])
    flow[:-1] = (camera.rays_to_pixels(rt @ axis) - centre) * rate_hz
    flow[~np.isfinite(flow)] = 0.0
    return vel, flow


def detect_ivat(
    t_s: np.ndarray,
    gaze_px: np.ndarray,
    camera: CameraModel,
    imu: ImuSamples | None,
    params: IvatParameters = NEON_IVAT,
) -> FixationEvents:
    """Fixations by Pupil Labs' velocity threshold, head rotation compensated by the IMU.

    See the module docstring for the steps.

    Args:
        t_s: sample times, shape ``(N,)``, seconds, increasing.
        gaze_px: gaze in the recorded (distorted) scene image, shape ``(N, 2)``, pixels
            (NaN rows: missing, treated as dropped samples).
        camera: the scene camera's model (pixels to rays and back).
        imu: the glasses' gyroscope on the same clock (None: no compensation).
        params: the detector's parameters (:data:`NEON_IVAT`, :data:`NEON_COMPANION_IVAT`,
            :data:`INVISIBLE_IVT`).

    Returns:
        The fixations, indices into the caller's arrays.
    """
    finite = np.isfinite(gaze_px).all(axis=1)
    if not finite.all():  # missing gaze: a hole, like a sample the reader dropped
        idx = np.flatnonzero(finite)
        sub = detect_ivat(t_s[idx], gaze_px[idx], camera, imu, params)
        a, b = idx[sub.start_index], idx[sub.end_index]
        return FixationEvents(a, b, t_s[a], t_s[b], sub.mean_ray)
    n0 = t_s.shape[0]
    empty = FixationEvents(
        np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0), np.zeros(0), np.zeros((0, 3))
    )
    if n0 < 2:
        return empty
    fs = params.rate_hz
    grid = np.arange(t_s[0], t_s[-1] + 1e-9, 1.0 / fs)
    n = grid.shape[0]
    px = np.column_stack([np.interp(grid, t_s, gaze_px[:, k]) for k in range(2)])
    if n > params.smoothing_window:
        px = savgol_filter(px, params.smoothing_window, params.smoothing_order, axis=0)
    # holes the reader left (dropped samples) longer than three periods are not fixation
    steps = np.diff(t_s)
    period = float(np.median(steps))
    j = np.clip(np.searchsorted(t_s, grid, side="right"), 1, n0 - 1)
    in_hole = (t_s[j] - t_s[j - 1]) > 3 * period
    rot, known = rotations_between(grid, imu)
    if imu is not None:
        logger.info(
            "head rotation from %s: %.0f%% of %d steps covered", imu.source,
            100 * known.mean(), known.size,
        )  # fmt: skip
    vel, flow = corrected_velocity_px_s(px, camera, rot, fs)
    rms = np.hypot(
        _window_rms(flow[:, 0], params.adaptive_window_samples),
        _window_rms(flow[:, 1], params.adaptive_window_samples),
    )
    threshold = params.velocity_threshold_px_s + params.adaptive_gain * rms
    fixation = np.isfinite(vel) & (vel <= threshold) & ~in_hole
    rays = camera.pixels_to_rays(px)
    runs = _runs(fixation.astype(np.int8))

    def start_s(r: list[int]) -> float:
        return float(grid[r[1]])

    def end_s(r: list[int]) -> float:
        return float(grid[min(r[2], n - 1)])

    # microsaccades: short, small gaps join the fixations around them
    for k, r in enumerate(runs):
        if r[0] == 0 and k > 0:
            dur = end_s(r) - start_s(r)
            amp = float(angle_deg(rays[r[1]][None], rays[min(r[2], n - 1)][None])[0])
            if (
                dur <= params.microsaccade_max_duration_s + 1e-9
                and amp <= params.microsaccade_max_amplitude_deg
            ):
                r[0] = 1
    runs = _merge(runs)
    for r in runs:
        if r[0] == 1 and end_s(r) - start_s(r) <= params.min_duration_s + 1e-9:
            r[0] = 0
    runs = _merge(runs)
    fixations = [r for r in runs if r[0] == 1]
    if not fixations:
        return empty
    start_t = np.array([start_s(r) for r in fixations])
    end_t = np.array([end_s(r) for r in fixations])
    a = _nearest(t_s, start_t)
    b = np.maximum(_nearest(t_s, end_t), a)
    sample_rays = camera.pixels_to_rays(gaze_px)
    mean = np.array([np.nanmean(sample_rays[i : k + 1], axis=0) for i, k in zip(a, b, strict=True)])
    return FixationEvents(a, b, t_s[a], t_s[b], _unit(mean.reshape(-1, 3)))


def _nearest(t_s: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Index of the sample nearest each query time."""
    j = np.clip(np.searchsorted(t_s, q), 1, t_s.shape[0] - 1)
    left = (q - t_s[j - 1]) <= (t_s[j] - q)
    return np.asarray(np.where(left, j - 1, j), dtype=np.int64)
