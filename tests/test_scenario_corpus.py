"""The bad-scenario corpus of issue 15: hostile or careless scenario files must end in one
``error: <file>: <field>: ...`` line and exit status 2 - no traceback, no hang, no silent
acceptance.

Each case is written to ``tmp_path`` and run through ``pe-ros solve relay <file> --quiet``
(the CLI's own ``main``) in a forked child of one helper process: the helper imports
pe_ros once (a fresh ``python -m pe_ros.cli`` costs ~4 s of imports, 30 of them would cost
two minutes), then forks per case with a 20 s timeout and a 2 GB address-space limit, so a
hang or a memory bomb is seen as such and cannot take the machine down. One case also runs
as a real ``python -m pe_ros.cli`` process, to pin that the fork harness sees what a user sees.

Bugs caught, per case: an uncaught arithmetic error (traceback), a loader that hangs (the
timeout), a scenario accepted that should not be (exit 0/1 or a solver running into the
timeout), an error that does not name the file and the field.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

#: one helper process (~4 s of imports) runs the 40 cases and the base solve: ~9 s in all
pytestmark = pytest.mark.slow

BASE = {
    "name": "corpus",
    "dimension": 2,
    "domain": {"lower": [0.0, 0.0], "upper": [10.0, 10.0]},
    "flow": {"model": "uniform", "velocity": [0.1, 0.0]},
    "simulation": {"dt": 0.05, "t_max": 10.0, "capture_radius": 0.1},
    "vehicles": [
        {"id": "p1", "role": "pursuer", "position": [1.0, 1.0], "max_speed": 1.0},
        {"id": "e1", "role": "evader", "position": [5.0, 5.0], "max_speed": 0.5,
         "behaviour": {"type": "fixed_velocity", "velocity": [0.1, 0.1]}},
    ],
}


def _yaml(d: dict) -> str:
    # JSON is YAML; the cases below edit the dict, then a few splice raw text in (PyYAML reads
    # 1e+308 as a string, YAML 1.1 floats need the dot: 1.0e+308)
    return json.dumps(d)


def _with(path: tuple, value: object) -> str:
    d = json.loads(json.dumps(BASE))
    node = d
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return _yaml(d)


def _raw(path: tuple, raw: str) -> str:
    """``BASE`` with ``raw`` YAML text (not representable in JSON) at ``path``."""
    return _with(path, "@@RAW@@").replace('"@@RAW@@"', raw)


def _flow(flow: dict) -> str:
    return _with(("flow",), flow)


def _expr(component: str) -> str:
    return _flow({"model": "expression", "velocity": [component, "0"]})


def _bomb() -> str:
    """A billion-laughs value in YAML flow style: nine levels of nine aliases each (9^9
    strings once expanded), the last one the value itself."""
    parts = ["&l0 [" + ", ".join(["lol"] * 9) + "]"]
    for k in range(1, 9):
        parts.append(f"&l{k} [" + ", ".join([f"*l{k - 1}"] * 9) + "]")
    return "[" + ", ".join(parts) + ", *l8]"


def _many_vehicles(n: int) -> str:
    d = json.loads(json.dumps(BASE))
    d["vehicles"] = [{"id": f"p{k}", "role": "pursuer", "position": [1.0, 1.0],
                      "max_speed": 1.0} for k in range(n)] + [BASE["vehicles"][1]]
    return _yaml(d)


def _no_grid_float_dimension() -> str:
    return _with(("dimension",), 2.0)


#: (case id, file text (str) or bytes, or "DIR"; the start of the field the error line must
#: name, right after the file: "flow.w0" matches "flow.w0[0]", "vehicles:" only "vehicles")
CASES: list[tuple[str, object, str]] = [
    ("dt_1e308", _raw(("simulation", "dt"), "1.0e+308"), "simulation.dt"),
    ("max_speed_400_digits", _raw(("vehicles", 0, "max_speed"), "9" * 400),
     "vehicles[0].max_speed"),
    ("dimension_float_no_grid", _no_grid_float_dimension(), "dimension"),
    ("expr_div_zero", _expr("1/0"), "flow.velocity"),
    ("expr_mod_zero", _expr("1 % 0"), "flow.velocity"),
    ("rankine_w0_1e308", _raw(("flow",), '{"model": "rankine", "w0": [1.0e+308, 0.0], '
                              '"singularities": [{"center": [5.0, 5.0], "radius": 1.0, '
                              '"A": [[0.0, 1.0], [-1.0, 0.0]]}]}'), "flow.w0"),
    ("rankine_w0_string", _flow({"model": "rankine", "w0": ["1e308", 0.0], "singularities": [
        {"center": [5.0, 5.0], "radius": 1.0, "A": [[0.0, 1.0], [-1.0, 0.0]]}]}), "flow.w0"),
    ("nested_brackets_50000", _raw(("description",), "[" * 50000 + "]" * 50000), "line"),
    ("expr_power_tower", _expr("9**9**9"), "flow.velocity"),
    ("expr_sum_1000_terms", _expr("+".join(["x"] * 1000)), "flow.velocity"),
    ("expr_sum_1e5_terms", _expr("+".join(["x"] * 100_000)), "flow.velocity"),
    ("dt_1e-9", _raw(("simulation", "dt"), "1.0e-9"), "simulation.dt"),
    ("t_max_1e12", _with(("simulation", "t_max"), 1e12), "simulation.t_max"),
    ("vehicles_1e5", _many_vehicles(100_000), "file"),
    # the count is checked before any vehicle: 10 001 empty ones are enough (and cheap)
    ("vehicles_10001", _with(("vehicles",), [{}] * 10_001), "vehicles:"),
    ("yaml_values_3e5", _with(("description",), [0] * 300_001), "line"),
    ("alias_bomb_description", _raw(("description",), _bomb()), "line"),
    ("alias_bomb_dimension", _raw(("dimension",), _bomb()), "line"),
    ("alias_bomb_vehicle_id", _raw(("vehicles", 0, "id"), _bomb()), "line"),
    ("flow_singular_in_time", _flow({"model": "uniform_time_varying",
                                     "velocity": ["1/(t-1)", "0"]}), "flow.velocity"),
    ("not_utf8", b"name: caf\xe9\n" + _yaml(BASE).encode(), "file"),
    ("directory", "DIR", "file"),
    ("rankine_nan_A", _raw(("flow",), '{"model": "rankine", "singularities": [{"center": '
                           '[5.0, 5.0], "radius": 1.0, "A": [[.nan, 1.0], [-1.0, 0.0]]}]}'),
     "flow.singularities[0].A"),
    ("behavior_typo", _with(("vehicles", 1, "behavior"), {"type": "fixed_velocity"}),
     "vehicles[1].behavior"),
    ("id_not_ros_name", _with(("vehicles", 0, "id"), "pé1"), "vehicles[0].id"),
    ("id_5000_chars", _with(("vehicles", 0, "id"), "p" * 5000), "vehicles[0].id"),
    ("lockstep_timeout_1e-9", _raw(("simulation", "lockstep_timeout"), "1.0e-9"),
     "simulation.lockstep_timeout"),
    ("capture_radius_1e6", _with(("simulation", "capture_radius"), 1e6),
     "simulation.capture_radius"),
    ("max_speed_1e308", _raw(("vehicles", 0, "max_speed"), "1.0e+308"),
     "vehicles[0].max_speed"),
    ("evader_velocity_above_max", _with(("vehicles", 1, "behaviour", "velocity"), [3.0, 0.0]),
     "vehicles[1].behaviour.velocity"),
    ("extra_flow_key", _flow({"model": "uniform", "velocity": [0.1, 0.0], "speed": 3}),
     "flow.speed"),
    ("publish_period_1e-9", _raw(("grid",), "{publish_period: 1.0e-9}"),
     "grid.publish_period"),
    ("t_max_1e308", _raw(("simulation", "t_max"), "1.0e+308"), "simulation.t_max"),
    ("t_max_steps", _with(("simulation", "t_max"), 1e6), "simulation.t_max"),
    ("expr_huge_integer", _expr("1" * 20 + "*x"), "flow.velocity"),
    ("singularity_extra_key", _flow({"model": "rankine", "singularities": [
        {"center": [5.0, 5.0], "radius": 1.0, "A": [[0.0, 1.0], [-1.0, 0.0]], "strength": 2}]}),
     "flow.singularities[0].strength"),
    ("grid_extra_key", _with(("grid",), {"shape": [21, 21], "period": 1.0}), "grid.period"),
    ("behaviour_extra_key", _with(("vehicles", 1, "behaviour", "bearing"), 0.5),
     "vehicles[1].behaviour.bearing"),
    ("expr_nested_calls", _expr("sin(" * 150 + "x" + ")" * 150), "flow.velocity"),
    ("speed_bound_exceeded", _flow({"model": "uniform_time_varying",
                                    "velocity": ["2*cos(t)", "0"], "speed_bound": 0.5}),
     "flow.speed_bound"),
]

_HARNESS = r"""
import io, json, os, resource, signal, sys, traceback
from pe_ros.cli import build_parser, main
build_parser()      # import every solver once, here, not in each child
cases = json.loads(sys.stdin.read())
out = {}
for name, path, timeout in cases:
    err = path + ".stderr"
    pid = os.fork()
    if pid == 0:
        resource.setrlimit(resource.RLIMIT_AS, (2 << 30, 2 << 30))
        fd = os.open(err, os.O_WRONLY | os.O_CREAT | os.O_TRUNC)
        os.dup2(fd, 2)
        sys.stderr = io.TextIOWrapper(os.fdopen(2, "wb", buffering=0), write_through=True)
        sys.stdout = open(os.devnull, "w")
        try:
            code = main(["solve", "relay", path, "--quiet"])
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else 1
        except BaseException:
            traceback.print_exc()
            code = 1
        sys.stderr.flush()
        os._exit(int(code or 0))
    import time
    t0 = time.monotonic()
    while True:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            code = os.waitstatus_to_exitcode(status)
            break
        if time.monotonic() - t0 > timeout:
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
            code = "timeout"
            break
        time.sleep(0.02)
    with open(err, errors="replace") as f:
        out[name] = [code, f.read(), round(time.monotonic() - t0, 2)]
