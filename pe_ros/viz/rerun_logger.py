"""Logging pe_ros state to Rerun with simulation time as the timeline.

Entity layout (2D scenarios use the 2D archetypes, 3D ones the 3D archetypes):

* ``/world/flow``                      flow arrows on the published grid
* ``/world/pursuers``, ``/world/evaders``  vehicles, labelled by id
* ``/world/trails``                    path of every vehicle: each row holds only the new
                                       segment of each vehicle that moved since the last row
                                       (the blueprint shows this entity's whole history up to
                                       the time cursor), so the .rrd grows linearly with the run
* ``/world/assignments``               active pursuer -> target lines
* ``/world/captures``                  capture points
* ``/events``                          text log of assignment changes, chapter 4 guard /
                                       redundant roles (also on the pursuers' labels) and
                                       captures
* ``/metrics/distance/<target>``       distance target - active pursuer [m]
* ``/metrics/predicted_capture_time/<target>``  planner's predicted capture time [s]
* ``/world/predicted_intercepts``      the planner's predicted capture point of each actively
                                       pursued target (labelled pursuer->target @ time; the
                                       label shows on hover, not over the vehicles), and
                                       ``/world/predicted_intercepts/lead`` the segment from the
                                       target to it (mode ``predictive``: where the target
                                       is predicted to be met; eq. 7 modes: the target itself)
* ``/world/fronts/<id>``               chapter 4 reachable front of each player at a few
                                       predicted times up to capture, nested rings (older
                                       lighter and thinner), logged at the solve time
* ``/world/usable_set``                boundary of the evader's usable reachable set
                                       (Definition 4.3) at the same times, green
* ``/world/predicted_paths/<id>``      chapter 4 backtracked optimal paths
* ``/world/capture_point``             X_f of the last solve
* ``/world/augmented/<id>``            chapter 6 (stochastic flow): augmented reachable set
                                       (Def. 6.3, R + E) of each player at the fronts' times,
                                       nested like the fronts (pursuers cyan, evader orange)
* ``/world/ellipses/<id>``             chapter 6: each vehicle's confidence ellipse
                                       (chi-squared, at the plan's confidence) around its mean
                                       position at the expected capture time T (magenta)
* ``/metrics/capture_probability/<evader>``  chapter 6: beta^2 of the last plan (Prop. 6.1)
* ``/world/monte_carlo/<id>``          positions at T of sampled games (offline,
                                       :mod:`pe_ros.viz.stochastic_result`)
* ``/world/teams/<evader>/fronts/<id>``, ``.../usable_set``, ``.../predicted_paths/<id>``,
  ``.../capture_point``                3D plans (chapter 5): each team's fronts and usable
                                       set as meshes (``Mesh3D``) in the team's colour
* ``/world/zvd``                       Zermelo-Voronoi cells (closed polygons, by pursuer)
* ``/world/encounters``                chapter 3 zone of each assessed pair at the evader
                                       (green: capture zone, red: escape zone)
* ``/metrics/linear_game_capture_time/<evader>``  chapter 3 predicted time to capture [s]

Timeline ``sim_time`` (seconds of simulation time).
"""

from __future__ import annotations

from collections import defaultdict

import numpy as np
import pyarrow as pa
import rerun as rr
import rerun.blueprint as rrb
from numpy.typing import NDArray

from ..core.capture_game.front_snapshots import FrontSnapshot
from ..core.sim.fleet import Capture, FleetSnapshot
from ..core.sim.scenario import EVADER, PURSUER

TIMELINE = "sim_time"
#: id -> (center (2,) [m], covariance (2, 2) [m^2]) of a confidence ellipse (chapter 6)
Ellipses = dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]]
PURSUER_COLOR = (40, 120, 255)
EVADER_COLOR = (240, 60, 40)
CAPTURED_COLOR = (150, 150, 150)
USABLE_COLOR = (0, 160, 60)
AUGMENTED_PURSUER_COLOR = (0, 180, 220)
AUGMENTED_EVADER_COLOR = (255, 150, 0)
ELLIPSE_COLOR = (200, 0, 200)
INTERCEPT_COLOR = (255, 215, 0)
# 2D draw order of the vehicles: above Rerun's defaults (points 30, lines 20), so the predicted
# intercept points, assignment lines and trails drawn near an evader do not hide it
VEHICLE_DRAW_ORDER = 40.0


