"""Bags decoded by readers independent of GLIDE's own typestore, and the dry run's targets.

An MCAP file is read with ``mcap`` and ``mcap-ros2-support`` from the schemas it
embeds; a SQLite bag with rosbags' reader, its types built from the definitions the
bag records (an empty typestore to start).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from support.cli import run_glide


def dry_run_targets(grounded: Path, *options: str) -> dict[str, Any]:
    """What ``glide execute GROUNDED --backend dry-run --out targets.json`` writes."""
    out = grounded.parent / f"targets-{abs(hash(options))}.json"
    done = run_glide("execute", grounded, "--backend", "dry-run", "--out", out, *options)
    assert done.returncode == 0, done.stderr
    result: dict[str, Any] = json.loads(out.read_text())
    return result


def _plain(value: Any) -> Any:
    """A decoded message (objects with attributes, numpy arrays) as dicts and lists."""
    if isinstance(value, (str, bytes, bool, int, float)) or value is None:
        return value
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    fields = getattr(value, "__slots__", None) or getattr(value, "__dataclass_fields__", None)
    if fields is None:
        fields = [k for k in vars(value) if not k.startswith("_")]
    return {
        k: _plain(getattr(value, k)) for k in fields if not k.startswith("_") and not k.isupper()
    }


def decode_mcap(path: Path) -> dict[str, list[tuple[int, str, dict[str, Any]]]]:
    """Every message of an MCAP file, decoded from its embedded schemas.

    Returns:
        topic -> [(log time ns, schema name, message as a dict)], in log-time order.
    """
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    out: dict[str, list[tuple[int, str, dict[str, Any]]]] = {}
    with path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=True):
            assert schema is not None and schema.encoding == "ros2msg"
            assert channel.message_encoding == "cdr"
            out.setdefault(channel.topic, []).append(
                (message.log_time, schema.name, _plain(decoded))
            )
    return out


def decode_sqlite3(folder: Path) -> dict[str, list[tuple[int, str, dict[str, Any]]]]:
    """Every message of a SQLite rosbag2 folder, with rosbags' reader and the bag's own types."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    out: dict[str, list[tuple[int, str, dict[str, Any]]]] = {}
    with AnyReader([folder], default_typestore=get_typestore(Stores.EMPTY)) as reader:
        assert reader.connections
        for connection, t_ns, raw in reader.messages():
            decoded = reader.deserialize(raw, connection.msgtype)
            out.setdefault(connection.topic, []).append((t_ns, connection.msgtype, _plain(decoded)))
    return out
