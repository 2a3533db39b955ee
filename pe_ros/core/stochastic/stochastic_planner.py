"""Prop. 6.1's game at a replan of the live planner (chapter 6, section 6.3, with chapter 4).

The planner's ``reachability`` mode (:class:`~pe_ros.core.capture_game.reachability_planner.
ReachabilityPlanner`) in a stochastic flow plays, at every replan and from the observed
(noisy) states, two games on the same grid:

* the mean game (chapter 4's on the drift F, eqs. 139-140): its roles and backtracked
  optimal paths (eqs. 99-102) steer the pursuers, exactly as in a deterministic flow (a
  :class:`~pe_ros.core.flow.stochastic_flow.StochasticFlow`'s velocity is F);
* Prop. 6.1's game (:func:`~.stochastic_game.solve_stochastic_game`): the expected capture
  time ``T``, its probability ``beta^2`` and the confidence ``beta`` the plan carries.

For display the plan also carries (:func:`augmented_snapshots`) the boundaries of the
augmented sets of Def. 6.3, ``R~ = R + E``, at the mean fronts' times (the pursuers' without
the capture radius: Def. 6.3's own sets), and (:func:`vehicle_ellipses`) each steered
vehicle's confidence ellipse ``{Y : Y' Sigma^-1 Y <= alpha}`` at ``T`` around its mean
position on its optimal path then.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..capture_game.front_snapshots import FrontSnapshot, _field_at
from ..capture_game.problem import CaptureGameProblem, CaptureGameResult
from ..level_set.contour import zero_contour
from ..level_set.grid import Grid
from ..level_set.settings import LevelSetSettings
from ..sim.scenario import Scenario
from .augmented_sets import CovarianceModel, augmented_level, front_segments
from .stochastic_game import StochasticGameResult, covariance_models, solve_stochastic_game

_NO_SEGMENTS = np.zeros((0, 2, 2))


def diffusion_refusal(scenario: Scenario, mode: str | None = None) -> str | None:
    """Why planner ``mode`` (default the scenario's ``planner.mode``) cannot take the
    scenario's stochastic flow, as the problem of the field ``flow.diffusion``; ``None`` where
    it can: a deterministic flow, or ``reachability`` / ``team`` in 2D (Prop. 6.1's game at
    every replan). Every other mode (``relay``, ``zvd``, and the reachability modes in 3D,
    where the augmented sets are not built) would plan on the drift F alone and ignore G: the
    issue asks for a refusal, not a plan on the mean."""
    from ..planners import plays_stochastic_game

    if not scenario.flow.is_stochastic:
        return None
    if scenario.controller.kind == "gtddp":
        # the GT-DDP controller steers on the drift F (chapter 7's game); chapter 8's
        # stochastic GT-DDP has its own noise model, not this flow's G
        return ("controller gtddp cannot use a stochastic flow (it plans on the drift F and "
                "ignores G); remove the diffusion or the controller")
    mode = mode or scenario.planner.mode
    if plays_stochastic_game(scenario, mode):
        return None
    where = (f"planner mode {mode!r} in 3D" if mode in ("reachability", "team")
             else f"planner mode {mode!r}")
    return (f"{where} cannot use a stochastic flow (it would plan on the drift F and ignore "
            "G); use planner mode reachability or team in 2D (Prop. 6.1), or remove the "
            "diffusion")


@dataclass(frozen=True)
class StochasticPlan:
    """Prop. 6.1's game of one replan: ``result`` (``T``, ``beta^2``, ``beta``) and the
    covariance model of every player (id -> model; ``None``: no noise) used to draw the
    augmented sets and the ellipses."""

    result: StochasticGameResult
    covariances: dict[str, CovarianceModel | None] = field(default_factory=dict)


def play_stochastic_game(problem: CaptureGameProblem, settings: LevelSetSettings,
                         confidence: float) -> StochasticPlan:
    """:func:`~.stochastic_game.solve_stochastic_game` of ``problem`` at ``settings`` and
    ``confidence`` (``beta``), with the covariance models it used. Raises ``ValueError``
    where the game does not apply (3D, an evader faster than a pursuer)."""
    res = solve_stochastic_game(problem, settings, confidence)
    models, _ = covariance_models(problem, "auto" if res.covariance_mode == "none"
                                  else res.covariance_mode, problem.t0 + problem.horizon)
    return StochasticPlan(res, models)


def _augmented_boundary(grid: Grid, phi: NDArray[np.float64], model: CovarianceModel | None,
                        t: float, alpha: float) -> NDArray[np.float64]:
    segs = front_segments(grid, phi)
    if model is None or len(segs) == 0:
        return segs
    S = model.at(0.5 * (segs[:, 0] + segs[:, 1]), t)
    x, y = grid.axes
    return zero_contour(x, y, augmented_level(grid, phi, segs, S, alpha))


def augmented_snapshots(mean: CaptureGameResult, plan: StochasticPlan,
                        fronts: tuple[FrontSnapshot, ...]) -> tuple[FrontSnapshot, ...]:
    """The augmented sets' boundaries (Def. 6.3) at the times of ``fronts`` (the mean game's
    :func:`~pe_ros.core.capture_game.front_snapshots.front_snapshots`): one
    :class:`FrontSnapshot` per time, ``fronts`` id -> segments ``(k, 2, 2)`` [m], ``usable``
    empty. The mean fields come from ``mean.history`` (linear in time, as the fronts do), the
    last time's from ``mean.fields``."""
    grid = mean.grid
    if grid is None or grid.dimension != 2 or not fronts:
        return ()
    alpha = plan.result.alpha
    out = []
    for k, snap in enumerate(fronts):
        last = k == len(fronts) - 1
        hist = mean.history
        aug = {}
        for aid in snap.fronts:
            if last or hist is None or not hist.times:
                phi = np.asarray(mean.fields[aid], float)
            else:
                phi = _field_at(hist, aid, snap.time)
            aug[aid] = _augmented_boundary(grid, phi, plan.covariances.get(aid), snap.time,
                                           alpha)
        out.append(FrontSnapshot(snap.time, aug, _NO_SEGMENTS.copy()))
    return tuple(out)


@dataclass(frozen=True)
class VehicleEllipse:
    """Confidence ellipse of one vehicle: ``center`` ``(2,)`` [m] (its mean position at
    ``time``), ``covariance`` ``Sigma`` ``(2, 2)`` [m^2], ``time`` [s]; the ellipse is
    ``{Y : (Y - center)' Sigma^-1 (Y - center) <= alpha}``."""

    vehicle_id: str
    center: NDArray[np.float64]
    covariance: NDArray[np.float64]
    time: float


def vehicle_ellipses(mean: CaptureGameResult, plan: StochasticPlan
                     ) -> tuple[VehicleEllipse, ...]:
    """At Prop. 6.1's ``T``, the ellipse of every vehicle with a mean optimal path (the
    active pursuers and the evader, eqs. 99-103), centred on the path's position at ``T``
    (its end if ``T`` is later). Empty if the game found no capture."""
    T = plan.result.capture_time
    if T is None:
        return ()
    out = []
    for aid, path in mean.paths.items():
        c = np.array([np.interp(T, path.times, path.positions[:, j]) for j in range(2)])
        model = plan.covariances.get(aid)
        S = np.zeros((2, 2)) if model is None else np.asarray(model.at(c[None, :], T)[0])
        out.append(VehicleEllipse(aid, c, S, float(T)))
    return tuple(out)
