"""A demonstration on its own clock for Foxglove: gaze, steps, instances, targets, video.

Every message is stamped on the demo clock (seconds since the demonstration's start, as
in the grounded plan and the targets) and logged at that time, so Foxglove's timeline
plays the demonstration back. The frames are the targets': ``table`` (the fixation
program's x, y, the grounded positions) placed in ``world`` by ``/tf``. Topics (all
``foxglove.SceneUpdate`` but ``/tf`` and ``/glide/video``):

* ``/tf`` (``foxglove.FrameTransforms``): world -> table, at the demo's start;
* ``/glide/table``: the table top, at the start;
* ``/glide/gaze``: the gaze trail (the last second's path and the current point), at
  ``gaze_hz`` (default :data:`GAZE_HZ`; every sample of a slower recording);
* ``/glide/step``: the step under way (text), at each step's start;
* ``/glide/instances``: each instance (a box of its size and colour, its 1-sigma
  ellipse, its name) from the end of its first segment, when gaze has grounded it;
* ``/glide/places``: each known place the grounding used (the grounded plan's
  ``parameters.known_places``: its 1-sigma ellipse and name), at the start;
* ``/glide/targets``: each robot target (a box where the object goes and its label),
  at its step's start;
* ``/glide/video`` (``foxglove.CompressedImage``, JPEG): the scene video's frames with
  the gaze drawn on them, when they are given (:mod:`glide_plan.export.view_video`).

:data:`LAYOUT_FILE` is a Foxglove layout that opens these panels.

:func:`view_messages` yields the messages in time order, one at a time;
:func:`write_view` writes them to an MCAP file as they are made (none is held in
memory once written) and :func:`serve_view` streams them live on Foxglove's
WebSocket protocol. Needs the ``view`` extra (foxglove-sdk).
"""

from __future__ import annotations

import heapq
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from glide_plan.errors import ExportError
from glide_plan.execution.poses import quaternion_xyzw
from glide_plan.execution.targets import TargetPlan, make_targets
from glide_plan.export.ros2_messages import ellipse_m, instance_colours
from grounding.report.grounded_plan import GroundedPlan
from perception.errors import OptionError
from perception.io.output_files import atomic_output_file

INSTALL_HINT = "glide view needs foxglove-sdk: pip install 'glide[view]'"
#: Seconds of gaze the trail shows behind the current point.
TRAIL_S = 1.0
#: The rate (Hz) the gaze is drawn at by default: about a display's, so a 200 Hz
#: recording's view is a seventh of the size with no visible difference at 1x playback.
GAZE_HZ = 30.0
#: The view's topics and their Foxglove schemas, in the order they are advertised.
TOPICS: dict[str, str] = {
    "/tf": "foxglove.FrameTransforms",
    "/glide/table": "foxglove.SceneUpdate",
    "/glide/gaze": "foxglove.SceneUpdate",
    "/glide/step": "foxglove.SceneUpdate",
    "/glide/instances": "foxglove.SceneUpdate",
    "/glide/places": "foxglove.SceneUpdate",
    "/glide/targets": "foxglove.SceneUpdate",
    "/glide/video": "foxglove.CompressedImage",
}
#: The Foxglove layout for the view (Foxglove: Layouts > Import from file): the 3D panel
#: following the ``table`` frame with the scene topics, an Image panel on
#: ``/glide/video`` and the step under way as text.
LAYOUT_FILE = Path(__file__).resolve().parent / "layouts" / "glide-view.json"
#: The MCAP magic: the first bytes of every view file.
MCAP_MAGIC = b"\x89MCAP0\r\n"


@dataclass(frozen=True)
class ViewSummary:
    """What :func:`write_view` wrote: the file, messages per topic, the span (s)."""

    path: Path
    counts: dict[str, int]
    t_start_s: float
    t_end_s: float
    size_bytes: int


@dataclass(frozen=True)
class VideoFrame:
    """One scene-video frame for the view.

    Attributes:
        t_s: the frame's time on the demo clock (s).
        jpeg: the frame, JPEG-encoded, the gaze already drawn on it.
    """

    t_s: float
    jpeg: bytes


