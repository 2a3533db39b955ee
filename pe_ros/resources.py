"""Find package data (scenarios, parameter files) without AMENT_PREFIX_PATH.

Search order: the source tree (editable install or a plain checkout), ``<sys.prefix>/share``
(``pip install .`` and the colcon install space put ``config/`` there via data_files), and
the ament index when a ROS 2 environment is sourced.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

PACKAGE = "pe_ros"


def config_dir() -> Path:
    """The package's ``config/`` folder: the first with a ``scenarios/`` folder of the source tree,
    ``<sys.prefix>/share/pe_ros/config`` and the ament index. Raises FileNotFoundError naming every
    place it looked."""
    candidates = [Path(__file__).resolve().parents[1] / "config",
                  Path(sys.prefix) / "share" / PACKAGE / "config"]
    if os.environ.get("AMENT_PREFIX_PATH"):
        try:
            from ament_index_python.packages import get_package_share_directory

            candidates.append(Path(get_package_share_directory(PACKAGE)) / "config")
        except Exception:  # noqa: BLE001 - not found in the index: keep searching
            pass
    for c in candidates:
        if (c / "scenarios").is_dir():
            return c
    raise FileNotFoundError("pe_ros: cannot find the config/ folder (looked in "
                            + ", ".join(map(str, candidates)) + ")")


def scenario_dir() -> Path:
    """``config/scenarios``, the folder of the bundled scenario files (see :func:`config_dir`)."""
    return config_dir() / "scenarios"


def bundled_scenarios() -> dict[str, Path]:
    """Bundled scenario name -> file."""
    return {p.stem: p for p in sorted(scenario_dir().glob("*.yaml"))}
