"""Problem data of a live or offline run, as frozen dataclasses.

A scenario file (``config/scenarios/*.yaml``) is parsed and validated at the edge
(:mod:`pe_ros.scenario_file`) into these objects; the core and the nodes only see them.
The scenario carries its flow already built (one :class:`FlowField` object) and its
:class:`~pe_ros.core.domain.Domain` (box and obstacles, the flow's solid regions included),
so every consumer gets the same objects instead of rebuilding them.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from ..domain import Domain
from ..flow.flow_field import FlowField

PURSUER = "pursuer"
EVADER = "evader"

#: evader behaviours built into the fleet simulator
BEHAVIOURS = ("fixed_velocity", "constant_bearing", "stationary", "external")


@dataclass(frozen=True)
class Behaviour:
    """How a vehicle not driven by the planner moves.

    * ``fixed_velocity``: u = ``velocity`` (clamped to max speed).
    * ``constant_bearing``: u = max_speed * [cos(bearing), sin(bearing)] (2D) or
      max_speed * ``direction`` / |direction| (3D).
    * ``stationary``: does not move at all (a moored target; the flow does not act on it).
    * ``external``: u from ``<id>/cmd_vel`` like a pursuer.
    """

    kind: str = "external"
    velocity: tuple[float, ...] | None = None
    bearing: float | None = None
    direction: tuple[float, ...] | None = None


@dataclass(frozen=True)
class VehicleSpec:
    """One vehicle of a scenario: its role, start ``X(0)``, speed bound and behaviour.

    ``max_speed`` bounds the control: ``u_bar`` of a pursuer (eq. 4), ``q_bar`` of a
    chapter 2 target (eq. 6) or ``v_bar`` of an evader (eq. 81). With ``affected_by_flow``
    it moves by ``dX/dt = u + w(X, t)`` (eq. 1), otherwise by ``dX/dt = u`` like the
    chapter 2 targets; ``behaviour`` gives ``u`` when the planner does not steer it.
    """

    id: str
    role: str                         # "pursuer" | "evader"
    position: tuple[float, ...]       # [m]
    max_speed: float                  # [m/s]
    behaviour: Behaviour = field(default_factory=Behaviour)
    affected_by_flow: bool = True     # chapter 2 targets are not (eq. 6)


@dataclass(frozen=True)
class SimulationSettings:
    """The fixed-step closed loop: step, time limit, capture radius and live pacing.

    An evader is captured within ``capture_radius`` of a pursuer (the ``epsilon``
    of the capture time ``T_c``, section 2.3). ``seed`` fixes the noise of a stochastic
    flow (eq. 126): the same seed gives the same run, each vehicle its own noise stream.
    """

    dt: float = 0.05                  # fixed step [s]
    t_max: float = 30.0               # time limit [s]
    capture_radius: float = 0.1       # [m]
    real_time_factor: float = 1.0     # sim seconds per wall second; 0 = as fast as possible
    lockstep: bool = True             # wait for fresh commands before each step
    lockstep_timeout: float = 2.0     # wall seconds to wait before stepping anyway
    command_timeout: float = 0.5      # sim seconds after which a stale command becomes u = 0
    seed: int = 0                     # noise of a stochastic flow (numpy SeedSequence)


@dataclass(frozen=True)
class PlannerSettings:
    """Which planner assigns and steers the pursuers, and its options.

    ``mode`` is a key of :data:`pe_ros.core.planners.MODES`: ``relay`` (section 2.3),
    ``zvd`` (sections 2.4-2.6) or ``reachability`` (chapter 4), whose fields become a
    :class:`~pe_ros.core.capture_game.reachability_planner.ReachabilityPlannerSettings`
    (:func:`~pe_ros.core.planners.reachability_settings`).
    """

    mode: str = "relay"               # "relay": section 2.3; "zvd": sections 2.4-2.6
    law: str = "zermelo"              # "zermelo" (eqs. 8-9) or "rols" (eqs. 13-14)
    method: str = "II"                # zvd mode, several targets: Method I or II (2.6)
    # reachability mode (chapter 4), see pe_ros.core.capture_game.reachability_planner
    replan_period: float = 0.5        # sim seconds between replans
    deviation_tolerance: float = 0.2  # [m] evader off its predicted path -> replan
    guards_join: bool = False
    level_set_preset: str = "fast"
    horizon: float = 10.0             # [s]
    commands: bool = True             # False: assignments only, a controller steers


@dataclass(frozen=True)
class ControllerSettings:
    """A receding-horizon controller node steering assigned pursuers (chapters 7-8).

    ``kind``: "none" or "gtddp". ``optimal_evaders``: evader ids the controller also steers
    with the maximising control; every other evader keeps its behaviour.
    """

    kind: str = "none"
    horizon: float = 2.0              # [s]
    period: float = 0.1               # sim seconds between re-solves
    n_steps: int = 40                 # time steps of the horizon
    iterations: int = 3               # GT-DDP iterations per solve (warm-started)
    gamma: float = 0.8                # Algorithm 2 step multiplier
    optimal_evaders: tuple[str, ...] = ()


@dataclass(frozen=True)
class GridSettings:
    """The flow server's published sample grid."""

    shape: tuple[int, ...] = (21, 21)
    publish_period: float = 0.5       # sim seconds between re-publications of a varying field


@dataclass(frozen=True)
class LinearGameSettings:
    """Window and resolution of the chapter 3 zone analysis (relative coordinates)."""

    half_width: float = 0.5           # zones on [-hw, hw]^2 [m]
    resolution: int = 101             # grid nodes per axis
    horizon: float = 10.0             # simulation horizon of the optimal play [s]


@dataclass(frozen=True)
class Scenario:
    """One run's problem data: domain, flow, vehicles and the settings of every node.

    ``dimension`` is 2 or 3 and must match the flow's; ``domain`` holds the box and its
    obstacles (a plain :class:`~pe_ros.core.domain.Box` is taken with the flow's own).
    """

    name: str
    dimension: int
    domain: Domain                    # a plain Box is taken with the flow's obstacles
    flow: FlowField
    vehicles: tuple[VehicleSpec, ...]
    simulation: SimulationSettings = field(default_factory=SimulationSettings)
    planner: PlannerSettings = field(default_factory=PlannerSettings)
    grid: GridSettings = field(default_factory=GridSettings)
    controller: ControllerSettings = field(default_factory=ControllerSettings)
    linear_game: LinearGameSettings = field(default_factory=LinearGameSettings)
    description: str = ""
    source: str = ""                  # file it came from, for messages

    def __post_init__(self) -> None:
        if not isinstance(self.domain, Domain):
            object.__setattr__(self, "domain", Domain.of(self.domain, self.flow.obstacles))
        if self.flow.dimension != self.dimension:
            raise ValueError(f"flow is {self.flow.dimension}D but the scenario is "
                             f"{self.dimension}D")

    @property
    def pursuers(self) -> tuple[VehicleSpec, ...]:
        return tuple(v for v in self.vehicles if v.role == PURSUER)

    @property
    def evaders(self) -> tuple[VehicleSpec, ...]:
        return tuple(v for v in self.vehicles if v.role == EVADER)

    def with_pursuers(self, ids: tuple[str, ...] | list[str]) -> Scenario:
        """The same scenario with only the listed pursuers (all evaders kept)."""
        unknown = set(ids) - {v.id for v in self.pursuers}
        if unknown:
            raise ValueError(f"no such pursuer(s): {sorted(unknown)}")
        kept = tuple(v for v in self.vehicles if v.role == EVADER or v.id in ids)
        return replace(self, vehicles=kept, name=f"{self.name}[{','.join(ids)}]")
