"""Core <-> ROS message conversion. The one place where seconds become stamps and back."""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import (
    Point,
    Point32,
    Polygon,
    PoseStamped,
    Quaternion,
    Twist,
    TwistStamped,
    Vector3,
)
from nav_msgs.msg import Odometry, Path
from numpy.typing import ArrayLike, NDArray
from pe_ros_interfaces.msg import (
    Assignment,
    AssignmentArray,
    CaptureEvent,
    Encounter,
    EncounterArray,
    FleetState,
    FlowGrid,
    ReachabilityPlan,
    RunStatus,
    VehicleState,
    ZermeloVoronoiCells,
)
from rosgraph_msgs.msg import Clock

from .core.capture_game.front_snapshots import FrontSnapshot
from .core.sim.decision import Assignment as AssignmentCore
from .core.sim.decision import Decision, Role
from .core.sim.fleet import Capture, FleetSnapshot
from .core.sim.scenario import EVADER, PURSUER
from .time_units import (  # noqa: F401 - NANOS_PER_SEC, seconds_from_nanos re-exported
    NANOS_PER_SEC,
    join_nanos,
    nanos_from_seconds,
    seconds_from_nanos,
    split_nanos,
)

#: the one map between core roles and message role constants
ROLE_TO_MSG = {Role.ACTIVE: Assignment.ROLE_ACTIVE, Role.IDLE: Assignment.ROLE_IDLE,
               Role.GUARD: Assignment.ROLE_GUARD, Role.REDUNDANT: Assignment.ROLE_REDUNDANT}
ROLE_FROM_MSG = {v: k for k, v in ROLE_TO_MSG.items()}

_ROLE_TO_MSG = {PURSUER: VehicleState.ROLE_PURSUER, EVADER: VehicleState.ROLE_EVADER}
_ROLE_FROM_MSG = {v: k for k, v in _ROLE_TO_MSG.items()}


def stamp_from_seconds(t: float) -> Time:
    """``builtin_interfaces/Time`` of ``t`` [s], rounded to the nearest nanosecond."""
    return stamp_from_nanos(nanos_from_seconds(t))


def stamp_from_nanos(nanos: int) -> Time:
    """``builtin_interfaces/Time`` of ``nanos`` [ns]: ``sec`` and ``0 <= nanosec < 1e9``."""
    sec, nanosec = split_nanos(nanos)
    return Time(sec=sec, nanosec=nanosec)


def seconds_from_stamp(stamp: Time) -> float:
    """A ``builtin_interfaces/Time`` stamp -> seconds [s] (float; compare stamps with
    :func:`stamp_nanos`)."""
    return stamp.sec + stamp.nanosec / NANOS_PER_SEC


def stamp_nanos(stamp: Time) -> int:
    """A ``builtin_interfaces/Time`` stamp -> integer nanoseconds, exact: how stamps are compared
    (e.g. a fleet state with the assignments made for it)."""
    return join_nanos(stamp.sec, stamp.nanosec)


def clock_msg(stamp: Time) -> Clock:
    """``rosgraph_msgs/Clock`` for ``/clock``: simulation time ``stamp``."""
    return Clock(clock=stamp)


def point(p: NDArray[np.float64] | tuple[float, ...]) -> Point:
    """``geometry_msgs/Point`` [m] of a 2- or 3-vector ``p`` (z = 0 in 2D)."""
    q = [float(v) for v in p] + [0.0] * (3 - len(p))
    return Point(x=q[0], y=q[1], z=q[2])


def vector3(v: NDArray[np.float64] | tuple[float, ...]) -> Vector3:
    """``geometry_msgs/Vector3`` of a 2- or 3-vector ``v`` (a velocity [m/s] here; z = 0 in 2D)."""
    q = [float(x) for x in v] + [0.0] * (3 - len(v))
    return Vector3(x=q[0], y=q[1], z=q[2])


def xyz(msg: Point | Vector3, dim: int = 3) -> NDArray[np.float64]:
    """The first ``dim`` components of a Point or Vector3 as a (dim,) array; the inverse of
    :func:`point` and :func:`vector3`."""
    return np.array([msg.x, msg.y, msg.z][:dim])


def points_array(points, dim: int) -> NDArray[np.float64]:  # type: ignore[no-untyped-def]
    """A sequence of Point messages -> (n, dim) array."""
    return np.array([xyz(p, dim) for p in points], dtype=float).reshape(-1, dim)


