"""Compile and install msg_defs/pe_ros_interfaces (and the interface packages the wheels lack,
tools/pip_interfaces/: tf2_msgs) into the active virtual environment.

Used in pip mode only (no ROS distribution, ROS 2 Kilted wheels): runs CMake with the
environment that ../shared/notes/ros2-from-pypi.md describes and installs into sys.prefix.
A hash of each package's sources is kept in <venv>/share/<package>/.source-hash so that a
second run with unchanged sources does not recompile. A package of tools/pip_interfaces/ is
built only when it is not importable already (a ROS 2 installation has it). On a ROS 2
installation build msg_defs/ with colcon instead (see README).

Usage: python tools/build_interfaces.py [--force]
"""

from __future__ import annotations

import argparse
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PREFIX = Path(sys.prefix)
#: the include-dir fix that every package built against the wheels needs
CMAKE_DIR = ROOT / "msg_defs" / "pe_ros_interfaces" / "cmake"


@dataclass(frozen=True)
class InterfacePackage:
    """One interface package: its source folder, an import probe, and whether it is built only
    when missing (a fallback for a package the wheels lack)."""

    name: str
    source: Path
    probe: str
    only_if_missing: bool = False

    @property
    def stamp(self) -> Path:
        return PREFIX / "share" / self.name / ".source-hash"


PACKAGES = (
    InterfacePackage("pe_ros_interfaces", ROOT / "msg_defs" / "pe_ros_interfaces",
                     "import pe_ros_interfaces.msg as m; m.FleetState()"),
    InterfacePackage("tf2_msgs", ROOT / "tools" / "pip_interfaces" / "tf2_msgs",
                     "import tf2_msgs.msg as m; m.TFMessage()", only_if_missing=True),
)


def source_hash(pkg: InterfacePackage) -> str:
    digest = hashlib.sha256()
    files = [p for p in pkg.source.rglob("*") if p.is_file()]
    if pkg.source != CMAKE_DIR.parent:
        files += [p for p in CMAKE_DIR.rglob("*") if p.is_file()]
    for path in sorted(files):
        digest.update(str(path.relative_to(ROOT)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


def is_importable(pkg: InterfacePackage) -> bool:
    return subprocess.run([sys.executable, "-c", pkg.probe],
                          capture_output=True).returncode == 0


def build(pkg: InterfacePackage, log: Path) -> None:
    import ros_wheels_bootstrapper

    env = dict(os.environ)
    env["AMENT_PREFIX_PATH"] = str(PREFIX)
    env["CMAKE_PREFIX_PATH"] = str(PREFIX)
    env["LD_LIBRARY_PATH"] = ros_wheels_bootstrapper.get_ros_paths()
    env["PATH"] = f"{PREFIX / 'bin'}{os.pathsep}{env.get('PATH', '')}"
    build_dir = Path(tempfile.mkdtemp(prefix=f"{pkg.name}-build-"))
    steps = [
        [
            "cmake", "-S", str(pkg.source), "-B", str(build_dir),
            f"-DPE_ROS_CMAKE_DIR={CMAKE_DIR}",
            f"-DCMAKE_INSTALL_PREFIX={PREFIX}",
            f"-DPython3_EXECUTABLE={sys.executable}",
            "-DBUILD_TESTING=OFF",
            "-DCMAKE_BUILD_TYPE=Release",
        ],
        ["cmake", "--build", str(build_dir), "--parallel", str(os.cpu_count() or 2)],
        ["cmake", "--install", str(build_dir)],
    ]
    try:
        with log.open("w") as out:
            for cmd in steps:
                out.write("$ " + " ".join(cmd) + "\n")
                out.flush()
                proc = subprocess.run(cmd, env=env, stdout=out, stderr=subprocess.STDOUT)
                if proc.returncode != 0:
                    raise SystemExit(
                        f"build_interfaces: '{' '.join(cmd[:2])}' failed "
                        f"(exit {proc.returncode}); full log in {log}"
                    )
    finally:
        shutil.rmtree(build_dir, ignore_errors=True)


def ensure(pkg: InterfacePackage, force: bool) -> None:
    """Build and install ``pkg`` unless it is up to date (or, for a fallback, present)."""
    wanted = source_hash(pkg)
    ours = pkg.stamp.exists()
    if pkg.only_if_missing and not ours and is_importable(pkg):
        print(f"{pkg.name}: provided by the installation")
        return
    if not force and ours and pkg.stamp.read_text().strip() == wanted and is_importable(pkg):
        print(f"{pkg.name}: up to date")
        return
    log = PREFIX / f"{pkg.name}-build.log"
    print(f"{pkg.name}: compiling {pkg.source.relative_to(ROOT)} into {PREFIX} (log: {log})",
          flush=True)
    build(pkg, log)
    if not is_importable(pkg):
        raise SystemExit(f"build_interfaces: built, but '{pkg.probe}' fails; see {log}")
    pkg.stamp.parent.mkdir(parents=True, exist_ok=True)
    pkg.stamp.write_text(wanted + "\n")
    print(f"{pkg.name}: installed")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--force", action="store_true", help="rebuild even if unchanged")
    args = parser.parse_args()
    for pkg in PACKAGES:
        ensure(pkg, args.force)
    return 0


if __name__ == "__main__":
    sys.exit(main())
