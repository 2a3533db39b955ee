"""The expected capture time of Prop. 6.1 by level sets and augmented sets (section 6.3).

``T = inf {t : R~_E(t) \\ R~_P(t) = empty}``, with probability ``beta^2`` (``beta`` the
confidence of the ellipses). The mean fronts of every player are eq. (94)'s with the drift F
(eqs. 139-140), advanced together by the chapter 4 propagator and started from chapter 4's
small-time ellipses (:mod:`pe_ros.core.capture_game.propagation`: the same start time
``t_init``, the same validation). After every step each mean field is turned into its
augmented level function (:mod:`.augmented_sets`) and the chapter 4 capture test runs on
those: ``min_X max(psi_E, -min_i psi_P^i)`` below the grid scale
(:func:`~pe_ros.core.capture_game.usable_set.usable_margin_subcell`), several pursuers by the
union (the min) as in chapters 4-5. ``T`` is the secant root of that margin between the two
steps around it and ``X_f`` its minimiser interpolated alike, as chapter 4 does. A capture
radius ``r`` dilates each pursuer's mean set before its ellipses (by the exact distance to
its front): ``R_P + B(r) + E = R~_P + B(r)``, so the containment is Prop. 6.1's with capture
within ``r``, and the pursuers' ``psi`` are those of the dilated sets.

The augmented fields are computed only where the test can need them: the evader's in the
box of its mean front widened by its largest ellipse and ``PAD_CELLS``; the pursuers' at
the nodes where the evader's is below ``PAD_CELLS`` cells (the margin is a minimum over
``psi_E <= |margin|``, and a step moves it by well under a pad). Elsewhere they hold
``+-pad`` by the mean sign.

Covariances (``covariance_mode``): ``"uniform"`` - one ``Sigma(t)`` per player for its whole
set (eq. 132 with ``D`` constant: an affine steady drift and a constant diffusion);
``"characteristics"`` - ``Sigma`` carried along the extremals of eq. (139)
(:class:`~.augmented_sets.CharacteristicCovariance`); ``"auto"`` picks the first when it
applies. ``diffusions``: a per-player diffusion (id -> ``G G'`` callable) instead of the
flow's (the chapter's model has one G for all; per-player noise is the case where the
ellipses do not cancel, docs/chapter6.md). A deterministic flow is played as zero
diffusion: the augmented sets are the mean sets and T is chapter 4's.
"""

from __future__ import annotations

import time as _time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..capture_game.problem import (
    CANCELLED,
    CAPTURED,
    ESCAPED,
    Cancel,
    CaptureGameProblem,
    Progress,
)
from ..capture_game.propagation import (
    EVADER_MIN_RADIUS_CELLS,
    PLAYER_MIN_RADIUS_CELLS,
    small_time_front,
    validate,
)
from ..capture_game.usable_set import usable_margin_subcell
from ..level_set.front_propagator import FrontPropagator
from ..level_set.grid import Grid
from ..level_set.settings import LevelSetSettings
from .augmented_sets import (
    CharacteristicCovariance,
    CovarianceModel,
    UniformCovariance,
    augmented_level,
    front_segments,
)
from .moments import chi2_radius

#: the augmented fields are computed this many cells beyond where the test needs them
PAD_CELLS = 4.0
COVARIANCE_MODES = ("auto", "uniform", "characteristics")

CovarianceRate = Callable[[NDArray[np.float64], float], NDArray[np.float64]]


@dataclass(frozen=True)
class StochasticGameResult:
    """Outcome of :func:`solve_stochastic_game`.

    ``status``: captured | escaped (the augmented evader set is not covered at the horizon)
    | cancelled. ``capture_time`` [s]: Prop. 6.1's ``T``; ``probability``: ``beta^2``;
    ``confidence``: ``beta``; ``alpha``: the chi-squared radius; ``capture_point``: X_f
    (``(2,)`` [m], where the augmented sets last overlapped). ``mean_fields`` /
    ``augmented_fields``: id -> field on ``grid`` (``grid.shape``) at ``T`` (at ``t_end`` if
    not captured); the augmented ones on the whole grid, the pursuers' with the capture
    radius included. ``covariances``: id -> ``Sigma`` at
    ``T`` of the front point nearest X_f, ``(2, 2)`` [m^2]. ``covariance_mode``: uniform |
    characteristics | none (zero diffusion). ``margins``: ``(times, margin)`` after every
    step [s, m]. ``timings`` [s]: ``steps_secs``, ``augment_secs`` (fronts -> augmented
    fields), ``capture_test_secs``, ``covariance_secs``, ``total_secs``.
    """

    success: bool
    status: str
    message: str
    capture_time: float | None
    probability: float
    confidence: float
    alpha: float
    capture_point: NDArray[np.float64] | None
    t_init: float
    t_end: float
    steps: int
    grid: Grid
    covariance_mode: str
    mean_fields: dict[str, NDArray[np.float64]] = field(default_factory=dict)
    augmented_fields: dict[str, NDArray[np.float64]] = field(default_factory=dict)
    covariances: dict[str, NDArray[np.float64]] = field(default_factory=dict)
    margins: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None
    timings: dict[str, float] = field(default_factory=dict)

    @property
    def captured(self) -> bool:
        return self.status == CAPTURED