def yaw_quaternion(yaw: float) -> Quaternion:
    """Orientation of a heading ``yaw`` [rad] about +z."""
    return Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))


def fleet_state_msg(snap: FleetSnapshot, frame_id: str = "world") -> FleetState:
    """``pe_ros_interfaces/FleetState`` (``/pe/fleet/state``) of ``snap``: stamp = simulation time,
    ``step``, ``capture_radius`` [m], and one VehicleState per vehicle with ``position`` [m] in
    ``frame_id``, ground ``velocity`` and ``control`` (relative to the flow) [m/s], ``max_speed``
    [m/s] and ``captured``."""
    msg = FleetState()
    msg.header.stamp = stamp_from_seconds(snap.time)
    msg.header.frame_id = frame_id
    msg.dimension = snap.positions.shape[1]
    msg.step = snap.step
    msg.capture_radius = snap.capture_radius
    for i, vid in enumerate(snap.ids):
        msg.vehicles.append(VehicleState(
            id=vid, role=_ROLE_TO_MSG[snap.roles[i]], position=point(snap.positions[i]),
            velocity=vector3(snap.velocities[i]), control=vector3(snap.controls[i]),
            max_speed=float(snap.max_speeds[i]), captured=bool(snap.captured[i]),
        ))
    return msg


def snapshot_from_msg(msg: FleetState) -> FleetSnapshot:
    """The :class:`FleetSnapshot` of a FleetState message (rclpy or rosbags-decoded), the inverse
    of :func:`fleet_state_msg`: time [s] from the stamp, positions, velocities and controls (n,
    dimension). KeyError for an unknown role."""
    d = msg.dimension
    vs = msg.vehicles
    return FleetSnapshot(
        time=seconds_from_stamp(msg.header.stamp), step=msg.step,
        ids=tuple(v.id for v in vs), roles=tuple(_ROLE_FROM_MSG[v.role] for v in vs),
        positions=np.array([xyz(v.position, d) for v in vs]).reshape(len(vs), d),
        velocities=np.array([xyz(v.velocity, d) for v in vs]).reshape(len(vs), d),
        controls=np.array([xyz(v.control, d) for v in vs]).reshape(len(vs), d),
        max_speeds=np.array([v.max_speed for v in vs], dtype=float),
        captured=np.array([v.captured for v in vs], dtype=bool),
        capture_radius=msg.capture_radius,
    )


class MalformedMessage(ValueError):
    """A message a node refuses: ``cause`` is a short fixed name of the check that failed
    (what a per-cause log limiter keys on), the text names the vehicle and value."""

    def __init__(self, cause: str, text: str) -> None:
        super().__init__(text)
        self.cause = cause


def _quoted(vid: str) -> str:
    return repr(vid if len(vid) <= 40 else vid[:37] + "...")


def checked_snapshot(msg: FleetState, dimension: int,
                     roles: Mapping[str, str] | None = None) -> FleetSnapshot:
    """:func:`snapshot_from_msg` for a node that computes with the state:
    :class:`MalformedMessage` (a ValueError) naming the first problem of a malformed one - a
    ``dimension`` other than the scenario's, an unknown role, a repeated id, a non-finite
    position, a max speed that is not finite and >= 0, or such a capture radius; with
    ``roles`` (the scenario's vehicle id -> role) also a fleet other than the scenario's:
    another number of vehicles, an id not in it, or a vehicle with another role. Without it a
    NaN position fails deep inside the core (the relay planner's "need ... a finite
    horizon"), an id that is no ROS name stopped the flow server, and 2000 unknown ids were
    planned for as pursuers and evaders. The whole state is refused, not its bad vehicles:
    a state is one instant of one fleet, and the rest of a state that holds strangers cannot
    be trusted to be that fleet either."""
    def bad(cause: str, text: str) -> MalformedMessage:
        return MalformedMessage(cause, text)

    if msg.dimension != dimension:
        raise bad("dimension", f"dimension {msg.dimension}, the scenario's is {dimension}")
    vs = msg.vehicles
    if roles is not None and len(vs) != len(roles):
        raise bad("vehicle count", f"{len(vs)} vehicles, the scenario has {len(roles)}")
    ids = [v.id for v in vs]
    for v in vs:
        if v.role not in _ROLE_FROM_MSG:
            raise bad("role", f"vehicle {_quoted(v.id)} has the unknown role {v.role}")
        if roles is not None and v.id not in roles:
            raise bad("unknown id", f"vehicle {_quoted(v.id)} is not in the scenario")
        if roles is not None and _ROLE_FROM_MSG[v.role] != roles[v.id]:
            raise bad("role", f"vehicle {_quoted(v.id)} is a {_ROLE_FROM_MSG[v.role]}, "
                              f"the scenario's is a {roles[v.id]}")
    if len(set(ids)) != len(ids):
        raise bad("repeated id", "repeated vehicle id "
                  + _quoted(next(i for i in ids if ids.count(i) > 1)))
    if not (math.isfinite(msg.capture_radius) and msg.capture_radius >= 0):
        raise bad("capture radius", f"capture radius {msg.capture_radius}")
    snap = snapshot_from_msg(msg)
    for vid, x, speed in zip(snap.ids, snap.positions, snap.max_speeds):
        if not np.all(np.isfinite(x)):
            raise bad("position", f"vehicle {_quoted(vid)} at the non-finite position "
                                  f"{x.tolist()}")
        if not (math.isfinite(speed) and speed >= 0):
            raise bad("max speed", f"vehicle {_quoted(vid)} has the max speed {speed}")
    return snap


