"""Reading rosbag2 MCAP bags: topics, QoS offers, raw or decoded messages.

The MCAP file is read with the ``mcap`` library through its summary (index), which is much
faster than parsing ``metadata.yaml``; QoS offers (YAML in each channel's metadata) are
parsed only when asked for. ``metadata.yaml`` must exist all the same: a bag without it was
not closed, and :mod:`pe_ros.bags.recover` repairs it. An ``.mcap`` without a readable summary
(cut: a full disk, a copy interrupted) is read front to back with the ``mcap`` stream reader up
to its last complete record (``truncated`` is then True).

Message definitions: every bag embeds the definition of each type it holds. Where that
differs from this build's (a bag recorded by an older pe_ros, say), messages are decoded
with the bag's own definition, so old bags still convert and inspect; they cannot be
replayed into the live system, whose subscribers expect this build's layout
(``select(..., replay=True)`` leaves such topics out or refuses them by name).
"""

from __future__ import annotations

import io
import struct
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING

from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, ChunkIndex, Message, Schema, Statistics
from mcap.stream_reader import StreamReader
from mcap.summary import Summary

from . import BagError
from .typestore import (
    bag_typestore,
    build_type_hash,
    deserialize,
    is_interface,
    known,
    same_as_build,
    typestore,
    typestore_with,
)

if TYPE_CHECKING:
    from rosbags.interfaces import Qos


@dataclass(frozen=True)
class TopicInfo:
    """One topic of a bag: ``name``, ``msgtype`` (``pkg/msg/Name``), message ``count``, the
    publishers' QoS offers (``qos``, parsed from ``qos_text`` on first use), ``decodable``
    (this build knows the type) and ``same_definition`` (the bag's embedded ``definition`` of
    the type is this build's), both found on first use: they need the typestore, which a
    conversion that reads a few topics need not build for every other one."""

    name: str
    msgtype: str
    count: int
    qos_text: str = field(default="", repr=False)
    definition: str = field(default="", repr=False)
    type_hash: str = ""               # the channel's topic_type_hash (RIHS01), "" if none

    @cached_property
    def qos(self) -> tuple[Qos, ...]:
        from rosbags.rosbag2.metadata import parse_qos

        return tuple(parse_qos(self.qos_text)) if self.qos_text else ()

    @cached_property
    def decodable(self) -> bool:
        return known(self.msgtype)

    @cached_property
    def same_definition(self) -> bool:
        # the type hash the bag's channel carries (rosbag2 and pe_ros write it) against this
        # build's, both REP 2011 over every field and nested type: no definition to parse
        ours = build_type_hash(self.msgtype) if self.type_hash else ""
        if ours:
            return self.type_hash == ours
        return same_as_build(self.msgtype, self.definition)


_READ_ERRORS = (McapError, EOFError, ValueError, OSError, struct.error)


def _cause(exc: BaseException) -> str:
    """An exception as text that names its cause even when its message is empty."""
    return f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__


