"""Read and validate scenario files (YAML) into :class:`pe_ros.core.sim.scenario.Scenario`.

Every problem is reported as ``ScenarioError`` naming the file and the dotted field path,
e.g. ``scenario.yaml: vehicles[2].max_speed: must be a positive number``; the command line
prints that single line and exits non-zero.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from .core.domain import Box, Domain
from .core.flow.expression import ExpressionError
from .core.flow.flow_field import FlowField
from .core.flow.flow_models import FLOW_MODELS, build_flow
from .core.flow.gridded_flow import TIME_OUTSIDE, GriddedFlow, OutsideGridError
from .core.flow.stochastic_flow import (
    AffineDiffusion,
    ConstantDiffusion,
    Diffusion,
    ExpressionDiffusion,
    StochasticFlow,
)
from .core.level_set.settings import PRESETS as LEVEL_SET_PRESETS
from .core.planners import CONTROLLERS as CONTROLLER_TYPES
from .core.planners import MODES as PLANNER_MODES
from .core.relay.multi_target_assignment import LAWS as PLANNER_LAWS
from .core.relay.multi_target_assignment import METHODS as PLANNER_METHODS
from .core.sim.scenario import (
    BEHAVIOURS,
    EVADER,
    PURSUER,
    Behaviour,
    ControllerSettings,
    GridSettings,
    LinearGameSettings,
    PlannerSettings,
    Scenario,
    SimulationSettings,
    VehicleSpec,
)
from .resources import bundled_scenarios
from .wind_files import WindFileError, read_wind_file


class ScenarioError(ValueError):
    """A scenario that cannot be used: ``source`` (file), dotted ``field`` path and ``problem``,
    printed as ``"<source>: <field>: <problem>"``."""

    def __init__(self, source: str, field: str, problem: str) -> None:
        self.source, self.field, self.problem = source, field, problem
        super().__init__(f"{source}: {field}: {problem}")


class _Reader:
    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, field: str, problem: str) -> ScenarioError:
        return ScenarioError(self.source, field, problem)

    def mapping(self, data: Any, field: str) -> dict:
        if not isinstance(data, dict):
            raise self.fail(field, "must be a mapping")
        return data

    def number(self, data: dict, key: str, field: str, *, default: Any = None,
               positive: bool = False, nonneg: bool = False) -> float:
        value = data.get(key, default)
        path = f"{field}.{key}" if field else key
        if value is None:
            raise self.fail(path, "is required")
        if isinstance(value, bool) or not isinstance(value, (int, float)) \
                or not math.isfinite(value):
            raise self.fail(path, f"must be a finite number, got {value!r}")
        if positive and value <= 0:
            raise self.fail(path, f"must be > 0, got {value}")
        if nonneg and value < 0:
            raise self.fail(path, f"must be >= 0, got {value}")
        return float(value)

    def vector(self, value: Any, field: str, dim: int | None = None) -> tuple[float, ...]:
        if not isinstance(value, (list, tuple)) or not value:
            raise self.fail(field, f"must be a list of numbers, got {value!r}")
        out = []
        for k, v in enumerate(value):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise self.fail(f"{field}[{k}]", f"must be a finite number, got {v!r}")
            out.append(float(v))
        if dim is not None and len(out) != dim:
            raise self.fail(field, f"must have {dim} entries, got {len(out)}")
        return tuple(out)


def resolve(name_or_path: str) -> Path:
    """A bundled scenario name or a file path -> existing file."""
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") or p.exists():
        if not p.is_file():
            raise ScenarioError(str(p), "file", "does not exist")
        return p
    known = bundled_scenarios()
    if name_or_path not in known:
        raise ScenarioError(name_or_path, "scenario",
                            f"unknown scenario (bundled: {', '.join(known) or 'none'})")
    return known[name_or_path]


def load(name_or_path: str) -> Scenario:
    """Read and validate a scenario given by bundled name (``demo``) or YAML path. Raises
    :class:`ScenarioError`."""
    path = resolve(name_or_path)
    return parse(path.read_text(), source=str(path))


def parse(text: str, *, source: str = "<scenario>") -> Scenario:
    """Validate scenario YAML ``text`` into a :class:`Scenario`; ``source`` names it in errors.
    Raises :class:`ScenarioError` for invalid YAML, an unknown or missing field, or a bad value."""
    r = _Reader(source)
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else "yaml"
        raise r.fail(where, f"not valid YAML ({getattr(exc, 'problem', exc)})") from None
    data = r.mapping(data, "<top level>")
    unknown = set(data) - {"name", "description", "dimension", "domain", "flow", "vehicles",
                           "simulation", "planner", "grid", "controller",
                           "linear_game"}
    if unknown:
        raise r.fail(sorted(unknown)[0], "unknown field")
    dim = data.get("dimension", 2)
    if dim not in (2, 3):
        raise r.fail("dimension", f"must be 2 or 3, got {dim!r}")
    dom = r.mapping(data.get("domain"), "domain")
    try:
        domain = Box(r.vector(dom.get("lower"), "domain.lower", dim),
                     r.vector(dom.get("upper"), "domain.upper", dim))
    except ValueError as exc:
        if isinstance(exc, ScenarioError):
            raise
        raise r.fail("domain", str(exc).removeprefix("domain: ")) from None

    flow = _flow(r, data.get("flow"), dim, domain)
    domain = Domain.of(domain, flow.obstacles)
    sim = _simulation(r, data.get("simulation", {}))
    drift = flow.drift if isinstance(flow, StochasticFlow) else flow
    if isinstance(drift, GriddedFlow):
        try:
            drift.check_time_covers(sim.t_max)
        except OutsideGridError as exc:
            raise r.fail("flow.file", f"{_wind_path(r, data['flow']['file'])}: {exc}") from None
    planner = r.mapping(data.get("planner", {}), "planner")
    mode = planner.get("mode", "relay")
    if mode not in PLANNER_MODES:
        raise r.fail("planner.mode", f"unknown mode {mode!r} (known: {', '.join(PLANNER_MODES)})")
    law = planner.get("law", "zermelo")
    if law not in PLANNER_LAWS:
        raise r.fail("planner.law", f"unknown law {law!r} (known: {', '.join(PLANNER_LAWS)})")
    method = str(planner.get("method", "II"))
    if method not in PLANNER_METHODS:
        raise r.fail("planner.method", f"must be I or II, got {method!r}")
    unknown = set(planner) - {"mode", "law", "method", "commands", "replan_period",
                              "deviation_tolerance", "guards_join", "level_set_preset",
                              "horizon"}
    if unknown:
        raise r.fail(f"planner.{sorted(unknown)[0]}", "unknown field")
    dp = PlannerSettings()
    preset = planner.get("level_set_preset", dp.level_set_preset)
    if preset not in LEVEL_SET_PRESETS:
        *rest, last = LEVEL_SET_PRESETS
        raise r.fail("planner.level_set_preset", f"must be {', '.join(rest)} or {last}, "
                     f"got {preset!r}")
    guards_join = planner.get("guards_join", dp.guards_join)
    if not isinstance(guards_join, bool):
        raise r.fail("planner.guards_join", "must be true or false")
    reach = dict(
        replan_period=r.number(planner, "replan_period", "planner",
                               default=dp.replan_period, positive=True),
        deviation_tolerance=r.number(planner, "deviation_tolerance", "planner",
                                     default=dp.deviation_tolerance, positive=True),
        horizon=r.number(planner, "horizon", "planner", default=dp.horizon, positive=True),
        guards_join=guards_join, level_set_preset=preset)
    grid = r.mapping(data.get("grid", {}), "grid")
    shape = grid.get("shape", [21] * dim)
    if not (isinstance(shape, list) and len(shape) == dim
            and all(isinstance(s, int) and not isinstance(s, bool) and 2 <= s <= 512
                    for s in shape)):
        raise r.fail("grid.shape", f"must be {dim} integers in [2, 512], got {shape!r}")
    grid_settings = GridSettings(tuple(shape), r.number(grid, "publish_period", "grid",
                                                        default=0.5, positive=True))
    vehicles = _vehicles(r, data.get("vehicles"), dim, domain)
    controller = _controller(r, data.get("controller", {}), vehicles)
    commands = planner.get("commands", True)
    if not isinstance(commands, bool):
        raise r.fail("planner.commands", "must be true or false")
    if controller.kind == "none" and not commands:
        raise r.fail("planner.commands", "false needs a controller to steer the pursuers")
    name = data.get("name", Path(source).stem)
    if not isinstance(name, str) or not name:
        raise r.fail("name", "must be a non-empty string")
    return Scenario(
        name=name, dimension=dim, domain=domain, flow=flow, vehicles=vehicles,
        simulation=sim,
        planner=PlannerSettings(mode=mode, law=law, method=method, commands=commands, **reach),
        grid=grid_settings, controller=controller,
        linear_game=_linear_game(r, data.get("linear_game", {})),
        description=str(data.get("description", "")), source=source,
    )


def _flow(r: _Reader, data: Any, dim: int, domain: Box) -> FlowField:
    """The scenario's flow model, built once here (every consumer gets this object).

    A ``gridded`` model's ``file`` is read relative to the scenario file's folder (the
    working directory for YAML text without a file); its grid must cover the domain."""
    data = r.mapping(data, "flow")
    model = data.get("model")
    if model not in FLOW_MODELS:
        raise r.fail("flow.model", f"unknown model {model!r} (known: {', '.join(FLOW_MODELS)})")
    params = {k: v for k, v in data.items() if k not in ("model", "diffusion")}
    if model == "gridded":
        file = params.get("file")
        if file is not None and not (isinstance(file, str) and file):
            raise r.fail("flow.file", f"must be the path of a .nc or .npz file, got {file!r}")
        if file is not None:
            params["file"] = _wind_path(r, file)
        when = params.get("time_outside", "error")
        if when not in TIME_OUTSIDE:
            *rest, last = TIME_OUTSIDE
            raise r.fail("flow.time_outside", f"must be {', '.join(rest)} or {last}, "
                         f"got {when!r}")
    try:
        flow = build_flow(model, params, read_samples=read_wind_file)
    except KeyError as exc:
        raise r.fail(f"flow.{exc.args[0]}", f"is required for model {model}") from None
    except ExpressionError as exc:
        raise r.fail("flow.velocity", str(exc)) from None
    except WindFileError as exc:
        raise r.fail("flow.file", str(exc)) from None
    except (ValueError, TypeError) as exc:
        raise r.fail("flow", str(exc)) from None
    if flow.dimension != dim:
        raise r.fail("flow", f"is {flow.dimension}D but dimension is {dim}")
    if isinstance(flow, GriddedFlow):
        try:
            flow.check_covers(domain)
        except OutsideGridError as exc:
            raise r.fail("flow.file", f"{params['file']}: {exc}") from None
    if "diffusion" in data:
        diffusion = _diffusion(r, data["diffusion"], dim)
        # G must be finite where the vehicles can be: sampled on an 11^d grid of the domain
        # at t = 0 (an expression such as 1/(x - 5) passes at the origin and would put NaN
        # into every trajectory that comes near x = 5)
        axes = [np.linspace(lo, hi, 11) for lo, hi in zip(domain.lower, domain.upper)]
        nodes = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, dim)
        values = diffusion.matrix(nodes, 0.0)
        bad = ~np.all(np.isfinite(values), axis=(-2, -1))
        if bad.any():
            raise r.fail("flow.diffusion", f"G is not finite at {nodes[bad][0].tolist()} "
                         "(inside the domain, t = 0)")
        flow = StochasticFlow(flow, diffusion)
    return flow


DIFFUSION_MODELS = {"constant": ("B",), "affine": ("G0", "G1"), "expression": ("G",)}


def _diffusion(r: _Reader, data: Any, dim: int) -> Diffusion:
    """``flow.diffusion``: G of a stochastic flow W = F dt + G dw (eq. 126), d x m.

    ``{model: constant, B: d x m}`` | ``{model: affine, G0: d x m, G1: d x m x d}``
    (G_ij = G0_ij + sum_k G1_ijk X_k) | ``{model: expression, G: d x m expressions in
    x, y[, z], t}``."""
    f = "flow.diffusion"
    data = r.mapping(data, f)
    model = data.get("model")
    if model not in DIFFUSION_MODELS:
        raise r.fail(f"{f}.model", f"unknown diffusion model {model!r} "
                     f"(known: {', '.join(DIFFUSION_MODELS)})")
    keys = DIFFUSION_MODELS[model]
    unknown = set(data) - {"model", *keys}
    if unknown:
        raise r.fail(f"{f}.{sorted(unknown)[0]}", f"unknown field for model {model}")
    for key in keys:
        if key not in data:
            raise r.fail(f"{f}.{key}", f"is required for diffusion model {model}")
    if model == "expression":
        entries = data["G"]
        if not (isinstance(entries, list) and len(entries) == dim
                and all(isinstance(row, list) and row for row in entries)):
            raise r.fail(f"{f}.G", f"must be {dim} rows of expressions (d x m), got "
                         f"{entries!r}")
        try:
            return ExpressionDiffusion(entries)
        except ValueError as exc:          # ExpressionError included
            raise r.fail(f"{f}.G", str(exc)) from None
    arrays = {key: _numbers(r, data[key], f"{f}.{key}") for key in keys}
    first = arrays[keys[0]]
    if first.ndim != 2 or first.shape[0] != dim or first.shape[1] < 1:
        raise r.fail(f"{f}.{keys[0]}", f"must be a {dim} x m matrix (m >= 1), got shape "
                     f"{list(first.shape)}")
    try:
        if model == "constant":
            return ConstantDiffusion(arrays["B"])
        return AffineDiffusion(arrays["G0"], arrays["G1"])
    except ValueError as exc:
        key = "G1" if "G1" in str(exc) else keys[0]
        raise r.fail(f"{f}.{key}", str(exc)) from None


def _numbers(r: _Reader, value: Any, field: str) -> np.ndarray:
    """A nested list of finite numbers (a matrix or a 3-index array) -> array."""
    def check(v: Any, path: str) -> None:
        if isinstance(v, list):
            if not v:
                raise r.fail(path, "must not be empty")
            for k, item in enumerate(v):
                check(item, f"{path}[{k}]")
        elif isinstance(v, bool) or not isinstance(v, (int, float)):
            raise r.fail(path, f"must be a number, got {v!r}")
        elif not math.isfinite(v):
            raise r.fail(path, f"must be finite, got {v!r}")

    if not isinstance(value, list):
        raise r.fail(field, f"must be a nested list of numbers, got {value!r}")
    check(value, field)
    try:
        return np.array(value, dtype=float)
    except ValueError:
        raise r.fail(field, "rows of different lengths (not a matrix)") from None


def _wind_path(r: _Reader, file: str) -> str:
    return str(Path(r.source).parent / Path(file).expanduser())


def _simulation(r: _Reader, data: Any) -> SimulationSettings:
    data = r.mapping(data, "simulation")
    unknown = set(data) - set(SimulationSettings.__dataclass_fields__)
    if unknown:
        raise r.fail(f"simulation.{sorted(unknown)[0]}", "unknown field")
    d = SimulationSettings()
    lockstep = data.get("lockstep", d.lockstep)
    if not isinstance(lockstep, bool):
        raise r.fail("simulation.lockstep", "must be true or false")
    return SimulationSettings(
        dt=r.number(data, "dt", "simulation", default=d.dt, positive=True),
        t_max=r.number(data, "t_max", "simulation", default=d.t_max, positive=True),
        capture_radius=r.number(data, "capture_radius", "simulation",
                                default=d.capture_radius, positive=True),
        real_time_factor=r.number(data, "real_time_factor", "simulation",
                                  default=d.real_time_factor, nonneg=True),
        lockstep=lockstep,
        lockstep_timeout=r.number(data, "lockstep_timeout", "simulation",
                                  default=d.lockstep_timeout, positive=True),
        command_timeout=r.number(data, "command_timeout", "simulation",
                                 default=d.command_timeout, positive=True),
        seed=_seed(r, data.get("seed", d.seed)),
    )


def _seed(r: _Reader, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise r.fail("simulation.seed", f"must be an integer >= 0, got {value!r}")
    return value


def _linear_game(r: _Reader, data: Any) -> LinearGameSettings:
    data = r.mapping(data, "linear_game")
    unknown = set(data) - {"half_width", "resolution", "horizon"}
    if unknown:
        raise r.fail(f"linear_game.{sorted(unknown)[0]}", "unknown field")
    d = LinearGameSettings()
    res = data.get("resolution", d.resolution)
    if isinstance(res, bool) or not isinstance(res, int) or not 11 <= res <= 1001:
        raise r.fail("linear_game.resolution", f"must be an integer in [11, 1001], got {res!r}")
    return LinearGameSettings(
        half_width=r.number(data, "half_width", "linear_game", default=d.half_width,
                            positive=True),
        resolution=res,
        horizon=r.number(data, "horizon", "linear_game", default=d.horizon, positive=True),
    )


CONTROLLERS = ("none", *CONTROLLER_TYPES)


def _controller(r: _Reader, data: Any, vehicles: tuple[VehicleSpec, ...]) -> ControllerSettings:
    data = r.mapping(data, "controller")
    unknown = set(data) - {"type", "horizon", "period", "n_steps", "iterations", "gamma",
                           "optimal_evaders"}
    if unknown:
        raise r.fail(f"controller.{sorted(unknown)[0]}", "unknown field")
    kind = data.get("type", "none")
    if kind not in CONTROLLERS:
        raise r.fail("controller.type", f"unknown controller {kind!r} "
                     f"(known: {', '.join(CONTROLLERS)})")
    d = ControllerSettings()
    ints = {}
    for key in ("n_steps", "iterations"):
        v = data.get(key, getattr(d, key))
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise r.fail(f"controller.{key}", f"must be a positive integer, got {v!r}")
        ints[key] = v
    evaders = data.get("optimal_evaders", [])
    known = {v.id for v in vehicles if v.role == EVADER}
    if not isinstance(evaders, list) or any(e not in known for e in evaders):
        raise r.fail("controller.optimal_evaders", f"must list evader ids (known: "
                     f"{', '.join(sorted(known))})")
    for v in vehicles:
        if v.id in evaders and v.behaviour.kind != "external":
            raise r.fail("controller.optimal_evaders",
                         f"{v.id} must have behaviour 'external' to be steered")
    return ControllerSettings(
        kind=kind,
        horizon=r.number(data, "horizon", "controller", default=d.horizon, positive=True),
        period=r.number(data, "period", "controller", default=d.period, positive=True),
        gamma=r.number(data, "gamma", "controller", default=d.gamma, positive=True),
        optimal_evaders=tuple(evaders), **ints,
    )


def _vehicles(r: _Reader, data: Any, dim: int, domain: Box) -> tuple[VehicleSpec, ...]:
    if not isinstance(data, list) or not data:
        raise r.fail("vehicles", "must be a non-empty list")
    out: list[VehicleSpec] = []
    seen: set[str] = set()
    for k, item in enumerate(data):
        f = f"vehicles[{k}]"
        item = r.mapping(item, f)
        vid = item.get("id")
        if not isinstance(vid, str) or not vid.isidentifier():
            raise r.fail(f"{f}.id", f"must be an identifier-like string, got {vid!r}")
        if vid in seen:
            raise r.fail(f"{f}.id", f"duplicate id {vid!r}")
        seen.add(vid)
        role = item.get("role")
        if role not in (PURSUER, EVADER):
            raise r.fail(f"{f}.role", f"must be 'pursuer' or 'evader', got {role!r}")
        pos = r.vector(item.get("position"), f"{f}.position", dim)
        if not bool(domain.contains(pos)):
            raise r.fail(f"{f}.position", f"{list(pos)} is outside the domain")
        speed = r.number(item, "max_speed", f, positive=True)
        beh = _behaviour(r, item.get("behaviour", {"type": "external"}), f"{f}.behaviour", dim,
                         role)
        in_flow = item.get("affected_by_flow", True)
        if not isinstance(in_flow, bool):
            raise r.fail(f"{f}.affected_by_flow", "must be true or false")
        out.append(VehicleSpec(vid, role, pos, speed, beh, in_flow))
    if not any(v.role == PURSUER for v in out):
        raise r.fail("vehicles", "needs at least one pursuer")
    if not any(v.role == EVADER for v in out):
        raise r.fail("vehicles", "needs at least one evader")
    return tuple(out)


def _behaviour(r: _Reader, data: Any, f: str, dim: int, role: str) -> Behaviour:
    if isinstance(data, str):
        data = {"type": data}
    data = r.mapping(data, f)
    kind = data.get("type", "external")
    if kind not in BEHAVIOURS:
        raise r.fail(f"{f}.type", f"unknown behaviour {kind!r} (known: {', '.join(BEHAVIOURS)})")
    if role == PURSUER and kind != "external":
        raise r.fail(f"{f}.type", "pursuers are always driven by the planner ('external')")
    if kind == "fixed_velocity":
        return Behaviour(kind, velocity=r.vector(data.get("velocity"), f"{f}.velocity", dim))
    if kind == "constant_bearing":
        if dim == 2:
            return Behaviour(kind, bearing=r.number(data, "bearing", f))
        direction = r.vector(data.get("direction"), f"{f}.direction", 3)
        if math.hypot(*direction) == 0:
            raise r.fail(f"{f}.direction", "must not be zero")
        return Behaviour(kind, direction=direction)
    return Behaviour(kind)