#: the vehicle's body frame: ``child_frame_id`` of its odometry (REP 105's base_link)
BASE_FRAME = "{id}/base_link"


def odometry_msg(snap: FleetSnapshot, index: int, frame_id: str = "world",
                 base_frame: str = BASE_FRAME) -> Odometry:
    """Vehicle ``index`` of ``snap`` as REP 105 / nav_msgs define it: the pose (position,
    heading along the horizontal ground velocity, 0 when still) in ``frame_id``, the twist in
    the body frame ``child_frame_id`` (``base_frame`` with ``{id}`` replaced by the vehicle id):
    the ground velocity rotated by minus the heading, ``(|v_xy|, 0, v_z)``. It used to be the
    world-frame velocity with the bare id as child frame."""
    vid, vel = snap.ids[index], np.asarray(snap.velocities[index], float)
    msg = Odometry(child_frame_id=base_frame.replace("{id}", vid))
    msg.header.stamp = stamp_from_seconds(snap.time)
    msg.header.frame_id = frame_id
    msg.pose.pose.position = point(snap.positions[index])
    yaw = math.atan2(vel[1], vel[0]) if np.linalg.norm(vel[:2]) > 0 else 0.0
    msg.pose.pose.orientation = yaw_quaternion(yaw)
    c, s = math.cos(yaw), math.sin(yaw)
    body = np.array([c * vel[0] + s * vel[1], -s * vel[0] + c * vel[1], *vel[2:]])
    msg.twist.twist.linear = vector3(body)
    return msg


def run_status_msg(t: float, finished: bool, reason: str, evaders_left: int, steps: int,
                   frame_id: str = "world") -> RunStatus:
    """``pe_ros_interfaces/RunStatus`` (``/pe/run/status``) at simulation time ``t`` [s]:
    ``finished``, ``reason`` (``"running"`` | ``"all_captured"`` | ``"time_limit"`` | ``"reset"``
    | ``"interrupted"``: fleet_sim stopped by a signal), evaders still free and steps taken."""
    msg = RunStatus(finished=finished, reason=reason, evaders_left=evaders_left, steps=steps)
    msg.header.stamp = stamp_from_seconds(t)
    msg.header.frame_id = frame_id
    return msg


def capture_msg(c: Capture, frame_id: str = "world") -> CaptureEvent:
    """``pe_ros_interfaces/CaptureEvent`` (``/pe/captures``) of ``c``: stamp = capture time, the
    evader's ``position`` [m] and the pursuer-evader ``distance`` [m] at capture."""
    msg = CaptureEvent(pursuer_id=c.pursuer_id, evader_id=c.evader_id,
                       position=point(c.position), distance=c.distance)
    msg.header.stamp = stamp_from_seconds(c.time)
    msg.header.frame_id = frame_id
    return msg