def _foxglove(out: Path | str) -> tuple[Any, Any]:
    """``foxglove`` and ``foxglove.messages``, or the install hint naming ``out``."""
    try:
        import foxglove
        from foxglove import messages as fm
    except ImportError:
        raise ExportError(INSTALL_HINT, out) from None
    return foxglove, fm


def first_per_bin(t_s: np.ndarray, rate_hz: float, *, with_last: bool = True) -> np.ndarray:
    """Indices of the samples drawn at ``rate_hz``: the first of each ``1 / rate_hz`` bin.

    Args:
        t_s: sample (or frame) times (s), shape ``(T,)``, non-decreasing.
        rate_hz: the drawing rate (Hz), positive.
        with_last: also keep the last sample, so the drawing spans the whole recording.

    Returns:
        increasing indices into ``t_s``, shape ``(K,)``: the first sample of every bin
        of ``1 / rate_hz`` seconds from the first sample (and the last sample).
    """
    if len(t_s) == 0:
        return np.zeros(0, dtype=np.int64)
    # the tolerance keeps samples spaced exactly 1 / rate_hz apart in their own bins
    bins = np.floor((t_s - t_s[0]) * rate_hz + 1e-6).astype(np.int64)
    keep = np.flatnonzero(np.r_[True, bins[1:] != bins[:-1]])
    if with_last and keep[-1] != len(t_s) - 1:
        keep = np.r_[keep, len(t_s) - 1]
    return keep


