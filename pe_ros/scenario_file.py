"""Read and validate scenario files (YAML) into :class:`pe_ros.core.sim.scenario.Scenario`.

Every problem is reported as ``ScenarioError`` naming the file and the dotted field path,
e.g. ``scenario.yaml: vehicles[2].max_speed: must be a positive number``; the command line
prints that single line and exits non-zero.

Limits (issue 15: no file can crash, hang or exhaust the loader): the file is UTF-8 text of
at most :data:`MAX_FILE_BYTES`; YAML aliases/anchors are refused and nesting is at most
:data:`MAX_YAML_DEPTH` levels; every key at every level must be known (the error lists the
valid ones); numbers are finite and at most :data:`MAX_ABS` in magnitude;
``dt >= MIN_DT``, ``t_max / dt <= MAX_STEPS``; periods and timeouts ``>= MIN_PERIOD``;
at most :data:`MAX_VEHICLES` vehicles with ids that are ROS names (:data:`ID_PATTERN`);
``max_speed * dt`` and ``capture_radius`` below the domain's diagonal; a fixed evader
velocity at most ``VELOCITY_SLACK`` above its ``max_speed``; expression flows are sampled
on a grid of the domain and times in ``[0, t_max]`` and refused if not finite there (or
faster than a stated ``speed_bound``); expression sizes are bounded in
:mod:`pe_ros.core.flow.expression`. Arithmetic errors while building become the one-line
error naming the field.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from .core.domain import Box, Domain
from .core.flow.expression import ExpressionError
from .core.flow.expression_flow import ExpressionFlow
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

#: largest scenario file [bytes]
MAX_FILE_BYTES = 4_000_000
#: deepest YAML nesting (mappings and lists)
MAX_YAML_DEPTH = 32
#: largest magnitude of any number in a scenario
MAX_ABS = 1e9
#: smallest simulation step [s]
MIN_DT = 1e-6
#: most simulation steps, t_max / dt
MAX_STEPS = 10**7
#: smallest period or timeout (publish, replan, controller, lockstep, command) [s]
MIN_PERIOD = 1e-3
#: most vehicles
MAX_VEHICLES = 10_000
#: a vehicle id: a ROS name token (letters, digits, underscore; no leading digit; <= 64)
ID_PATTERN = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,63}")
#: relative excess of a fixed evader velocity over its max_speed accepted (then clamped):
#: demo.yaml's [-0.4, -0.5] is 0.6403 for max_speed 0.64
VELOCITY_SLACK = 0.01
#: a vehicle's keys
VEHICLE_KEYS = ("id", "role", "position", "max_speed", "behaviour", "affected_by_flow")
#: the keys of each behaviour type (besides ``type``)
BEHAVIOUR_KEYS = {"fixed_velocity": ("velocity",), "constant_bearing": ("bearing", "direction"),
                  "stationary": (), "external": ()}
#: each analytic flow model's keys (besides ``model`` and ``diffusion``); channel and
#: gridded check theirs where they are built
FLOW_KEYS = {"uniform": ("velocity",), "uniform_time_varying": ("velocity", "speed_bound"),
             "affine": ("A", "center", "gamma"), "rankine": ("w0", "singularities"),
             "hurricane": ("A", "center", "height"), "expression": ("velocity", "speed_bound")}
SINGULARITY_KEYS = ("center", "radius", "A")
TOP_KEYS = ("name", "description", "dimension", "domain", "flow", "vehicles", "simulation",
            "planner", "grid", "controller", "linear_game")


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

    def keys(self, data: dict, valid: Any, field: str, what: str = "") -> None:
        """Unknown keys of ``data`` are an error listing the ``valid`` ones."""
        unknown = sorted(map(str, set(data) - set(valid)))
        if unknown:
            where = f"{field}.{unknown[0]}" if field else unknown[0]
            raise self.fail(where, f"unknown field{what} (valid: {', '.join(valid)})")

    def number(self, data: dict, key: str, field: str, *, default: Any = None,
               positive: bool = False, nonneg: bool = False) -> float:
        value = data.get(key, default)
        path = f"{field}.{key}" if field else key
        if value is None:
            raise self.fail(path, "is required")
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(path, f"must be a finite number, got {_short(value)}")
        value = self.bounded(value, path)
        if positive and value <= 0:
            raise self.fail(path, f"must be > 0, got {value}")
        if nonneg and value < 0:
            raise self.fail(path, f"must be >= 0, got {value}")
        return float(value)

    def bounded(self, value: int | float, path: str) -> float:
        """``value`` as a float, finite and at most :data:`MAX_ABS` in magnitude."""
        try:
            x = float(value)
        except OverflowError:
            x = math.inf
        if not math.isfinite(x):
            raise self.fail(path, f"must be a finite number, got {_short(value)}")
        if abs(x) > MAX_ABS:
            raise self.fail(path, f"must be at most {MAX_ABS:g} in magnitude, got {x:g}")
        return x

    def vector(self, value: Any, field: str, dim: int | None = None) -> tuple[float, ...]:
        if not isinstance(value, (list, tuple)) or not value:
            raise self.fail(field, f"must be a list of numbers, got {_short(value)}")
        if dim is not None and len(value) != dim:
            raise self.fail(field, f"must have {dim} entries, got {len(value)}")
        out = []
        for k, v in enumerate(value):
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise self.fail(f"{field}[{k}]", f"must be a finite number, got {_short(v)}")
            out.append(self.bounded(v, f"{field}[{k}]"))
        if dim is not None and len(out) != dim:
            raise self.fail(field, f"must have {dim} entries, got {len(out)}")
        return tuple(out)


def _short(value: Any) -> str:
    """``repr`` cut to 60 characters (a 400-digit number must not fill the error line)."""
    text = repr(value) if not isinstance(value, int) or abs(value) < 10**40 \
        else f"an integer of {len(str(abs(value)))} digits"
    return text if len(text) <= 60 else text[:57] + "..."


def resolve(name_or_path: str) -> Path:
    """A bundled scenario name or a file path -> existing file."""
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") or p.exists():
        if p.is_dir():
            raise ScenarioError(str(p), "file", "is a directory, not a scenario file")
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
    try:
        size = path.stat().st_size
        if size > MAX_FILE_BYTES:
            raise ScenarioError(str(path), "file", f"{size} bytes, more than {MAX_FILE_BYTES}")
        raw = path.read_bytes()
    except OSError as exc:
        raise ScenarioError(str(path), "file", f"cannot read ({exc.strerror})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(str(path), "file", f"not UTF-8 text (byte 0x{raw[exc.start]:02x} "
                            f"at offset {exc.start})") from None
    return parse(text, source=str(path))


def parse(text: str, *, source: str = "<scenario>") -> Scenario:
    """Validate scenario YAML ``text`` into a :class:`Scenario`; ``source`` names it in errors.
    Raises :class:`ScenarioError` for invalid YAML, an unknown or missing field, or a bad value."""
    r = _Reader(source)
    if len(text) > MAX_FILE_BYTES:
        raise r.fail("file", f"{len(text)} characters, more than {MAX_FILE_BYTES}")
    try:
        _check_yaml_events(r, text)
        data = yaml.load(text, Loader=_LOADER)   # noqa: S506 - a safe loader (C or Python)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else "yaml"
        raise r.fail(where, f"not valid YAML ({getattr(exc, 'problem', exc)})") from None
    data = r.mapping(data, "<top level>")
    r.keys(data, TOP_KEYS, "")
    dim = data.get("dimension", 2)
    if isinstance(dim, bool) or not isinstance(dim, int) or dim not in (2, 3):
        raise r.fail("dimension", f"must be 2 or 3, got {_short(dim)}")
    dom = r.mapping(data.get("domain"), "domain")
    try:
        domain = Box(r.vector(dom.get("lower"), "domain.lower", dim),
                     r.vector(dom.get("upper"), "domain.upper", dim))
    except ValueError as exc:
        if isinstance(exc, ScenarioError):
            raise
        raise r.fail("domain", str(exc).removeprefix("domain: ")) from None

    box = domain
    diagonal = float(np.linalg.norm(np.subtract(box.upper, box.lower)))
    sim = _simulation(r, data.get("simulation", {}), diagonal)
    flow = _flow(r, data.get("flow"), dim, domain)
    _check_flow_samples(r, flow, data.get("flow"), box, sim.t_max)
    domain = Domain.of(domain, flow.obstacles)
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
    r.keys(planner, ("mode", "law", "method", "commands", "replan_period",
                     "deviation_tolerance", "guards_join", "level_set_preset", "horizon"),
           "planner")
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
        replan_period=_period(r, planner, "replan_period", "planner", dp.replan_period),
        deviation_tolerance=r.number(planner, "deviation_tolerance", "planner",
                                     default=dp.deviation_tolerance, positive=True),
        horizon=r.number(planner, "horizon", "planner", default=dp.horizon, positive=True),
        guards_join=guards_join, level_set_preset=preset)
    grid = r.mapping(data.get("grid", {}), "grid")
    r.keys(grid, ("shape", "publish_period"), "grid")
    shape = grid.get("shape", [21] * dim)
    if not (isinstance(shape, list) and len(shape) == dim
            and all(isinstance(s, int) and not isinstance(s, bool) and 2 <= s <= 512
                    for s in shape)):
        raise r.fail("grid.shape", f"must be {dim} integers in [2, 512], got {_short(shape)}")
    grid_settings = GridSettings(tuple(shape), _period(r, grid, "publish_period", "grid", 0.5))
    vehicles = _vehicles(r, data.get("vehicles"), dim, domain, diagonal / sim.dt)
    controller = _controller(r, data.get("controller", {}), vehicles)
    commands = planner.get("commands", True)
    if not isinstance(commands, bool):
        raise r.fail("planner.commands", "must be true or false")
    if controller.kind == "none" and not commands:
        raise r.fail("planner.commands", "false needs a controller to steer the pursuers")
    name = data.get("name", Path(source).stem)
    if not isinstance(name, str) or not name:
        raise r.fail("name", "must be a non-empty string")
    description = data.get("description", "")
    if not isinstance(description, (str, int, float)):
        raise r.fail("description", f"must be text, got {_short(description)}")
    return Scenario(
        name=name, dimension=dim, domain=domain, flow=flow, vehicles=vehicles,
        simulation=sim,
        planner=PlannerSettings(mode=mode, law=law, method=method, commands=commands, **reach),
        grid=grid_settings, controller=controller,
        linear_game=_linear_game(r, data.get("linear_game", {})),
        description=str(description), source=source,
    )


_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
#: most YAML values (10 000 vehicles of ~15 values each fit; PyYAML builds ~30 000 values
#: a second, so this also bounds the time of the load)
MAX_YAML_NODES = 300_000


def _check_yaml_events(r: _Reader, text: str) -> None:
    """Refuse aliases (a billion-laughs bomb expands 9^9-fold in a few lines), nesting deeper
    than :data:`MAX_YAML_DEPTH` (the composer recurses per level) and more than
    :data:`MAX_YAML_NODES` nodes, from the event stream, before anything is built."""
    depth = nodes = 0
    for event in yaml.parse(text, Loader=_LOADER):
        if isinstance(event, yaml.AliasEvent) or getattr(event, "anchor", None):
            line = event.start_mark.line + 1
            raise r.fail(f"line {line}", "YAML anchors and aliases (&name, *name) are not "
                         "allowed")
        if isinstance(event, (yaml.ScalarEvent, yaml.CollectionStartEvent)):
            nodes += 1
            if nodes > MAX_YAML_NODES:
                raise r.fail(f"line {event.start_mark.line + 1}",
                             f"more than {MAX_YAML_NODES} YAML values")
        if isinstance(event, yaml.CollectionStartEvent):
            depth += 1
            if depth > MAX_YAML_DEPTH:
                raise r.fail(f"line {event.start_mark.line + 1}",
                             f"nested deeper than {MAX_YAML_DEPTH} levels")
        elif isinstance(event, yaml.CollectionEndEvent):
            depth -= 1


def _period(r: _Reader, data: dict, key: str, field: str, default: float) -> float:
    value = r.number(data, key, field, default=default, positive=True)
    if value < MIN_PERIOD:
        raise r.fail(f"{field}.{key}", f"must be >= {MIN_PERIOD:g} s, got {value:g}")
    return value


def _check_numbers(r: _Reader, value: Any, path: str, text: bool = False) -> None:
    """Every leaf of a nested flow parameter a number, finite and at most :data:`MAX_ABS`
    (``text``: or an expression string; numpy would turn ``"1e308"`` into a number)."""
    if isinstance(value, dict):
        for k, v in value.items():
            _check_numbers(r, v, f"{path}.{k}", text)
    elif isinstance(value, list):
        for k, v in enumerate(value):
            _check_numbers(r, v, f"{path}[{k}]", text)
    elif isinstance(value, (int, float)) and not isinstance(value, bool):
        r.bounded(value, path)
    elif not (text and isinstance(value, str)):
        raise r.fail(path, f"must be a number, got {_short(value)}")


def _check_flow_samples(r: _Reader, flow: FlowField, data: Any, box: Box,
                        t_max: float) -> None:
    """An expression flow must be finite on an 11^d grid of the domain at 101 times in
    [0, t_max] (``1/(t - 1)`` is refused, not turned into NaN at t = 1), and no faster there
    than its stated ``speed_bound``. A sample grid, not a proof: a singularity between its
    nodes is not seen."""
    drift = flow.drift if isinstance(flow, StochasticFlow) else flow
    if not isinstance(drift, ExpressionFlow):
        return
    dim = drift.dimension
    axes = [np.linspace(lo, hi, 11) for lo, hi in zip(box.lower, box.upper)]
    nodes = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, dim)
    fastest = 0.0
    for t in np.linspace(0.0, t_max, 101):
        try:
            with np.errstate(all="ignore"):
                w = np.asarray(drift.velocity(nodes, float(t)), dtype=float)
        except (ArithmeticError, ValueError, MemoryError, RecursionError) as exc:
            raise r.fail("flow.velocity", f"cannot be evaluated at t = {t:g} "
                         f"({type(exc).__name__})") from None
        bad = ~np.all(np.isfinite(w), axis=-1)
        if bad.any():
            raise r.fail("flow.velocity", f"is not finite at {nodes[bad][0].tolist()}, "
                         f"t = {t:g} (sampled on an 11^{dim} grid of the domain, 101 times)")
        fastest = max(fastest, float(np.max(np.linalg.norm(w, axis=-1))))
    bound = data.get("speed_bound")
    if bound is not None and fastest > float(bound) * (1 + 1e-9):
        raise r.fail("flow.speed_bound", f"{bound:g} is below the flow's speed "
                     f"{fastest:.6g} sampled in the domain")


def _flow(r: _Reader, data: Any, dim: int, domain: Box) -> FlowField:
    """The scenario's flow model, built once here (every consumer gets this object).

    A ``gridded`` model's ``file`` is read relative to the scenario file's folder (the
    working directory for YAML text without a file); its grid must cover the domain."""
    data = r.mapping(data, "flow")
    model = data.get("model")
    if model not in FLOW_MODELS:
        raise r.fail("flow.model", f"unknown model {model!r} (known: {', '.join(FLOW_MODELS)})")
    params = {k: v for k, v in data.items() if k not in ("model", "diffusion")}
    if model in FLOW_KEYS:
        for k, v in params.items():
            _check_numbers(r, v, f"flow.{k}", text=k == "velocity" and model in (
                "expression", "uniform_time_varying"))
    if model == "rankine":
        sings = params.get("singularities")
        if not isinstance(sings, list) or not sings:
            raise r.fail("flow.singularities", "must be a non-empty list")
        if len(sings) > 1000:
            raise r.fail("flow.singularities", f"at most 1000, got {len(sings)}")
        for k, sing in enumerate(sings):
            r.keys(r.mapping(sing, f"flow.singularities[{k}]"), SINGULARITY_KEYS,
                   f"flow.singularities[{k}]")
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
    except (ArithmeticError, RecursionError, MemoryError) as exc:
        where = "flow.velocity" if model in ("expression", "uniform_time_varying") else "flow"
        raise r.fail(where, f"cannot be evaluated ({type(exc).__name__}: {exc})") from None
    if model in FLOW_KEYS:      # after building: a missing key is named first
        r.keys(params, FLOW_KEYS[model], "flow", f" for model {model}")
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


def _simulation(r: _Reader, data: Any, diagonal: float) -> SimulationSettings:
    data = r.mapping(data, "simulation")
    r.keys(data, tuple(SimulationSettings.__dataclass_fields__), "simulation")
    d = SimulationSettings()
    lockstep = data.get("lockstep", d.lockstep)
    if not isinstance(lockstep, bool):
        raise r.fail("simulation.lockstep", "must be true or false")
    dt = r.number(data, "dt", "simulation", default=d.dt, positive=True)
    if dt < MIN_DT:
        raise r.fail("simulation.dt", f"must be >= {MIN_DT:g} s, got {dt:g}")
    t_max = r.number(data, "t_max", "simulation", default=d.t_max, positive=True)
    if t_max / dt > MAX_STEPS:
        raise r.fail("simulation.t_max", f"t_max / dt = {t_max / dt:.3g} steps, more than "
                     f"{MAX_STEPS:.0e}")
    radius = r.number(data, "capture_radius", "simulation", default=d.capture_radius,
                      positive=True)
    if radius >= diagonal:
        raise r.fail("simulation.capture_radius", f"{radius:g} is not smaller than the "
                     f"domain's diagonal {diagonal:g}")
    return SimulationSettings(
        dt=dt, t_max=t_max, capture_radius=radius,
        real_time_factor=r.number(data, "real_time_factor", "simulation",
                                  default=d.real_time_factor, nonneg=True),
        lockstep=lockstep,
        lockstep_timeout=_period(r, data, "lockstep_timeout", "simulation",
                                 d.lockstep_timeout),
        command_timeout=_period(r, data, "command_timeout", "simulation", d.command_timeout),
        seed=_seed(r, data.get("seed", d.seed)),
    )


def _seed(r: _Reader, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise r.fail("simulation.seed", f"must be an integer >= 0, got {value!r}")
    return value


def _linear_game(r: _Reader, data: Any) -> LinearGameSettings:
    data = r.mapping(data, "linear_game")
    r.keys(data, ("half_width", "resolution", "horizon"), "linear_game")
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
    r.keys(data, ("type", "horizon", "period", "n_steps", "iterations", "gamma",
                  "optimal_evaders"), "controller")
    kind = data.get("type", "none")
    if kind not in CONTROLLERS:
        raise r.fail("controller.type", f"unknown controller {kind!r} "
                     f"(known: {', '.join(CONTROLLERS)})")
    d = ControllerSettings()
    ints = {}
    for key in ("n_steps", "iterations"):
        v = data.get(key, getattr(d, key))
        if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= 10**6:
            raise r.fail(f"controller.{key}", f"must be an integer in [1, 10^6], got "
                         f"{_short(v)}")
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
        period=_period(r, data, "period", "controller", d.period),
        gamma=r.number(data, "gamma", "controller", default=d.gamma, positive=True),
        optimal_evaders=tuple(evaders), **ints,
    )


def _vehicles(r: _Reader, data: Any, dim: int, domain: Box,
              speed_limit: float) -> tuple[VehicleSpec, ...]:
    """``speed_limit``: the domain's diagonal / dt (no vehicle crosses it in one step)."""
    if not isinstance(data, list) or not data:
        raise r.fail("vehicles", "must be a non-empty list")
    if len(data) > MAX_VEHICLES:
        raise r.fail("vehicles", f"{len(data)} vehicles, more than {MAX_VEHICLES}")
    out: list[VehicleSpec] = []
    seen: set[str] = set()
    for k, item in enumerate(data):
        f = f"vehicles[{k}]"
        item = r.mapping(item, f)
        r.keys(item, VEHICLE_KEYS, f)
        vid = item.get("id")
        if not isinstance(vid, str) or not ID_PATTERN.fullmatch(vid):
            raise r.fail(f"{f}.id", "must be a ROS name: letters, digits and _, not starting "
                         f"with a digit, at most 64 characters, got {_short(vid)}")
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
        if speed > speed_limit:
            raise r.fail(f"{f}.max_speed", f"{speed:g} crosses the whole domain in one step "
                         f"(at most diagonal / dt = {speed_limit:g})")
        beh = _behaviour(r, item.get("behaviour", {"type": "external"}), f"{f}.behaviour", dim,
                         role)
        if beh.velocity is not None and math.hypot(*beh.velocity) > speed * (1 + VELOCITY_SLACK):
            raise r.fail(f"{f}.behaviour.velocity", f"speed {math.hypot(*beh.velocity):g} is "
                         f"above max_speed {speed:g}")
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
    if kind in BEHAVIOUR_KEYS:
        r.keys(data, ("type", *BEHAVIOUR_KEYS[kind]), f, f" for behaviour {kind}")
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