def capture_from_msg(msg: CaptureEvent) -> Capture:
    """The inverse of :func:`capture_msg` (step unknown: 0); position with three
    components."""
    return Capture(seconds_from_stamp(msg.header.stamp), 0, msg.pursuer_id, msg.evader_id,
                   (msg.position.x, msg.position.y, msg.position.z), msg.distance)


def flow_twist_msg(header, w: NDArray[np.float64]) -> TwistStamped:  # type: ignore[no-untyped-def]
    """The flow ``w`` felt by a vehicle, stamped with the fleet state's ``header``."""
    msg = TwistStamped(header=header)
    msg.twist.linear = vector3(w)
    return msg


def path_msg(times: ArrayLike, positions: ArrayLike, headings: ArrayLike,
             frame_id: str = "world") -> Path:
    """A predicted path: ``positions`` (n, 2|3) [m] at ``times`` (n,) [s], each pose
    heading ``headings`` (n,) [rad]; the path is stamped with the first time."""
    t = np.asarray(times, dtype=float)
    msg = Path()
    msg.header.stamp = stamp_from_seconds(float(t[0]))
    msg.header.frame_id = frame_id
    for ti, x, yaw in zip(t, np.asarray(positions, dtype=float), np.asarray(headings)):
        pose = PoseStamped()
        pose.header.stamp = stamp_from_seconds(float(ti))
        pose.header.frame_id = frame_id
        pose.pose.position = point(x)
        pose.pose.orientation = yaw_quaternion(float(yaw))
        msg.poses.append(pose)
    return msg


def zvd_cells_msg(diagram, header, target_positions: dict[str, ArrayLike]  # type: ignore[no-untyped-def]
                  ) -> ZermeloVoronoiCells:
    """Zermelo-Voronoi cells of ``diagram`` (``ids``, ``cells``: (k, 2) polygons,
    ``locate(points)``), stamped with the fleet state's ``header``; for every target id in
    ``target_positions`` (id -> position, in that order) the pursuer whose cell holds it
    ("" if none)."""
    msg = ZermeloVoronoiCells(header=header, pursuer_ids=list(diagram.ids))
    msg.cells = [Polygon(points=[Point32(x=float(p[0]), y=float(p[1])) for p in cell])
                 for cell in diagram.cells]
    if target_positions:
        owner = diagram.locate(list(target_positions.values()))
        msg.target_ids = list(target_positions)
        msg.target_cells = [diagram.ids[k] if k >= 0 else "" for k in owner]
    return msg


def zvd_cells_arrays(msg) -> tuple[list[str], list[NDArray[np.float64]], dict[str, str]]:  # type: ignore[no-untyped-def]
    """(pursuer ids, cells as (k, 2) polygons, target id -> pursuer whose cell holds it) of
    a ZermeloVoronoiCells message; the inverse of :func:`zvd_cells_msg`."""
    cells = [np.array([[p.x, p.y] for p in poly.points], dtype=float).reshape(-1, 2)
             for poly in msg.cells]
    return list(msg.pursuer_ids), cells, dict(zip(msg.target_ids, msg.target_cells))


def encounter_array_msg(header, assessed) -> EncounterArray:  # type: ignore[no-untyped-def]
    """``/pe/encounters``: ``assessed`` is ``[(pursuer id, evader id, assessment), ...]``
    (:class:`~pe_ros.core.linear_game.encounter_assessment.EncounterAssessment`)."""
    out = EncounterArray(header=header)
    for pursuer, evader, a in assessed:
        out.encounters.append(Encounter(pursuer_id=pursuer, evader_id=evader,
                                        capture=a.capture, capture_time=a.capture_time,
                                        heading=a.heading))
    return out


def assess_response(res, assessment=None, *, error: str | None = None):  # type: ignore[no-untyped-def]
    """Fill an ``AssessEncounter`` response from an assessment, or as refused with
    ``error`` (capture time inf, heading nan)."""
    res.capture_time, res.heading = math.inf, math.nan
    if assessment is None:
        res.success, res.message = False, error or "no assessment"
        return res
    a = assessment
    res.success, res.message = True, a.message
    res.capture, res.capture_time, res.heading = a.capture, a.capture_time, a.heading
    res.flow_jacobian = [float(v) for v in np.asarray(a.flow_jacobian).ravel()]  # row-major
    return res