class _Builder:
    """The view's messages for one grounded plan (foxglove message classes in ``fm``)."""

    def __init__(self, fm: Any, grounded: GroundedPlan, targets: TargetPlan) -> None:
        self.fm = fm
        self.grounded = grounded
        self.targets = targets
        self.table = targets.table_frame_id

    def stamp(self, t_s: float) -> Any:
        n = _ns(t_s)
        return self.fm.Timestamp(sec=n // 1_000_000_000, nsec=n % 1_000_000_000)

    def colour(self, rgba: tuple[float, ...], a: float | None = None) -> Any:
        return self.fm.Color(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3] if a is None else a)

    def pose(self, x: float, y: float, z: float, q: tuple[float, ...] = (0, 0, 0, 1)) -> Any:
        fm = self.fm
        return fm.Pose(
            position=fm.Vector3(x=x, y=y, z=z),
            orientation=fm.Quaternion(x=q[0], y=q[1], z=q[2], w=q[3]),
        )

    def scene(self, t_s: float, **entity: Any) -> Any:
        fm = self.fm
        return fm.SceneUpdate(entities=[fm.SceneEntity(timestamp=self.stamp(t_s), **entity)])

    def once(self) -> list[tuple[float, str, Any]]:
        """The few messages logged once (all but the gaze and the video): ``(t_s, topic, msg)``."""
        fm, g, targets, table = self.fm, self.grounded, self.targets, self.table
        t0 = g.fixations.t_start_s
        out: list[tuple[float, str, Any]] = []
        world_from_table = np.asarray(targets.world_from_table)
        q = quaternion_xyzw(world_from_table[:3, :3])
        tx, ty, tz = (float(v) for v in world_from_table[:3, 3])
        transform = fm.FrameTransform(
            timestamp=self.stamp(t0),
            parent_frame_id=targets.frame_id,
            child_frame_id=table,
            translation=fm.Vector3(x=tx, y=ty, z=tz),
            rotation=fm.Quaternion(x=q[0], y=q[1], z=q[2], w=q[3]),
        )
        out.append((t0, "/tf", fm.FrameTransforms(transforms=[transform])))
        radius = g.table.get("radius_m")
        rect = g.table.get("rect_m")
        top = (0.85, 0.8, 0.7, 0.6)
        if radius is not None:
            size = fm.Vector3(x=2 * radius, y=2 * radius, z=0.01)
            prim = fm.CylinderPrimitive(
                pose=self.pose(0, 0, -0.005),
                size=size,
                bottom_scale=1,
                top_scale=1,
                color=self.colour(top),
            )
            out.append(
                (t0, "/glide/table", self.scene(t0, frame_id=table, id="table", cylinders=[prim]))
            )
        elif rect is not None:
            x0, y0, x1, y1 = (float(v) for v in rect)
            size = fm.Vector3(x=x1 - x0, y=y1 - y0, z=0.01)
            cube = fm.CubePrimitive(
                pose=self.pose((x0 + x1) / 2, (y0 + y1) / 2, -0.005),
                size=size,
                color=self.colour(top),
            )
            out.append(
                (t0, "/glide/table", self.scene(t0, frame_id=table, id="table", cubes=[cube]))
            )
        for step in g.plan.steps:
            text = f"step {step.index}: ({step.action} {step.object} {step.location})"
            label = fm.TextPrimitive(
                pose=self.pose(0, 0, 0.4),
                billboard=True,
                font_size=18,
                scale_invariant=True,
                color=self.colour((1, 1, 1, 1)),
                text=text,
            )
            msg = self.scene(step.t_start_s, frame_id=table, id="step", texts=[label])
            out.append((step.t_start_s, "/glide/step", msg))
        out += self._instances(t0)
        out += self._places(t0)
        out += self._targets()
        return out

    def _instances(self, t0: float) -> list[tuple[float, str, Any]]:
        fm, g, targets = self.fm, self.grounded, self.targets
        colours = instance_colours(g)
        moved = {s.object for s in g.plan.steps}
        out = []
        for key, inst in g.instances.items():
            size_m = targets.object_size_m.get(inst.symbol, targets.object_size_m["*"])
            height = size_m if inst.symbol in moved else 0.004
            x, y = inst.mean
            major, minor, yaw = ellipse_m(inst.cov)
            half = yaw / 2
            t_grounded = inst.segments_s[0][1] if inst.segments_s else t0
            cube = fm.CubePrimitive(
                pose=self.pose(x, y, height / 2),
                size=fm.Vector3(x=size_m, y=size_m, z=height),
                color=self.colour(colours[key]),
            )
            sigma = fm.CylinderPrimitive(
                pose=self.pose(x, y, 0.001, (0, 0, float(np.sin(half)), float(np.cos(half)))),
                size=fm.Vector3(x=max(major, 1e-4), y=max(minor, 1e-4), z=0.002),
                bottom_scale=1,
                top_scale=1,
                color=self.colour(colours[key], 0.35),
            )
            name = fm.TextPrimitive(
                pose=self.pose(x, y, height + 0.03),
                billboard=True,
                font_size=14,
                scale_invariant=True,
                color=self.colour((1, 1, 1, 1)),
                text=key,
            )
            msg = self.scene(
                t_grounded,
                frame_id=self.table,
                id=f"instance/{key}",
                cubes=[cube],
                cylinders=[sigma],
                texts=[name],
            )
            out.append((t_grounded, "/glide/instances", msg))
        return out

    def _places(self, t0: float) -> list[tuple[float, str, Any]]:
        """The known places the grounding used, each a ring of its 1-sigma and its name."""
        from grounding.priors.known_places import KnownPlace

        fm, out = self.fm, []
        known = self.grounded.parameters.get("known_places") or {}
        for symbol, entry in known.items():
            place = KnownPlace.model_validate(entry)
            x, y = (float(v) for v in place.xy_m)
            major, minor, yaw = ellipse_m(place.covariance_m2())
            half = yaw / 2
            sigma = fm.CylinderPrimitive(
                pose=self.pose(x, y, 0.0015, (0, 0, float(np.sin(half)), float(np.cos(half)))),
                size=fm.Vector3(x=max(major, 1e-4), y=max(minor, 1e-4), z=0.001),
                bottom_scale=1,
                top_scale=1,
                color=self.colour((0.3, 0.7, 1.0, 0.45)),
            )
            name = fm.TextPrimitive(
                pose=self.pose(x, y, 0.02),
                billboard=True,
                font_size=12,
                scale_invariant=True,
                color=self.colour((0.6, 0.85, 1, 1)),
                text=f"known: {symbol}",
            )
            msg = self.scene(
                t0, frame_id=self.table, id=f"place/{symbol}", cylinders=[sigma], texts=[name]
            )
            out.append((t0, "/glide/places", msg))
        return out

    def _targets(self) -> list[tuple[float, str, Any]]:
        fm, targets = self.fm, self.targets
        out = []
        for t in targets.targets:
            p = t.pose.pose.position
            o = t.pose.pose.orientation
            size_m = targets.object_size_m.get(t.object, targets.object_size_m["*"])
            rgba = (0.2, 0.9, 0.3, 0.5) if t.kind == "place" else (0.95, 0.6, 0.1, 0.5)
            cube = fm.CubePrimitive(
                pose=self.pose(p.x, p.y, p.z, (o.x, o.y, o.z, o.w)),
                size=fm.Vector3(x=size_m, y=size_m, z=size_m),
                color=self.colour(rgba),
            )
            label = fm.TextPrimitive(
                pose=self.pose(p.x, p.y, p.z + size_m),
                billboard=True,
                font_size=12,
                scale_invariant=True,
                color=self.colour((1, 1, 0.6, 1)),
                text=f"{t.step}: {t.kind} {t.object}",
            )
            msg = self.scene(
                t.t_s, frame_id=targets.frame_id, id=f"target/{t.step}", cubes=[cube], texts=[label]
            )
            out.append((t.t_s, "/glide/targets", msg))
        return out

    def gaze(
        self, t_s: np.ndarray, xy_m: np.ndarray, gaze_hz: float
    ) -> Iterator[tuple[float, str, Any]]:
        """The gaze trail at ``gaze_hz``, one message at a time, in time order."""
        fm = self.fm
        order = np.argsort(t_s, kind="stable")
        t_s, xy_m = t_s[order], xy_m[order]
        keep = first_per_bin(t_s, gaze_hz)
        kt = t_s[keep]
        kxy = xy_m[keep].tolist()
        starts = np.searchsorted(kt, kt - TRAIL_S, side="right").tolist()
        rgba = (1.0, 0.3, 0.9, 1.0)
        trail_colour, point_colour = self.colour(rgba, 0.6), self.colour(rgba)
        # the trail's points lie on z = 0 of a line pose 3 mm above the table: the
        # encoded points then carry x and y only
        line_pose, size = self.pose(0, 0, 0.003), fm.Vector3(x=0.02, y=0.02, z=0.02)
        for k, t in enumerate(kt.tolist()):
            points = [fm.Point3(x=x, y=y) for x, y in kxy[starts[k] : k + 1]]
            x, y = kxy[k]
            msg = self.scene(
                t,
                frame_id=self.table,
                id="gaze",
                lines=[
                    fm.LinePrimitive(
                        pose=line_pose, thickness=0.004, points=points, color=trail_colour
                    )
                ],
                spheres=[
                    fm.SpherePrimitive(pose=self.pose(x, y, 0.005), size=size, color=point_colour)
                ],
            )
            yield t, "/glide/gaze", msg

    def video(self, frames: Iterable[VideoFrame]) -> Iterator[tuple[float, str, Any]]:
        """The scene video's frames, as they come (in time order)."""
        for frame in frames:
            msg = self.fm.CompressedImage(
                timestamp=self.stamp(frame.t_s), frame_id="scene_camera", data=frame.jpeg,
                format="jpeg",
            )  # fmt: skip
            yield frame.t_s, "/glide/video", msg


