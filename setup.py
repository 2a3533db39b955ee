"""pe_ros: ament_python package (colcon) that also installs with plain pip."""

import runpy
from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "pe_ros"
# the node registry, run as a plain file: building must not import pe_ros (or rclpy)
REGISTRY = runpy.run_path(str(Path(__file__).resolve().parent / PACKAGE / "nodes"
                              / "registry.py"))


def data_files():
    files = [
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
    ]
    for folder in sorted({p.parent for p in Path("config").rglob("*") if p.is_file()}):
        files.append((f"share/{PACKAGE}/{folder}",
                      sorted(str(p) for p in folder.iterdir() if p.is_file())))
    return files


setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["tests", "tests.*"]),
    data_files=data_files(),
    install_requires=["setuptools", "numpy", "scipy", "PyYAML", "tqdm", "matplotlib", "numba",
                      "xarray", "h5netcdf", "h5py", "scikit-image"],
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