def encounters_from_msg(msg) -> list[tuple[str, str, bool, float]]:  # type: ignore[no-untyped-def]
    """(pursuer, evader, capture zone?, predicted time to capture) of each assessed pair."""
    return [(e.pursuer_id, e.evader_id, e.capture, e.capture_time) for e in msg.encounters]


def twist_msg(u: NDArray[np.float64] | None) -> Twist:
    """A velocity command (u relative to the flow); u = 0 for None."""
    return Twist(linear=vector3(u)) if u is not None else Twist()


def capture_game_result(msg, res, *, solve_secs: float):  # type: ignore[no-untyped-def]
    """Fill a ``SolveCaptureGame.Result`` from a ``CaptureGameResult``."""
    msg.solve_secs = solve_secs
    msg.success, msg.status, msg.message = res.success, res.status, res.message
    if res.capture_time is not None:
        msg.capture_time = res.capture_time
        msg.capture_point = point(res.capture_point)
    msg.pursuer_ids = list(res.roles)
    msg.roles = [role_msg(r) for r in res.roles.values()]
    return msg


def role_msg(role: str) -> int:
    """The message constant of a role (a :class:`Role` or its string value)."""
    return ROLE_TO_MSG[Role(role)]


def assignment_array_msg(decision: Decision, stamp: Time, mode: str) -> AssignmentArray:
    """``pe_ros_interfaces/AssignmentArray`` (``/pe/assignments``) of ``decision`` for planner
    ``mode``, stamped ``stamp`` (the fleet state's, so that a controller can pair them), frame
    ``world``: per pursuer its target, role, predicted capture time (absolute simulation time [s])
    and point [m], both NaN when unknown."""
    msg = AssignmentArray(mode=mode)
    msg.header.stamp = stamp
    msg.header.frame_id = "world"
    for a in decision.assignments:
        known = bool(a.target_id) and math.isfinite(a.time_to_intercept)
        msg.assignments.append(Assignment(
            pursuer_id=a.pursuer_id, target_id=a.target_id, role=ROLE_TO_MSG[a.role],
            predicted_capture_time=(decision.time + a.time_to_intercept) if known else math.nan,
            predicted_capture_point=point(a.intercept_point) if known
            else Point(x=math.nan, y=math.nan, z=math.nan),
        ))
    return msg


def decision_from_msg(msg: AssignmentArray) -> Decision:
    """The assignments of ``msg`` as a :class:`Decision` without controls (the upstream
    decision a controller refines)."""
    assignments = []
    for a in msg.assignments:
        t, x = a.predicted_capture_time, a.predicted_capture_point
        assignments.append(AssignmentCore(
            a.pursuer_id, a.target_id, ROLE_FROM_MSG[a.role],
            t - seconds_from_stamp(msg.header.stamp) if math.isfinite(t) else math.nan,
            (x.x, x.y, x.z)))
    targets = tuple(dict.fromkeys(a.target_id for a in msg.assignments if a.target_id))
    return Decision(seconds_from_stamp(msg.header.stamp), tuple(assignments), {}, targets)


def active_pursuers(msg: AssignmentArray) -> dict[str, str]:
    """target id -> active pursuer id."""
    return {a.target_id: a.pursuer_id for a in msg.assignments
            if a.role == Assignment.ROLE_ACTIVE and a.target_id}


def predicted_capture_times(msg: AssignmentArray) -> dict[str, float]:
    """target id -> predicted capture time [s] (NaN when unknown)."""
    return {a.target_id: a.predicted_capture_time for a in msg.assignments if a.target_id}


def predicted_capture_points(msg: AssignmentArray) -> dict[str, NDArray[np.float64]]:
    """target id -> predicted capture point (3,) [m] of its active pursuer (NaN when
    unknown)."""
    return {a.target_id: np.array([a.predicted_capture_point.x, a.predicted_capture_point.y,
                                   a.predicted_capture_point.z])
            for a in msg.assignments if a.role == Assignment.ROLE_ACTIVE and a.target_id}


def standby_roles(msg: AssignmentArray) -> dict[str, str]:
    """pursuer id -> ``"guard"`` | ``"redundant"`` (chapter 4, section 4.4.2)."""
    standby = (Assignment.ROLE_GUARD, Assignment.ROLE_REDUNDANT)
    return {a.pursuer_id: ROLE_FROM_MSG[a.role].value for a in msg.assignments
            if a.role in standby}


