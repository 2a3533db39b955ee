"""Reading an .rrd back (tests, `pe-ros` tooling): entities, archetypes, row counts, times."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class RrdContents:
    """What :func:`read_rrd` finds in an .rrd: entity paths, rows and archetypes per entity,
    timelines and number of blueprints."""

    entity_paths: tuple[str, ...]
    rows: dict[str, int]                    # entity -> number of logged rows (all chunks)
    archetypes: dict[str, tuple[str, ...]]  # entity -> archetype names
    timelines: tuple[str, ...]
    blueprints: int


def read_rrd(path: str | Path) -> RrdContents:
    """Summarise the .rrd file ``path`` (reads it all)."""
    from rerun.chunk import RrdReader

    reader = RrdReader(str(path))
    schema = reader.store().schema()
    entities = tuple(sorted(schema.entity_paths()))
    rows: dict[str, int] = {}
    for chunk in reader.stream():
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
        blueprints=len(reader.blueprints()),
    )


def read_column(path: str | Path, entity: str, column: str) -> list:  # type: ignore[type-arg]
    """Every logged value of ``column`` (e.g. ``"TextLog:text"``, ``"Points2D:labels"``)
    of ``entity``, in file order, one list entry per row."""
    from rerun.chunk import RrdReader

    out: list = []  # type: ignore[type-arg]
    for chunk in RrdReader(str(path)).stream():
        if chunk.entity_path == entity:
            batch = chunk.to_record_batch()
            if column in batch.schema.names:
                out.extend(batch.column(column).to_pylist())
    return out
