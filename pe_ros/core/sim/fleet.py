"""The simulated fleet: N pursuers and M evaders moving by dX/dt = u + w(X, t) (eq. 1).

One object holds the mutable simulation state; the ``fleet_sim`` node and the offline
closed loop (:mod:`pe_ros.core.sim.closed_loop`) drive the very same class, so a live
run and an offline run of a scenario follow identical arithmetic.

Per step of fixed length dt each vehicle's control is held constant: the latest command
(pursuers, ``external`` evaders; u = 0 once it is older than ``command_timeout``) or the
built-in behaviour. |u| is clamped to the vehicle's max speed. Capture is tested at every
step time: an evader within ``capture_radius`` of any pursuer is captured and stops.

In a stochastic flow (eq. 126, :class:`~pe_ros.core.flow.stochastic_flow.StochasticFlow`)
each step is integrated by Euler-Maruyama on ``ceil(dt / EM_SUBSTEP)`` equal sub-steps
(eqs. 125, 127). Every vehicle has its own noise stream, spawned from
``simulation.seed`` by ``numpy.random.SeedSequence(seed).spawn(n_vehicles)`` in declaration
order, and draws its increments for every step whether it moves or not, so the same seed
gives the same run and one vehicle's noise never depends on another's. Deterministic
flows are integrated exactly as before (:func:`~pe_ros.core.flow.flow_integrator.advance`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..flow.flow_field import FlowField
from ..flow.flow_integrator import advance
from .scenario import EVADER, PURSUER, Scenario

#: largest Euler-Maruyama sub-step [s] in a stochastic flow (weak error O(h): at 5 ms the
#: bias of the section 6.4 statistics is a fraction of their Monte Carlo error at 10^4 runs)
EM_SUBSTEP = 0.005


#: evader-pursuer pairs above which the capture test takes its candidates from a k-d tree
TREE_PAIRS = 4096


def _capture_candidates(P: NDArray[np.float64], E: NDArray[np.float64],
                        radius: float) -> NDArray[np.intp]:
    """Rows of ``E`` with a pursuer of ``P`` within ``radius`` by a k-d tree, the radius
    widened by far more than the rounding between the tree's distances and
    ``np.linalg.norm``: every evader the full matrix would capture is among them, and each
    gets its full row of distances, so nearest pursuer, ties and distance are unchanged."""
    from scipy.spatial import cKDTree

    bound = radius * (1.0 + 1e-9) + 1e-12
    d, _ = cKDTree(P).query(E, k=1, distance_upper_bound=bound)
    return np.flatnonzero(np.isfinite(d))


@dataclass(frozen=True)
class Capture:
    """An evader captured at simulation time ``time`` [s]."""

    time: float
    step: int
    pursuer_id: str
    evader_id: str
    position: tuple[float, ...]       # evader position [m]
    distance: float                   # [m]


@dataclass(frozen=True)
class FleetSnapshot:
    """Fleet state at one step: arrays of shape (n,) or (n, d), vehicle order as declared."""

    time: float
    step: int
    ids: tuple[str, ...]
    roles: tuple[str, ...]
    positions: NDArray[np.float64]
    velocities: NDArray[np.float64]   # ground velocity u + w [m/s]
    controls: NDArray[np.float64]     # u [m/s]
    max_speeds: NDArray[np.float64]
    captured: NDArray[np.bool_]
    capture_radius: float

    def index(self, role: str) -> NDArray[np.intp]:
        return np.array([i for i, r in enumerate(self.roles) if r == role], dtype=np.intp)

    def restricted(self, keep: set[str] | frozenset[str]) -> FleetSnapshot:
        """The same state with only the vehicles whose ids are in ``keep`` (order kept)."""
        m = np.array([vid in keep for vid in self.ids], dtype=bool)
        return FleetSnapshot(
            time=self.time, step=self.step, ids=tuple(np.array(self.ids)[m]),
            roles=tuple(np.array(self.roles)[m]), positions=self.positions[m],
            velocities=self.velocities[m], controls=self.controls[m],
            max_speeds=self.max_speeds[m], captured=self.captured[m],
            capture_radius=self.capture_radius)


#: largest component whose square (times 3) cannot overflow: below it |u| is computed as is
_SQUARE_SAFE = 1e150


def clamp_speed(u: NDArray[np.float64], max_speed: float) -> NDArray[np.float64]:
    """Scale u (finite, shape (d,)) down to |u| <= max_speed, keeping its direction.

    A huge finite command ([1e308, 1e308]) overflowed |u| to inf, with a RuntimeWarning, and
    came out as u * (max_speed / inf) = 0: the vehicle stopped instead of going at max speed
    in that direction. Such a u is divided by its largest component before the norm; any
    other u takes the plain norm, so ordinary commands are clamped bit for bit as before.
    """
    peak = float(np.max(np.abs(u))) if u.size else 0.0
    if peak < _SQUARE_SAFE:
        s = float(np.linalg.norm(u))
        return u if s <= max_speed else u * (max_speed / s)
    unit = u / peak                       # |unit| in [1, sqrt(d)]: no overflow
    n = float(np.linalg.norm(unit))
    return u if n <= max_speed / peak else unit * (max_speed / n)


class Fleet:
    """Mutable simulation state of a scenario's vehicles under a flow."""

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        self.flow: FlowField = scenario.flow
        self.sim = scenario.simulation
        specs = scenario.vehicles
        self.ids = tuple(v.id for v in specs)
        self.roles = tuple(v.role for v in specs)
        self.max_speeds = np.array([v.max_speed for v in specs], dtype=float)
        self.in_flow = np.array([v.affected_by_flow and v.behaviour.kind != "stationary"
                                 for v in specs])
        self.frozen = np.array([v.behaviour.kind == "stationary" for v in specs])
        self.external = np.array(
            [v.role == PURSUER or v.behaviour.kind == "external" for v in specs]
        )
        self.behaviour_u = np.array([self._behaviour_control(v) for v in specs]).reshape(
            len(specs), scenario.dimension
        )
        self._index = {vid: i for i, vid in enumerate(self.ids)}
        self._evader = np.array([r == EVADER for r in self.roles], dtype=bool)
        self._pursuers = np.array([i for i, r in enumerate(self.roles) if r == PURSUER],
                                  dtype=np.intp)
        self.stochastic = bool(self.flow.is_stochastic)
        self.em_substeps = max(1, int(np.ceil(self.sim.dt / EM_SUBSTEP - 1e-9)))
        self.reset()

    def _behaviour_control(self, v) -> NDArray[np.float64]:  # type: ignore[no-untyped-def]
        d = self.scenario.dimension
        b = v.behaviour
        if b.kind == "fixed_velocity":
            return clamp_speed(np.asarray(b.velocity, dtype=float), v.max_speed)
        if b.kind == "constant_bearing":
            if d == 2 and b.bearing is not None:
                return v.max_speed * np.array([np.cos(b.bearing), np.sin(b.bearing)])
            direction = np.asarray(b.direction, dtype=float)
            return v.max_speed * direction / np.linalg.norm(direction)
        return np.zeros(d)

    # -- state -------------------------------------------------------------------------
    def reset(self) -> list[Capture]:
        specs = self.scenario.vehicles
        self.step_index = 0
        self.positions = np.array([v.position for v in specs], dtype=float)
        self.commands = np.zeros_like(self.positions)
        self.command_time = np.full(len(specs), -np.inf)
        self.captured = np.zeros(len(specs), dtype=bool)
        self.captures: list[Capture] = []
        if self.stochastic:
            seeds = np.random.SeedSequence(self.sim.seed).spawn(len(specs))
            self._noise = [np.random.default_rng(s) for s in seeds]
            self._draw_increments()
        return self._detect_captures()

    def _draw_increments(self) -> None:
        """The Wiener increments of the coming step: ``(substeps, n, m)``, vehicle i's from
        its own stream."""
        m = self.flow.noise_dimension  # type: ignore[attr-defined]
        k = self.em_substeps
        h = self.sim.dt / k
        self._dw = np.stack([g.standard_normal((k, m)) for g in self._noise], axis=1)
        self._dw *= np.sqrt(h)

    @property
    def time(self) -> float:
        return self.step_index * self.sim.dt

    @property
    def evaders_left(self) -> int:
        return int(np.count_nonzero(self._evader & ~self.captured))

    @property
    def done(self) -> bool:
        return self.evaders_left == 0 or self.time >= self.sim.t_max - 1e-9

    def has_vehicle(self, vehicle_id: str) -> bool:
        return vehicle_id in self._index

    def set_command(self, vehicle_id: str, u: ArrayLike) -> NDArray[np.float64]:
        """Store a velocity command (relative to the flow); returns it after clamping.

        Raises ``KeyError`` for an unknown vehicle and ``ValueError`` for a non-finite or
        wrongly sized command, leaving the previous command in place.
        """
        i = self._index[vehicle_id]
        vec = np.asarray(u, dtype=float).ravel()
        d = self.scenario.dimension
        if vec.size < d:
            raise ValueError(f"command for {vehicle_id} has {vec.size} components, needs {d}")
        vec = vec[:d]
        if not np.all(np.isfinite(vec)):
            raise ValueError(f"command for {vehicle_id} is not finite: {vec.tolist()}")
        vec = clamp_speed(vec, float(self.max_speeds[i]))
        self.commands[i] = vec
        self.command_time[i] = self.time
        return vec

    def index_of(self, vehicle_ids: tuple[str, ...] | list[str]) -> NDArray[np.intp]:
        """Row of each id (KeyError for an unknown one)."""
        return np.fromiter((self._index[v] for v in vehicle_ids), dtype=np.intp,
                           count=len(vehicle_ids))

    def set_commands(self, rows: NDArray[np.intp], u: NDArray[np.float64]
                     ) -> NDArray[np.bool_]:
        """:meth:`set_command` for many vehicles at once: ``rows`` (k,) from :meth:`index_of`,
        ``u`` (k, d). Rows whose command is not finite are left as they were; returns which
        rows were taken. Every stored command equals what :meth:`set_command` stores for it,
        bit for bit: a command well inside its max speed is kept as is (``clamp_speed``
        returns it unchanged), any other goes through ``clamp_speed`` itself."""
        u = np.asarray(u, dtype=float)
        d = self.scenario.dimension
        if u.size != len(rows) * d:
            raise ValueError(f"{len(rows)} commands of {d} components, got {u.size} numbers")
        u = u.reshape(len(rows), d)
        ok: NDArray[np.bool_] = np.asarray(np.isfinite(u).all(axis=1), dtype=bool)
        rows, u = rows[ok], u[ok]
        limit = self.max_speeds[rows]
        # |u|^2 below (limit (1 - 1e-9))^2 with |u| < 1e150: |u| <= limit whatever the
        # rounding of the norm, so clamp_speed would return u itself
        inside = (np.abs(u).max(axis=1, initial=0.0) < _SQUARE_SAFE) & (
            np.einsum("ij,ij->i", u, u) < (limit * (1.0 - 1e-9)) ** 2)
        out = u.copy()
        for k in np.flatnonzero(~inside):
            out[k] = clamp_speed(u[k], float(limit[k]))
        self.commands[rows] = out
        self.command_time[rows] = self.time
        return ok

    def controls(self) -> NDArray[np.float64]:
        """u for every vehicle over the coming step (n, d)."""
        stale = (self.time - self.command_time) > self.sim.command_timeout + 1e-12
        u = np.where(self.external[:, None], self.commands, self.behaviour_u)
        u = np.where((self.external & stale)[:, None], 0.0, u)
        u[self.captured | self.frozen] = 0.0
        return u

    def snapshot(self) -> FleetSnapshot:
        u = self.controls()
        w = self.flow.velocity(self.positions, self.time)
        vel = u + np.where(self.in_flow[:, None], w, 0.0)
        vel[self.captured | self.frozen] = 0.0
        return FleetSnapshot(
            time=self.time, step=self.step_index, ids=self.ids, roles=self.roles,
            positions=self.positions.copy(), velocities=vel, controls=u,
            max_speeds=self.max_speeds.copy(), captured=self.captured.copy(),
            capture_radius=self.sim.capture_radius,
        )

    # -- dynamics ----------------------------------------------------------------------
    def preview(self, tau: float) -> NDArray[np.float64]:
        """Positions (n, d) ``tau`` seconds ahead with the current controls held, exactly as
        :meth:`step` moves them; the fleet does not change."""
        u = self.controls()
        moving = ~(self.captured | self.frozen)
        if self.stochastic:
            new = self._euler_maruyama(u, tau, self.in_flow & moving)
        else:
            new = advance(self.positions, u, self.time, tau, self.flow,
                          in_flow=self.in_flow & moving)
        return np.where(moving[:, None], new, self.positions)

    def _euler_maruyama(self, u: NDArray[np.float64], tau: float,
                        in_flow: NDArray[np.bool_]) -> NDArray[np.float64]:
        """Positions ``tau`` in [0, dt] ahead on this step's Euler-Maruyama path (the
        increments drawn for the step); between sub-step nodes the path is interpolated
        linearly, so ``preview`` is continuous in tau and ``preview(dt)`` is the step."""
        # deferred: the sampling module imports scipy.stats (~1 s cold), which a fleet in a
        # deterministic flow - and ``pe-ros replay --to-rrd`` - never needs
        from ..stochastic.sampling import euler_maruyama_step

        k = self.em_substeps
        h = self.sim.dt / k
        out = self.positions + u * tau           # vehicles the flow does not act on
        if not in_flow.any() or tau <= 0.0:
            return out
        x = self.positions[in_flow]
        ui = u[in_flow]
        frac = min(max(tau / h, 0.0), float(k))
        full = min(int(np.floor(frac + 1e-12)), k)
        for j in range(full):
            x = euler_maruyama_step(self.flow, x, ui, self.time + j * h, h,
                                    self._dw[j][in_flow])
        rest = frac - full
        if rest > 1e-12 and full < k:
            nxt = euler_maruyama_step(self.flow, x, ui, self.time + full * h, h,
                                      self._dw[full][in_flow])
            x = x + rest * (nxt - x)
        out[in_flow] = x
        return out

    def step(self) -> list[Capture]:
        """Advance one dt; returns the captures detected at the new time."""
        self.positions = self.preview(self.sim.dt)
        self.step_index += 1
        if self.stochastic:
            self._draw_increments()
        return self._detect_captures()

    def _detect_captures(self) -> list[Capture]:
        """Every free evader within the capture radius of its nearest pursuer (the first of
        equally near ones) is captured, in declaration order. All evader-pursuer distances at
        once: the same ``np.linalg.norm(..., axis=-1)`` per pair as one evader at a time (a
        Python loop over 250 evaders was a tenth of fleet_sim's time at 1000 vehicles). Above
        ``TREE_PAIRS`` pairs only the evaders a k-d tree finds near a pursuer get their row of
        distances (the 250 x 1000 matrix was half of fleet_sim's time at 1000 vehicles); the
        captures are the same, bit for bit."""
        pursuers = self._pursuers
        found: list[Capture] = []
        free = np.flatnonzero(self._evader & ~self.captured)
        if not len(pursuers) or not len(free):
            return found
        P, E = self.positions[pursuers], self.positions[free]
        rows = np.arange(len(free))
        if len(free) * len(pursuers) > TREE_PAIRS:
            rows = _capture_candidates(P, E, self.sim.capture_radius)
        dist = np.linalg.norm(P[None, :, :] - E[rows][:, None, :], axis=-1)
        nearest = np.argmin(dist, axis=1)
        closest = dist[np.arange(len(rows)), nearest]
        for j in np.flatnonzero(closest < self.sim.capture_radius):
            i, k = int(free[rows[j]]), int(nearest[j])
            self.captured[i] = True
            found.append(Capture(self.time, self.step_index, self.ids[pursuers[k]],
                                 self.ids[i], tuple(self.positions[i].tolist()),
                                 float(closest[j])))
        self.captures.extend(found)
        return found
