"""ROS 2 message types per distro (rosbags' typestore, with moveit_msgs added) and CDR bytes.

rosbags ships the message definitions of each ROS 2 distro but not moveit_msgs':
``Grasp``, ``GripperTranslation`` and ``PlaceLocation`` are registered from their
``.msg`` text, copied unchanged from moveit_msgs (``msg/moveit_msgs/`` beside this
module, with moveit_msgs' BSD-3-Clause licence). A message dict of
:mod:`glide_plan.export.ros2_messages` becomes the typestore's message object with
:func:`to_ros`, which fills the fields the dict leaves out for the distro's own
definition, which the bag records (Jazzy's ``Marker`` adds ``ARROW_STRIP``, for example).

Needs the ``ros`` extra (rosbags); import this module only after checking it
(:func:`glide_plan.export.rosbag_writer.require_rosbags`).
"""

from __future__ import annotations

from functools import cache
from importlib import resources
from typing import Any

import numpy as np
from rosbags.interfaces import Nodetype
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

#: The ROS 2 distros a bag can be written for: their typestore in rosbags.
DISTROS: dict[str, Stores] = {"humble": Stores.ROS2_HUMBLE, "jazzy": Stores.ROS2_JAZZY}

#: The moveit_msgs types registered from their ``.msg`` text, dependencies first.
MOVEIT_TYPES = ("GripperTranslation", "Grasp", "PlaceLocation")

_NUMPY = {
    "bool": np.bool_,
    "byte": np.uint8,
    "char": np.uint8,
    "octet": np.uint8,
    "int8": np.int8,
    "uint8": np.uint8,
    "int16": np.int16,
    "uint16": np.uint16,
    "int32": np.int32,
    "uint32": np.uint32,
    "int64": np.int64,
    "uint64": np.uint64,
    "float32": np.float32,
    "float64": np.float64,
}


def moveit_definitions() -> dict[str, str]:
    """The vendored moveit_msgs definitions: ``moveit_msgs/msg/Name`` -> ``.msg`` text."""
    folder = resources.files("glide_plan.export") / "msg" / "moveit_msgs"
    return {
        f"moveit_msgs/msg/{name}": (folder / f"{name}.msg").read_text(encoding="utf-8")
        for name in MOVEIT_TYPES
    }


@cache
def typestore_for(distro: str) -> Typestore:
    """The typestore of ``distro`` (a key of :data:`DISTROS`) with moveit_msgs' types added."""
    store = get_typestore(DISTROS[distro])
    types: dict[str, Any] = {}
    for name, text in moveit_definitions().items():
        types.update(get_types_from_msg(text, name))
    store.register(types)
    return store


def _base_value(kind: str, value: Any) -> Any:
    if kind == "string" or kind == "wstring":
        return "" if value is None else str(value)
    if kind == "bool":
        return bool(value)
    if kind.startswith("float"):
        return 0.0 if value is None else float(value)
    return 0 if value is None else int(value)


def _value(store: Typestore, desc: tuple[Any, Any], value: Any) -> Any:
    nodetype, detail = desc
    if nodetype == Nodetype.BASE:
        return _base_value(detail[0], value)
    if nodetype == Nodetype.NAME:
        return to_ros(store, detail, value or {})
    (sub_type, sub_detail), length = detail
    items = list(value) if value is not None else []
    if nodetype == Nodetype.ARRAY and not items:
        items = [None] * length
    if sub_type == Nodetype.BASE and sub_detail[0] in _NUMPY:
        return np.array([_base_value(sub_detail[0], v) for v in items], dtype=_NUMPY[sub_detail[0]])
    return [_value(store, (sub_type, sub_detail), v) for v in items]


def to_ros(store: Typestore, msgtype: str, message: dict[str, Any]) -> Any:
    """The typestore's object of ``msgtype`` from a dict of its fields.

    A field the dict leaves out is zero, empty or false (a nested message filled the
    same way); a numeric sequence becomes a numpy array, as rosbags serialises it.

    Raises:
        KeyError: a field the type does not have (a bug in the message's builder).
    """
    fields = store.fielddefs[msgtype][1]
    known = {name for name, _ in fields}
    unknown = set(message) - known
    if unknown:
        raise KeyError(f"{msgtype} has no field {sorted(unknown)}")
    cls = store.types[msgtype]
    return cls(**{name: _value(store, desc, message.get(name)) for name, desc in fields})


def serialize(store: Typestore, msgtype: str, message: dict[str, Any]) -> bytes:
    """The CDR bytes of a message dict (little-endian, as rosbag2 stores them)."""
    return bytes(store.serialize_cdr(to_ros(store, msgtype, message), msgtype))
