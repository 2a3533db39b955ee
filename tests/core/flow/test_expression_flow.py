"""Expression flows w(X, t) from scenario text: Jacobian, time vectorisation, speed bound.

References: Jacobians written out by hand and fourth-order central differences (an
independent stencil, not the contract's default); per-point evaluation for the vectorised
calls; max |w| sampled on a dense grid and the closed-form maxima for the speed bound.
"""

from __future__ import annotations

import numpy as np
import pytest

from pe_ros.core.domain import Box
from pe_ros.core.flow.expression_flow import ExpressionFlow
from pe_ros.core.flow.flow_models import UniformTimeVaryingFlow
from tests.core.flow.sampled_speed import sampled_max_speed

PAPER = ("0.1*sin(t)*x - 0.2*y", "-0.1*x + 0.4*cos(t)*y")          # section 7.4.3
SMOOTH = ("sin(x)*exp(0.3*y) + t*x**2", "sqrt(1 + x*x + y*y)*log(2 + cos(t*y))")


def fd5(flow: ExpressionFlow, x: np.ndarray, t: float, h: float = 1e-3) -> np.ndarray:
    """Five-point central differences, ``(n, d, d)``; truncation ~ h^4 |w^(5)| / 30."""
    cols = []
    for j in range(x.shape[-1]):
        e = np.zeros(x.shape[-1])
        e[j] = h
        v = [flow.velocity(x + k * e, t) for k in (-2, -1, 1, 2)]
        cols.append((v[0] - 8 * v[1] + 8 * v[2] - v[3]) / (12 * h))
    return np.stack(cols, axis=-1)


def smooth_jacobian(x: np.ndarray, t: float) -> np.ndarray:
    """dw_i/dX_j of :data:`SMOOTH`, by hand."""
    X, Y = x[..., 0], x[..., 1]
    s, L = np.sqrt(1 + X * X + Y * Y), np.log(2 + np.cos(t * Y))
    J = np.empty(x.shape + (2,))
    J[..., 0, 0] = np.cos(X) * np.exp(0.3 * Y) + 2 * t * X
    J[..., 0, 1] = 0.3 * np.sin(X) * np.exp(0.3 * Y)
    J[..., 1, 0] = X / s * L
    J[..., 1, 1] = Y / s * L - s * t * np.sin(t * Y) / (2 + np.cos(t * Y))
    return J


def test_complex_step_jacobian_is_exact_to_rounding() -> None:
    """The complex step ``Im w(X + i h e_j) / h`` against the hand-written Jacobians: equal
    to rounding (1e-13), which a central difference (error ~1e-10 at its step 1e-6) is not,
    and equal to an independent five-point stencil to its truncation error. Bugs caught:
    the step on the wrong axis, J transposed (``J[i, j]`` must be dw_i/dX_j), the complex
    step silently not used, a complex-unsafe function slipping through the whitelist."""
    rng = np.random.default_rng(4)
    x = rng.uniform(-2.0, 2.0, (20, 2))
    for t in (0.0, 0.7, 3.1):
        paper = ExpressionFlow(PAPER)
        exact = np.broadcast_to([[0.1 * np.sin(t), -0.2], [-0.1, 0.4 * np.cos(t)]], (20, 2, 2))
        np.testing.assert_allclose(paper.jacobian(x, t), exact, rtol=0, atol=1e-15)
        smooth = ExpressionFlow(SMOOTH)
        J = smooth.jacobian(x, t)
        np.testing.assert_allclose(J, smooth_jacobian(x, t), rtol=0, atol=1e-13)
        np.testing.assert_allclose(J, fd5(smooth, x, t), rtol=0, atol=1e-9)
    # the contract's central difference is ~1e-10 off here: the complex step is in use
    central = super(ExpressionFlow, smooth).jacobian(x, 3.1)
    assert np.abs(central - smooth_jacobian(x, 3.1)).max() > 1e-12


