"""The hand-written derivatives of the live game against finite differences in general flows.

:class:`FlowFieldPursuitGame` writes ``F_x, F_u, F_v`` (eq. 146), the gradient and Hessian
blocks of ``L = (P - E) . (dP/dt - dE/dt)`` (eq. 153) and the terminal derivatives by hand
from ``flow.velocity`` and ``flow.jacobian``. ``test_flow_pursuit_game.py`` compares them
with the text's game, whose flow is *linear* in X: there ``J_P = J_E`` and the flow's
Hessian is zero, so a wrong cross block ``d^2 L / dP dE`` or a wrong ``sum_i r_i d^2 w_i``
term passes it. Here the reference is finite differences of the game's own ``dynamics`` and
``running_cost`` (nothing else of the class is used) in flows that are non-affine and
time-varying:

* an :class:`ExpressionFlow` with ``sin``/``cos`` in ``x``, ``y`` and ``t`` (vectorised in
  time: one call for all samples);
* the unsteady :class:`ChannelFlow` (Fig. 30's substitute: doublets and a Lamb-Oseen
  street; not time-vectorised, so the per-time loop is exercised; its Jacobian is the
  contract's central difference);
* a steady :class:`RankineFlow` (eqs. 104-105) with points inside and outside the cores
  (kept 0.05 m off the radii, where w is not smooth).

Reference stencils: first derivatives by the fourth-order five-point central difference
with step ``H1 = 1e-3`` (truncation ~ ``H1^4 f^(5) / 30`` ~ 1e-13, rounding ~ ``eps |f| / H1``
~ 1e-12); second derivatives by the same stencil applied twice with ``H2 = 2e-3``
(truncation ~ ``H2^4`` ~ 1e-11 times the sixth derivatives, rounding ~ ``eps |L| / H2^2``
~ 1e-9). The error levels measured, and the tolerances, are in :data:`CASES`.

Bug caught: the cross block ``L_PE`` was written as ``-J_P - J_E^T`` (the transpose of
``-J_E - J_P^T``); its error ``(J_E - J_E^T) - (J_P - J_P^T)`` is the difference of the
flow's vorticity at P and E, 0.17 on these samples in the expression flow and zero in any
affine flow. Any sign or index slip in ``F_x`` (P and E blocks), ``F_u``/``F_v``, ``L_x``,
``L_ux``/``L_vx``, ``L_uu``/``L_vv``, the flow-Hessian term of ``L_xx``, the ``in_flow``
switches, or evaluating the flow at the wrong time or the wrong vehicle, fails here.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from pe_ros.core.flow.channel_flow import ChannelFlow
from pe_ros.core.flow.expression_flow import ExpressionFlow
from pe_ros.core.flow.flow_models import RankineFlow, Singularity
from pe_ros.core.gtddp.flow_pursuit_game import FlowFieldPursuitGame

H1, H2 = 1e-3, 2e-3
_OFFSETS = np.array([-2.0, -1.0, 1.0, 2.0])
_WEIGHTS = np.array([1.0, -8.0, 8.0, -1.0]) / 12.0

EXPRESSION = ("0.3*sin(x)*cos(y) + 0.2*sin(t)*y",
              "-0.25*cos(x + 0.5*t)*sin(2*y) + 0.1*x*y")
RANKINE = RankineFlow((0.2, -0.3), (
    Singularity((0.0, 0.0), 1.0, ((0.0, 3.0), (-1.5, 0.0))),
    Singularity((2.5, 1.0), 0.8, ((4.0, 2.0), (0.0, -2.0)))))


def _fd_gradient(f: Callable[[Any], Any], z: np.ndarray, h: float) -> np.ndarray:
    """``df/dz`` of ``f: (..., n) -> (..., r)`` or ``(...)``, shape ``(r, n)`` or ``(n,)``."""
    n = z.size
    steps = _OFFSETS[:, None, None] * h * np.eye(n)[None]          # (4, n, n)
    vals = np.asarray(f(z + steps))                                # (4, n[, r])
    d = np.tensordot(_WEIGHTS, vals, axes=(0, 0)) / h              # (n[, r])
    return d.T if d.ndim == 2 else d


def _fd_hessian(f: Callable[[Any], Any], z: np.ndarray, h: float) -> np.ndarray:
    """The five-point stencil applied along ``e_i`` and then ``e_j``: ``(n, n)``."""
    n = z.size
    E = np.eye(n)
    steps = (_OFFSETS[:, None, None, None, None] * E[None, None, :, None, :]
             + _OFFSETS[None, :, None, None, None] * E[None, None, None, :, :]) * h
    vals = np.asarray(f(z + steps))                                # (4, 4, n, n)
    return np.einsum("a,b,abij->ij", _WEIGHTS, _WEIGHTS, vals) / h**2


def _expression_samples(rng: np.random.Generator, n: int) -> np.ndarray:
    return rng.uniform(-2.0, 2.0, (n, 4))


def _channel_samples(rng: np.random.Generator, n: int) -> np.ndarray:
    flow = ChannelFlow()
    c, a = np.array(flow.params.island_center), flow.params.island_radius
    pts = []
    while len(pts) < 2 * n:                    # off the island (w = 0 inside, not smooth)
        p = rng.uniform((1.0, 0.3), (9.0, 2.7))
        if np.linalg.norm(p - c) > a + 0.15:
            pts.append(p)
    return np.array(pts).reshape(n, 4)


def _rankine_samples(rng: np.random.Generator, n: int) -> np.ndarray:
    pts: list[np.ndarray] = []
    while len(pts) < 2 * n:
        p = rng.uniform((-1.5, -1.5), (3.5, 2.0))
        r = np.linalg.norm(p - RANKINE.centers, axis=1)
        if np.all(np.abs(r - RANKINE.radii) > 0.05):
            pts.append(p)
    x = np.array(pts).reshape(n, 4)
    r = np.linalg.norm(x.reshape(n, 2, 1, 2) - RANKINE.centers, axis=-1)
    inside = np.any(r < RANKINE.radii, axis=-1)
    assert inside.any() and (~inside).any()      # both pieces of eq. (104) are sampled
    return x


#: flow, samples, and the tolerances (first derivatives, second derivatives), three to ten
#: times the largest error measured over the samples and the in_flow variants (-s prints
#: them). The second-derivative errors are the game's own: its flow-Hessian term in L_xx is
#: a central difference (step 1e-4) of flow.jacobian; the reference is converged in H2 (it
#: moves by < 1e-9 between H2 = 2e-3 and 5e-4).
CASES = {
    # measured: first 1.6e-12, second 1.0e-8 (h^2/6 times the fourth derivatives of w)
    "expression": (lambda: ExpressionFlow(EXPRESSION), _expression_samples, 1e-11, 1e-7),
    # measured: first 1.5e-9 (the contract's default Jacobian, h = 1e-6: eps |w| / h),
    # second 3.6e-6 (that Jacobian differenced again with step 1e-4)
    "channel": (ChannelFlow, _channel_samples, 1e-8, 2e-5),
    # measured: first 1.5e-10, second 3.7e-7 (analytic Jacobian; its second derivatives,
    # ~ |A| / r^5, are large just outside the cores)
    "rankine": (lambda: RANKINE, _rankine_samples, 1e-9, 2e-6),
}
N_SAMPLES = 12


@pytest.fixture(params=[(True, True), (False, True), (True, False)],
                ids=["both_in_flow", "pursuer_not_in_flow", "evader_not_in_flow"])
def in_flow(request: pytest.FixtureRequest) -> tuple[bool, bool]:
    return request.param


@pytest.mark.parametrize("case", sorted(CASES))
def test_derivatives_match_finite_differences(case: str, in_flow: tuple[bool, bool]) -> None:
    make_flow, sampler, tol1, tol2 = CASES[case]
    flow = make_flow()
    game = FlowFieldPursuitGame(flow, pursuer_speed=1.0, evader_speed=0.8,
                                pursuer_in_flow=in_flow[0], evader_in_flow=in_flow[1])
    rng = np.random.default_rng(2024)
    x = sampler(rng, N_SAMPLES)
    u = rng.uniform(-np.pi, np.pi, (N_SAMPLES, 1))
    v = rng.uniform(-np.pi, np.pi, (N_SAMPLES, 1))
    t = rng.uniform(0.0, 6.0, N_SAMPLES)
    # the hand-written derivatives, all samples (each at its own time) in one call
    Fx, Fu, Fv = game.dynamics_jacobians(x, u, v, t)
    d = game.running_cost_derivatives(x, u, v, t)
    phi_x, phi_xx = game.terminal_cost_derivatives(x, t)
    errors = {"first": 0.0, "second": 0.0}
    cross = 0.0
    for k in range(N_SAMPLES):
        z = np.concatenate([x[k], u[k], v[k]])

        def F(zz: np.ndarray, tk: float = t[k]) -> Any:
            return game.dynamics(zz[..., :4], zz[..., 4:5], zz[..., 5:6], tk)

        def L(zz: np.ndarray, tk: float = t[k]) -> Any:
            return game.running_cost(zz[..., :4], zz[..., 4:5], zz[..., 5:6], tk)

        def phi(y: np.ndarray, tk: float = t[k]) -> Any:
            return game.terminal_cost(y, tk)

        jac = _fd_gradient(F, z, H1)                       # (4, 6)
        grad = _fd_gradient(L, z, H1)                      # (6,)
        hess = _fd_hessian(L, z, H2)                       # (6, 6)
        first = {"F_x": (Fx[k], jac[:, :4]), "F_u": (Fu[k], jac[:, 4:5]),
                 "F_v": (Fv[k], jac[:, 5:6]), "L_x": (d.L_x[k], grad[:4]),
                 "L_u": (d.L_u[k], grad[4:5]), "L_v": (d.L_v[k], grad[5:6]),
                 "phi_x": (phi_x[k], _fd_gradient(phi, x[k], H1))}
        second = {"L_xx": (d.L_xx[k], hess[:4, :4]), "L_uu": (d.L_uu[k], hess[4:5, 4:5]),
                  "L_vv": (d.L_vv[k], hess[5:6, 5:6]), "L_ux": (d.L_ux[k], hess[4:5, :4]),
                  "L_vx": (d.L_vx[k], hess[5:6, :4]), "L_uv": (d.L_uv[k], hess[4:5, 5:6]),
                  "phi_xx": (phi_xx[k], _fd_hessian(phi, x[k], H2))}
        for level, table, tol in (("first", first, tol1), ("second", second, tol2)):
            for name, (got, ref) in table.items():
                np.testing.assert_allclose(got, ref, rtol=0, atol=tol,
                                           err_msg=f"{name}, sample {k}")
                errors[level] = max(errors[level], float(np.max(np.abs(got - ref))))
        assert d.L[k] == pytest.approx(float(L(z)), abs=1e-12)
        cross = max(cross, float(np.max(np.abs(hess[:2, 2:4]))))
    # the samples make the checks bite: the cross block the bug got wrong is not small,
    # and the flow is felt (its Jacobian is not zero where it acts)
    assert cross > 0.1
    if any(in_flow):
        assert np.max(np.abs(Fx)) > 0.1
    assert not in_flow[0] or np.max(np.abs(Fx[:, 0:2, 0:2])) > 0.1
    assert in_flow[0] or np.max(np.abs(Fx[:, 0:2, 0:2])) == 0.0
    assert not in_flow[1] or np.max(np.abs(Fx[:, 2:4, 2:4])) > 0.1
    assert in_flow[1] or np.max(np.abs(Fx[:, 2:4, 2:4])) == 0.0
    print(f"{case} {in_flow}: max |error| first {errors['first']:.2g}, "
          f"second {errors['second']:.2g}")


def test_cross_block_error_is_the_vorticity_difference() -> None:
    """The symptom of the old cross block, computed here from the flow alone: in the
    expression flow ``(J_E - J_E^T) - (J_P - J_P^T)`` is far from zero, so a test in this
    flow separates ``-J_E - J_P^T`` from its transpose (in the paper's linear flow it is 0)."""
    flow = ExpressionFlow(EXPRESSION)
    x = _expression_samples(np.random.default_rng(2024), N_SAMPLES)
    J = flow.jacobian(x.reshape(-1, 2, 2), 0.7)
    skew = J - np.swapaxes(J, -1, -2)
    assert np.max(np.abs(skew[:, 1] - skew[:, 0])) > 0.1