def _zero_rate(x: NDArray[np.float64], t: float) -> NDArray[np.float64]:
    return np.zeros(np.shape(x)[:-1] + (2, 2))


def covariance_models(problem: CaptureGameProblem, mode: str, t_stop: float, *,
                      diffusions: dict[str, CovarianceRate] | None = None,
                      characteristics: int = 512, dt: float = 0.01
                      ) -> tuple[dict[str, CovarianceModel | None], str]:
    """Per player, the covariance model of :mod:`.augmented_sets` (``None``: no noise), and
    the mode used. ``ValueError`` for ``"uniform"`` where ``D`` or ``G`` varies."""
    if mode not in COVARIANCE_MODES:
        raise ValueError(f"covariance_mode must be one of {COVARIANCE_MODES}, got {mode!r}")
    flow = problem.flow
    diffusion = getattr(flow, "diffusion", None) if flow.is_stochastic else None
    rates: dict[str, CovarianceRate | None] = {}
    constant: dict[str, bool] = {}
    for a in (*problem.pursuers, problem.evader):
        if diffusions is not None and a.id in diffusions:
            rates[a.id] = diffusions[a.id]
            q = np.asarray(diffusions[a.id](np.array([a.position, np.add(a.position, 1.0)]),
                                            problem.t0))
            constant[a.id] = bool(np.allclose(q[0], q[1]))
        elif diffusion is not None:
            rates[a.id] = diffusion.covariance_rate
            constant[a.id] = bool(diffusion.is_constant)
        else:
            rates[a.id], constant[a.id] = None, True
    if all(r is None for r in rates.values()):
        return {k: None for k in rates}, "none"
    uniform_ok = flow.is_affine and flow.is_steady and all(constant.values())
    if mode == "uniform" and not uniform_ok:
        raise ValueError("covariance_mode 'uniform' needs an affine steady drift and a "
                         "constant diffusion (D and G G' the same on every mean path)")
    use_uniform = uniform_ok and mode != "characteristics"
    models: dict[str, CovarianceModel | None] = {}
    for a in (*problem.pursuers, problem.evader):
        rate = rates[a.id]
        if rate is None:
            models[a.id] = None
        elif use_uniform:
            x = np.array([a.position], float)
            D = np.asarray(flow.jacobian(x, problem.t0), float)[0]
            models[a.id] = UniformCovariance(D, np.asarray(rate(x, problem.t0), float)[0],
                                             problem.t0)
        else:
            models[a.id] = CharacteristicCovariance(flow, rate, a.position, a.max_speed,
                                                    problem.t0, t_stop, n=characteristics,
                                                    dt=dt)
    return models, "uniform" if use_uniform else "characteristics"