print(json.dumps(out))
"""


def _write(tmp: Path, name: str, content: object) -> Path:
    path = tmp / f"{name}.yaml"
    if content == "DIR":
        path.mkdir()
    elif isinstance(content, bytes):
        path.write_bytes(content)
    else:
        assert isinstance(content, str)
        path.write_text(content)
    return path


def run_corpus(tmp: Path, timeout: float = 20.0) -> dict[str, tuple[object, str, float]]:
    """Run every case of :data:`CASES` (forked children of one helper); case -> (exit code or
    ``"timeout"``, stderr, seconds)."""
    cases = [(name, str(_write(tmp, name, content)), timeout)
             for name, content, _ in [*CASES, ("valid_base", _yaml(BASE), "")]]
    proc = subprocess.run([sys.executable, "-c", _HARNESS], input=json.dumps(cases),
                          capture_output=True, text=True, timeout=timeout * len(cases) + 60)
    assert proc.returncode == 0, proc.stderr
    return {k: tuple(v) for k, v in json.loads(proc.stdout).items()}  # type: ignore[misc]


def classify(code: object, stderr: str, path: str, field: str) -> str:
    """clear | traceback | hang | accepted | unclear (exit 2 but not one line naming both)."""
    if code == "timeout":
        return "hang"
    if "Traceback" in stderr:
        return "traceback"
    if code != 2:
        return "accepted"
    lines = stderr.strip().splitlines()
    ok = len(lines) == 1 and lines[0].startswith(f"error: {path}: {field}")
    return "clear" if ok else "unclear"


@pytest.fixture(scope="module")
def corpus(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    tmp = tmp_path_factory.mktemp("corpus")
    return tmp, run_corpus(tmp)


@pytest.mark.parametrize("name,field", [(c[0], c[2]) for c in CASES], ids=[c[0] for c in CASES])
def test_bad_scenario_one_line_exit_2(corpus: tuple[Path, dict], name: str, field: str) -> None:
    """Exit 2, exactly one ``error: <file>...<field>`` line, no traceback, within 20 s."""
    tmp, results = corpus
    code, stderr, _ = results[name]
    path = str(tmp / f"{name}.yaml")
    assert classify(code, stderr, path, field) == "clear", (code, stderr[-2000:])


def test_valid_base_scenario_is_solved(corpus: tuple[Path, dict]) -> None:
    """The positive control: the scenario every case is cut from loads and solves (exit 0 or
    1, nothing on stderr). Catches a loader that refuses everything, which would pass every
    case above."""
    code, stderr, _ = corpus[1]["valid_base"]
    assert code in (0, 1) and not stderr.strip(), (code, stderr[-2000:])


def test_real_process_matches_harness(tmp_path: Path) -> None:
    """The fork harness must see what ``python -m pe_ros.cli`` shows a user (catches a harness
    that hides a traceback the interpreter would print, e.g. from the module's import)."""
    path = _write(tmp_path, "typo", dict((c[0], c[1]) for c in CASES)["behavior_typo"])
    proc = subprocess.run([sys.executable, "-m", "pe_ros.cli", "solve", "relay", str(path),
                           "--quiet"], capture_output=True, text=True, timeout=60)
    assert classify(proc.returncode, proc.stderr, str(path), "vehicles[1].behavior") == "clear", \
        proc.stderr


if __name__ == "__main__":      # print the counts: python tests/test_scenario_corpus.py
    import collections
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        res = run_corpus(Path(d))
        kinds = {}
        for name, _, field in CASES:
            code, err, secs = res[name]
            kinds[name] = classify(code, err, str(Path(d) / f"{name}.yaml"), field)
            last = err.strip().splitlines()[-1] if err.strip() else ""
            print(f"{kinds[name]:10s} {secs:6.2f}s {name:28s} {last[:150]}")
        print(dict(collections.Counter(kinds.values())))
        print("valid_base:", res["valid_base"][0], res["valid_base"][1][-300:])
