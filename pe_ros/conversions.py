"""Core <-> ROS message conversion. The one place where seconds become stamps and back."""

from __future__ import annotations

import math

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Vector3
from numpy.typing import NDArray

from pe_ros_interfaces.msg import (
    Assignment, AssignmentArray, CaptureEvent, FleetState, FlowGrid, ReachabilityPlan,
    VehicleState,
)

from .core.sim.fleet import Capture, FleetSnapshot
from .core.capture_game.front_snapshots import FrontSnapshot
from .core.relay.relay_pursuit import ACTIVE, RelayDecision
from .core.sim.scenario import EVADER, PURSUER

_ASSIGNMENT_ROLE = {ACTIVE: Assignment.ROLE_ACTIVE, "idle": Assignment.ROLE_IDLE,
                    "guard": Assignment.ROLE_GUARD, "redundant": Assignment.ROLE_REDUNDANT}

NANOS_PER_SEC = 1_000_000_000
_ROLE_TO_MSG = {PURSUER: VehicleState.ROLE_PURSUER, EVADER: VehicleState.ROLE_EVADER}
_ROLE_FROM_MSG = {v: k for k, v in _ROLE_TO_MSG.items()}


def stamp_from_seconds(t: float) -> Time:
    nanos = int(round(t * NANOS_PER_SEC))
    return Time(sec=nanos // NANOS_PER_SEC, nanosec=nanos % NANOS_PER_SEC)


def seconds_from_stamp(stamp: Time) -> float:
    return stamp.sec + stamp.nanosec / NANOS_PER_SEC


def stamp_nanos(stamp: Time) -> int:
    return stamp.sec * NANOS_PER_SEC + stamp.nanosec


def point(p: NDArray[np.float64] | tuple[float, ...]) -> Point:
    q = [float(v) for v in p] + [0.0] * (3 - len(p))
    return Point(x=q[0], y=q[1], z=q[2])


def vector3(v: NDArray[np.float64] | tuple[float, ...]) -> Vector3:
    q = [float(x) for x in v] + [0.0] * (3 - len(v))
    return Vector3(x=q[0], y=q[1], z=q[2])


def xyz(msg: Point | Vector3, dim: int = 3) -> NDArray[np.float64]:
    return np.array([msg.x, msg.y, msg.z][:dim])


def fleet_state_msg(snap: FleetSnapshot, frame_id: str = "world") -> FleetState:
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


def capture_msg(c: Capture, frame_id: str = "world") -> CaptureEvent:
    msg = CaptureEvent(pursuer_id=c.pursuer_id, evader_id=c.evader_id,
                       position=point(c.position), distance=c.distance)
    msg.header.stamp = stamp_from_seconds(c.time)
    msg.header.frame_id = frame_id
    return msg


def assignment_array_msg(decision: RelayDecision, stamp: Time, mode: str) -> AssignmentArray:
    msg = AssignmentArray(mode=mode)
    msg.header.stamp = stamp
    msg.header.frame_id = "world"
    for a in decision.assignments:
        known = bool(a.target_id) and math.isfinite(a.time_to_intercept)
        msg.assignments.append(Assignment(
            pursuer_id=a.pursuer_id, target_id=a.target_id, role=_ASSIGNMENT_ROLE[a.role],
            predicted_capture_time=(decision.time + a.time_to_intercept) if known else math.nan,
            predicted_capture_point=point(a.intercept_point) if known
            else Point(x=math.nan, y=math.nan, z=math.nan),
        ))
    return msg


def active_pursuers(msg: AssignmentArray) -> dict[str, str]:
    """target id -> active pursuer id."""
    return {a.target_id: a.pursuer_id for a in msg.assignments
            if a.role == Assignment.ROLE_ACTIVE and a.target_id}


def standby_roles(msg: AssignmentArray) -> dict[str, str]:
    """pursuer id -> ``"guard"`` | ``"redundant"`` (chapter 4, section 4.4.2)."""
    names = {Assignment.ROLE_GUARD: "guard", Assignment.ROLE_REDUNDANT: "redundant"}
    return {a.pursuer_id: names[a.role] for a in msg.assignments if a.role in names}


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
    points.extend(point(p) for p in np.asarray(segs, float).reshape(-1, 2))
    return len(segs)


def reachability_plan_msg(result, evader_id: str, t_solve: float,  # type: ignore[no-untyped-def]
                          snapshots: tuple[FrontSnapshot, ...]) -> ReachabilityPlan:
    """A chapter 4 plan: ``result`` (a ``CaptureGameResult``) solved at ``t_solve`` [s],
    with the fronts and usable-set boundaries of ``snapshots``
    (:func:`pe_ros.core.capture_game.front_snapshots.front_snapshots`)."""
    msg = ReachabilityPlan(evader_id=evader_id, status=result.status)
    msg.header.stamp = stamp_from_seconds(t_solve)
    msg.header.frame_id = "world"
    captured = result.capture_time is not None
    msg.capture_time = float(result.capture_time) if captured else math.nan
    msg.capture_point = point(result.capture_point) if captured else Point(
        x=math.nan, y=math.nan, z=math.nan)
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


def _segments(points, counts) -> list[NDArray[np.float64]]:  # type: ignore[no-untyped-def]
    pts = np.array([[p.x, p.y] for p in points], dtype=float).reshape(-1, 2)
    ends = 2 * np.cumsum([0, *[int(n) for n in counts]])
    return [pts[a:b].reshape(-1, 2, 2) for a, b in zip(ends[:-1], ends[1:])]


PlanArrays = tuple[tuple[FrontSnapshot, ...], dict[str, NDArray[np.float64]]]


def reachability_plan_arrays(msg) -> PlanArrays:  # type: ignore[no-untyped-def]
    """(snapshots, paths: id -> (n, 2) points) of a plan message; the inverse of
    :func:`reachability_plan_msg`. Snapshots in increasing time."""
    fronts: dict[float, dict[str, NDArray[np.float64]]] = {}
    # plans recorded before front_times existed carry the fronts at the capture time only
    times = getattr(msg, "front_times", None)
    if times is None:
        t_end = msg.capture_time if math.isfinite(msg.capture_time) else \
            seconds_from_stamp(msg.header.stamp)
        times = [t_end] * len(msg.front_ids)
    for pid, t, segs in zip(msg.front_ids, times,
                            _segments(msg.front_points, msg.front_segments)):
        fronts.setdefault(float(t), {})[pid] = segs
    usable = dict(zip((float(t) for t in getattr(msg, "usable_times", ())),
                      _segments(getattr(msg, "usable_points", ()),
                                getattr(msg, "usable_segments", ()))))
    snapshots = tuple(FrontSnapshot(t, fronts.get(t, {}), usable.get(t, np.zeros((0, 2, 2))))
                      for t in sorted({*fronts, *usable}))
    pts = np.array([[p.x, p.y] for p in msg.path_points]).reshape(-1, 2)
    paths: dict[str, NDArray[np.float64]] = {}
    k = 0
    for pid, n in zip(msg.path_ids, msg.path_lengths):
        paths[pid] = pts[k: k + n]
        k += n
    return snapshots, paths
