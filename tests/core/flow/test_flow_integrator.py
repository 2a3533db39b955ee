"""The one-step integrator against exact motion."""

import numpy as np
import pytest

from pe_ros.core.flow.flow_integrator import advance
from pe_ros.core.flow.flow_models import AffineFlow, UniformFlow, UniformTimeVaryingFlow

CH2_WIND = UniformTimeVaryingFlow(["-0.2 - 0.2*cos(t)", "0.3"])


def exact_ch2(x0, u, t0, t1):
    return x0 + u * (t1 - t0) + np.array(
        [-0.2 * (t1 - t0) - 0.2 * (np.sin(t1) - np.sin(t0)), 0.3 * (t1 - t0)])


def test_uniform_flow_exact() -> None:
    x = np.array([[0.0, 0.0], [1.0, 2.0]])
    u = np.array([[1.0, 0.0], [0.0, -1.0]])
    out = advance(x, u, 3.0, 0.1, UniformFlow([0.5, 0.25]))
    np.testing.assert_allclose(out, x + (u + [0.5, 0.25]) * 0.1, atol=1e-15)


def test_time_varying_uniform_flow_exact_over_many_steps() -> None:
    x = np.array([[1.0, -2.0]])
    u = np.array([[0.6, 0.8]])
    dt, t = 0.05, 0.0
    for _ in range(400):
        x = advance(x, u, t, dt, CH2_WIND)
        t += dt
    np.testing.assert_allclose(x[0], exact_ch2(np.array([1.0, -2.0]), u[0], 0.0, t),
                               atol=1e-12)


def test_vehicles_outside_the_flow_move_with_u_only() -> None:
    x = np.zeros((2, 2))
    u = np.array([[1.0, 0.0], [1.0, 0.0]])
    out = advance(x, u, 0.0, 1.0, CH2_WIND, in_flow=np.array([True, False]))
    np.testing.assert_allclose(out[1], [1.0, 0.0])
    np.testing.assert_allclose(out[0], exact_ch2(np.zeros(2), u[0], 0.0, 1.0), atol=1e-13)


@pytest.mark.parametrize("dt", [0.05, 0.5])
def test_affine_flow_against_matrix_exponential(dt: float) -> None:
    # dX/dt = A X + (gamma + u): X(t) = e^{At} X0 + A^{-1} (e^{At} - I)(gamma + u)
    from scipy.linalg import expm

    A = np.array([[0.2, 0.3], [-0.15, 0.1]])
    flow = AffineFlow.about(A, [15.0, 15.0])
    x0 = np.array([[13.0, 13.0], [16.0, 14.0]])
    u = np.array([[1.5, 0.0], [0.0, -1.2]])
    E = expm(A * dt)
    b = flow.gamma + u
    exact = x0 @ E.T + (np.linalg.solve(A, (E - np.eye(2)) @ b.T)).T
    np.testing.assert_allclose(advance(x0, u, 0.0, dt, flow), exact, atol=1e-10)