class BagReader:
    """Context manager over a bag folder (metadata.yaml + one .mcap file); ``truncated``: the
    .mcap had no readable summary and is read up to its last complete record."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        if not self.path.exists():
            raise BagError(f"{self.path}: no such bag")
        if not self.path.is_dir():
            raise BagError(f"{self.path}: not a bag folder (give the folder that holds "
                           f"metadata.yaml and the .mcap file)")
        files = sorted(self.path.glob("*.mcap"))
        has_metadata = (self.path / "metadata.yaml").exists()
        if not files and not has_metadata:
            what = "is empty" if not any(self.path.iterdir()) else \
                "has no metadata.yaml and no .mcap file"
            raise BagError(f"{self.path}: not a bag (the folder {what})")
        if not files:
            raise BagError(f"{self.path}: no .mcap file (only MCAP bags are supported)")
        if not has_metadata:
            raise BagError(f"{self.path}: metadata.yaml is missing - the recorder was killed "
                           f"before closing the bag; recover it with "
                           f"'pe-ros bag recover {self.path}'")
        self.mcap_path = files[0]
        self._file = files[0].open("rb")
        self.truncated = False
        try:
            self._reader = make_reader(self._file)
            summary = _read_summary(self._file) or self._reader.get_summary()
            reason = "it has no summary"
        except _READ_ERRORS as exc:
            summary, reason = None, f"its summary is unreadable ({_cause(exc)})"
        if summary is None:
            summary = self._scan_records(reason)
            self.truncated = True
        self._summary = summary
        self._stores: dict[str, object] = {}

    def _scan_records(self, reason: str) -> Summary:
        """Schemas, channels, message counts and times of a summary-less .mcap, from one pass
        of the stream reader up to its last complete record."""
        summary = Summary()
        counts: dict[int, int] = {}
        start, end = None, 0
        self._file.seek(0)
        try:
            for record in StreamReader(self._file).records:
                if isinstance(record, Schema):
                    summary.schemas[record.id] = record
                elif isinstance(record, Channel):
                    summary.channels[record.id] = record
                elif isinstance(record, Message):
                    counts[record.channel_id] = counts.get(record.channel_id, 0) + 1
                    start = record.log_time if start is None else min(start, record.log_time)
                    end = max(end, record.log_time)
        except _READ_ERRORS as exc:
            if not summary.channels:
                self._file.close()
                raise BagError(f"{self.path}: cannot read {self.mcap_path.name}: {reason}, and "
                               f"no channel precedes the cut ({_cause(exc)})") from None
        summary.statistics = Statistics(
            attachment_count=0, channel_count=len(summary.channels),
            channel_message_counts=counts, chunk_count=0, message_count=sum(counts.values()),
            message_end_time=end, message_start_time=start or 0, metadata_count=0,
            schema_count=len(summary.schemas))
        return summary

    def __enter__(self) -> BagReader:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        self._file.close()

    @property
    def start_nanos(self) -> int:
        stats = self._summary.statistics
        return int(stats.message_start_time) if stats else 0

    @property
    def end_nanos(self) -> int:
        stats = self._summary.statistics
        return int(stats.message_end_time) if stats else 0

    @cached_property
    def _topics(self) -> dict[str, TopicInfo]:
        counts = self._summary.statistics.channel_message_counts \
            if self._summary.statistics else {}
        out: dict[str, TopicInfo] = {}
        for cid, ch in self._summary.channels.items():
            schema = self._summary.schemas[ch.schema_id]
            msgtype = schema.name
            text = bytes(schema.data).decode("utf-8", "replace") if schema.data else ""
            out[ch.topic] = TopicInfo(ch.topic, msgtype, int(counts.get(cid, 0)),
                                      ch.metadata.get("offered_qos_profiles", ""), text,
                                      ch.metadata.get("topic_type_hash", ""))
        return out

    @cached_property
    def _typestore(self):  # type: ignore[no-untyped-def]
        """This build's typestore, with the bag's own definitions where they differ."""
        differing = {}
        for ch in self._summary.channels.values():
            schema = self._summary.schemas[ch.schema_id]
            if not self._topics[ch.topic].same_definition and schema.data:
                differing[schema.name] = bytes(schema.data).decode("utf-8", "replace")
        if not differing:
            return typestore()
        try:
            return typestore_with(differing)
        except Exception as exc:  # noqa: BLE001 - rosbags raises several parser errors
            raise BagError(f"{self.path}: cannot use the bag's own definitions of "
                           f"{', '.join(sorted(differing))} ({exc})") from None

    def topics(self) -> dict[str, TopicInfo]:
        return dict(self._topics)

    def select(self, topics: Iterable[str] | None, *, replay: bool = False) -> list[str]:
        """Validate a topic filter; ``None`` = every topic this build can decode.

        ``replay``: the topics go back onto DDS with this build's types, so topics recorded
        with another definition are left out (``None``) or refused (named)."""
        info = self._topics
        if topics is None:
            return sorted(t for t, i in info.items() if i.decodable
                          and (i.same_definition or not replay))
        wanted = list(topics)
        unknown = [t for t in wanted if t not in info]
        if unknown:
            raise BagError(f"{self.path}: no topic {', '.join(unknown)} in the bag "
                           f"(topics: {', '.join(sorted(info))})")
        undecodable = [t for t in wanted if not info[t].decodable]
        if undecodable:
            raise BagError(f"{self.path}: this build does not know the type of "
                           + ", ".join(f"{t} ({info[t].msgtype})" for t in undecodable))
        if replay:
            other = [t for t in wanted if not info[t].same_definition]
            if other:
                raise BagError(f"{self.path}: recorded with another definition of "
                               + ", ".join(f"{t} ({info[t].msgtype})" for t in other)
                               + " than this build's: cannot replay it (convert or inspect "
                               "it instead)")
        return wanted

    def raw(self, topics: Iterable[str] | None = None, *, start_nanos: int | None = None
            ) -> Iterator[tuple[str, str, int, bytes]]:
        """(topic, msgtype, log time [ns], CDR bytes) in log-time order."""
        names = self.select(topics)
        if self.truncated:
            yield from self._stream_messages(set(names), start_nanos or 0)
            return
        try:
            if all(c.compression in ("", "zstd") for c in self._summary.chunk_indexes):
                yield from self._scan_chunks(set(names), start_nanos or 0)
                return
            for schema, channel, message in self._reader.iter_messages(
                    topics=names, start_time=start_nanos, log_time_order=True):
                yield channel.topic, schema.name, int(message.log_time), message.data
        except _READ_ERRORS as exc:
            raise BagError(f"{self.path}: bag is truncated or corrupt after the last "
                           f"readable message ({_cause(exc)})") from None

    def _stream_messages(self, names: set[str], start: int
                         ) -> Iterator[tuple[str, str, int, bytes]]:
        """A truncated .mcap's messages up to its last complete record, in log-time order
        (held in memory to sort them: only for this fault)."""
        summary = self._summary
        wanted = {cid: (ch.topic, summary.schemas[ch.schema_id].name)
                  for cid, ch in summary.channels.items() if ch.topic in names}
        found = []
        self._file.seek(0)
        try:
            for record in StreamReader(self._file).records:
                if isinstance(record, Message) and record.channel_id in wanted \
                        and record.log_time >= start:
                    found.append((record.log_time, record.channel_id, record.data))
        except _READ_ERRORS:
            pass                            # the cut: keep every message before it
        found.sort(key=lambda m: m[0])
        for log_time, cid, payload in found:
            topic, msgtype = wanted[cid]
            yield topic, msgtype, log_time, payload

    def _scan_chunks(self, names: set[str], start: int) -> Iterator[tuple[str, str, int, bytes]]:
        """Fast path: read each chunk with struct and keep only the wanted channels' messages
        (the mcap library builds an object for every record). A chunk without any is not
        read; the messages of one with message indexes (rosbags and rosbag2 write them) are
        found through them, without walking the other channels' records."""
        summary = self._summary
        wanted = {cid: (ch.topic, summary.schemas[ch.schema_id].name)
                  for cid, ch in summary.channels.items() if ch.topic in names}
        for index in sorted(summary.chunk_indexes, key=lambda c: c.message_start_time):
            if index.message_end_time < start:
                continue
            indexed = index.message_index_offsets
            if indexed and not wanted.keys() & indexed.keys():
                continue
            self._file.seek(index.chunk_start_offset + 9)     # opcode + record length
            # chunk: start u64, end u64, uncompressed size u64, crc u32, compression str,
            # records (u64 length + bytes)
            head = self._file.read(32)
            comp = self._file.read(struct.unpack_from("<I", head, 28)[0]).decode()
            clen = struct.unpack("<Q", self._file.read(8))[0]
            data = self._file.read(clen)
            if comp == "zstd":
                import zstandard

                data = zstandard.ZstdDecompressor().decompress(data)
            view = memoryview(data)
            found = self._indexed_messages(index, wanted, view, start) if indexed else None
            if found is None:
                found = _walk_records(view, wanted, start)
            found.sort(key=lambda m: m[0])
            for log_time, cid, payload in found:
                topic, msgtype = wanted[cid]
                yield topic, msgtype, log_time, payload

    def _indexed_messages(self, index, wanted: dict, view: memoryview, start: int  # type: ignore[no-untyped-def]
                          ) -> list[tuple[int, int, bytes]] | None:
        """The wanted channels' messages of one chunk through its message index records (log
        time, offset into the chunk's records), in record order; None if an index is not
        what the MCAP format says it is (the caller then walks the records)."""
        entries = []
        for cid in wanted.keys() & index.message_index_offsets.keys():
            self._file.seek(index.message_index_offsets[cid])
            head = self._file.read(15)       # opcode, length u64, channel u16, bytes u32
            if len(head) < 15:
                return None
            op, _, channel, nbytes = struct.unpack("<BQHI", head)
            if op != 0x07 or channel != cid or nbytes % 16:
                return None
            for log_time, offset in struct.iter_unpack("<QQ", self._file.read(nbytes)):
                if log_time >= start:
                    entries.append((offset, log_time, cid))
        entries.sort()
        found = []
        for offset, log_time, cid in entries:
            if offset + 31 > len(view) or view[offset] != 0x05:
                return None
            length = struct.unpack_from("<Q", view, offset + 1)[0]
            found.append((log_time, cid, bytes(view[offset + 31: offset + 9 + length])))
        return found

    def decoded(self, topics: Iterable[str] | None = None) -> Iterator[tuple[str, int, object]]:
        """(topic, log time [ns], message object) decoded with the rosbags typestore."""
        for topic, msgtype, stamp, data in self.raw(topics):
            yield topic, stamp, deserialize(self._store_for(msgtype), data, msgtype)

    def decode(self, msgtype: str, data: bytes) -> object:
        """One payload of :meth:`raw` decoded as :meth:`decoded` does."""
        return deserialize(self._store_for(msgtype), data, msgtype)

    def _store_for(self, msgtype: str):  # type: ignore[no-untyped-def]
        """This build's typestore for a type the bag defines as this build does (its fields
        and its dependencies'), else the one with the bag's own definitions: comparing only
        the types decoded spares a conversion the other topics' definitions."""
        store = self._stores.get(msgtype)
        if store is None:
            infos = [i for i in self._topics.values() if i.msgtype == msgtype]
            if not all(i.same_definition for i in infos):
                store = self._typestore
            elif is_interface(msgtype) and infos and infos[0].definition.strip():
                store = self._bag_store(msgtype, infos[0].definition)
            else:
                store = typestore()
            self._stores[msgtype] = store
        return store

    def _bag_store(self, msgtype: str, definition: str):  # type: ignore[no-untyped-def]
        """A store of the bag's own definitions of the pe_ros_interfaces types decoded (they
        are this build's: checked by the caller), their dependencies included: decoding a
        few topics then needs no ROS 2 typestore (see ``typestore.interface_fielddefs``)."""
        try:
            return bag_typestore(msgtype, definition)
        except Exception:  # noqa: BLE001 - rosbags raises several parser and type errors
            return typestore()


