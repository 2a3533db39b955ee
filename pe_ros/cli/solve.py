"""``pe-ros solve <solver>``: one subcommand per offline solver of :mod:`pe_ros.solvers`
(no ROS). A solver module that fails to import becomes a subcommand that reports why, so
that it cannot take the rest of the command line down."""

from __future__ import annotations

import argparse
import importlib
import sys
import types
from pathlib import Path

from .skeleton import add_common_options


def add_commands(sub) -> None:  # type: ignore[no-untyped-def]
    """Add ``solve`` with one subcommand per solver of :data:`pe_ros.solvers.SOLVERS`, each also
    taking ``--json``, ``--plot FILE`` and the common options."""
    p = sub.add_parser("solve", help="offline solvers (no ROS)")
    solvers = p.add_subparsers(dest="solver", required=True)
    for name, module in available_solvers().items():
        sp = solvers.add_parser(name, help=(module.__doc__ or "").strip().splitlines()[0])
        module.add_arguments(sp)
        sp.add_argument("--json", action="store_true", help="print the result as JSON")
        sp.add_argument("--plot", type=Path, default=None, help="draw figures into FILE")
        add_common_options(sp)
        sp.set_defaults(handler=module.run)


def available_solvers() -> dict[str, types.ModuleType]:
    """Solver modules that import; a broken one is reported when it is used."""
    from ..solvers import SOLVERS

    found = {}
    for name, module in SOLVERS.items():
        try:
            found[name] = importlib.import_module(module)
        except ModuleNotFoundError as exc:
            if exc.name == module:          # not written yet: no subcommand
                continue
            found[name] = _broken_solver(name, exc)
        except Exception as exc:  # noqa: BLE001 - reported when the solver is used
            found[name] = _broken_solver(name, exc)
    return found


def _broken_solver(name: str, exc: Exception) -> types.ModuleType:
    mod = types.ModuleType(name, f"{name} solver (unavailable: {exc})")

    def add_arguments(p: argparse.ArgumentParser) -> None:
        p.add_argument("rest", nargs=argparse.REMAINDER)

    def run(args: argparse.Namespace) -> int:
        print(f"error: solver {name} is unavailable: {type(exc).__name__}: {exc}",
              file=sys.stderr)
        return 1

    mod.add_arguments, mod.run = add_arguments, run  # type: ignore[attr-defined]
    return mod