def _ns(t_s: float) -> int:
    return round(t_s * 1e9)


def view_messages(
    grounded: GroundedPlan,
    out: str | Path,
    *,
    gaze_t_s: np.ndarray | None = None,
    gaze_xy_m: np.ndarray | None = None,
    targets: TargetPlan | None = None,
    gaze_hz: float = GAZE_HZ,
    frames: Iterable[VideoFrame] | None = None,
) -> Iterator[tuple[float, str, Any]]:
    """The view's messages in time order, made one at a time.

    Args:
        grounded: the grounded plan.
        out: the file or address the view goes to (named in errors).
        gaze_t_s: the fixation samples' times on the demo clock (s), shape ``(T,)``;
            without them the view has no gaze trail.
        gaze_xy_m: the samples' positions in the table frame (m), shape ``(T, 2)``.
        targets: the robot targets (default: :func:`make_targets` with its defaults).
        gaze_hz: the rate (Hz) the gaze trail is drawn at.
        frames: scene-video frames in time order; those before 0 s are left out.

    Yields:
        ``(t_s, topic, message)``: the demo-clock time (s), the topic (one of
        :data:`TOPICS`) and the foxglove message, in non-decreasing ``t_s``.

    Raises:
        ExportError: foxglove-sdk is not installed, or a time before 0 s.
        OptionError: a ``gaze_hz`` that is not positive.

    The checks run when the first message is asked for, before any is made.
    """
    _, fm = _foxglove(out)
    if not gaze_hz > 0:
        raise OptionError(f"{{param}} must be positive, got {gaze_hz:g}", parameter="gaze_hz")
    if targets is None:
        targets = make_targets(grounded)
    times = [grounded.fixations.t_start_s, *(s.t_start_s for s in grounded.plan.steps)]
    if gaze_t_s is not None and len(gaze_t_s):
        times.append(float(np.min(gaze_t_s)))
    if min(times) < 0:
        raise ExportError(
            f"the demonstration's clock starts at {min(times):g} s: an MCAP file's times "
            "cannot be negative",
            out,
        )
    build = _Builder(fm, grounded, targets)
    streams: list[Iterable[tuple[float, str, Any]]] = [sorted(build.once(), key=lambda m: m[0])]
    if gaze_t_s is not None and gaze_xy_m is not None and len(gaze_t_s):
        streams.append(
            build.gaze(np.asarray(gaze_t_s, float), np.asarray(gaze_xy_m, float), gaze_hz)
        )
    if frames is not None:
        streams.append(build.video(f for f in frames if f.t_s >= 0))
    yield from heapq.merge(*streams, key=lambda m: m[0])


