"""The project's .rrd reader on recordings whose writer was killed (issue 15: a SIGKILLed
bridge left an .rrd that ``read_rrd`` refused with ``Legacy RRD without footer``)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
import rerun as rr

from pe_ros.viz.rrd_reader import read_column, read_rrd

ROWS = 6

WRITER = """
import os, sys, time, rerun as rr
rec = rr.RecordingStream("pe_ros_test", recording_id="killed")
rec.save(sys.argv[1])
for k in range({rows}):
    rec.set_time("sim_time", duration=k * 0.1)
    rec.log("/a", rr.Points2D([[k, 0]]))
    rec.flush()
print("ready", flush=True)
time.sleep(60)
"""


def _write(path: Path) -> list[int]:
    """A closed .rrd of ROWS rows of ``/a``, each flushed as its own message; returns the file
    size after each flush (where each row's message ends, measured, not parsed)."""
    rec = rr.RecordingStream("pe_ros_test", recording_id="cut")
    rec.save(str(path))
    ends = []
    for k in range(ROWS):
        rec.set_time("sim_time", duration=k * 0.1)
        rec.log("/a", rr.Points2D([[k, 0]]))
        rec.flush()
        ends.append(os.path.getsize(path))
    rec.disconnect()
    return ends


def test_a_sigkilled_writers_rrd_is_read_to_its_last_message(tmp_path) -> None:
    """Catches the reader refusing a footerless file: a writer killed with SIGKILL after
    flushing ROWS rows leaves them all readable."""
    rrd = tmp_path / "killed.rrd"
    proc = subprocess.Popen([sys.executable, "-c", WRITER.format(rows=ROWS), str(rrd)],
                            stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None and proc.stdout.readline().strip() == "ready"
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        proc.stdout.close()  # type: ignore[union-attr]
    contents = read_rrd(rrd)
    assert not contents.complete
    assert contents.rows["/a"] == ROWS
    assert "sim_time" in contents.timelines
    assert [p[0][0] for p in read_column(rrd, "/a", "Points2D:positions")] == list(range(ROWS))


@pytest.mark.parametrize("cut", ["footer", "mid_message"])
def test_a_cut_rrd_is_read_up_to_its_last_complete_message(tmp_path, cut) -> None:
    """Catches a cut file refused (``Failed to decode frame``) or read past the cut: the
    footer removed gives every row; a cut inside row 4's message gives rows 0-2."""
    full = tmp_path / "full.rrd"
    ends = _write(full)
    data = full.read_bytes()
    assert read_rrd(full).complete and read_rrd(full).rows["/a"] == ROWS
    size, want = (ends[-1], ROWS) if cut == "footer" else ((ends[2] + ends[3]) // 2, 3)
    part = tmp_path / "cut.rrd"
    part.write_bytes(data[:size])
    contents = read_rrd(part)
    assert not contents.complete
    assert contents.rows.get("/a", 0) == want
    assert [p[0][0] for p in read_column(part, "/a", "Points2D:positions")] == list(range(want))


def test_a_file_that_is_not_an_rrd_is_a_value_error(tmp_path) -> None:
    """Catches a RuntimeError traceback (or an empty summary) for a non-.rrd file."""
    bad = tmp_path / "bad.rrd"
    bad.write_bytes(b"not a recording at all")
    with pytest.raises(ValueError, match="bad.rrd: not a readable .rrd"):
        read_rrd(bad)
