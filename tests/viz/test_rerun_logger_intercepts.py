"""Predicted intercept points in Rerun (issue 18): the live logger and the offline history
draw the same points, labels and target -> point segments, and only for active targets."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import rerun as rr

from pe_ros.core.sim.fleet import FleetSnapshot
from pe_ros.core.sim.scenario import EVADER, PURSUER
from pe_ros.viz.rerun_logger import RerunLogger
from pe_ros.viz.rrd_reader import read_column

IDS = ("p1", "p2", "e1", "e2")
ROLES = (PURSUER, PURSUER, EVADER, EVADER)


def _snap(k: int) -> FleetSnapshot:
    pos = np.array([[0.0, 0.0], [10.0, 0.0], [5.0, 5.0 - 0.1 * k], [8.0, 8.0]])
    z = np.zeros((4, 2))
    return FleetSnapshot(0.1 * k, k, IDS, ROLES, pos, z, z, np.ones(4), np.zeros(4, bool), 0.1)


def _decisions(k: int):  # type: ignore[no-untyped-def]
    active = {"e1": "p1"}                          # e2 is not pursued: no point for it
    predicted = {"e1": 0.1 * k + 4.0, "e2": float("nan")}
    points = {"e1": np.array([5.0, 1.0 - 0.1 * k, 0.0]), "e2": np.full(3, np.nan)}
    return active, predicted, points


def _record(path: Path, live: bool) -> None:
    rec = rr.RecordingStream("pe_ros_test", recording_id=path.stem)
    rec.save(str(path))
    logger = RerunLogger(rec)
    snaps = [_snap(k) for k in range(4)]
    if live:
        for k, s in enumerate(snaps):
            logger.log_fleet(s)
            logger.log_assignments(s.time, *_decisions(k))
    else:
        logger.log_fleet_history(np.array([s.time for s in snaps]), IDS, ROLES,
                                 np.array([s.positions for s in snaps]),
                                 np.array([s.captured for s in snaps]))
        rows = [_decisions(k) for k in range(4)]
        logger.log_assignment_history(
            np.array([s.time for s in snaps]), [r[0] for r in rows], [r[1] for r in rows],
            [dict(zip(IDS, s.positions)) for s in snaps], [r[2] for r in rows])
    rec.flush()
    rec.disconnect()


def test_live_and_offline_draw_the_same_predicted_points(tmp_path: Path) -> None:
    """Catches: points not drawn, drawn for targets nobody chases (NaN / unassigned e2),
    labels without the predicted time, the segment not starting at the target, and the
    offline columns partitioned differently from the live rows (bag -> rrd would show
    another point at some time)."""
    for live in (True, False):
        path = tmp_path / f"{live}.rrd"
        _record(path, live)
        pts = read_column(path, "/world/predicted_intercepts", "Points2D:positions")
        labels = read_column(path, "/world/predicted_intercepts", "Points2D:labels")
        leads = read_column(path, "/world/predicted_intercepts/lead", "LineStrips2D:strips")
        assert len(pts) == len(labels) == len(leads) == 4      # one row per decision
        for k in range(4):
            np.testing.assert_allclose(np.array(pts[k]), [[5.0, 1.0 - 0.1 * k]], rtol=1e-6)
            assert list(labels[k]) == [f"p1->e1 @ {0.1 * k + 4.0:.2f}s"]
            np.testing.assert_allclose(np.array(leads[k][0]),
                                       [[5.0, 5.0 - 0.1 * k], [5.0, 1.0 - 0.1 * k]], rtol=1e-6)


def _values(path: Path, entity: str, column: str) -> list:  # type: ignore[type-arg]
    """Every non-null value of ``column`` of ``entity`` (static rows included), flattened."""
    out = []
    for row in read_column(path, entity, column):
        out.extend(v for v in (row if isinstance(row, list) else [row]) if v is not None)
    return out


def test_vehicles_are_drawn_above_the_intercept_points(tmp_path: Path) -> None:
    """Catches: an evader hidden under its own predicted intercept (in the eq. 7 modes the
    intercept point is the target itself, drawn after it with Rerun's equal default draw
    order) and under the intercept's label. Seen in the served viewer's screenshot: the red
    evaders were down to 4-10 pixels under orange points and "p->e @ t" labels. The
    vehicles' 2D draw order must be above the intercepts' (default 30) and the intercept
    labels shown only on hover."""
    for live in (True, False):
        path = tmp_path / f"{live}.rrd"
        _record(path, live)
        for entity in ("/world/pursuers", "/world/evaders"):
            orders = _values(path, entity, "Points2D:draw_order")
            assert orders and min(orders) > 30.0, (entity, live, orders)
        shown = _values(path, "/world/predicted_intercepts", "Points2D:show_labels")
        assert shown and not any(shown), (live, shown)
        assert not _values(path, "/world/predicted_intercepts", "Points2D:draw_order")
