"""Recover a bag whose recorder was killed (SIGKILL, power loss) before closing it.

Such a bag folder has an ``.mcap`` file without summary and footer and no
``metadata.yaml``. The MCAP file is read front to back with the ``mcap`` stream reader up to
the last complete record (the recorder flushes complete chunks every ``flush_period``), and
its schemas, channels (with their QoS offers) and messages are written into a new, complete
bag ``<bag>-recovered`` (or ``output``).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from pathlib import Path

from mcap.exceptions import McapError
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.metadata import parse_qos

from . import BagError
from .typestore import typestore


@dataclass(frozen=True)
class Recovery:
    """Result of :func:`recover`: the new bag ``output``, the number of ``messages`` and the
    ``topics`` copied, and whether the source was ``complete``."""

    output: Path
    messages: int
    topics: tuple[str, ...]
    complete: bool          # the source ended cleanly (nothing was cut off)


def recover(bag: str | Path, output: str | Path | None = None) -> Recovery:
    """Copy every complete record of an unclosed bag (its folder or .mcap file) into a new, closed
    bag ``output`` (default ``<bag>-recovered``). Raises BagError if there is no .mcap file or
    ``output`` exists."""
    src = Path(bag)
    files = sorted(src.glob("*.mcap")) if src.is_dir() else [src]
    if not files or not files[0].is_file():
        raise BagError(f"{src}: no .mcap file to recover")
    out = Path(output) if output else src.with_name(src.name + "-recovered")
    if out.exists():
        raise BagError(f"{out}: already exists")
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    conns: dict[int, object] = {}
    count, complete = 0, True
    writer = Writer(out, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    try:
        with files[0].open("rb") as f:
            try:
                for record in StreamReader(f).records:
                    if isinstance(record, Schema):
                        schemas[record.id] = record
                    elif isinstance(record, Channel):
                        channels[record.id] = record
                    elif isinstance(record, Message) and record.channel_id in channels:
                        if record.channel_id not in conns:
                            ch = channels[record.channel_id]
                            schema = schemas[ch.schema_id]
                            conns[record.channel_id] = writer.add_connection(
                                ch.topic, schema.name, typestore=typestore(),
                                offered_qos_profiles=_qos(ch))
                        writer.write(conns[record.channel_id],  # type: ignore[arg-type]
                                     record.log_time, record.data)
                        count += 1
            except (McapError, EOFError, ValueError, OSError, struct.error):
                complete = False    # truncated mid-record: keep what came before
    finally:
        writer.close()
    return Recovery(out, count, tuple(sorted(channels[c].topic for c in conns)), complete)


def _qos(channel: Channel) -> list:
    text = channel.metadata.get("offered_qos_profiles", "")
    if not text:
        return []
    try:
        return list(parse_qos(text))
    except Exception:  # noqa: BLE001 - unreadable QoS is not worth losing the data
        return []
