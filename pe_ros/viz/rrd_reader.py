"""Reading an .rrd back (tests, `pe-ros` tooling): entities, archetypes, row counts, times.

A recording whose writer was killed (SIGKILL of the bridge) has no footer and may end in the
middle of a message; the Rerun SDK refuses it (``Legacy RRD without footer``, ``Failed to decode
frame``). It is then read up to its last complete message: the file is a 12-byte header
(``RRF2``, version, options) and messages of a 16-byte header (kind u64, payload length u64)
and payload, kind 0 ending the stream before the footer.
"""

from __future__ import annotations

import struct
import tempfile
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

_FILE_HEADER = 12
_MESSAGE_HEADER = 16


@dataclass(frozen=True)
class RrdContents:
    """What :func:`read_rrd` finds in an .rrd: entity paths, rows and archetypes per entity,
    timelines and number of blueprints."""

    entity_paths: tuple[str, ...]
    rows: dict[str, int]                    # entity -> number of logged rows (all chunks)
    archetypes: dict[str, tuple[str, ...]]  # entity -> archetype names
    timelines: tuple[str, ...]
    blueprints: int
    complete: bool = True     # False: no footer (writer killed), read to its last message


def read_rrd(path: str | Path) -> RrdContents:
    """Summarise the .rrd file ``path`` (reads it all; a footerless one up to its last complete
    message, ``complete`` False). Raises ValueError if nothing in it can be read."""
    with _opened(path) as (reader, complete):
        store = reader.store() if complete else reader.stream().collect()
        return _summary(reader, store, complete)


def _summary(reader: Any, store: Any, complete: bool) -> RrdContents:
    schema = store.schema()
    entities = tuple(sorted(schema.entity_paths()))
    rows: dict[str, int] = {}
    for chunk in store.stream():
        if chunk.entity_path in entities:
            rows[chunk.entity_path] = rows.get(chunk.entity_path, 0) + chunk.num_rows
    arche: dict[str, set[str]] = {e: set() for e in entities}
    for col in schema.component_columns():
        if col.entity_path in arche and col.archetype:
            arche[col.entity_path].add(str(col.archetype))
    return RrdContents(
        entity_paths=entities, rows=rows,
        archetypes={e: tuple(sorted(a)) for e, a in arche.items()},
        timelines=tuple(c.name for c in schema.index_columns()),
        blueprints=len(reader.blueprints()), complete=complete,
    )


def read_column(path: str | Path, entity: str, column: str) -> list:  # type: ignore[type-arg]
    """Every logged value of ``column`` (e.g. ``"TextLog:text"``, ``"Points2D:labels"``)
    of ``entity``, in file order, one list entry per row (a footerless file: up to its last
    complete message)."""
    out: list = []  # type: ignore[type-arg]
    with _opened(path) as (reader, _):
        for chunk in reader.stream():
            if chunk.entity_path == entity:
                batch = chunk.to_record_batch()
                if column in batch.schema.names:
                    out.extend(batch.column(column).to_pylist())
    return out


@contextmanager
def _opened(path: str | Path) -> Iterator[tuple[Any, bool]]:
    """(reader, complete): the SDK's reader of ``path`` if it reads it, else one of a
    temporary copy of its complete messages."""
    from rerun.chunk import RrdReader

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")   # the SDK warns of a footerless file
            reader = RrdReader(str(path))
        reader.store()                  # raises for a footerless or cut file
        reason = ""
    except (RuntimeError, Warning) as exc:
        reason = str(exc)
    if not reason:
        yield reader, True
        return
    prefix = complete_messages(Path(path).read_bytes())
    if prefix is None:
        raise ValueError(f"{path}: not a readable .rrd ({reason})") from None
    with tempfile.TemporaryDirectory() as tmp:
        copy = Path(tmp) / "complete.rrd"
        copy.write_bytes(prefix)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # "RRD file has no footer": known, handled
            salvaged = RrdReader(str(copy))
        yield salvaged, False


def complete_messages(data: bytes) -> bytes | None:
    """The file header and every complete message of the .rrd bytes ``data`` before the end of
    its stream or the cut (``None`` if it is not an .rrd or holds no complete message)."""
    if len(data) < _FILE_HEADER or data[:4] != b"RRF2":
        return None
    pos = _FILE_HEADER
    while pos + _MESSAGE_HEADER <= len(data):
        kind, length = struct.unpack_from("<QQ", data, pos)
        end = pos + _MESSAGE_HEADER + length
        if kind == 0 or end > len(data):
            break                           # end of stream (footer follows) or cut here
        pos = end
    return data[:pos] if pos > _FILE_HEADER else None


def entity_rows(path: str | Path, timeline: str = "sim_time"
                ) -> dict[tuple[str, str], list[tuple[Any, Any]]]:
    """Every row of every component column of ``path``, by (entity, column): ``(time on
    ``timeline`` or None for a static row, value)`` in file order; wall-clock timelines and
    row ids left out. For comparing two conversions of one bag value for value."""
    out: dict[tuple[str, str], list[tuple[Any, Any]]] = {}
    with _opened(path) as (reader, _):
        for chunk in reader.store().stream():
            batch = chunk.to_record_batch()
            names = batch.schema.names
            times = (batch.column(timeline).to_pylist() if timeline in names
                     else [None] * batch.num_rows)
            for name in names:
                if ":" not in name:                  # RowId, log_time, sim_time, ...
                    continue
                rows = out.setdefault((chunk.entity_path, name), [])
                rows.extend(zip(times, batch.column(name).to_pylist()))
    return out