def flow_grid_msg(t: float, model: str, origin: NDArray[np.float64],
                  spacing: NDArray[np.float64], values: NDArray[np.float64],
                  speed_bound: float) -> FlowGrid:
    """``values``: (nx, ny[, nz], d) flow samples in C order."""
    d = values.shape[-1]
    shape = list(values.shape[:-1]) + [1] * (3 - (values.ndim - 1))
    msg = FlowGrid(model=model, dimension=d, speed_bound=float(speed_bound))
    msg.header.stamp = stamp_from_seconds(t)
    msg.header.frame_id = "world"
    msg.origin = [float(x) for x in list(origin) + [0.0] * (3 - d)]
    msg.spacing = [float(x) for x in list(spacing) + [0.0] * (3 - d)]
    msg.shape = [int(s) for s in shape]
    flat = values.reshape(-1, d)
    msg.u = flat[:, 0].tolist()
    msg.v = flat[:, 1].tolist()
    msg.w = flat[:, 2].tolist() if d == 3 else []
    return msg


def flow_grid_arrays(msg: FlowGrid) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(points (n, d), velocities (n, d)) of a FlowGrid message."""
    d = msg.dimension
    shape = tuple(int(s) for s in msg.shape)[:d]
    axes = [msg.origin[k] + msg.spacing[k] * np.arange(shape[k]) for k in range(d)]
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, d)
    comps = [np.asarray(msg.u), np.asarray(msg.v)] + ([np.asarray(msg.w)] if d == 3 else [])
    return pts, np.stack(comps, axis=-1)


def _append_segments(points: list[Point], segs: NDArray[np.float64]) -> int:
    segs = np.asarray(segs, float)
    points.extend(point(p) for p in segs.reshape(-1, segs.shape[-1] if segs.ndim == 3 else 2))
    return len(segs)


def reachability_plan_msg(result, evader_id: str, t_solve: float,  # type: ignore[no-untyped-def]
                          snapshots: tuple[FrontSnapshot, ...], *, stochastic=None,
                          augmented: tuple[FrontSnapshot, ...] = (),
                          ellipses=()) -> ReachabilityPlan:
    """A chapter 4 plan: ``result`` (a ``CaptureGameResult``) solved at ``t_solve`` [s],
    with the fronts and usable-set boundaries of ``snapshots``
    (:func:`pe_ros.core.capture_game.front_snapshots.front_snapshots`).

    Chapter 6: ``stochastic`` (a ``StochasticGameResult`` of the same state) makes the
    status, capture time and X_f Prop. 6.1's and fills confidence and probability;
    ``augmented`` (:func:`pe_ros.core.stochastic.stochastic_planner.augmented_snapshots`)
    and ``ellipses`` (``VehicleEllipse`` s, :func:`~pe_ros.core.stochastic.
    stochastic_planner.vehicle_ellipses`) the augmented sets and the covariance ellipses.
    Without ``stochastic`` those fields are empty and confidence/probability NaN."""
    game = result if stochastic is None else stochastic
    msg = ReachabilityPlan(evader_id=evader_id, status=game.status)
    msg.header.stamp = stamp_from_seconds(t_solve)
    msg.header.frame_id = "world"
    captured = game.capture_time is not None
    msg.capture_time = float(game.capture_time) if captured else math.nan
    msg.capture_point = point(game.capture_point) if captured else Point(
        x=math.nan, y=math.nan, z=math.nan)
    msg.confidence = math.nan if stochastic is None else float(stochastic.confidence)
    msg.probability = math.nan if stochastic is None else float(stochastic.probability)
    for snap in augmented:
        for pid, segs in snap.fronts.items():
            msg.augmented_ids.append(pid)
            msg.augmented_times.append(float(snap.time))
            msg.augmented_segments.append(_append_segments(msg.augmented_points, segs))
    for e in ellipses:
        msg.ellipse_ids.append(e.vehicle_id)
        msg.ellipse_centers.append(point(e.center))
        msg.ellipse_covariances.extend(float(v) for v in np.asarray(e.covariance).ravel())
    ids, times, counts, pts = [], [], [], []
    u_times, u_counts, u_pts = [], [], []
    for snap in snapshots:
        for pid, segs in snap.fronts.items():
            ids.append(pid)
            times.append(float(snap.time))
            counts.append(_append_segments(pts, segs))
        u_times.append(float(snap.time))
        u_counts.append(_append_segments(u_pts, snap.usable))
    msg.front_ids, msg.front_times, msg.front_segments, msg.front_points = (
        ids, times, counts, pts)
    msg.usable_times, msg.usable_segments, msg.usable_points = u_times, u_counts, u_pts
    for pid, path in result.paths.items():
        msg.path_ids.append(pid)
        msg.path_lengths.append(len(path.positions))
        msg.path_points.extend(point(p) for p in path.positions)
    return msg


StochasticPlanArrays = tuple[float, float, tuple[FrontSnapshot, ...],
                             dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]]]


def stochastic_plan_arrays(msg) -> StochasticPlanArrays:  # type: ignore[no-untyped-def]
    """(confidence, probability, augmented snapshots in increasing time, ellipses: id ->
    (center (2,) [m], Sigma (2, 2) [m^2])) of a 2D plan message (chapter 6 fields).
    Deterministic plans and plans recorded before these fields: ``(nan, nan, (), {})``."""
    conf = float(getattr(msg, "confidence", math.nan))
    prob = float(getattr(msg, "probability", math.nan))
    aug: dict[float, dict[str, NDArray[np.float64]]] = {}
    for pid, t, segs in zip(getattr(msg, "augmented_ids", ()),
                            getattr(msg, "augmented_times", ()),
                            _segments(getattr(msg, "augmented_points", ()),
                                      getattr(msg, "augmented_segments", ()))):
        aug.setdefault(float(t), {})[pid] = segs
    snaps = tuple(FrontSnapshot(t, aug[t]) for t in sorted(aug))
    covs = np.asarray(getattr(msg, "ellipse_covariances", ()), float).reshape(-1, 2, 2)
    centers = getattr(msg, "ellipse_centers", ())
    ellipses = {pid: (np.array([c.x, c.y]), covs[i])
                for i, (pid, c) in enumerate(zip(getattr(msg, "ellipse_ids", ()), centers))}
    return conf, prob, snaps, ellipses


def _segments(points, counts, d: int = 2) -> list[NDArray[np.float64]]:  # type: ignore[no-untyped-def]
    pts = np.array([[p.x, p.y, p.z][:d] for p in points], dtype=float).reshape(-1, d)
    ends = 2 * np.cumsum([0, *[int(n) for n in counts]])
    return [pts[a:b].reshape(-1, 2, d) for a, b in zip(ends[:-1], ends[1:])]


PlanArrays = tuple[tuple[FrontSnapshot, ...], dict[str, NDArray[np.float64]]]


def reachability_plan_arrays(msg, dimension: int = 2) -> PlanArrays:  # type: ignore[no-untyped-def]
    """(snapshots, paths: id -> (n, d) points) of a plan message; the inverse of
    :func:`reachability_plan_msg`. Snapshots in increasing time; ``dimension`` 3: segments
    (k, 2, 3) (a 3D plan's fronts are triangles, three segments each:
    :mod:`pe_ros.viz.front_meshes`)."""
    d = dimension
    fronts: dict[float, dict[str, NDArray[np.float64]]] = {}
    # plans recorded before front_times existed carry the fronts at the capture time only
    times = getattr(msg, "front_times", None)
    if times is None:
        t_end = msg.capture_time if math.isfinite(msg.capture_time) else \
            seconds_from_stamp(msg.header.stamp)
        times = [t_end] * len(msg.front_ids)
    for pid, t, segs in zip(msg.front_ids, times,
                            _segments(msg.front_points, msg.front_segments, d)):
        fronts.setdefault(float(t), {})[pid] = segs
    usable = dict(zip((float(t) for t in getattr(msg, "usable_times", ())),
                      _segments(getattr(msg, "usable_points", ()),
                                getattr(msg, "usable_segments", ()), d)))
    snapshots = tuple(FrontSnapshot(t, fronts.get(t, {}), usable.get(t, np.zeros((0, 2, d))))
                      for t in sorted({*fronts, *usable}))
    pts = np.array([[p.x, p.y, p.z][:d] for p in msg.path_points]).reshape(-1, d)
    paths: dict[str, NDArray[np.float64]] = {}
    k = 0
    for pid, n in zip(msg.path_ids, msg.path_lengths):
        paths[pid] = pts[k: k + n]
        k += n
    return snapshots, paths
