"""pe_ros: ament_python package (colcon) that also installs with plain pip."""

import runpy
from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "pe_ros"
# the node registry, run as a plain file: building must not import pe_ros (or rclpy)
REGISTRY = runpy.run_path(str(Path(__file__).resolve().parent / PACKAGE / "nodes"
                              / "registry.py"))


def data_files() -> list[tuple[str, list[str]]]:
    """What colcon's ament_python build (and pip) install besides the package: the ament index
    marker and package.xml that ``ros2 run`` / ``ros2 launch`` need, the launch files, and
    config/ (scenarios, flows, parameter files) under share/pe_ros. Paths are relative to this
    file's folder, where colcon and pip run it."""
    here = Path(__file__).resolve().parent

    def files_in(folder: Path) -> list[str]:
        return sorted(str(p.relative_to(here)) for p in folder.iterdir() if p.is_file())

    files = [
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/launch", sorted(str(p.relative_to(here))
                                           for p in (here / "launch").glob("*.launch.py"))),
    ]
    for folder in sorted({p.parent for p in (here / "config").rglob("*") if p.is_file()}):
        files.append((f"share/{PACKAGE}/{folder.relative_to(here)}", files_in(folder)))
    return files


if __name__ == "__main__":     # colcon and pip run it so; tests import data_files()
    setup(
        name=PACKAGE,
        version="0.1.0",
        packages=find_packages(exclude=["tests", "tests.*"]),
        data_files=data_files(),
        install_requires=["setuptools", "numpy", "scipy", "PyYAML", "tqdm", "matplotlib",
                          "numba", "xarray", "h5netcdf", "h5py", "scikit-image"],
        python_requires=">=3.10",
        zip_safe=True,
        maintainer="pe_ros maintainers",
        maintainer_email="maintainers@pe-ros.org",
        description="Live multi-vehicle pursuit-evasion in flow fields on ROS 2",
        license="Apache-2.0",
        tests_require=["pytest"],
        entry_points={
            "console_scripts": REGISTRY["console_scripts"]() + ["pe-ros = pe_ros.cli:main"],
        },
    )
