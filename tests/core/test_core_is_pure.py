"""The science core never imports ROS, Rerun, bag or plotting libraries (STYLE habit 1).

Two checks over every module of ``pe_ros.core`` and its rooms, recursively: importing all of
them in a fresh interpreter must not load any forbidden module (even indirectly), and every
import statement in the core's source - top level or inside a function, absolute or
relative - names only the standard library, numpy, scipy, numba or the core itself (numba
loads yaml internally, so yaml is checked statically rather than at run time).
"""

import ast
import subprocess
import sys
from pathlib import Path

import pe_ros.core

FORBIDDEN_AT_RUNTIME = ("rclpy", "rerun", "rosbags", "mcap", "mcap_ros2", "matplotlib",
                        "pe_ros_interfaces", "std_msgs", "geometry_msgs")
ALLOWED_ROOTS = {"numpy", "scipy", "numba"} | set(sys.stdlib_module_names)
CORE = Path(pe_ros.core.__file__).parent


def test_core_loads_no_ros_rerun_or_bag_modules() -> None:
    code = (
        "import importlib, pkgutil, sys, pe_ros.core as c\n"
        "names = [m.name for m in pkgutil.walk_packages(c.__path__, 'pe_ros.core.')]\n"
        "for name in names:\n"
        "    importlib.import_module(name)\n"
        f"bad = sorted(m for m in sys.modules if m.split('.')[0] in {FORBIDDEN_AT_RUNTIME!r})\n"
        "bad += sorted(m for m in sys.modules if m.startswith('pe_ros.')\n"
        "              and not m.startswith('pe_ros.core'))\n"
        "print(len(names))\n"
        "print(','.join(bad))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    count, bad = (out.stdout.splitlines() + [""])[:2]
    # every file below core/ is a module that was imported (the walk is recursive)
    assert int(count) == len([p for p in CORE.rglob("*.py") if p.name != "__init__.py"]) + \
        len([p for p in CORE.rglob("__init__.py") if p.parent != CORE])
    assert bad == "", f"core pulled in: {bad}"


def _module_of(path: Path) -> list[str]:
    """``pe_ros.core.x.y`` of a file as parts (a package's own name for ``__init__``)."""
    rel = path.relative_to(CORE.parent.parent).with_suffix("")
    parts = list(rel.parts)
    return parts[:-1] if parts[-1] == "__init__" else parts


def _package_of(path: Path) -> list[str]:
    return _module_of(path) if path.name == "__init__.py" else _module_of(path)[:-1]


def imported_names(source: str, package: list[str]) -> list[str]:
    """Absolute module names of every import statement in ``source``, a module of
    ``package`` (relative imports resolved against it)."""
    names = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            names += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level == 0:
                names.append(node.module or "")
            else:
                base = package[: len(package) - (node.level - 1)]
                if len(base) < len(package) - (node.level - 1) or not base:
                    names.append("<relative import beyond the top level>")
                    continue
                names.append(".".join(base + ([node.module] if node.module else [])))
    return names


def test_core_import_statements_name_only_numpy_scipy_stdlib() -> None:
    offenders = []
    files = sorted(CORE.rglob("*.py"))
    assert len(files) > 40 and any(p.parent != CORE for p in files)
    for path in files:
        for name in imported_names(path.read_text(), _package_of(path)):
            root = name.split(".")[0]
            if not (root in ALLOWED_ROOTS or name == "pe_ros.core"
                    or name.startswith("pe_ros.core.")):
                offenders.append(f"{path.relative_to(CORE)}: {name}")
    assert offenders == []


def test_the_static_check_sees_relative_and_in_function_imports() -> None:
    """The checker itself: an import inside a function and a relative import that leaves
    the core are both found (a checker that only read top-level absolute imports would miss
    both), and one that stays inside the core resolves to the core."""
    source = ("def f():\n    import rclpy\n    from ...nodes import common\n"
              "from ..flow import flow_field\n")
    names = imported_names(source, ["pe_ros", "core", "sim"])
    assert sorted(names) == ["pe_ros.core.flow", "pe_ros.nodes", "rclpy"]