def _channel(foxglove: Any, context: Any, topic: str) -> Any:
    """The channel of ``topic`` (one of :data:`TOPICS`) in ``context``."""
    kinds = {
        "foxglove.FrameTransforms": foxglove.channels.FrameTransformsChannel,
        "foxglove.SceneUpdate": foxglove.channels.SceneUpdateChannel,
        "foxglove.CompressedImage": foxglove.channels.CompressedImageChannel,
    }
    return kinds[TOPICS[topic]](topic, context=context)


def write_view(
    grounded: GroundedPlan,
    out: str | Path,
    *,
    gaze_t_s: np.ndarray | None = None,
    gaze_xy_m: np.ndarray | None = None,
    targets: TargetPlan | None = None,
    gaze_hz: float = GAZE_HZ,
    frames: Iterable[VideoFrame] | None = None,
) -> ViewSummary:
    """Write the demonstration as an MCAP file for Foxglove, atomically, as it is made.

    The messages go to a temporary file beside ``out`` as they are made (zstd chunks),
    which is renamed to ``out`` when complete: no message is held once written.
    Arguments as :func:`view_messages`; a topic with no message (no gaze, no video)
    is left out of the file.

    Raises:
        ExportError: foxglove-sdk is not installed, or a time before 0 s.
        OptionError: a ``gaze_hz`` that is not positive.
        OutputFileError: ``out`` cannot be written.
        InputFileError: a video frame source that fails while it is read (nothing is
            left at ``out``).
    """
    out = Path(out)
    foxglove, _ = _foxglove(out)
    messages = view_messages(
        grounded, out, gaze_t_s=gaze_t_s, gaze_xy_m=gaze_xy_m, targets=targets,
        gaze_hz=gaze_hz, frames=frames,
    )  # fmt: skip
    first = next(messages)  # the checks run before anything is written
    counts: dict[str, int] = {}
    with atomic_output_file(out, MCAP_MAGIC) as handle:
        context = foxglove.Context()
        writer = foxglove.open_mcap(handle, context=context)
        channels: dict[str, Any] = {}
        try:
            for t_s, topic, message in _chain(first, messages):
                if topic not in channels:  # channels made on first use: no empty ones
                    channels[topic] = _channel(foxglove, context, topic)
                channels[topic].log(message, log_time=_ns(t_s))
                counts[topic] = counts.get(topic, 0) + 1
        finally:
            writer.close()
        size = handle.seek(0, 2)
    return ViewSummary(out, counts, grounded.fixations.t_start_s, grounded.fixations.t_end_s, size)


