"""Section 4.5 examples: grid refinement of the level-set capture time and a second method.

Every example is solved with the default preset (WENO5 + TVD-RK3, re-initialisation every
10 steps) at two resolutions, ``N_COARSE`` and ``N_FINE`` nodes per axis, and asserts

* refinement: ``|T(N_COARSE) - T(N_FINE)| < refinement_tolerance`` (reasoning below);
* a REGRESSION PIN, not an independent check: the value this code gave at 161 nodes
  (``pinned_T``), within the same kind of tolerance at ``N_FINE``;
* a second, independent method: Zermelo extremals where Prop. 4.1 holds
  (``extremal_capture_time``), chapter 3's value of the affine game for flow (107), and
  for the games with a pursuer slower than the evader (eq. 97: Fig. 25 and its sub-game
  {P1, P3}, Figs. 27-28) the forbidden-region method of eq. (86)
  (:mod:`pe_ros.core.capture_game.forbidden_region`: Bellman steps on its own grid, no
  modified speed; validated on closed forms in test_forbidden_region.py);
* roles only where they are the same at every resolution measured (81, 121, 161) and,
  where there is one, the second method says the same.

The dissertation's printed value stands beside each case as ``paper_T`` and is never
asserted (the two methods here disagree with several of them, docs/reachability.md).

Fig. 25 (u3 = 0.5): the level-set solve used to lose P3's set (a sub-cell initial disk
drifted by a flow faster than P3 dissipates, test_forbidden_region.py) and played the game
without P3; since every front starts at least ``initial_radius_cells`` across it keeps P3,
which shortens the game by ~0.8 s, and agrees with the forbidden-region method
(docs/slower_pursuers.md). The two tests that were strict xfails now pass.

Not covered here (already asserted elsewhere, or too slow for this file's ~60 s budget):
Rankine u3 = 2 against extremals and the flow (106) roles (test_solve.py),
the channel flow (Fig. 30) and the closed loop (test_closed_loop_pursuit.py).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pytest

from pe_ros.core.capture_game import reachability_examples as ex
from pe_ros.core.capture_game.forbidden_region import (
    ForbiddenRegionSettings,
    solve_forbidden_region,
)
from pe_ros.core.capture_game.problem import CaptureGameProblem
from pe_ros.core.capture_game.solve import solve_capture_game
from pe_ros.core.capture_game.zermelo_extremals import extremal_capture_time
from pe_ros.core.level_set import LevelSetSettings
from pe_ros.core.linear_game.linear_flow_value import MinTimeValue

N_COARSE, N_FINE = 81, 121
# The module fixture solves all eight cases at both grids (~60 s on a quiet machine) inside the
# first test's timeout; a fresh-clone run at load 8-9 on 2 cores took over the suite's 300 s
# and errored all 15 tests. The timeout is a hang detector, not a speed check.
pytestmark = pytest.mark.timeout(1200)


def refinement_tolerance(T: float, spacing: float, v_evader: float) -> float:
    """Largest change of T between two grids that still counts as "converged".

    The capture times converge about first order (the initial disks are a fixed number of
    cells, docs/reachability.md), so the error is ~ C h. The bound used is the solver's own
    threshold for two capture times being equal (``solve_capture_game``'s default
    ``time_tolerance``, Definition 4.5): 1 % of T plus a quarter of the time the evader
    needs to cross one coarse cell. A larger change would make the redundant / active
    classification itself resolution-dependent; a wrong answer (e.g. the 4-16 % gaps to
    the printed values, 0.1-0.9 s) fails it by a wide margin.
    """
    return 0.01 * T + 0.25 * spacing / v_evader


@dataclass(frozen=True)
class Case:
    name: str
    make: Callable[[], CaptureGameProblem]
    paper_T: float | None            # printed in section 4.5: for comparison only
    pinned_T: float                  # REGRESSION PIN: this code, default preset, 161 nodes
    roles: dict[str, str] = field(default_factory=dict)   # asserted only if given


CASES = [
    # Fig. 25, all three pursuers, u3 = 0.5 (Prop. 4.1 fails: eq. 97). 81/121/161/201:
    # 4.284 / 4.393 / 4.411 / 4.474 since every front starts >= initial_radius_cells
    # across (before: 5.08-5.10 with P3's set lost). The forbidden-region method:
    # 3.69 / 4.26 / 4.51 / 4.58 at 101 / 201 / 401 / 565 (~4.7 extrapolated); both
    # converge from below (docs/slower_pursuers.md).
    Case("rankine_fig25", lambda: ex.rankine_three_pursuers(0.5, horizon=6.0),
         paper_T=4.25, pinned_T=4.411, roles={"P1": "active"}),
    # Fig. 25 subset {P1, P3}. 81/121/161/201: 4.887 / 4.884 / 4.900 / 4.912 (before,
    # P3 lost: 5.10-5.14; text: 5.04); forbidden region 4.34 / 4.75 / 4.91 (~5.0).
    Case("rankine_P1_P3",
         lambda: ex.rankine_three_pursuers(0.5, pursuers=(1, 3), horizon=6.0),
         paper_T=5.04, pinned_T=4.900, roles={"P1": "active"}),
    # Fig. 25 subset {P1} (u3 irrelevant). 81/121/161: 5.237 / 5.164 / 5.189.
    Case("rankine_P1", lambda: ex.rankine_three_pursuers(0.5, pursuers=(1,), horizon=6.0),
         paper_T=5.38, pinned_T=5.189, roles={"P1": "active"}),
    # Fig. 25 subset {P1, P2}. 81/121/161: 5.196 / 5.151 / 5.179; P2 redundant at all
    # three (docs table says "both active"; the extremals agree that T{P1,P2} = T{P1}).
    Case("rankine_P1_P2",
         lambda: ex.rankine_three_pursuers(0.5, pursuers=(1, 2), horizon=6.0),
         paper_T=5.33, pinned_T=5.179, roles={"P1": "active", "P2": "redundant"}),
    # Fig. 26, u3 = 2. 81/121/161: 1.524 / 1.513 / 1.515. Roles flip with resolution
    # (P2 redundant at 81, active at 121/161): not asserted.
    Case("rankine_u3_2", lambda: ex.rankine_three_pursuers(2.0, horizon=2.0),
         paper_T=1.31, pinned_T=1.515),
    # Fig. 27, four pursuers at 0.9. 81/121/161: 1.969 / 1.940 / 1.935; roles identical at
    # all three and with the fast preset (ENO2) too. Second method: the forbidden-region
    # test below (1.882 / 1.894 at 101 / 201, converging up).
    Case("four_slow", lambda: ex.rankine_four_slow_pursuers(horizon=2.5),
         paper_T=1.99, pinned_T=1.935,
         roles={"P1": "active", "P2": "active", "P3": "active", "P4": "guard"}),
    # Fig. 28, flow (106), faster evader. 81/121/161: 1.529 / 1.539 / 1.541. Roles change
    # with resolution (all active at 81, P4 active at 121, P3 P4 guards at 161): not
    # asserted. (The fast preset, ENO2 on a band, gives 1.89 / 1.84 / 1.79: not converged.)
    # Forbidden region: 1.502 / 1.527 at 101 / 201 (converging up; test below).
    Case("faster_evader_106", lambda: ex.faster_evader(True, horizon=2.5),
         paper_T=1.71, pinned_T=1.541),
    # Fig. 31, flow (107), 1 v 1. 81/121/161: 0.9704 / 0.9728 / 0.9742.
    Case("one_on_one_107", lambda: ex.one_on_one_107(horizon=1.5),
         paper_T=1.08, pinned_T=0.974, roles={"P1": "active"}),
]


def _solve(case: Case, n: int):
    res = solve_capture_game(case.make(), LevelSetSettings.default(grid_shape=n), paths=False)
    assert res.status == "captured", f"{case.name} at {n}: {res.message}"
    return res


def _spacing(problem: CaptureGameProblem, n: int) -> float:
    lo, hi = np.asarray(problem.domain.lower, float), np.asarray(problem.domain.upper, float)
    return float(np.max((hi - lo) / (n - 1)))


@pytest.fixture(scope="module")
def solved() -> dict[str, tuple]:
    return {c.name: (_solve(c, N_COARSE), _solve(c, N_FINE)) for c in CASES}


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_capture_time_converges_under_refinement(case: Case, solved) -> None:
    coarse, fine = solved[case.name]
    prob = case.make()
    v_e = prob.evader.max_speed
    tol = refinement_tolerance(fine.capture_time, _spacing(prob, N_COARSE), v_e)
    assert abs(coarse.capture_time - fine.capture_time) < tol   # paper: case.paper_T
    # REGRESSION PIN (this code at 161 nodes), bound at the finer spacing
    tol_fine = refinement_tolerance(fine.capture_time, _spacing(prob, N_FINE), v_e)
    assert abs(fine.capture_time - case.pinned_T) < tol_fine  # paper: case.paper_T
    for pid, role in case.roles.items():
        assert coarse.roles[pid] == role and fine.roles[pid] == role


# Extremals for the Rankine {P1} / {P1, P2} games (Prop. 4.1 holds: evader 1 <= 1.2, 1.5).
# 240 headings, 0.02 s scan, 0.04 m raster: 5.20 for {P1}; 480 / 0.01 / 0.02 also gives
# 5.20 (116 s, not run). Past caustics the extremal polygon over-estimates the front's
# reach only inside the set, so its T is an upper estimate good to ~ the scan step plus the
# raster over the closing speed; the level-set T oscillates by +-0.04 under refinement at
# T ~ 5 (above). Tolerance 0.1 s = the docs' stated agreement at T ~ 5, < 2 % of T.
EXTREMAL_TOL = 0.1


@pytest.mark.parametrize("pursuers, paper_T", [((1,), 5.38), ((1, 2), 5.33)],
                         ids=["P1", "P1_P2"])
def test_rankine_long_horizon_agrees_with_extremals(pursuers, paper_T, solved) -> None:
    name = "rankine_P1" if pursuers == (1,) else "rankine_P1_P2"
    fine = solved[name][1]
    pos = {1: ((13, 13), 1.5), 2: ((16, 14), 1.2)}
    t_ext, _ = extremal_capture_time(ex.rankine_flow(), [pos[k] for k in pursuers],
                                     ((14, 15), 1.0), t_max=5.6, dt_scan=0.02,
                                     n_headings=240, raster=0.04)
    assert t_ext is not None                                   # both methods: capture
    assert abs(fine.capture_time - t_ext) < EXTREMAL_TOL       # paper: paper_T
    if pursuers == (1, 2):
        # P2 redundant by both methods: removing it leaves T unchanged (Definition 4.5)
        t_p1 = solved["rankine_P1"][1].capture_time
        assert abs(fine.capture_time - t_p1) <= refinement_tolerance(t_p1, 25 / 120, 1.0)
        assert fine.roles["P2"] == "redundant"


# --- the eq. (97) games against the forbidden-region method (eq. 86) ---------------------

def _fr(problem: CaptureGameProblem, n: int) -> float | None:
    """Forbidden-region capture time at ``n`` nodes per axis, dt = 0.1 s x 100 / (n - 1)."""
    res = solve_forbidden_region(problem, ForbiddenRegionSettings(grid_shape=n,
                                                                  dt=10.0 / (n - 1)))
    return res.capture_time


@pytest.mark.slow
def test_fig25_ordering_by_the_forbidden_region_method() -> None:
    """The text's ordering T < T13 < T12 (P2 and P3 both shorten the game) by the
    second method, at 101 nodes: 3.69 < 4.34 < 5.18 (at 201: 4.26 < 4.75 < 5.195; at 401
    4.51 < 4.91 < 5.204; docs/slower_pursuers.md). The method is low by up to ~1 s at this grid
    for the games with P3 (its cut of the evader's set converges from below) and by
    0.01 s for {P1, P2}, so the gaps asserted are those that hold at every grid measured.
    Catches a second method in which the slow P3 does not matter (the level-set
    failure) or in which it blocks too much (T13 below T). Paper: 4.25 < 5.04 < 5.33."""
    T = _fr(ex.rankine_three_pursuers(0.5, horizon=6.0), 101)
    T13 = _fr(ex.rankine_three_pursuers(0.5, pursuers=(1, 3), horizon=6.0), 101)
    T12 = _fr(ex.rankine_three_pursuers(0.5, pursuers=(1, 2), horizon=6.0), 101)
    assert T is not None and T13 is not None and T12 is not None
    assert T13 - T > 0.15 and T12 - T13 > 0.15


def test_fig25_level_set_keeps_the_slow_pursuer(solved) -> None:
    """P3's reachable set is never empty (it contains the drift of its start); at the
    level-set T it must still be there. Catches a lost front."""
    for res in solved["rankine_fig25"]:
        assert float(np.min(res.fields["P3"])) < 0.0


def test_fig25_slow_pursuer_shortens_the_game_as_in_the_forbidden_region_method(
        solved) -> None:
    """T12 - T (what P3 adds) by the level sets against the forbidden-region method's
    lower bound: the second method's T12 - T falls under refinement (1.49, 0.94, 0.69 s
    at 101 / 201 / 401) towards ~0.5 s; 0.3 s is below every value and its
    extrapolation. Catches P3 not mattering. Paper: T12 - T = 1.08."""
    for res, ref in zip(solved["rankine_fig25"], solved["rankine_P1_P2"]):
        assert ref.capture_time - res.capture_time > 0.3


@pytest.mark.parametrize("name", ["four_slow", "faster_evader_106"])
def test_figs_27_28_agree_with_the_forbidden_region_method(name: str, solved) -> None:
    """Figs. 27 (four pursuers at 0.9) and 28 (0.65, 0.65, 0.95, 0.95; flow 106): the
    forbidden-region method at 201 nodes against the level sets at 121.

    Error model of the second method: its cut ``max(phi_E, r - phi_P)`` is a kink, and
    the Bellman step reads it by linear interpolation, which over-estimates a kink of
    slope jump 2 by at most h / 2: the evader's set lags by up to h / 2 along the slow
    pursuers' fronts, so T is low by at most (h / 2) / (dm/dt), dm/dt the margin's
    closing rate at T (from its last two steps). It converges from below (Fig. 27:
    1.882 / 1.894 / 1.901 at 101 / 201 / 401; Fig. 28: 1.502 / 1.527 / 1.525), the level
    sets from above (1.969 / 1.940 / 1.935 and 1.529 / 1.539 / 1.541 at 81 / 121 / 161:
    their slow pursuers' sets fall 0.06-0.25 cells short of the exact reach at t = 1 s,
    benchmarks/forbidden_region_refinement.py --fronts); the level set's bound is its
    refinement tolerance. Catches a level-set eq. (97) that lets the evader through a
    slower pursuer's set or loses a pursuer (escape, or T off by tenths), and a second
    method above the level sets (its error has a sign). Paper: 1.99, 1.71."""
    case = next(c for c in CASES if c.name == name)
    fine = solved[name][1]
    n = 201
    fr = solve_forbidden_region(case.make(), ForbiddenRegionSettings(grid_shape=n,
                                                                     dt=10.0 / (n - 1)))
    assert fr.captured and fine.capture_time is not None and fr.capture_time is not None
    rate = (fr.margins[-1] - fr.margins[-2]) / (fr.times[-1] - fr.times[-2])
    assert rate > 0.5                                        # a clean closing (measured 0.9)
    fr_tol = 0.5 * fr.spacing / rate
    ls_tol = refinement_tolerance(fine.capture_time, _spacing(case.make(), N_FINE), 1.0)
    gap = fine.capture_time - fr.capture_time
    assert -ls_tol < gap < fr_tol + ls_tol                   # paper: case.paper_T


def test_flow_107_agrees_with_chapter_3_value(solved) -> None:
    """Flow (107) is affine: the 1-v-1 game is chapter 3's relative game
    dx/dt = A x + (v_P - v_E) w, x = X_E - X_P, whose value MinTimeValue computes from
    support functions (no PDE). Point capture: l = 1e-4 (l = 1e-3 gives 0.97689, 1e-4
    0.97719, the l -> 0 limit moves by l / k). Paper: T = 1.08."""
    prob = ex.one_on_one_107()
    A = ex.affine_107_flow().jacobian(np.zeros((1, 2)), 0.0)[0]
    k = prob.pursuers[0].max_speed - prob.evader.max_speed
    x = np.asarray(prob.evader.position, float) - np.asarray(prob.pursuers[0].position, float)
    t3 = MinTimeValue(A, k, 1e-4, horizon=4.0).evaluate(x).time         # 0.97719
    coarse, fine = solved["one_on_one_107"]
    h_c, h_f = _spacing(prob, N_COARSE), _spacing(prob, N_FINE)
    # A front error of a quarter cell closes at k: T error <= h / (4 k) (0.0069 s at 121).
    # Measured 0.9728 (121), 0.0044 below t3.
    assert abs(fine.capture_time - t3) < h_f / (4 * k)
    # First-order convergence (T = T* + C h): Richardson's T* from 81 and 121 removes the
    # leading error; what is left is O(h^2) ~ (C h_f)^2-size, bounded here by a tenth of a
    # fine cell at the closing speed (0.0028 s). Measured: T* = 0.97751, 0.0003 from t3.
    t_star = (h_c * fine.capture_time - h_f * coarse.capture_time) / (h_c - h_f)
    assert abs(t_star - t3) < 0.1 * h_f / k                    # paper: 1.08


@pytest.mark.parametrize("n", [N_COARSE, N_FINE])
def test_no_flow_faster_evader_escapes_over_full_horizon(n: int) -> None:
    """Fig. 29: without flow the evader (1 m/s) outruns pursuers at 0.65 and 0.95, so the
    usable set never empties (every pursuer slower: escape in any straight line away).
    Paper: escape. Horizon 6 s as in docs (the other suite uses 2.5 s at 101)."""
    res = solve_capture_game(ex.faster_evader(with_flow=False, horizon=6.0),
                             LevelSetSettings.default(grid_shape=n), paths=False)
    assert res.status == "escaped" and res.capture_time is None
