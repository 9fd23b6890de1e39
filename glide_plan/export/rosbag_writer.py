"""A grounded plan as a rosbag2 folder (``metadata.yaml`` and one MCAP or SQLite file).

The bag is written into a temporary sibling folder and renamed into place when it is
complete (:func:`perception.io.output_files.staged_folder`): a failed or killed export
leaves no half-written bag. A folder this export wrote before (``metadata.yaml`` and
its data file, nothing else) is replaced; a folder holding other files, or a file, is
refused. The messages are :func:`glide_plan.export.ros2_messages.ros2_records`, their
types the distro's (:mod:`glide_plan.export.ros2_types`); every topic is offered
reliable and transient-local, with a history as deep as its messages, so a node that
subscribes late during ``ros2 bag play`` still gets every target, grasp and marker.
"""

from __future__ import annotations

import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from glide_plan import __version__
from glide_plan.errors import ExportError
from glide_plan.execution.targets import TargetPlan, make_targets
from glide_plan.export.ros2_messages import PANDA_GRIPPER, TOPICS, Gripper, ros2_records
from grounding.report.grounded_plan import GroundedPlan
from perception.errors import OutputFileError
from perception.io.output_files import staged_folder

Storage = Literal["mcap", "sqlite3"]
Distro = Literal["humble", "jazzy"]

#: The data file's suffix of each storage plugin.
STORAGE_SUFFIX: dict[str, str] = {"mcap": ".mcap", "sqlite3": ".db3"}

#: The rosbag2 metadata version written: the newest whose QoS profiles are a YAML text,
#: as Humble's reader expects (version 9 writes them as a list, which Humble refuses).
METADATA_VERSION: Literal[8] = 8

#: The clock of every stamp and record time, as the bag's metadata names it.
CLOCK = "demo: seconds since the demonstration's start"

INSTALL_HINT = "the ROS 2 export needs rosbags: pip install 'glide[ros]'"


@dataclass(frozen=True)
class BagSummary:
    """What :func:`write_ros2_bag` wrote.

    Attributes:
        path: the bag folder.
        data_file: its MCAP or SQLite file.
        distro: the ROS 2 distro whose message definitions it holds.
        storage: ``mcap`` or ``sqlite3``.
        counts: messages per topic.
        size_bytes: the folder's size (metadata and data file).
        duration_s: the last record's time on the demo clock (seconds).
        wall_s: how long writing took (seconds).
    """

    path: Path
    data_file: Path
    distro: str
    storage: str
    counts: dict[str, int] = field(default_factory=dict)
    size_bytes: int = 0
    duration_s: float = 0.0
    wall_s: float = 0.0


def require_rosbags(out: str | Path | None = None) -> None:
    """Check that rosbags (the ``ros`` extra) is installed.

    Raises:
        ExportError: it is not (the message says how to install it; ``out`` is named).
    """
    try:
        import rosbags.rosbag2
        import rosbags.typesys  # noqa: F401
    except ImportError:
        raise ExportError(INSTALL_HINT, out) from None


def bag_files(out: Path) -> set[str]:
    """The names of the files a bag at ``out`` holds (``metadata.yaml``, its data file)."""
    return {"metadata.yaml", *(f"{out.name}{suffix}" for suffix in STORAGE_SUFFIX.values())}