@pytest.mark.parametrize("components, jac, complex_step_breaks", [
    (("abs(x - 1)*y", "y"), lambda x: [[np.sign(x[0] - 1) * x[1], abs(x[0] - 1)], [0, 1]],
     True),
    (("sign(x)*y + x", "2*y"), lambda x: [[1.0, np.sign(x[0])], [0, 2]], True),
    (("max(x, y)", "min(x, 2*y)"),
     lambda x: [[float(x[0] > x[1]), float(x[1] > x[0])],
                [float(x[0] < 2 * x[1]), 2 * float(2 * x[1] < x[0])]], False),
    (("arctan2(y, x)", "x % 3 + y"),
     lambda x: [[-x[1] / (x @ x), x[0] / (x @ x)], [1, 1]], True),
])
def test_non_complex_safe_expressions_fall_back_to_central_differences(
        components, jac, complex_step_breaks: bool) -> None:
    """``abs``, ``sign``, ``arctan2`` and ``%`` are not complex-safe: the complex step gives
    wrong derivatives (``abs`` of a complex number is real, so d|x - 1|/dx came out 0;
    numpy's complex ``sign`` is z/|z|) or raises (``arctan2``, ``%``). ``min``/``max`` go to
    the fallback too, although numpy compares complex numbers by their real part first, so
    away from ties the complex step would be right (checked: the two agree). Bug caught:
    the fallback test misses one of them. Reference: the derivatives by hand, at points away
    from the kinks (central differences there: error ~1e-10)."""
    rng = np.random.default_rng(9)
    pts = rng.uniform(-2.5, 2.5, (30, 2))
    pts = pts[(np.abs(pts[:, 0] - 1) > 0.1) & (np.abs(pts[:, 0]) > 0.1)
              & (np.abs(pts[:, 0] - pts[:, 1]) > 0.1) & (np.abs(pts[:, 0] - 2 * pts[:, 1]) > 0.1)
              & (np.abs(np.mod(pts[:, 0], 3.0) - 1.5) < 1.4)]
    flow = ExpressionFlow(components)
    got = flow.jacobian(pts, 0.3)
    np.testing.assert_allclose(got, [jac(p) for p in pts], rtol=0, atol=1e-8)
    forced = ExpressionFlow(components)
    forced._complex_safe = True                 # what the complex step alone would give
    try:
        wrong = forced.jacobian(pts, 0.3)
    except TypeError:
        assert complex_step_breaks
        return                                  # arctan2 / % refuse complex input
    assert bool(np.abs(wrong - got).max() > 0.1) is complex_step_breaks


def test_time_vectorised_evaluation_equals_point_by_point() -> None:
    """``time_vectorized``: one time per point (the GT-DDP linearisation's call). Bugs
    caught: times broadcast along the wrong axis (an (n, n) result, or every point at the
    first time), a constant component not broadcast, the complex step or its fallback
    evaluated at a scalar time."""
    rng = np.random.default_rng(1)
    x, t = rng.uniform(-2, 2, (15, 2)), rng.uniform(0, 10, 15)
    for comps in (PAPER, SMOOTH, ("abs(x)*sin(t)", "0.5")):
        flow = ExpressionFlow(comps)
        assert flow.time_vectorized
        v, J = flow.velocity(x, t), flow.jacobian(x, t)
        assert v.shape == (15, 2) and J.shape == (15, 2, 2)
        for i in range(15):
            np.testing.assert_allclose(v[i], flow.velocity(x[i], float(t[i])), rtol=0,
                                       atol=1e-15)
            np.testing.assert_allclose(J[i], flow.jacobian(x[i], float(t[i])), rtol=0,
                                       atol=1e-12)
    wind = UniformTimeVaryingFlow(["-0.2 - 0.2*cos(t)", "0.3"])
    np.testing.assert_allclose(wind.velocity(x, t),
                               np.stack([-0.2 - 0.2 * np.cos(t), np.full(15, 0.3)], -1))


def test_speed_bound_is_never_below_the_sampled_maximum() -> None:
    """``speed_bound`` is ``w_bar`` of eq. (5), trusted by the capture guarantees. Bug
    caught (fixed here): the 41-point grid put the bound of sin(10 x) on [0, 1] at 0.9993
    (the peak x = pi/20 lies between nodes), below the true 1; the sampled maximum is now
    polished by a local maximisation. Checked against closed-form maxima and a denser
    sample than the bound's own."""
    box = Box((0.0, 0.0), (1.0, 1.0))
    peaked = ExpressionFlow(["sin(10*x)", "0"])
    assert peaked.speed_bound(box) == pytest.approx(1.0, abs=1e-9)
    assert peaked.speed_bound(box) <= 1.0 + 1e-12
    paper = ExpressionFlow(PAPER)
    big = Box((-2.0, -2.0), (2.0, 2.0))
    dense = sampled_max_speed(paper, big, 100.0, n_space=41, n_time=5001)
    assert dense <= paper.speed_bound(big) <= dense + 1e-4
    assert paper.speed_bound(None) == float("inf")            # w depends on X
    wind = UniformTimeVaryingFlow(["-0.2 - 0.2*cos(t)", "0.3"])
    assert wind.speed_bound() == pytest.approx(0.5, abs=1e-12)    # at cos t = 1
    fast = UniformTimeVaryingFlow(["cos(37.1*t)", "0.2*sin(37.1*t)"])
    assert fast.speed_bound() == pytest.approx(1.0, abs=1e-12)
    assert ExpressionFlow(PAPER, speed_bound=3.0).speed_bound(big) == 3.0   # declared