#: team colours (chapter 5): a team's fronts and paths take its evader's colour, by the
#: evader's order of appearance
TEAM_COLORS = ((230, 50, 40), (220, 170, 0), (150, 60, 200), (0, 150, 150), (240, 120, 0),
               (120, 80, 40))


def default_blueprint(dimension: int = 2) -> rrb.Blueprint:
    """The viewer layout of a run: the ``/world`` view (2D, or 3D for ``dimension`` 3) beside
    the ``/metrics`` time series and the ``/events`` log, time panel on ``sim_time``."""
    # trails are logged as new segments only: the view shows their whole past
    history = {"/world/trails": rrb.VisibleTimeRanges([rrb.VisibleTimeRange(
        TIMELINE, start=rrb.TimeRangeBoundary.infinite(),
        end=rrb.TimeRangeBoundary.cursor_relative())])}
    world = rrb.Spatial2DView(origin="/world", name="World", overrides=history) \
        if dimension == 2 else rrb.Spatial3DView(origin="/world", name="World",
                                                 overrides=history)
    return rrb.Blueprint(
        rrb.Horizontal(
            world,
            rrb.Vertical(
                rrb.TimeSeriesView(origin="/metrics", name="Distances and predictions"),
                rrb.TextLogView(origin="/events", name="Events"),
            ),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(timeline=TIMELINE),
        collapse_panels=True,
    )


def strips_arrow(strips: list[NDArray[np.float64]], d: int) -> pa.Array:
    """Line strips ``(k_i, d)`` as the Arrow array of ``LineStrip2D``/``3D`` components, built
    in one go: Rerun's own conversion of a list of strips takes each strip through Python
    (most of the trails of a long bag). Same float32 values, same offsets."""
    batch = rr.components.LineStrip2DBatch if d == 2 else rr.components.LineStrip3DBatch
    kind = batch._ARROW_DATATYPE
    lengths = np.fromiter((len(a) for a in strips), dtype=np.int32, count=len(strips))
    offsets = np.zeros(len(strips) + 1, dtype=np.int32)
    np.cumsum(lengths, out=offsets[1:])
    flat = (np.concatenate([np.asarray(a, dtype=np.float32).reshape(-1) for a in strips])
            if strips else np.zeros(0, dtype=np.float32))
    points = pa.FixedSizeListArray.from_arrays(pa.array(flat, type=pa.float32()),
                                               type=kind.value_type)
    return pa.ListArray.from_arrays(pa.array(offsets), points, type=kind)


class RerunLogger:
    """Turns pe_ros core objects into Rerun entities on a recording stream."""

    def __init__(self, rec: rr.RecordingStream, *, trail_every: int = 1) -> None:
        self.rec = rec
        #: id -> the points of its trail not logged yet, after its last logged point (only
        #: the new segment is logged, so this holds at most ``trail_every`` + 1 points)
        self.pending: dict[str, list[NDArray[np.float64]]] = defaultdict(list)
        self.trail_points: dict[str, int] = defaultdict(int)   # id -> points of its trail
        self.trail_every = max(1, trail_every)
        self.positions: dict[str, NDArray[np.float64]] = {}
        self.capture_points: list[tuple[float, ...]] = []
        self.capture_labels: list[str] = []
        self.zones: dict[tuple[str, str], bool] = {}
        self.plan_entities: set[str] = set()
        self.standby: dict[str, str] = {}      # pursuer -> guard | redundant (chapter 4)
        self.team_of: dict[str, str] = {}      # pursuer -> its evader (chapter 5 teams)
        self.team_colors: dict[str, tuple[int, int, int]] = {}   # evader -> colour
        self.dim = 2
        self.sent_3d_layout = False

    def _time(self, t: float) -> None:
        self.rec.set_time(TIMELINE, duration=float(t))

    def _points(self, path: str, pts: NDArray[np.float64], **kw) -> None:  # type: ignore[no-untyped-def]
        arch = rr.Points2D if self.dim == 2 else rr.Points3D
        self.rec.log(path, arch(pts, **kw))

    def _strips(self, path: str, strips: list[NDArray[np.float64]], **kw) -> None:  # type: ignore[no-untyped-def]
        arch = rr.LineStrips2D if self.dim == 2 else rr.LineStrips3D
        self.rec.log(path, arch(strips, **kw))

    def _on_top(self) -> dict[str, float]:
        """The vehicles' 2D draw order (3D points have none)."""
        return {"draw_order": VEHICLE_DRAW_ORDER} if self.dim == 2 else {}

    def _vehicle_style(self, ids, roles, captured):  # type: ignore[no-untyped-def]
        colors = np.array([CAPTURED_COLOR if c else
                           (PURSUER_COLOR if r == PURSUER else EVADER_COLOR)
                           for r, c in zip(roles, captured)], dtype=np.uint8)
        return colors

    def set_dimension(self, d: int) -> None:
        """Take the run's dimension; the first 3D one sends the 3D default layout."""
        self.dim = d
        if d == 3 and not self.sent_3d_layout:    # the default layout is 2D until we know
            self.rec.send_blueprint(default_blueprint(3))
            self.sent_3d_layout = True

    def team_color(self, evader_id: str) -> tuple[int, int, int]:
        """The colour of ``evader_id``'s team (fixed at its first use)."""
        if evader_id not in self.team_colors:
            self.team_colors[evader_id] = TEAM_COLORS[len(self.team_colors) % len(TEAM_COLORS)]
        return self.team_colors[evader_id]

    def log_teams(self, team_of: dict[str, str]) -> None:
        """``team_of``: pursuer -> evader of every assigned pursuer (any role)."""
        self.team_of.update(team_of)

    def log_fleet(self, snap: FleetSnapshot) -> None:
        self._time(snap.time)
        self.set_dimension(snap.positions.shape[1])
        radius = 0.15 if self.dim == 2 else 1.0
        colors = self._vehicle_style(snap.ids, snap.roles, snap.captured)
        for role, path in ((PURSUER, "/world/pursuers"), (EVADER, "/world/evaders")):
            idx = snap.index(role)
            if len(idx):
                labels = [f"{snap.ids[i]} ({self.standby[snap.ids[i]]})"
                          if snap.ids[i] in self.standby else snap.ids[i] for i in idx]
                self._points(path, snap.positions[idx], labels=labels,
                             colors=colors[idx], radii=radius, **self._on_top())
        for i, vid in enumerate(snap.ids):
            self.positions[vid] = snap.positions[i]
            pend = self.pending[vid]
            if not pend or np.any(pend[-1] != snap.positions[i]):
                pend.append(snap.positions[i].copy())
                self.trail_points[vid] += 1
        if snap.step % self.trail_every == 0 or snap.captured.any():
            self._log_new_segments(snap.ids, snap.roles)

    def _log_new_segments(self, ids, roles) -> None:  # type: ignore[no-untyped-def]
        """Log each vehicle's trail since its last logged point (nothing for one that has not
        moved), keeping that point as the start of its next segment."""
        strips, colors = [], []
        for vid, role in zip(ids, roles):
            pend = self.pending[vid]
            if len(pend) >= 2:
                strips.append(np.array(pend))
                colors.append(PURSUER_COLOR if role == PURSUER else EVADER_COLOR)
                del pend[:-1]
        if strips:
            self._strips("/world/trails", strips, colors=np.array(colors, dtype=np.uint8),
                         radii=0.03 if self.dim == 2 else 0.3)

    def log_fleet_history(self, times: NDArray[np.float64], ids: tuple[str, ...],
                          roles: tuple[str, ...], positions: NDArray[np.float64],
                          captured: NDArray[np.bool_]) -> None:
        """The whole run at once (offline conversion): same entities as :meth:`log_fleet`,
        sent as columns. positions (n, V, d), captured (n, V), one row per fleet state."""
        n, V, d = positions.shape
        self.set_dimension(d)
        P2, L2 = (rr.Points2D, rr.LineStrips2D) if d == 2 else (rr.Points3D, rr.LineStrips3D)
        idx_t = [rr.TimeColumn(TIMELINE, duration=np.asarray(times, dtype=float))]
        radius = 0.15 if d == 2 else 1.0
        for role, path in ((PURSUER, "/world/pursuers"), (EVADER, "/world/evaders")):
            idx = np.array([i for i, r in enumerate(roles) if r == role], dtype=np.intp)
            if not len(idx):
                continue
            # one style per run of equal captured rows (they change at captures only)
            cap = captured[:, idx]
            starts = np.flatnonzero(np.r_[True, (cap[1:] != cap[:-1]).any(axis=1)])
            cols = np.repeat(np.array([self._vehicle_style(
                [ids[i] for i in idx], [role] * len(idx), cap[k]) for k in starts]),
                np.diff(np.r_[starts, n]), axis=0)
            self.rec.log(path, P2.from_fields(labels=[ids[i] for i in idx], radii=radius,
                                              **self._on_top()), static=True)
            self.rec.send_columns(path, indexes=idx_t, columns=P2.columns(
                positions=positions[:, idx].reshape(-1, d),
                colors=cols.reshape(-1, 3)).partition([len(idx)] * n))
        # each row: every vehicle's segment since the previous row (linear in n)
        rows = np.arange(0, n, self.trail_every)
        strips, lengths = [], []
        for j, k in enumerate(rows):
            prev = rows[j - 1] if j else 0
            strips.extend(positions[prev: k + 1, v] for v in range(V))
            lengths.append(V)
        colors = np.array([PURSUER_COLOR if r == PURSUER else EVADER_COLOR for r in roles],
                          dtype=np.uint8)
        self.rec.log("/world/trails", L2.from_fields(colors=colors,
                                                     radii=0.03 if d == 2 else 0.3),
                     static=True)
        self.rec.send_columns(
            "/world/trails",
            indexes=[rr.TimeColumn(TIMELINE, duration=np.asarray(times, dtype=float)[rows])],
            columns=L2.columns(strips=strips_arrow(strips, d)).partition(lengths))
        for v, vid in enumerate(ids):
            self.positions[vid] = positions[-1, v]
            self.pending[vid] = [positions[-1, v].copy()]
            self.trail_points[vid] = n

    def log_flow(self, t: float, points: NDArray[np.float64], vectors: NDArray[np.float64],
                 *, scale: float = 1.0, max_arrows: int = 1500) -> None:
        self._time(t)
        step = max(1, int(np.ceil(len(points) / max_arrows)))
        p, v = points[::step], vectors[::step] * scale
        if points.shape[1] == 2:
            self.rec.log("/world/flow", rr.Arrows2D(origins=p, vectors=v, colors=[(90, 90, 90)],
                                                    radii=0.02))
        else:
            self.rec.log("/world/flow", rr.Arrows3D(origins=p, vectors=v, colors=[(90, 90, 90)]))

    def log_flow_history(self, times: NDArray[np.float64], points: list[NDArray[np.float64]],
                         vectors: list[NDArray[np.float64]], *, scale: float = 1.0,
                         max_arrows: int = 1500) -> None:
        """Flow grids at ``times`` at once (offline conversion): the arrows :meth:`log_flow`
        logs for each, sent as columns; colours and radii as one static row."""
        if not len(times):
            return
        steps = [max(1, int(np.ceil(len(p) / max_arrows))) for p in points]
        origins = [p[::k] for p, k in zip(points, steps)]
        vecs = [v[::k] * scale for v, k in zip(vectors, steps)]
        arrows = rr.Arrows2D if points[0].shape[1] == 2 else rr.Arrows3D
        style = {"radii": 0.02} if arrows is rr.Arrows2D else {}
        self.rec.log("/world/flow", arrows.from_fields(colors=[(90, 90, 90)], **style),
                     static=True)
        self.rec.send_columns(
            "/world/flow", indexes=[rr.TimeColumn(TIMELINE, duration=np.asarray(times, float))],
            columns=arrows.columns(origins=np.concatenate(origins),
                                   vectors=np.concatenate(vecs)).partition(
                                       [len(o) for o in origins]))

    def log_assignments(self, t: float, active: dict[str, str],
                        predicted: dict[str, float],
                        points: dict[str, NDArray[np.float64]] | None = None) -> None:
        """``active``: target -> pursuer; ``predicted``: target -> predicted capture time;
        ``points``: target -> predicted capture point [m] (NaN when unknown), drawn at
        ``/world/predicted_intercepts`` when given."""
        self._time(t)
        if points is not None:
            pts, labels, leads = self._intercepts(active, predicted, points, self.positions)
            self._points("/world/predicted_intercepts", np.reshape(pts, (-1, self.dim)),
                         labels=labels, colors=[INTERCEPT_COLOR], show_labels=False,
                         radii=0.08 if self.dim == 2 else 0.6)
            self._strips("/world/predicted_intercepts/lead", leads, colors=[INTERCEPT_COLOR],
                         radii=0.015 if self.dim == 2 else 0.15)
        lines = [np.array([self.positions[p], self.positions[tgt]])
                 for tgt, p in sorted(active.items())
                 if p in self.positions and tgt in self.positions]
        self._strips("/world/assignments", lines, colors=[(255, 200, 0)],
                     radii=0.04 if self.dim == 2 else 0.4,
                     labels=[f"{p}->{tgt}" for tgt, p in sorted(active.items())
                             if p in self.positions and tgt in self.positions])
        for tgt, p in active.items():
            if p in self.positions and tgt in self.positions:
                dist = float(np.linalg.norm(self.positions[p] - self.positions[tgt]))
                self.rec.log(f"/metrics/distance/{tgt}", rr.Scalars([dist]))
        for tgt, tc in predicted.items():
            if np.isfinite(tc):
                self.rec.log(f"/metrics/predicted_capture_time/{tgt}", rr.Scalars([tc]))

    def _intercepts(self, active: dict[str, str], predicted: dict[str, float],
                    points: dict[str, NDArray[np.float64]],
                    pos: dict[str, NDArray[np.float64]]):  # type: ignore[no-untyped-def]
        """Points, labels and target -> point segments of the finite predicted points of
        the actively pursued targets."""
        pts, labels, leads = [], [], []
        for tgt, p in sorted(active.items()):
            x = np.asarray(points.get(tgt, ()), dtype=float)[:self.dim]
            if x.shape != (self.dim,) or not np.all(np.isfinite(x)):
                continue
            pts.append(x)
            tc = predicted.get(tgt, float("nan"))
            labels.append(f"{p}->{tgt} @ {tc:.2f}s" if np.isfinite(tc) else f"{p}->{tgt}")
            if tgt in pos:
                leads.append(np.array([pos[tgt][:self.dim], x]))
        return pts, labels, leads

    def log_assignment_history(self, times: NDArray[np.float64],
                               actives: list[dict[str, str]],
                               predicted: list[dict[str, float]],
                               positions_at: list[dict[str, NDArray[np.float64]]],
                               points: list[dict[str, NDArray[np.float64]]] | None = None,
                               ) -> None:
        """All assignment messages at once (offline conversion), as columns; the same
        entities as :meth:`log_assignments`. ``positions_at[k]``: vehicle positions then;
        ``points[k]``: target -> predicted capture point (drawn when given)."""
        L2 = rr.LineStrips2D if self.dim == 2 else rr.LineStrips3D
        if points is not None:
            self._intercept_history(times, actives, predicted, positions_at, points)
        strips, lengths = [], []
        dist: dict[str, list[tuple[float, float]]] = defaultdict(list)
        pred: dict[str, list[tuple[float, float]]] = defaultdict(list)
        for t, active, pr, pos in zip(times, actives, predicted, positions_at):
            k = 0
            for tgt, p in sorted(active.items()):
                if p in pos and tgt in pos:
                    strips.append(np.array([pos[p], pos[tgt]]))
                    dist[tgt].append((t, float(np.linalg.norm(pos[p] - pos[tgt]))))
                    k += 1
            lengths.append(k)
            for tgt, tc in pr.items():
                if np.isfinite(tc):
                    pred[tgt].append((t, tc))
        self.rec.log("/world/assignments", L2.from_fields(
            colors=[(255, 200, 0)], radii=0.04 if self.dim == 2 else 0.4), static=True)
        self.rec.send_columns(
            "/world/assignments",
            indexes=[rr.TimeColumn(TIMELINE, duration=np.asarray(times, dtype=float))],
            columns=L2.columns(strips=strips_arrow(strips, self.dim)).partition(lengths))
        for prefix, series in (("/metrics/distance", dist),
                               ("/metrics/predicted_capture_time", pred)):
            for tgt, rows in series.items():
                arr = np.array(rows)
                self.rec.send_columns(f"{prefix}/{tgt}",
                                      indexes=[rr.TimeColumn(TIMELINE, duration=arr[:, 0])],
                                      columns=rr.Scalars.columns(scalars=arr[:, 1]))

    def _intercept_history(self, times, actives, predicted, positions_at, points  # type: ignore[no-untyped-def]
                           ) -> None:
        P2, L2 = ((rr.Points2D, rr.LineStrips2D) if self.dim == 2
                  else (rr.Points3D, rr.LineStrips3D))
        pts, labels, n_pts, leads, n_leads = [], [], [], [], []
        for active, pr, pos, at in zip(actives, predicted, positions_at, points):
            p, lab, lead = self._intercepts(active, pr, at, pos)
            pts += p
            labels += lab
            leads += lead
            n_pts.append(len(p))
            n_leads.append(len(lead))
        index = [rr.TimeColumn(TIMELINE, duration=np.asarray(times, dtype=float))]
        self.rec.log("/world/predicted_intercepts", P2.from_fields(
            colors=[INTERCEPT_COLOR], show_labels=False, radii=0.08 if self.dim == 2 else 0.6),
            static=True)
        self.rec.send_columns(
            "/world/predicted_intercepts", indexes=index,
            columns=P2.columns(positions=np.reshape(pts, (-1, self.dim)),
                               labels=labels).partition(n_pts))
        self.rec.log("/world/predicted_intercepts/lead", L2.from_fields(
            colors=[INTERCEPT_COLOR], radii=0.015 if self.dim == 2 else 0.15), static=True)
        self.rec.send_columns(
            "/world/predicted_intercepts/lead", indexes=index,
            columns=L2.columns(strips=strips_arrow(leads, self.dim)).partition(n_leads))

    def log_assignment_change(self, t: float, target: str, pursuer: str) -> None:
        self._time(t)
        self.rec.log("/events", rr.TextLog(f"t={t:.2f}s: {pursuer} now chases {target}",
                                           level=rr.TextLogLevel.INFO))

    def log_standby_roles(self, t: float, roles: dict[str, str]) -> None:
        """Chapter 4 guards and redundant pursuers (section 4.4.2): an event when a
        pursuer's standby role changes; live, the pursuer's label shows it."""
        self._time(t)
        for pid in sorted(set(roles) | set(self.standby)):
            new, old = roles.get(pid), self.standby.get(pid)
            if new != old:
                self.rec.log("/events", rr.TextLog(
                    f"t={t:.2f}s: {pid} is {new or 'no longer ' + str(old)} (ch. 4)",
                    level=rr.TextLogLevel.INFO))
        self.standby = dict(roles)

    def log_encounters(self, t: float,
                       encounters: list[tuple[str, str, bool, float]]) -> None:
        """(pursuer, evader, in capture zone, time to capture) of each assessed pair."""
        self._time(t)
        pts, colors, labels = [], [], []
        for pursuer, evader, capture, t_cap in encounters:
            if evader not in self.positions:
                continue
            pts.append(self.positions[evader])
            colors.append((0, 170, 0) if capture else (220, 0, 0))
            labels.append(f"{pursuer}->{evader}: " + (f"capture in {t_cap:.2f}s" if capture
                                                      else "escape zone"))
            if capture and np.isfinite(t_cap):
                self.rec.log(f"/metrics/linear_game_capture_time/{evader}", rr.Scalars([t_cap]))
            if self.zones.get((pursuer, evader)) != capture:
                self.zones[(pursuer, evader)] = capture
                self.rec.log("/events", rr.TextLog(
                    f"t={t:.2f}s: {pursuer}->{evader} in the "
                    f"{'capture' if capture else 'escape'} zone (ch. 3)",
                    level=rr.TextLogLevel.INFO))
        if pts:
            self._points("/world/encounters", np.array(pts), colors=colors, labels=labels,
                         radii=0.3 if self.dim == 2 else 2.0)

    def log_zvd(self, t: float, pursuer_ids: list[str],
                cells: list[NDArray[np.float64]], target_cells: dict[str, str]) -> None:
        """ZVD cells at time t; a cell that holds a target is drawn brighter."""
        self._time(t)
        holders = set(target_cells.values())
        strips = [np.vstack([c, c[:1]]) for c in cells if len(c)]
        ids = [pid for pid, c in zip(pursuer_ids, cells) if len(c)]
        colors = np.array([(230, 30, 30) if pid in holders else (240, 150, 150)
                           for pid in ids], dtype=np.uint8).reshape(-1, 3)
        self.rec.log("/world/zvd", rr.LineStrips2D(strips, colors=colors, labels=ids,
                                                   radii=0.02))

    def log_reachability_plan(self, t: float, snapshots: tuple[FrontSnapshot, ...],
                              paths: dict[str, NDArray[np.float64]],
                              capture_point: NDArray[np.float64] | None,
                              evader_id: str = "", *,
                              augmented: tuple[FrontSnapshot, ...] = (),
                              ellipses: Ellipses | None = None,
                              confidence: float = float("nan"),
                              probability: float = float("nan")) -> None:
        """A chapter 4 plan at its solve time ``t``: every player's fronts at all snapshot
        times as nested rings (older ones lighter and thinner, as in Figs. 21-31), the
        usable-set boundaries, the predicted paths and X_f. Entities of the previous plan
        that this one lacks (another evader, a path that is no longer unique) are cleared.

        Chapter 6 (2D): ``augmented`` snapshots (the augmented sets' boundaries),
        ``ellipses`` (id -> (center, Sigma)) drawn at ``confidence``, and ``probability``
        (beta^2, a metric); a deterministic plan has none, and clears the last ones."""
        self._time(t)
        if self.dim == 3:
            self._log_plan_3d(snapshots, paths, capture_point, evader_id)
            return
        n = len(snapshots)
        # newest (the capture time) full colour and width, the oldest faded to 35 %
        fade = np.linspace(0.35, 1.0, n) if n > 1 else np.ones(n)
        per_player: dict[str, tuple[list, list]] = defaultdict(lambda: ([], []))
        usable: tuple[list, list] = ([], [])
        for f, snap in zip(fade, snapshots):
            for pid, segs in snap.fronts.items():
                per_player[pid][0].extend(segs)
                per_player[pid][1].extend([f] * len(segs))
            usable[0].extend(snap.usable)
            usable[1].extend([f] * len(snap.usable))
        logged = set()
        for pid, (strips, fs) in per_player.items():
            color = EVADER_COLOR if pid == evader_id else PURSUER_COLOR
            logged.add(self._faded_strips(f"/world/fronts/{pid}", strips, fs, color))
        logged.add(self._faded_strips("/world/usable_set", *usable, USABLE_COLOR))
        for pid, pts in paths.items():
            path = f"/world/predicted_paths/{pid}"
            self.rec.log(path, rr.LineStrips2D([pts], colors=[(120, 0, 160)], radii=0.03,
                                               labels=[pid]))
            logged.add(path)
        if capture_point is not None and np.all(np.isfinite(capture_point)):
            self.rec.log("/world/capture_point", rr.Points2D(
                [capture_point[:2]], colors=[(0, 0, 0)], radii=0.12, labels=["X_f"]))
            logged.add("/world/capture_point")
        logged |= self._log_stochastic(augmented, ellipses or {}, confidence, evader_id)
        if np.isfinite(probability):
            self.rec.log(f"/metrics/capture_probability/{evader_id}", rr.Scalars([probability]))
        for path in sorted(self.plan_entities - logged):
            self.rec.log(path, rr.Clear(recursive=False))
        self.plan_entities = logged

    def _log_stochastic(self, augmented: tuple[FrontSnapshot, ...], ellipses: Ellipses,
                        confidence: float, evader_id: str) -> set[str]:
        """Augmented sets (nested like the fronts) and confidence ellipses; the paths."""
        logged = set()
        n = len(augmented)
        fade = np.linspace(0.35, 1.0, n) if n > 1 else np.ones(n)
        per_player: dict[str, tuple[list, list]] = defaultdict(lambda: ([], []))
        for f, snap in zip(fade, augmented):
            for pid, segs in snap.fronts.items():
                per_player[pid][0].extend(segs)
                per_player[pid][1].extend([f] * len(segs))
        for pid, (strips, fs) in per_player.items():
            color = AUGMENTED_EVADER_COLOR if pid == evader_id else AUGMENTED_PURSUER_COLOR
            logged.add(self._faded_strips(f"/world/augmented/{pid}", strips, fs, color))
        if ellipses and np.isfinite(confidence):
            logged |= self.log_ellipses(ellipses, confidence)
        return logged

    def log_ellipses(self, ellipses: Ellipses, confidence: float) -> set[str]:
        """``/world/ellipses/<id>``: ``{Y : (Y - c)' Sigma^-1 (Y - c) <= alpha}`` for each
        id -> (c, Sigma), alpha the chi-squared quantile of ``confidence`` (2 dof), as
        closed strips; returns the entity paths."""
        from ..core.stochastic.moments import chi2_radius, ellipse_points

        alpha = chi2_radius(confidence, 2)
        out = set()
        for vid, (c, S) in ellipses.items():
            e = ellipse_points(S, alpha, 72, center=np.asarray(c, float)[:2])
            path = f"/world/ellipses/{vid}"
            self.rec.log(path, rr.LineStrips2D([np.vstack([e, e[:1]])], colors=[ELLIPSE_COLOR],
                                               radii=0.02, labels=[vid]))
            out.add(path)
        return out

    def _log_plan_3d(self, snapshots: tuple[FrontSnapshot, ...],
                     paths: dict[str, NDArray[np.float64]],
                     capture_point: NDArray[np.float64] | None, evader_id: str) -> None:
        """A 3D plan (chapter 5): fronts as meshes (triangles from
        :func:`pe_ros.viz.front_meshes.triangles_from_segments`) under the team's path
        ``/world/teams/<evader>/``: every player's front at the snapshot times (older ones
        lighter), the usable set, the predicted paths and X_f, in the team's colour (the
        evader's front white-blended). A team's entities that its new plan lacks are cleared."""
        from .front_meshes import triangles_from_segments

        team = f"/world/teams/{evader_id}"
        color = np.array(self.team_color(evader_id), float)
        n = len(snapshots)
        fade = np.linspace(0.35, 1.0, n) if n > 1 else np.ones(n)
        tris: dict[str, list] = defaultdict(list)  # type: ignore[type-arg]
        shade: dict[str, list] = defaultdict(list)  # type: ignore[type-arg]
        for f, snap in zip(fade, snapshots):
            for pid, segs in (*snap.fronts.items(), ("usable_set", snap.usable)):
                t = triangles_from_segments(segs)
                tris[pid].append(t.reshape(-1, 3))
                shade[pid].extend([f] * (3 * len(t)))
        logged = set()
        for pid, parts in tris.items():
            path = f"{team}/fronts/{pid}" if pid != "usable_set" else f"{team}/usable_set"
            verts = np.concatenate(parts) if parts else np.zeros((0, 3))
            if not len(verts):
                continue
            base = np.array(USABLE_COLOR, float) if pid == "usable_set" else (
                0.5 * color + 0.5 * 255.0 if pid == evader_id else color)
            f = np.asarray(shade[pid], float).reshape(-1, 1)
            rgb = np.round(255.0 - f * (255.0 - base)).astype(np.uint8)
            alpha = np.full((len(rgb), 1), 90 if pid != "usable_set" else 160, np.uint8)
            self.rec.log(path, rr.Mesh3D(vertex_positions=verts,
                                         vertex_colors=np.hstack([rgb, alpha])))
            logged.add(path)
        for pid, pts in paths.items():
            path = f"{team}/predicted_paths/{pid}"
            self.rec.log(path, rr.LineStrips3D([pts], colors=[tuple(color.astype(int))],
                                               radii=0.4, labels=[pid]))
            logged.add(path)
        if capture_point is not None and np.all(np.isfinite(capture_point)):
            self.rec.log(f"{team}/capture_point", rr.Points3D(
                [capture_point[:3]], colors=[(0, 0, 0)], radii=1.5, labels=[f"X_f {evader_id}"]))
            logged.add(f"{team}/capture_point")
        mine = {p for p in self.plan_entities if p.startswith(team + "/")}
        for path in sorted(mine - logged):
            self.rec.log(path, rr.Clear(recursive=False))
        self.plan_entities = (self.plan_entities - mine) | logged

    def _faded_strips(self, path: str, strips: list, fade: list,  # type: ignore[type-arg]
                      color: tuple[int, int, int]) -> str:
        f = np.asarray(fade, float).reshape(-1, 1)
        colors = np.round(255.0 - f * (255.0 - np.array(color, float))).astype(np.uint8)
        self.rec.log(path, rr.LineStrips2D(list(strips), colors=colors.reshape(-1, 3),
                                           radii=(0.01 + 0.015 * f).ravel()))
        return path

    def log_capture(self, c: Capture) -> None:
        self._time(c.time)
        self.rec.log("/events", rr.TextLog(
            f"t={c.time:.2f}s: {c.pursuer_id} captured {c.evader_id}",
            level=rr.TextLogLevel.WARN))
        self.capture_points.append(tuple(c.position[: self.dim]))
        self.capture_labels.append(f"{c.evader_id} by {c.pursuer_id}")
        self._points("/world/captures", np.array(self.capture_points),
                     labels=self.capture_labels, colors=[(0, 0, 0)],
                     radii=0.25 if self.dim == 2 else 1.5)
