"""Regression pin, not an independent check: the offline solvers print what they printed
before the "one house" redesign (see ``solve_outputs.py`` for what it does and does not
prove). A difference means that a change of structure changed arithmetic; a deliberate
change of a result rewrites the golden file in the same commit."""

from __future__ import annotations

import json

import pytest

from .solve_outputs import CASES, CORE_CASES, GOLDEN, SCRIPT_ONLY, differences, run_case

NAMES = [n for n in (*CASES, *CORE_CASES) if n not in SCRIPT_ONLY]


@pytest.mark.parametrize("name", NAMES)
def test_output_is_unchanged(name: str) -> None:
    expected = json.loads((GOLDEN / f"{name}.json").read_text())
    diff = differences(expected, run_case(name))
    assert not diff, f"{name}: {len(diff)} differences, first: {diff[:5]}"


def test_comparison_can_fail() -> None:
    """The comparison notices a change in the 12th significant digit and a changed role."""
    base = {"t": 1.2345678901234, "roles": {"p1": "active"}}
    assert not differences(base, json.loads(json.dumps(base)))
    assert differences(base, {"t": 1.2345678901334, "roles": {"p1": "active"}})
    assert differences(base, {"t": 1.2345678901234, "roles": {"p1": "guard"}})
    assert differences({"n": 3}, {"n": 3.0})
