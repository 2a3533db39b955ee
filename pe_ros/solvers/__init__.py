"""Offline solvers behind ``pe-ros solve <name>`` (no ROS).

Each module here is one solver with the same two functions:

* ``add_arguments(parser)`` - its positional/optional arguments (the shared ``--json``,
  ``--plot FILE``, ``--quiet`` are added by the CLI);
* ``run(args) -> int`` - solve, print (JSON with ``--json``), draw with ``--plot``, and
  return the exit status (0 success, 1 solved but unsuccessful, e.g. no capture).

Bad input raises :class:`pe_ros.scenario_file.ScenarioError` (or ``ValueError``), which the
CLI turns into one ``error:`` line and exit status 2.
"""

SOLVERS = {
    "relay": "pe_ros.solvers.relay",
    "linear-game": "pe_ros.solvers.linear_game",
    "gtddp": "pe_ros.solvers.gtddp",
    "zvd": "pe_ros.solvers.zvd",
    "reach": "pe_ros.solvers.reach",
    "stochastic": "pe_ros.solvers.stochastic",
}