def _walk_records(view: memoryview, wanted: dict, start: int) -> list[tuple[int, int, bytes]]:  # type: ignore[type-arg]
    """The wanted channels' messages of one chunk's records, walked one record at a time."""
    found = []
    pos, end = 0, len(view)
    while pos + 9 <= end:
        op, length = view[pos], struct.unpack_from("<Q", view, pos + 1)[0]
        body = pos + 9
        if op == 0x05:
            cid, _, log_time = struct.unpack_from("<HIQ", view, body)
            if cid in wanted and log_time >= start:
                found.append((log_time, cid, bytes(view[body + 22: body + length])))
        pos = body + length
    return found


_MAGIC = b"\x89MCAP0\r\n"
_FOOTER = struct.Struct("<BQQQI")      # opcode, length, summary start, offset start, crc
_SUMMARY_RECORDS = {0x03: Schema, 0x04: Channel, 0x0B: Statistics}


def _read_summary(f) -> Summary | None:  # type: ignore[no-untyped-def]
    """The summary section of an .mcap: its chunk indexes parsed with struct, schemas,
    channels and statistics with the mcap library's record classes. A bag recorded slowly
    has thousands of chunks (the recorder closes one every ``flush_period`` of wall time),
    and the mcap library's reader built each index field by field: seconds of a long bag's
    conversion. None when the file has no footer pointing at a summary (the caller then
    asks the mcap library, which also reports what is wrong)."""
    f.seek(0, io.SEEK_END)
    size = f.tell()
    if size < len(_MAGIC) * 2 + _FOOTER.size:
        return None
    f.seek(size - len(_MAGIC) - _FOOTER.size)
    tail = f.read(_FOOTER.size + len(_MAGIC))
    op, length, start, _, _ = _FOOTER.unpack_from(tail)
    if op != 0x02 or length != 20 or tail[_FOOTER.size:] != _MAGIC or not 0 < start < size:
        return None
    f.seek(start)
    data = f.read(size - len(_MAGIC) - _FOOTER.size - start)
    summary, view, pos = Summary(), memoryview(data), 0
    while pos + 9 <= len(data):
        op, length = data[pos], struct.unpack_from("<Q", data, pos + 1)[0]
        body = view[pos + 9: pos + 9 + length]
        if len(body) < length:
            return None
        if op == 0x08:
            summary.chunk_indexes.append(_chunk_index(body))
        elif op in _SUMMARY_RECORDS:
            record = _SUMMARY_RECORDS[op].read(ReadDataStream(io.BytesIO(body)))  # type: ignore[attr-defined]
            if op == 0x0B:
                summary.statistics = record
            else:
                (summary.schemas if op == 0x03 else summary.channels)[record.id] = record
        pos += 9 + length
    return summary


def _chunk_index(body: memoryview) -> ChunkIndex:
    """One ChunkIndex record's body (the MCAP format's field order)."""
    start, end, offset, length, n = struct.unpack_from("<QQQQI", body, 0)
    offsets = dict(struct.iter_unpack("<HQ", body[36:36 + n]))
    pos = 36 + n
    index_length, name_length = struct.unpack_from("<QI", body, pos)
    pos += 12
    compression = bytes(body[pos:pos + name_length]).decode()
    compressed, uncompressed = struct.unpack_from("<QQ", body, pos + name_length)
    return ChunkIndex(message_start_time=start, message_end_time=end, chunk_start_offset=offset,
                      chunk_length=length, message_index_offsets=offsets,
                      message_index_length=index_length, compression=compression,
                      compressed_size=compressed, uncompressed_size=uncompressed)
