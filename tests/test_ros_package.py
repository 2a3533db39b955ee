"""The package as colcon and rosdep see it: docs/ros_distribution.md's workspace commands.

A scratch workspace ``<tmp>/src/pe_ros`` -> this checkout, exactly the layout the docs tell
users to clone. colcon, catkin_pkg and rosdep are the real tools (requirements/dev.txt); the
ROS side is the Kilted wheels of this venv. What a ROS 2 distribution adds (``ros2 run``,
``ros2 launch``, ``rosdep install``'s rules database) is not here; the docs say so.
"""

from __future__ import annotations

import ast
import json
import os
import re
import signal
import subprocess
import sys
import textwrap
import threading
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
VENV_PY = Path(sys.executable)
PREFIX = Path(sys.prefix)
MANIFESTS = {"pe_ros": ROOT / "package.xml",
             "pe_ros_interfaces": ROOT / "msg_defs" / "pe_ros_interfaces" / "package.xml"}
DOC = ROOT / "docs" / "ros_distribution.md"
BASE_PATHS = ["src", "src/pe_ros/msg_defs"]      # the docs' colcon --base-paths / --from-paths


@pytest.fixture()
def workspace(tmp_path: Path) -> Path:
    (tmp_path / "src").mkdir()
    (tmp_path / "src" / "pe_ros").symlink_to(ROOT, target_is_directory=True)
    return tmp_path


def _tool(name: str) -> str:
    path = PREFIX / "bin" / name
    if not path.exists():
        pytest.fail(f"{name} is not installed (requirements/dev.txt)")
    return str(path)


def _build_env() -> dict[str, str]:
    """pip mode's interface build environment (tools/build_interfaces.py): the venv as ament
    and CMake prefix, the wheels' library path."""
    import ros_wheels_bootstrapper

    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "AMENT_PREFIX_PATH", "CMAKE_PREFIX_PATH", "COLCON_HOME")}
    env.update(AMENT_PREFIX_PATH=str(PREFIX), CMAKE_PREFIX_PATH=str(PREFIX),
               LD_LIBRARY_PATH=ros_wheels_bootstrapper.get_ros_paths(),
               PATH=f"{PREFIX / 'bin'}{os.pathsep}{os.environ.get('PATH', '')}")
    return env


def _colcon_list(ws: Path, *base_paths: str) -> list[tuple[str, str]]:
    cmd = [_tool("colcon"), "--log-base", str(ws / "log"), "list", "--topological-order"]
    if base_paths:
        cmd += ["--base-paths", *base_paths]
    out = subprocess.run(cmd, cwd=ws, env=_build_env(), capture_output=True, text=True,
                         timeout=60, check=True).stdout
    return [tuple(line.split("\t")[:2]) for line in out.splitlines() if line.strip()]


def test_colcon_finds_both_packages_only_with_the_second_base_path(workspace: Path) -> None:
    """The docs' ``--base-paths src src/pe_ros/msg_defs`` finds both packages, interfaces first
    (the dependency order colcon builds in); plain ``colcon`` finds pe_ros alone. Catches a
    layout change that hides the interface package from colcon (or a docs command that no
    longer finds it), and pe_ros's package.xml losing its pe_ros_interfaces dependency (the
    order would then be alphabetical: pe_ros first)."""
    assert _colcon_list(workspace, *BASE_PATHS) == [
        ("pe_ros_interfaces", "src/pe_ros/msg_defs/pe_ros_interfaces"), ("pe_ros", "src/pe_ros")]
    # the finding the docs explain: colcon stops descending at src/pe_ros
    assert _colcon_list(workspace) == [("pe_ros", "src/pe_ros")]