def write_ros2_bag(
    grounded: GroundedPlan,
    out: str | Path,
    *,
    targets: TargetPlan | None = None,
    distro: Distro = "jazzy",
    storage: Storage = "mcap",
    gripper: Gripper = PANDA_GRIPPER,
) -> BagSummary:
    """Write a grounded plan and its robot targets as a rosbag2 folder.

    Topics (:data:`glide_plan.export.ros2_messages.TOPICS`): ``/tf_static``, the
    world -> table transform; ``/glide/plan``, the grounded plan's JSON;
    ``/glide/markers``, the instances, their 1-sigma ellipses and the step labels;
    ``/glide/targets``, one ``PoseStamped`` per step, in plan order; ``/glide/grasps``
    and ``/glide/place_locations``, a MoveIt ``Grasp`` per pick and a ``PlaceLocation``
    per place. Times are the demo clock (seconds since the demonstration's start);
    poses are in the targets' world frame, the instances in the table frame.

    Args:
        grounded: the grounded plan.
        out: the bag folder to write (``ros2 bag play OUT``).
        targets: its targets (default: :func:`~glide_plan.execution.targets.make_targets`
            with its defaults, what ``glide execute --backend dry-run`` writes).
        distro: the ROS 2 distro whose message definitions the bag records.
        storage: the rosbag2 storage plugin: ``mcap`` (default) or ``sqlite3``.
        gripper: the gripper whose postures the grasps and places carry.

    Raises:
        ExportError: rosbags is not installed; an unknown distro or storage; a
            demonstration whose clock starts before 0 s.
        OutputFileError: ``out`` is a file, a folder holding other files, or cannot be
            written.
    """
    out = Path(out)
    require_rosbags(out)
    from rosbags.interfaces import (
        Qos,
        QosDurability,
        QosHistory,
        QosLiveliness,
        QosReliability,
        QosTime,
    )
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.rosbag2.errors import WriterError

    from glide_plan.export.ros2_types import DISTROS, serialize, typestore_for

    if distro not in DISTROS:
        raise ExportError(f"unknown ROS 2 distro '{distro}' (one of: {', '.join(DISTROS)})")
    if storage not in STORAGE_SUFFIX:
        raise ExportError(f"unknown storage '{storage}' (one of: {', '.join(STORAGE_SUFFIX)})")
    started = time.perf_counter()
    if targets is None:
        targets = make_targets(grounded)
    records = ros2_records(grounded, targets, gripper)
    store = typestore_for(distro)
    counts = {topic: sum(r.topic == topic for r in records) for topic in TOPICS}
    zero = QosTime(sec=0, nsec=0)

    def qos(depth: int) -> Qos:
        return Qos(
            history=QosHistory.KEEP_LAST,
            depth=depth,
            reliability=QosReliability.RELIABLE,
            durability=QosDurability.TRANSIENT_LOCAL,
            deadline=zero,
            lifespan=zero,
            liveliness=QosLiveliness.AUTOMATIC,
            liveliness_lease_duration=zero,
            avoid_ros_namespace_conventions=False,
        )

    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    with staged_folder(out, replaces=bag_files(out)) as tmp:
        inner = tmp / out.name  # rosbags makes the folder and names the data file after it
        try:
            with Writer(inner, version=METADATA_VERSION, storage_plugin=plugin) as writer:
                writer.set_custom_data("glide.version", __version__)
                writer.set_custom_data("glide.clock", CLOCK)
                writer.set_custom_data("glide.world_frame", targets.frame_id)
                writer.set_custom_data("glide.table_frame", targets.table_frame_id)
                writer.set_custom_data("glide.ros_distro", distro)
                connections = {
                    topic: writer.add_connection(
                        topic,
                        msgtype,
                        typestore=store,
                        offered_qos_profiles=[qos(max(1, counts[topic]))],
                    )
                    for topic, msgtype in TOPICS.items()
                }
                for record in records:
                    data = serialize(store, record.msgtype, record.message)
                    writer.write(connections[record.topic], record.t_ns, data)
        except WriterError as err:
            raise OutputFileError(f"cannot write the bag ({err})", out) from err
        for item in inner.iterdir():
            item.rename(tmp / item.name)
        shutil.rmtree(inner)
        data_file = tmp / f"{out.name}{STORAGE_SUFFIX[storage]}"
        size = sum(p.stat().st_size for p in tmp.iterdir())
    return BagSummary(
        path=out,
        data_file=out / data_file.name,
        distro=distro,
        storage=storage,
        counts=counts,
        size_bytes=size,
        duration_s=max(r.t_ns for r in records) / 1e9,
        wall_s=time.perf_counter() - started,
    )
