"""Writing a rosbag2 bag (MCAP storage, metadata.yaml) from raw CDR messages.

Message definitions of every type (custom ones included) are embedded as MCAP schemas and
each topic's QoS offers go into metadata.yaml, so other tools decode the bag and a replayed
latched topic reaches late subscribers.

What rosbag2 (``rosbag2_storage_mcap``, bag format version 9) writes and rosbags 0.11 leaves
out is added here: each MCAP channel's ``topic_type_hash`` metadata next to
``offered_qos_profiles`` (the REP 2011 RIHS01 hash, the same string as the topic's
``type_description_hash`` in metadata.yaml), and ``ros_distro`` - rosbag2 stores
``$ROS_DISTRO``, rosbags the word "rosbags" - in metadata.yaml and in the MCAP's ``rosbag2``
metadata record. See docs/bags.md.
"""

from __future__ import annotations

import json
import os
import re
import types
from collections.abc import Sequence
from io import BytesIO
from pathlib import Path

from rosbags.interfaces import Qos
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.storage_mcap import Channel, write_channel, write_string

from . import BagError
from .typestore import DISTRO, known, typestore

_ROSBAGS_DISTRO = re.compile(r"^(\s*)ros_distro: rosbags$", re.MULTILINE)


def ros_distro() -> str:
    """The ``ros_distro`` a bag records: ``$ROS_DISTRO`` as rosbag2 stores it (a sourced ROS 2
    installation sets it), else the distribution of this build's wheels and typestore."""
    return os.environ.get("ROS_DISTRO") or DISTRO


def _with_distro(yaml_text: str, distro: str) -> str:
    """rosbags' metadata YAML with its ``ros_distro: rosbags`` line set to ``distro``."""
    value = distro if re.fullmatch(r"[A-Za-z0-9_.-]+", distro) else json.dumps(distro)
    return _ROSBAGS_DISTRO.sub(lambda m: f"{m.group(1)}ros_distro: {value}", yaml_text, count=1)


def _add_connection(storage, connection, offered_qos_profiles: str) -> None:  # type: ignore[no-untyped-def]
    """rosbags' ``MCAPWriter.add_connection`` with rosbag2's second channel metadata entry,
    ``topic_type_hash`` (rosbag2_storage_mcap's ``create_topic``)."""
    metadata = BytesIO()
    for key, value in (("offered_qos_profiles", offered_qos_profiles),
                       ("topic_type_hash", connection.digest)):
        write_string(metadata, key)
        write_string(metadata, value)
    storage.channels.append(Channel(connection.id, connection.msgtype, connection.topic,
                                    connection.ext.serialization_format, metadata.getvalue()))
    storage.channel_stats[connection.id] = 0
    write_channel(storage.chunk.bio, storage.channels[-1], storage.schemas)


class BagWriter:
    """Append-only bag writer; :meth:`flush` makes all written messages durable."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        if self.path.exists():
            raise BagError(f"{self.path}: already exists (choose another output)")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        self._writer.open()
        self.ros_distro = ros_distro()
        storage = self._writer.storage
        close_storage = storage.close           # type: ignore[union-attr]
        storage.add_connection = types.MethodType(_add_connection, storage)  # type: ignore[union-attr]
        storage.close = lambda version, metadata: close_storage(  # type: ignore[union-attr]
            version, _with_distro(metadata, self.ros_distro))
        self._connections: dict[str, object] = {}
        self.count = 0
        self.closed = False

    def has_topic(self, topic: str) -> bool:
        return topic in self._connections

    def add_topic(self, topic: str, msgtype: str, qos: Sequence[Qos] = ()) -> None:
        if not known(msgtype):
            raise BagError(f"{topic}: type {msgtype} is unknown to this build")
        self._connections[topic] = self._writer.add_connection(
            topic, msgtype, typestore=typestore(), offered_qos_profiles=list(qos))

    def write(self, topic: str, stamp_nanos: int, data: bytes) -> None:
        self._writer.write(self._connections[topic], stamp_nanos, data)  # type: ignore[arg-type]
        self.count += 1

    def flush(self) -> None:
        """Close the pending MCAP chunk and flush the file.

        rosbags 0.11 (pinned) keeps up to 1 MiB of messages in an open chunk; closing it
        bounds what a SIGKILL can lose to the messages since the last flush. Uses the
        storage object's close_chunk(), which rosbags does not expose publicly.
        """
        storage = getattr(self._writer, "storage", None)
        chunk = getattr(storage, "chunk", None)
        if storage is None or chunk is None or not chunk.bio.tell():
            return
        storage.close_chunk()
        storage.bio.flush()

    def close(self) -> None:
        if not self.closed:
            self._writer.close()
            meta = self.path / "metadata.yaml"
            tmp = meta.with_suffix(".yaml.tmp")          # replaced whole, as rosbags does
            tmp.write_text(_with_distro(meta.read_text(), self.ros_distro))
            tmp.replace(meta)
            self.closed = True