def test_rosdep_crawlers_find_both_packages_from_the_two_paths(workspace: Path) -> None:
    """catkin_pkg's find_packages and rosdep's find_catkin_packages_in (what ``rosdep install
    --from-paths`` and ``--ignore-src`` use) see both packages from the docs' two paths, and
    miss pe_ros_interfaces from ``src`` alone (why the docs name both). Catches a layout in
    which rosdep would try to install pe_ros_interfaces as a system key."""
    from catkin_pkg.packages import find_packages
    from rosdep2.catkin_packages import find_catkin_packages_in

    found = {p.name for path in BASE_PATHS for p in find_packages(workspace / path).values()}
    assert found == {"pe_ros", "pe_ros_interfaces"}
    by_rosdep = {n for path in BASE_PATHS for n in find_catkin_packages_in(str(workspace / path))}
    assert by_rosdep == {"pe_ros", "pe_ros_interfaces"}
    assert {p.name for p in find_packages(workspace / "src").values()} == {"pe_ros"}


def _rosdep_keys(ws: Path, tmp: Path, *paths: str) -> set[str]:
    """``rosdep keys --from-paths <paths> --ignore-src``, offline: rosdep initialised with a
    local sources list (one unrelated rule) and an empty rosdistro index, since ``rosdep
    update`` would download both. ``keys`` reads the workspace only, through rosdep's own
    crawler and its ``--ignore-src`` logic."""
    sources = tmp / "sources.list.d"
    sources.mkdir(parents=True, exist_ok=True)
    (tmp / "rules.yaml").write_text("pe-ros-unrelated-key:\n  ubuntu: [hello]\n")
    (sources / "10-local.list").write_text(f"yaml {(tmp / 'rules.yaml').as_uri()}\n")
    (tmp / "index-v4.yaml").write_text("%YAML 1.1\n---\ndistributions: {}\ntype: index\n"
                                       "version: 4\n")
    env = dict(os.environ, ROSDEP_SOURCE_PATH=str(sources), ROS_HOME=str(tmp / "ros_home"),
               ROSDISTRO_INDEX_URL=(tmp / "index-v4.yaml").as_uri(), ROS_DISTRO="kilted",
               ROS_PYTHON_VERSION="3")
    rosdep = _tool("rosdep")
    subprocess.run([rosdep, "update"], env=env, capture_output=True, check=True, timeout=60)
    out = subprocess.run([rosdep, "keys", "--from-paths", *paths, "--ignore-src"], cwd=ws,
                         env=env, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stdout + out.stderr
    return set(out.stdout.split())


def test_rosdep_keys_of_the_workspace(workspace: Path, tmp_path: Path) -> None:
    """rosdep itself (offline): from the docs' two paths the keys to install are every key of
    both package.xml files except the two packages the workspace holds; from ``src`` alone
    rosdep asks to install pe_ros_interfaces (issue 16's finding, why the docs name both
    paths). Catches a layout or command under which ``rosdep install`` fails on the
    interface package, and a key rosdep does not read from package.xml."""
    declared = set().union(*_manifest_keys().values())
    both = _rosdep_keys(workspace, tmp_path / "rosdep", *BASE_PATHS)
    assert both == declared - set(MANIFESTS), (both ^ (declared - set(MANIFESTS)))
    alone = _rosdep_keys(workspace, tmp_path / "rosdep", "src")
    assert "pe_ros_interfaces" in alone


@pytest.mark.slow
def test_a_symlink_makes_the_plain_commands_work(workspace: Path, tmp_path: Path) -> None:
    """The docs' alternative to the second path, ``ln -s pe_ros/msg_defs/pe_ros_interfaces
    src/pe_ros_interfaces``: plain ``colcon list``, catkin_pkg's crawler and ``rosdep keys
    --from-paths src --ignore-src`` then see both packages (each once). Catches the docs
    recommending a symlink the crawlers do not follow."""
    from catkin_pkg.packages import find_packages

    (workspace / "src" / "pe_ros_interfaces").symlink_to("pe_ros/msg_defs/pe_ros_interfaces")
    assert _colcon_list(workspace) == [("pe_ros_interfaces", "src/pe_ros_interfaces"),
                                       ("pe_ros", "src/pe_ros")]
    found = [p.name for p in find_packages(workspace / "src").values()]
    assert sorted(found) == ["pe_ros", "pe_ros_interfaces"]
    keys = _rosdep_keys(workspace, tmp_path / "rosdep", "src")
    assert keys == set().union(*_manifest_keys().values()) - set(MANIFESTS)


def _key_table() -> dict[str, tuple[str, set[str]]]:
    """docs/ros_distribution.md's rosdep key table: key -> (kind, imported modules); rows with
    no key are stored under '-<module>'."""
    text = DOC.read_text()
    block = text[text.index("<!-- rosdep-keys -->"):text.index("<!-- /rosdep-keys -->")]
    rows: dict[str, tuple[str, set[str]]] = {}
    for line in block.splitlines()[3:]:
        key, kind, imports, _ = (c.strip() for c in line.strip().strip("|").split("|"))
        modules = {m.strip() for m in imports.split(",")} - {"-"}
        rows[key if key != "-" else "-" + ",".join(sorted(modules))] = (kind, modules)
    return rows


def _manifest_keys() -> dict[str, set[str]]:
    from catkin_pkg.package import parse_package

    keys = {}
    for name, path in MANIFESTS.items():
        pkg = parse_package(str(path))
        pkg.validate()                  # catkin_pkg's strict checks (README pip mode, quirk 2)
        deps = (pkg.build_depends + pkg.buildtool_depends + pkg.build_export_depends
                + pkg.exec_depends + pkg.test_depends + pkg.doc_depends)
        keys[name] = {d.name for d in deps}
    return keys


def test_every_manifest_key_is_in_the_documented_table() -> None:
    """Every key of both package.xml files has a row in the docs' table, and every row's key is
    used (the table is the list, not a wish list); ``ros`` keys are ROS packages the wheels
    provide (their ament index entry in this venv), ``source`` keys are the packages of this
    repository, ``system``/``pip`` keys are named as in rosdistro's rosdep/python.yaml (checked
    by hand against the commit the docs name). Catches a misspelt or invented key (e.g.
    ``std_srv``, ``python3-rosbags``) and a dependency added to package.xml without its row."""
    table = _key_table()
    used = set().union(*_manifest_keys().values())
    keyed = {k for k in table if not k.startswith("-")}
    assert used - keyed == set(), "package.xml keys missing from the docs' table"
    assert keyed - used == set(), "table rows whose key no package.xml uses"
    index = PREFIX / "share" / "ament_index" / "resource_index" / "packages"
    for key, (kind, _) in table.items():
        assert kind in {"ros", "source", "system", "pip", "none"}, (key, kind)
        if kind == "ros":
            assert (index / key).exists(), f"{key}: not a ROS package of the wheels"
        if kind == "source":
            assert key in MANIFESTS
        if kind in ("system", "pip"):
            assert re.fullmatch(r"[a-z0-9][a-z0-9-]*", key), key


def _third_party_imports() -> set[str]:
    """Top-level modules pe_ros imports (absolute imports anywhere, also inside functions),
    without the standard library and pe_ros itself."""
    found: set[str] = set()
    for path in (ROOT / "pe_ros").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                found |= {a.name.partition(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                found.add(node.module.partition(".")[0])
    return found - set(sys.stdlib_module_names) - {"pe_ros", "__future__"}


def test_every_imported_module_has_a_dependency() -> None:
    """Each third-party module pe_ros's code imports is covered by a key in package.xml (or a
    documented pip-only row): the bug of issue 16, where std_srvs, numba, rosbags and mcap were
    imported but not declared. The table must not claim modules nobody imports either."""
    table = _key_table()
    pe_ros_keys = _manifest_keys()["pe_ros"]
    covered = {m for key, (kind, mods) in table.items()
               if key in pe_ros_keys or kind == "none" for m in mods}
    imported = _third_party_imports()
    assert imported - covered == set(), "imported by pe_ros but not declared"
    assert covered - imported == set(), "table modules that pe_ros does not import"


@pytest.mark.slow
def test_rerun_is_optional_outside_the_bridge() -> None:
    """With ``rerun`` unimportable (a venv that keeps apt's numpy 1.26, docs "The numpy
    question"), every node but rerun_bridge, the command line and the launch plan still import;
    the bridge does not (a positive control: the blocker works). Catches a top-level
    ``import rerun`` creeping into a node, the CLI or a module they import."""
    script = textwrap.dedent("""
        import importlib, importlib.abc, sys
        class Block(importlib.abc.MetaPathFinder):
            def find_spec(self, name, path=None, target=None):
                if name == "rerun" or name.startswith("rerun."):
                    raise ImportError("rerun blocked")
        sys.meta_path.insert(0, Block())
        from pe_ros.nodes.registry import NODES, module_of
        for mod in ["pe_ros.cli", "pe_ros.launch_description",
                    *(module_of(n) for n in NODES if n != "rerun_bridge")]:
            importlib.import_module(mod)
        try:
            importlib.import_module(module_of("rerun_bridge"))
        except ImportError as exc:
            print("bridge:", exc)
        else:
            print("bridge imported")
    """)
    out = subprocess.run([sys.executable, "-c", script], cwd=ROOT, capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-3000:]
    assert out.stdout.strip() == "bridge: rerun blocked"


def test_venv_recipe_path_order(tmp_path: Path) -> None:
    """The mechanics of docs/ros_distribution.md's venv: ``python3 -m venv
    --system-site-packages`` from this venv's base interpreter (standing in for Ubuntu's
    /usr/bin/python3), with a PYTHONPATH folder standing in for the /opt/ros site-packages
    that ``setup.bash`` adds. In it: the PYTHONPATH package and the base's packages (numpy
    here, apt's python3-* there) import, and sys.path puts the PYTHONPATH folder first, then
    the venv's site-packages, then the system's, so what pip installs into the venv (numpy 2,
    scipy, ...) shadows apt's copies but not /opt/ros. Catches the docs relying on an order
    Python does not give (the numpy answer depends on it). Not tested: Ubuntu's interpreter
    and /opt/ros themselves."""
    base = getattr(sys, "_base_executable", sys.executable)
    venv = tmp_path / "venv"
    subprocess.run([base, "-m", "venv", "--system-site-packages", "--without-pip", str(venv)],
                   check=True, timeout=120)
    ros = tmp_path / "opt_ros_site_packages"
    (ros / "pe_probe_ros").mkdir(parents=True)
    (ros / "pe_probe_ros" / "__init__.py").write_text("")
    script = textwrap.dedent("""
        import json, site, sys, sysconfig
        import numpy, pe_probe_ros
        print(json.dumps({"path": sys.path, "venv": sysconfig.get_paths()["purelib"],
                          "numpy": numpy.__file__, "ros": pe_probe_ros.__file__}))
    """)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONHOME", "VIRTUAL_ENV")}
    env["PYTHONPATH"] = str(ros)
    out = subprocess.run([str(venv / "bin" / "python"), "-c", script], env=env,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-3000:]
    got = json.loads(out.stdout)
    path = [str(Path(p).resolve()) for p in got["path"] if p]
    venv_site = str(Path(got["venv"]).resolve())
    system_site = str(Path(got["numpy"]).resolve().parents[1])
    assert venv_site.startswith(str(venv.resolve()))
    assert not system_site.startswith(str(venv.resolve()))       # numpy came from the base
    assert Path(got["ros"]).resolve().parent.parent == ros.resolve()
    assert path.index(str(ros.resolve())) < path.index(venv_site) < path.index(system_site)


def _wait_for_line(proc: subprocess.Popen, pattern: str, timeout: float) -> tuple[bool, str]:
    """Read the process's output until a line matches ``pattern`` (or it ends / times out)."""
    lines: list[str] = []
    seen = threading.Event()

    def read() -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            lines.append(line)
            if re.search(pattern, line):
                seen.set()
        seen.set()

    threading.Thread(target=read, daemon=True).start()
    seen.wait(timeout)
    return any(re.search(pattern, line) for line in lines), "".join(lines)


def _colcon_build(ws: Path, *extra: str) -> None:
    log = ws / "colcon.out"
    with log.open("w") as out:
        build = subprocess.run(
            [str(VENV_PY), "-m", "colcon", "build", "--base-paths", *BASE_PATHS, *extra,
             "--cmake-args", f"-DPython3_EXECUTABLE={VENV_PY}", "-DBUILD_TESTING=OFF"],
            cwd=ws, env=_build_env(), stdout=out, stderr=subprocess.STDOUT, timeout=1700)
    assert build.returncode == 0, log.read_text()[-6000:]


def _check_pe_ros_install(install: Path) -> None:
    """What ``ros2 run`` / ``ros2 launch`` look for in the install space: node scripts in
    lib/pe_ros with the building interpreter in their shebang (the docs' ``python -m colcon``
    in a venv), the ament index marker, package.xml, the launch files and config/."""
    from pe_ros.nodes.registry import NODES

    share = install / "pe_ros" / "share"
    for name in [*NODES, "pe-ros"]:
        script = install / "pe_ros" / "lib" / "pe_ros" / name
        assert script.is_file(), f"no {name} in lib/pe_ros"
        assert script.read_text().splitlines()[0] == f"#!{VENV_PY}"
    assert (share / "ament_index" / "resource_index" / "packages" / "pe_ros").is_file()
    assert (share / "pe_ros" / "package.xml").read_bytes() == MANIFESTS["pe_ros"].read_bytes()
    launch_files = sorted((ROOT / "launch").glob("*.launch.py"))
    assert launch_files
    for launch_file in launch_files:
        assert (share / "pe_ros" / "launch" / launch_file.name).is_file()
    for cfg in (ROOT / "config").rglob("*"):
        if cfg.is_file():
            assert (share / "pe_ros" / cfg.relative_to(ROOT)).is_file(), cfg


def _start_installed_node(ws: Path, interfaces_prefix: Path) -> None:
    """After ``. install/setup.sh`` (what a ROS user does): Python imports pe_ros from the
    install space and pe_ros_interfaces from ``interfaces_prefix``; the installed
    flow_field_server comes up with the installed demo scenario, maps the interface libraries
    of ``interfaces_prefix``, and stops on SIGINT."""
    install = ws / "install"
    env = {k: v for k, v in _build_env().items() if k != "CMAKE_PREFIX_PATH"}
    probe = subprocess.run(
        ["sh", "-c", '. "$1/setup.sh" && exec "$2" -c "$3"', "sh", str(install), str(VENV_PY),
         "import pe_ros, pe_ros_interfaces.msg as m; print(pe_ros.__file__); print(m.__file__)"],
        env=env, cwd=ws, capture_output=True, text=True, timeout=120)
    assert probe.returncode == 0, probe.stderr
    pe_ros_file, iface_file = probe.stdout.split()
    assert pe_ros_file.startswith(str(install / "pe_ros")), pe_ros_file
    assert iface_file.startswith(str(interfaces_prefix)), iface_file

    scenario = install / "pe_ros" / "share" / "pe_ros" / "config" / "scenarios" / "demo.yaml"
    node = subprocess.Popen(
        ["sh", "-c", '. "$1/setup.sh" && exec "$2" --ros-args -p "scenario:=$3"', "sh",
         str(install), str(install / "pe_ros" / "lib" / "pe_ros" / "flow_field_server"),
         str(scenario)],
        env=env, cwd=ws, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        start_new_session=True)
    try:
        up, output = _wait_for_line(node, r"serving .* flow of scenario 'demo'", timeout=120)
        assert up, output[-4000:]
        maps = Path(f"/proc/{node.pid}/maps").read_text()
        libs = {line.split()[-1] for line in maps.splitlines()
                if "libpe_ros_interfaces__" in line}
        assert libs and all(lib.startswith(str(interfaces_prefix / "lib")) for lib in libs), libs
        node.send_signal(signal.SIGINT)
        node.wait(timeout=20)
    finally:
        if node.poll() is None:
            os.killpg(node.pid, signal.SIGKILL)
            node.wait()
        assert node.stdout is not None
        node.stdout.close()


@pytest.mark.slow
def test_colcon_builds_pe_ros_and_the_installed_node_starts(workspace: Path) -> None:
    """The docs' ``python -m colcon build --base-paths src src/pe_ros/msg_defs`` with
    ``--packages-ignore pe_ros_interfaces``, which then comes from this venv as an underlay
    (scripts/setup.sh compiled the same CMake project into it): pe_ros's ament_python build
    installs what ``ros2 run`` / ``ros2 launch`` need and the installed node starts.
    Catches data_files missing the launch file or config, console scripts missing or installed
    elsewhere, an install space whose node imports the source tree instead of itself.

    The full build (test below) is opt-in: its cold CMake build of pe_ros_interfaces
    (153 C/C++ files, ~150 CPU-s) does not fit the suite's time."""
    _colcon_build(workspace, "--packages-ignore", "pe_ros_interfaces")
    assert not (workspace / "install" / "pe_ros_interfaces").exists()
    _check_pe_ros_install(workspace / "install")
    _start_installed_node(workspace, PREFIX)


@pytest.mark.slow
@pytest.mark.timeout(1800)
@pytest.mark.skipif(os.environ.get("PE_ROS_TEST_COLCON_FULL") != "1",
                    reason="cold CMake build of pe_ros_interfaces (3-10 min on 2 cores); "
                           "PE_ROS_TEST_COLCON_FULL=1 runs it")
def test_colcon_builds_both_packages_and_the_installed_node_starts(workspace: Path) -> None:
    """The docs' ``python -m colcon build --base-paths src src/pe_ros/msg_defs`` builds both
    packages against the wheels (the interface package's CMake run in pip mode's interface build
    environment); after ``. install/setup.sh`` Python imports both from the install space and
    the installed flow_field_server maps the install space's interface libraries, not this
    venv's. Catches a CMakeLists or package.xml that colcon cannot build, and everything the
    test above catches."""
    _colcon_build(workspace)
    install = workspace / "install"
    iface = install / "pe_ros_interfaces"
    assert (iface / "share" / "pe_ros_interfaces" / "package.xml").is_file()
    _check_pe_ros_install(install)
    _start_installed_node(workspace, iface)


_PROBE_CMAKE = """cmake_minimum_required(VERSION 3.16)
project(np_probe_msgs NONE)
enable_language(C CXX)
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
include("{drop}")
rosidl_generate_interfaces(${{PROJECT_NAME}} "msg/Probe.msg")
pe_ros_drop_missing_include_dirs()
ament_export_dependencies(rosidl_default_runtime)
ament_package()
"""

_PROBE_XML = """<?xml version="1.0"?>
<package format="3">
  <name>np_probe_msgs</name>
  <version>0.0.1</version>
  <description>numpy ABI probe</description>
  <maintainer email="maintainers@pe-ros.org">pe_ros maintainers</maintainer>
  <license>Apache-2.0</license>
  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>
  <export><build_type>ament_cmake</build_type></export>
</package>
"""

_ROUND_TRIP = """
import numpy as np
from rclpy.serialization import deserialize_message, serialize_message
from np_probe_msgs.msg import Probe
assert int(np.__version__.split(".")[0]) >= 2, np.__version__
msg = Probe(fixed=np.array([1.5, 2.5, 3.5], dtype=np.float32), samples=[0.0, 0.25, 1.0],
            counts=[1, -2, 3])
back = deserialize_message(serialize_message(msg), Probe)
assert isinstance(back.fixed, np.ndarray) and back.fixed.tolist() == [1.5, 2.5, 3.5]
assert list(back.samples) == [0.0, 0.25, 1.0] and list(back.counts) == [1, -2, 3]
print("round trip under numpy", np.__version__)
"""

_CONTROL_C = """#include <Python.h>
#include <numpy/arrayobject.h>
static struct PyModuleDef def = {PyModuleDef_HEAD_INIT, "abi_control", NULL, -1, NULL};
PyMODINIT_FUNC PyInit_abi_control(void) { import_array(); return PyModule_Create(&def); }
"""


@pytest.mark.slow
@pytest.mark.timeout(600)
@pytest.mark.skipif(os.environ.get("PE_ROS_TEST_NUMPY_ABI") != "1",
                    reason="downloads numpy 1.26 and compiles a message package (~30 s); "
                           "PE_ROS_TEST_NUMPY_ABI=1 runs it")
def test_messages_built_against_numpy_1_run_under_numpy_2(tmp_path: Path) -> None:
    """docs "The numpy question": a message package whose C extension is compiled against
    numpy 1.26's headers (as Ubuntu 24.04's are) converts a numpy-array field both ways under
    this venv's numpy 2. Positive control: a C extension compiled against the same headers
    that calls ``import_array()`` is refused by numpy 2 ("compiled using NumPy 1.x"), so the
    probe would have seen an ABI break. Catches the docs' claim being wrong for the rosidl
    generator of the wheels (e.g. a version that starts calling import_array)."""
    import sysconfig
    import zipfile

    subprocess.run([str(VENV_PY), "-m", "pip", "download", "-q", "--no-deps",
                    "--only-binary=:all:", "numpy==1.26.4", "-d", str(tmp_path / "whl")],
                   check=True, timeout=300)
    (wheel,) = (tmp_path / "whl").glob("numpy-1.26.4-*.whl")
    with zipfile.ZipFile(wheel) as z:
        z.extractall(tmp_path / "np126",
                     [n for n in z.namelist() if n.startswith("numpy/core/include/")])
    include = tmp_path / "np126" / "numpy" / "core" / "include"
    config = (include / "numpy" / "_numpyconfig.h").read_text()
    assert "#define NPY_ABI_VERSION 0x01000009" in config        # numpy 1.x's ABI

    pkg = tmp_path / "np_probe_msgs"
    (pkg / "msg").mkdir(parents=True)
    (pkg / "msg" / "Probe.msg").write_text("float32[3] fixed\nfloat64[] samples\nint32[] counts\n")
    drop = MANIFESTS["pe_ros_interfaces"].parent / "cmake" / "drop_missing_include_dirs.cmake"
    (pkg / "CMakeLists.txt").write_text(_PROBE_CMAKE.format(drop=drop))
    (pkg / "package.xml").write_text(_PROBE_XML)
    env, build, prefix = _build_env(), tmp_path / "build", tmp_path / "install"
    for cmd in (["cmake", "-S", str(pkg), "-B", str(build), f"-DCMAKE_INSTALL_PREFIX={prefix}",
                 f"-DPython3_EXECUTABLE={VENV_PY}", "-DBUILD_TESTING=OFF",
                 f"-DPython3_NumPy_INCLUDE_DIR={include}"],
                ["cmake", "--build", str(build), "--parallel", "2"],
                ["cmake", "--install", str(build)]):
        done = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=400)
        assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    flags = (build / "CMakeFiles" / "np_probe_msgs__rosidl_generator_py.dir" / "flags.make")
    assert f"-I{include}" in flags.read_text()    # compiled against 1.26's headers

    run_env = dict(env, PYTHONPATH=str(prefix / "lib" / "python3.11" / "site-packages"),
                   LD_LIBRARY_PATH=f"{prefix / 'lib'}{os.pathsep}{env['LD_LIBRARY_PATH']}")
    trip = subprocess.run([str(VENV_PY), "-c", _ROUND_TRIP], env=run_env, capture_output=True,
                          text=True, timeout=120)
    assert trip.returncode == 0, trip.stderr[-3000:]

    ctl = tmp_path / "control"
    ctl.mkdir()
    (ctl / "abi_control.c").write_text(_CONTROL_C)
    suffix = sysconfig.get_config_var("EXT_SUFFIX")
    subprocess.run(["cc", "-shared", "-fPIC", "-w", f"-I{sysconfig.get_paths()['include']}",
                    f"-I{include}", str(ctl / "abi_control.c"), "-o",
                    str(ctl / f"abi_control{suffix}")], check=True, timeout=120)
    refused = subprocess.run([str(VENV_PY), "-c", "import abi_control"], cwd=ctl,
                             capture_output=True, text=True, timeout=120)
    assert refused.returncode != 0
    assert "compiled using NumPy 1.x" in refused.stdout + refused.stderr