def solve_stochastic_game(problem: CaptureGameProblem, settings: LevelSetSettings | None = None,
                          confidence: float = 0.95, *, covariance_mode: str = "auto",
                          diffusions: dict[str, CovarianceRate] | None = None,
                          characteristics: int = 512, progress: Progress | None = None,
                          cancel: Cancel | None = None) -> StochasticGameResult:
    """Prop. 6.1's expected capture time ``T`` and its probability ``beta^2`` (module
    docstring). ``problem.flow``: a stochastic flow (its drift and diffusion) or a
    deterministic one (zero diffusion). 2D, ``v_bar <= min_i u_bar_i`` (the chapter's
    setting). ``progress(fraction, message)`` and ``cancel()`` as in
    :func:`~pe_ros.core.capture_game.solve.solve_capture_game`."""
    settings = settings or LevelSetSettings()
    alpha = chi2_radius(confidence, 2)
    if problem.domain.dimension != 2:
        raise ValueError("stochastic game: 2D only (augmented sets from 2D fronts)")
    if not problem.prop_4_1:
        raise ValueError("stochastic game: needs v_bar <= every pursuer's speed (chapter 6 "
                         "assumes v_bar < u_bar)")
    tic = _time.perf_counter()
    clock = dict.fromkeys(("steps_secs", "augment_secs", "capture_test_secs"), 0.0)
    t0 = problem.t0
    t_stop = t0 + problem.horizon
    models, mode = covariance_models(problem, covariance_mode, t_stop, diffusions=diffusions,
                                     characteristics=characteristics)
    clock["covariance_secs"] = _time.perf_counter() - tic
    grid = Grid.from_box(problem.domain, settings.grid_shape)
    prop = FrontPropagator(grid, problem.flow, settings,
                           problem.domain.obstacle_distance(grid.points))
    validate(problem, grid, prop)
    h = grid.min_spacing
    h_max = float(np.max(grid.spacing))
    pad = PAD_CELLS * h
    r = problem.capture_radius
    pursuers, ev = problem.pursuers, problem.evader
    agents = (*pursuers, ev)
    pids = [p.id for p in pursuers]
    order = [*pids, ev.id]
    # chapter 4's start (run_fronts under Prop. 4.1): small-time ellipses of at least
    # PLAYER_MIN_RADIUS_CELLS, the evader's holding a node
    u_max = max(a.max_speed for a in agents)
    cells = max(settings.initial_radius_cells / u_max,
                EVADER_MIN_RADIUS_CELLS / ev.max_speed,
                PLAYER_MIN_RADIUS_CELLS / min(a.max_speed for a in agents))
    t_init = min(t0 + cells * h, t0 + 0.5 * (t_stop - t0))
    phis = {a.id: small_time_front(prop, problem.flow, np.array(a.position), a.max_speed, t0,
                                   t_init) for a in agents}
    speeds = [prop.speed_field(a.max_speed) for a in agents if a.id != ev.id] + \
        [prop.speed_field(ev.max_speed)]

    def sigma(aid: str, segs: NDArray[np.float64], t: float) -> NDArray[np.float64]:
        model = models[aid]
        if model is None or len(segs) == 0:
            return np.zeros((len(segs), 2, 2))
        if isinstance(model, UniformCovariance):    # one Sigma: augmented_level broadcasts
            return model.matrix(t)
        return model.at(0.5 * (segs[:, 0] + segs[:, 1]), t)

    def extent(aid: str, t: float) -> float:
        model = models[aid]
        return 0.0 if model is None else float(np.sqrt(alpha) * model.largest_axis(t))

    gx, gy = grid.axes

    def in_box(lo: NDArray[np.float64], hi: NDArray[np.float64]) -> NDArray[np.bool_]:
        # the nodes P with lo <= P <= hi, from the axes (the grid is a tensor product)
        return ((gx >= lo[0]) & (gx <= hi[0]))[:, None] & ((gy >= lo[1]) & (gy <= hi[1]))

    def augmented(ph: dict[str, NDArray[np.float64]], t: float, full: bool = False
                  ) -> dict[str, NDArray[np.float64]]:
        c0 = _time.perf_counter()
        out = {}
        seg_e = front_segments(grid, ph[ev.id])
        region: NDArray[np.bool_] | None = None
        if not full and len(seg_e):
            lo = seg_e.reshape(-1, 2).min(0) - extent(ev.id, t) - pad
            hi = seg_e.reshape(-1, 2).max(0) + extent(ev.id, t) + pad
            region = in_box(lo, hi)
        out[ev.id] = augmented_level(grid, ph[ev.id], seg_e, sigma(ev.id, seg_e, t), alpha,
                                     region=region, fill=pad)
        near = None if full else out[ev.id] < pad
        box = None
        if near is not None and near.any():
            rows, cols = np.flatnonzero(near.any(axis=1)), np.flatnonzero(near.any(axis=0))
            box = (np.array([gx[rows[0]], gy[cols[0]]]), np.array([gx[rows[-1]], gy[cols[-1]]]))
        for i in pids:
            reach = extent(i, t) + 2 * pad
            window = None if box is None else (box[0] - reach, box[1] + reach)
            phi_r = ph[i]
            if r > 0.0:
                # the capture radius dilates the mean set first, R_P + B(r) + E = R~_P + B(r),
                # by the exact Euclidean distance to the mean front (psi of a disk of radius
                # r: d_k r - r is the distance less r); the HJ field's own r-level is no
                # distance (|grad phi| drifts from 1 in a straining flow: 10 ms on T here)
                region_r = None
                window0 = window
                if box is not None:
                    wide = reach + 2.0 * h_max
                    # the r-front lies r outside the mean set: nodes more than two cells
                    # inside it only need their sign (the fill)
                    region_r = in_box(box[0] - wide, box[1] + wide) & (ph[i] > -2.0 * h)
                    window0 = (box[0] - wide - r - pad, box[1] + wide + r + pad)
                seg0 = front_segments(grid, ph[i], window0)
                # outside the mean set phi_r is needed exactly only next to its zero set
                # (the crossed edges' ends, |phi_r| <= a cell: phi_r is a distance less r);
                # farther out its sign (> 0) is all the tests below read
                phi_r = augmented_level(grid, ph[i], seg0, (r * r / alpha) * np.eye(2), alpha,
                                        region=region_r, fill=pad + r,
                                        clip_outside=None if box is None else 2.0 * h_max)
            # only the front pieces that can be nearest to a node of the region (psi is a
            # distance to first order: farther ones give values above the pad; the window
            # also keeps out the r-front's spurious pieces at the edge of region_r)
            seg = front_segments(grid, phi_r, window)
            region = near
            if near is not None and r > 0.0:
                # phi_r is a distance: psi_P <= phi_r there, so nodes deeper than the pad
                # would be clipped to -pad anyway
                region = near & (phi_r > -pad)
            out[i] = augmented_level(grid, phi_r, seg, sigma(i, seg, t), alpha, region=region,
                                     fill=pad)
        clock["augment_secs"] += _time.perf_counter() - c0
        return out

    def margin(psi: dict[str, NDArray[np.float64]], window: float | None = None
               ) -> tuple[float, NDArray[np.float64]]:
        c0 = _time.perf_counter()
        m, x, _ = usable_margin_subcell(grid, psi[ev.id], [psi[i] for i in pids], 0.0,
                                        window=window)
        clock["capture_test_secs"] += _time.perf_counter() - c0
        return float(m), x

    def finish(status: str, T: float | None, X_f: NDArray[np.float64] | None, t_end: float,
               fields: dict[str, NDArray[np.float64]], msg: str,
               times: list[float], ms: list[float]) -> StochasticGameResult:
        t_fields = T if T is not None else t_end
        aug = augmented(fields, t_fields, full=True) if status != CANCELLED else {}
        covs: dict[str, NDArray[np.float64]] = {}
        where = X_f if X_f is not None else np.array(ev.position, float)
        for aid in order:
            model = models[aid]
            covs[aid] = (np.zeros((2, 2)) if model is None
                         else model.at(np.asarray(where, float)[None, :], t_fields)[0])
        clock["total_secs"] = _time.perf_counter() - tic
        return StochasticGameResult(
            status != CANCELLED, status, msg, T, float(confidence) ** 2, float(confidence),
            alpha, X_f, t_init, t_end, prop.steps, grid, mode, fields, aug, covs,
            (np.array(times), np.array(ms)), dict(clock))

    times: list[float] = []
    ms: list[float] = []
    t = t_init
    m_prev, x_prev = margin(augmented(phis, t))
    times.append(t)
    ms.append(m_prev)
    if m_prev >= 0.0:
        return finish(CAPTURED, t_init, x_prev, t, phis, _message(t_init, x_prev, confidence),
                      times, ms)
    last_report = -1.0
    while t < t_stop - 1e-12:
        if cancel is not None and cancel():
            return finish(CANCELLED, None, None, t, phis, "cancelled", times, ms)
        c0 = _time.perf_counter()
        new, dt = prop.step([phis[k] for k in order], speeds, t, t_stop)
        clock["steps_secs"] += _time.perf_counter() - c0
        prev, phis = phis, dict(zip(order, new))
        t_new = t + dt
        m, x = margin(augmented(phis, t_new))
        times.append(t_new)
        ms.append(m)
        if m >= 0.0:
            # as chapter 4: the previous margin polished whatever its size, then the secant
            # root (the margin is linear in t near T) and X_f interpolated alike
            m_prev, x_prev = margin(augmented(prev, t), window=np.inf)
            a = -m_prev / (m - m_prev) if m > m_prev else 1.0
            T = t + a * dt
            X_f = (1 - a) * x_prev + a * x
            fields_T = {k: (1 - a) * prev[k] + a * phis[k] for k in order}
            return finish(CAPTURED, T, X_f, t_new, fields_T, _message(T, X_f, confidence),
                          times, ms)
        m_prev, x_prev, t = m, x, t_new
        if progress is not None and (t - t0) / (t_stop - t0) - last_report >= 0.05:
            last_report = (t - t0) / (t_stop - t0)
            progress(last_report, f"augmented fronts at t={t:.3f} s")
    return finish(ESCAPED, None, None, t, phis,
                  f"escape: the evader's augmented set is not covered at t={t:.3f} s "
                  "(horizon)", times, ms)


def _message(T: float, X_f: NDArray[np.float64], confidence: float) -> str:
    return (f"expected capture at T={T:.3f} s at X_f={np.round(X_f, 3).tolist()} with "
            f"probability {confidence ** 2:.4f} (beta^2, beta={confidence:g})")
