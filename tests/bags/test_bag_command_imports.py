"""A bag command's start-up does not pay for the offline solvers (issue 17)."""

from __future__ import annotations

import subprocess
import sys

_PROBE = """
import contextlib, io, sys
from pe_ros.cli import main
with contextlib.redirect_stdout(io.StringIO()) as out:
    try:
        main(["replay", "--help"])
    except SystemExit as exc:
        assert exc.code == 0, exc.code
assert "--to-rrd" in out.getvalue(), out.getvalue()
print(sorted(m for m in sys.modules if m.startswith("pe_ros.solvers.")))
"""


def test_replay_parser_imports_no_solver_module() -> None:
    """Catches the bag commands' parser being built with ``solve``'s again: that imports every
    solver module (and through them level sets, numba, scipy), which was 3.6 s of a 9 s
    ``pe-ros replay BAG --to-rrd`` under load. ``--help`` must still describe the command."""
    done = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True,
                          timeout=120, check=False)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"