def _chain(first: Any, rest: Iterator[Any]) -> Iterator[Any]:
    yield first
    yield from rest


@dataclass(frozen=True)
class ServeSummary:
    """What :func:`serve_view` streamed: the address, messages per topic, wall seconds."""

    url: str
    counts: dict[str, int]
    wall_s: float


def serve_view(
    grounded: GroundedPlan,
    *,
    host: str = "127.0.0.1",
    port: int = 8765,
    speed: float = 1.0,
    on_listening: Callable[[str], None] | None = None,
    wait_s: float | None = None,
    **options: Any,
) -> ServeSummary:
    """Stream the view live on Foxglove's WebSocket protocol, on the demo clock.

    Starts foxglove-sdk's server on ``host:port`` with every topic of :data:`TOPICS`
    advertised, waits for a client to subscribe to one, then logs the messages of
    :func:`view_messages` as the demonstration unfolds (``speed`` times real time),
    and stops at its end.

    Args:
        grounded: the grounded plan.
        host: the address to listen on.
        port: the port (0: any free one).
        speed: playback speed, positive (1: real time).
        on_listening: called with the ``ws://`` address once the server listens.
        wait_s: stop if no client subscribes within this many seconds (None: wait).
        **options: ``gaze_t_s``, ``gaze_xy_m``, ``targets``, ``gaze_hz``, ``frames``
            as for :func:`view_messages`.

    Raises:
        ExportError: foxglove-sdk is missing, the port cannot be opened, no client
            within ``wait_s``, or as :func:`view_messages`.
        OptionError: a ``speed`` that is not positive, or as :func:`view_messages`.
    """
    where = f"ws://{host}:{port}"
    foxglove, _ = _foxglove(where)
    if not speed > 0:
        raise OptionError(f"{{param}} must be positive, got {speed:g}", parameter="speed")
    messages = view_messages(grounded, where, **options)
    first = next(messages)
    context = foxglove.Context()
    channels = {topic: _channel(foxglove, context, topic) for topic in TOPICS}
    subscribed: list[int] = []

    listener: Any = foxglove.websocket.ServerListener  # its methods do nothing by default

    class _Listener(listener):
        def on_subscribe(self, client: Any, channel: Any) -> None:
            subscribed.append(channel.id)

    try:
        server = foxglove.start_server(
            name="glide view", host=host, port=port, context=context, server_listener=_Listener()
        )
    except Exception as err:  # the SDK raises its own error type for a busy port
        raise ExportError(f"cannot listen there: {err}", where) from None
    url = f"ws://{host}:{server.port}"
    counts: dict[str, int] = {}
    try:
        if on_listening is not None:
            on_listening(url)
        waited = time.monotonic()
        while not subscribed:
            if wait_s is not None and time.monotonic() - waited > wait_s:
                raise ExportError(f"no client subscribed within {wait_s:g} s", url)
            time.sleep(0.02)
        time.sleep(SUBSCRIBE_GRACE_S)  # a client subscribes to its topics one by one
        start_wall, start_t = time.monotonic(), first[0]
        for t_s, topic, message in _chain(first, messages):
            lag = (t_s - start_t) / speed - (time.monotonic() - start_wall)
            if lag > 0:
                time.sleep(lag)
            channels[topic].log(message, log_time=_ns(t_s))
            counts[topic] = counts.get(topic, 0) + 1
        wall = time.monotonic() - start_wall
    finally:
        server.stop()
    return ServeSummary(url, counts, wall)


#: Seconds :func:`serve_view` waits after the first subscription before it plays, so a
#: client subscribing to several topics has them all from the demo's start.
SUBSCRIBE_GRACE_S = 0.5
