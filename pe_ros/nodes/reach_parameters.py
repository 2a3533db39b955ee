"""The planner's reachability parameters: the scenario's values unless overridden.

Each parameter defaults to the value of the scenario loaded (``planner`` section, chapter 4
receding horizon). One given another value, at start or by ``ros2 param set``, is an
override: it survives ``~/reset``, while the others follow the scenario that is loaded.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

from ..core.capture_game.reachability_planner import ReachabilityPlannerSettings
from ..core.planners import reachability_settings
from ..core.sim.scenario import Scenario
from .parameters import Parameters

#: planner parameter -> (ReachabilityPlannerSettings field, description)
REACH_PARAMETERS = {
    "replan_period": ("replan_period", "sim seconds between replans"),
    "deviation_tolerance": ("deviation_tolerance",
                            "evader off its predicted path [m] -> replan"),
    "guards_join": ("guards_join", "guards intercept the evader too (else they hold)"),
    "level_set_preset": ("preset", "fast | default | accurate"),
    "horizon": ("horizon", "solve horizon [s]"),
    "level_set_grid": ("grid", "nodes on the domain's longest axis (0: the preset's grid)"),
    "confidence": ("confidence", "stochastic flows: beta of Prop. 6.1's ellipses, in (0, 1)"),
}


class ReachParameters:
    """Declares the parameters (live) and keeps the overrides (field -> value)."""

    def __init__(self, params: Parameters, scenario: Scenario) -> None:
        self.params = params
        d = reachability_settings(scenario)
        self.overrides: dict[str, Any] = {}
        for name, (field, text) in REACH_PARAMETERS.items():
            value = params.declare(name, getattr(d, field), f"reachability: {text}",
                                   live=True)
            if value != getattr(d, field):
                self.overrides[field] = value

    def settings_for(self, scenario: Scenario) -> ReachabilityPlannerSettings:
        """The scenario's settings with the overrides; raises ValueError if invalid."""
        return replace(reachability_settings(scenario), **self.overrides)

    def change(self, scenario: Scenario, changes: dict[str, Any]
               ) -> ReachabilityPlannerSettings:
        """Take live changes (parameter name -> value); raises ValueError/TypeError with
        nothing changed if the settings they give are invalid."""
        overrides = dict(self.overrides)
        for name, value in changes.items():
            if name in REACH_PARAMETERS:
                overrides[REACH_PARAMETERS[name][0]] = value
        settings = replace(reachability_settings(scenario), **overrides)
        default = reachability_settings(scenario)
        self.overrides = {k: v for k, v in overrides.items() if v != getattr(default, k)}
        return settings

    def report(self, settings: ReachabilityPlannerSettings) -> None:
        """Show the values in force (``ros2 param get``)."""
        self.params.report({name: getattr(settings, field)
                            for name, (field, _) in REACH_PARAMETERS.items()})
