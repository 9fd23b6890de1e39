"""A demonstration on its own clock as a Foxglove MCAP file: gaze, steps, instances, targets.

Every message is stamped on the demo clock (seconds since the demonstration's start, as
in the grounded plan and the targets) and logged at that time, so Foxglove's timeline
plays the demonstration back. The frames are the targets': ``table`` (the fixation
program's x, y, the grounded positions) placed in ``world`` by ``/tf``. Topics (all
``foxglove.SceneUpdate`` but ``/tf``):

* ``/tf`` (``foxglove.FrameTransforms``): world -> table, at the demo's start;
* ``/glide/table``: the table top, at the start;
* ``/glide/gaze``: the gaze trail, at each fixation sample (the last second's path and
  the current point);
* ``/glide/step``: the step under way (text), at each step's start;
* ``/glide/instances``: each instance (a box of its size and colour, its 1-sigma
  ellipse, its name) from the end of its first segment, when gaze has grounded it;
* ``/glide/targets``: each robot target (a box where the object goes and its label),
  at its step's start.

Needs the ``view`` extra (foxglove-sdk).
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from glide_plan.errors import ExportError
from glide_plan.execution.poses import quaternion_xyzw
from glide_plan.execution.targets import TargetPlan, make_targets
from glide_plan.export.ros2_messages import ellipse_m, instance_colours
from grounding.report.grounded_plan import GroundedPlan
from perception.io.output_files import atomic_write_bytes

INSTALL_HINT = "glide view needs foxglove-sdk: pip install 'glide[view]'"
#: Seconds of gaze the trail shows behind the current point.
TRAIL_S = 1.0


@dataclass(frozen=True)
class ViewSummary:
    """What :func:`write_view` wrote: the file, messages per topic, the span (s)."""

    path: Path
    counts: dict[str, int]
    t_start_s: float
    t_end_s: float
    size_bytes: int


def write_view(
    grounded: GroundedPlan,
    out: str | Path,
    *,
    gaze_t_s: np.ndarray | None = None,
    gaze_xy_m: np.ndarray | None = None,
    targets: TargetPlan | None = None,
) -> ViewSummary:
    """Write the demonstration as an MCAP file for Foxglove, atomically.

    Args:
        grounded: the grounded plan.
        out: the ``.mcap`` file to write.
        gaze_t_s: the fixation samples' times on the demo clock (s), shape ``(T,)``;
            without them the view has no gaze trail.
        gaze_xy_m: the samples' positions in the table frame (m), shape ``(T, 2)``.
        targets: the robot targets (default: :func:`make_targets` with its defaults).

    Raises:
        ExportError: foxglove-sdk is not installed, or a time before 0 s.
        OutputFileError: ``out`` cannot be written.
    """
    out = Path(out)
    try:
        import foxglove
        from foxglove import messages as fm
    except ImportError:
        raise ExportError(INSTALL_HINT, out) from None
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

    def ns(t_s: float) -> int:
        return round(t_s * 1e9)

    def stamp(t_s: float) -> Any:
        n = ns(t_s)
        return fm.Timestamp(sec=n // 1_000_000_000, nsec=n % 1_000_000_000)

    def colour(rgba: tuple[float, ...], a: float | None = None) -> Any:
        return fm.Color(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3] if a is None else a)

    def pose(x: float, y: float, z: float, q: tuple[float, ...] = (0, 0, 0, 1)) -> Any:
        return fm.Pose(
            position=fm.Vector3(x=x, y=y, z=z),
            orientation=fm.Quaternion(x=q[0], y=q[1], z=q[2], w=q[3]),
        )

    table = targets.table_frame_id
    t0 = grounded.fixations.t_start_s
    t1 = grounded.fixations.t_end_s
    counts: dict[str, int] = {}
    buffer = io.BytesIO()
    context = foxglove.Context()
    writer = foxglove.open_mcap(buffer, context=context)
    channels: dict[str, Any] = {
        "/tf": foxglove.channels.FrameTransformsChannel("/tf", context=context)
    }

    def log(topic: str, message: Any, t_s: float) -> None:
        if topic not in channels:
            channels[topic] = foxglove.channels.SceneUpdateChannel(topic, context=context)
        channels[topic].log(message, log_time=ns(t_s))
        counts[topic] = counts.get(topic, 0) + 1

    def scene(topic: str, t_s: float, **entity: Any) -> None:
        log(topic, fm.SceneUpdate(entities=[fm.SceneEntity(timestamp=stamp(t_s), **entity)]), t_s)

    world_from_table = np.asarray(targets.world_from_table)
    q = quaternion_xyzw(world_from_table[:3, :3])
    tx, ty, tz = (float(v) for v in world_from_table[:3, 3])
    transform = fm.FrameTransform(
        timestamp=stamp(t0),
        parent_frame_id=targets.frame_id,
        child_frame_id=table,
        translation=fm.Vector3(x=tx, y=ty, z=tz),
        rotation=fm.Quaternion(x=q[0], y=q[1], z=q[2], w=q[3]),
    )
    log("/tf", fm.FrameTransforms(transforms=[transform]), t0)
    radius = grounded.table.get("radius_m")
    rect = grounded.table.get("rect_m")
    top = (0.85, 0.8, 0.7, 0.6)
    if radius is not None:
        size = fm.Vector3(x=2 * radius, y=2 * radius, z=0.01)
        top_prim = fm.CylinderPrimitive(
            pose=pose(0, 0, -0.005), size=size, bottom_scale=1, top_scale=1, color=colour(top)
        )
        scene("/glide/table", t0, frame_id=table, id="table", cylinders=[top_prim])
    elif rect is not None:
        x0, y0, x1, y1 = (float(v) for v in rect)
        size = fm.Vector3(x=x1 - x0, y=y1 - y0, z=0.01)
        cube = fm.CubePrimitive(
            pose=pose((x0 + x1) / 2, (y0 + y1) / 2, -0.005), size=size, color=colour(top)
        )
        scene("/glide/table", t0, frame_id=table, id="table", cubes=[cube])
    if gaze_t_s is not None and gaze_xy_m is not None:
        gaze = (1.0, 0.3, 0.9, 1.0)
        for i, t in enumerate(gaze_t_s):
            keep = (gaze_t_s > t - TRAIL_S) & (gaze_t_s <= t)
            trail = [fm.Point3(x=float(x), y=float(y), z=0.003) for x, y in gaze_xy_m[keep]]
            x, y = (float(v) for v in gaze_xy_m[i])
            scene(
                "/glide/gaze",
                float(t),
                frame_id=table,
                id="gaze",
                lines=[fm.LinePrimitive(thickness=0.004, points=trail, color=colour(gaze, 0.6))],
                spheres=[
                    fm.SpherePrimitive(
                        pose=pose(x, y, 0.005),
                        size=fm.Vector3(x=0.02, y=0.02, z=0.02),
                        color=colour(gaze),
                    )
                ],
            )
    for step in grounded.plan.steps:
        text = f"step {step.index}: ({step.action} {step.object} {step.location})"
        label = fm.TextPrimitive(
            pose=pose(0, 0, 0.4),
            billboard=True,
            font_size=18,
            scale_invariant=True,
            color=colour((1, 1, 1, 1)),
            text=text,
        )
        scene("/glide/step", step.t_start_s, frame_id=table, id="step", texts=[label])
    colours = instance_colours(grounded)
    moved = {s.object for s in grounded.plan.steps}
    for key, inst in grounded.instances.items():
        size_m = targets.object_size_m.get(inst.symbol, targets.object_size_m["*"])
        height = size_m if inst.symbol in moved else 0.004
        x, y = inst.mean
        major, minor, yaw = ellipse_m(inst.cov)
        half = yaw / 2
        t_grounded = inst.segments_s[0][1] if inst.segments_s else t0
        scene(
            "/glide/instances",
            t_grounded,
            frame_id=table,
            id=f"instance/{key}",
            cubes=[
                fm.CubePrimitive(
                    pose=pose(x, y, height / 2),
                    size=fm.Vector3(x=size_m, y=size_m, z=height),
                    color=colour(colours[key]),
                )
            ],
            cylinders=[
                fm.CylinderPrimitive(
                    pose=pose(x, y, 0.001, (0, 0, float(np.sin(half)), float(np.cos(half)))),
                    size=fm.Vector3(x=max(major, 1e-4), y=max(minor, 1e-4), z=0.002),
                    bottom_scale=1,
                    top_scale=1,
                    color=colour(colours[key], 0.35),
                )
            ],
            texts=[
                fm.TextPrimitive(
                    pose=pose(x, y, height + 0.03),
                    billboard=True,
                    font_size=14,
                    scale_invariant=True,
                    color=colour((1, 1, 1, 1)),
                    text=key,
                )
            ],
        )
    for t in targets.targets:
        p = t.pose.pose.position
        o = t.pose.pose.orientation
        size_m = targets.object_size_m.get(t.object, targets.object_size_m["*"])
        rgba = (0.2, 0.9, 0.3, 0.5) if t.kind == "place" else (0.95, 0.6, 0.1, 0.5)
        scene(
            "/glide/targets",
            t.t_s,
            frame_id=targets.frame_id,
            id=f"target/{t.step}",
            cubes=[
                fm.CubePrimitive(
                    pose=pose(p.x, p.y, p.z, (o.x, o.y, o.z, o.w)),
                    size=fm.Vector3(x=size_m, y=size_m, z=size_m),
                    color=colour(rgba),
                )
            ],
            texts=[
                fm.TextPrimitive(
                    pose=pose(p.x, p.y, p.z + size_m),
                    billboard=True,
                    font_size=12,
                    scale_invariant=True,
                    color=colour((1, 1, 0.6, 1)),
                    text=f"{t.step}: {t.kind} {t.object}",
                )
            ],
        )
    writer.close()
    data = buffer.getvalue()
    atomic_write_bytes(out, data)
    return ViewSummary(out, counts, t0, t1, len(data))
