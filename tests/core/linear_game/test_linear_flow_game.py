"""Game of kind on the terminal circle and the RPE integrators (chapter 3, eqs. 45-79)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pe_ros.core.linear_game.linear_flow_game import (
    LinearGameProblem,
    boundary_curvature,
    delta,
    min_max_rdot,
    optimal_hamiltonian,
    optimal_headings,
    retrogressive_paths,
    rpe_closed_form,
    sigma_zeta_theta,
    usable_part,
)
from pe_ros.core.linear_game.linear_flow_value import MinTimeValue

# Section 3.4: l = 0.1, v_P = 1.0, v_E = 0.9, gamma = 0, four flow matrices.
PAPER_CASES = {
    1: ([[0.0, 10.0], [-5.0, 0.0]], 5.0, 0.4, (0.2058, 1.3650, 3.3474, 4.5066)),
    2: ([[1.4020, -1.0772], [1.4770, 0.7756]], 0.7431, -0.2390,
        (5.6612, 1.1901, 2.5196, 4.3317)),
    3: ([[0.3188, -0.4336], [-1.3077, 0.3426]], 1.7415, 0.7687,
        (2.0023, 2.6964, 5.1439, 5.8380)),
    4: ([[1.0, 2.0], [2.0, 1.0]], 4.0, 0.0, (0.0, math.pi / 2, math.pi, 3 * math.pi / 2)),
}


def paper_problem(case: int) -> LinearGameProblem:
    return LinearGameProblem(np.array(PAPER_CASES[case][0]), np.zeros(2), 1.0, 0.9, 0.1)


@pytest.mark.parametrize("case", [1, 2, 3, 4])
def test_sigma_zeta_and_bup_match_section_3_4(case: int) -> None:
    _, sigma, zeta, s_paper = PAPER_CASES[case]
    up = usable_part(paper_problem(case))
    assert up.kind == "arcs"
    assert up.sigma == pytest.approx(sigma, abs=5e-5)  # printed sigma, 4 decimals
    assert up.zeta == pytest.approx(zeta, abs=5e-5)  # printed zeta, 4 decimals
    np.testing.assert_allclose(up.bup, s_paper, atol=5e-5)  # printed s_1..s_4


@pytest.mark.parametrize("case", [1, 2, 3, 4])
def test_bup_points_are_neutral_and_usable_part_is_eq_48_by_brute_force(case: int) -> None:
    p = paper_problem(case)
    up = usable_part(p)
    np.testing.assert_allclose(min_max_rdot(p, np.array(up.bup)), 0.0, atol=1e-12)
    np.testing.assert_allclose(np.sin(up.theta + 2 * np.array(up.bup)), up.zeta, atol=1e-12)
    # brute force: min over phi, max over psi of dr/dt on a 1-degree control grid (eq. 47)
    s = np.random.default_rng(3).uniform(0, 2 * math.pi, 60)
    ang = np.linspace(-math.pi, math.pi, 361)
    c = np.stack([np.cos(s), np.sin(s)], -1)
    flow = np.einsum("ni,ij,nj->n", c, p.A, p.l * c)
    ev = p.v_E * (np.cos(s)[:, None] * np.cos(ang) + np.sin(s)[:, None] * np.sin(ang))
    pu = -p.v_P * (np.cos(s)[:, None] * np.cos(ang) + np.sin(s)[:, None] * np.sin(ang))
    brute = ev.max(axis=1) + pu.min(axis=1) + flow
    np.testing.assert_allclose(brute, min_max_rdot(p, s), atol=1e-3)
    clear = np.abs(brute) > 2e-3
    np.testing.assert_array_equal(up.is_usable(s)[clear], (brute < 0)[clear])
    assert not up.is_usable(np.array(up.bup)).any()


def test_no_capture_whole_circle_and_sigma_zero_cases() -> None:
    # Prop. 3.1: zeta < -1 -> no usable part (strongly repelling symmetric flow)
    up = usable_part(LinearGameProblem(np.array([[10.0, 3.0], [3.0, 10.0]])))
    assert up.zeta < -1 and up.kind == "none" and not up.is_usable(np.linspace(0, 6, 50)).any()
    # Cor. 3.1: zeta >= 1 -> whole circle usable (weak shear)
    up = usable_part(LinearGameProblem(np.array([[0.1, 0.3], [0.0, 0.2]])))
    assert up.zeta >= 1 and up.kind == "whole" and up.is_usable(np.linspace(0, 6, 50)).all()
    # sigma = 0 (A = a I + b J): the sign of v_E - v_P + l a decides (text after eq. 50)
    rot = np.array([[0.0, -1.0], [1.0, 0.0]])
    assert usable_part(LinearGameProblem(0.5 * np.eye(2) + 3 * rot)).kind == "whole"
    assert usable_part(LinearGameProblem(2.0 * np.eye(2) + 3 * rot)).kind == "none"
    s, z, th = sigma_zeta_theta(LinearGameProblem(2.0 * np.eye(2) + 3 * rot))
    assert s == 0.0 and z == -math.inf and math.isnan(th)


def test_zeta_minus_one_is_the_boundary_of_prop_3_1() -> None:
    """zeta = -1 exactly (A = diag(3, 1), v_P = 1, v_E = 0.5, l = 0.5: eq. 55 gives
    (2 * 0.5 - 0.5 * 4) / (0.5 * 2) = -1 in floating point). Eq. (54), sin(theta + 2 s) <
    zeta, has no solution: no usable part, the circle touched at two neutral points where
    sin(theta + 2 s) = -1 (s = pi/2, 3 pi/2 for theta = pi/2). Checks: the brute-force
    min-max of eq. (47) is >= 0 with zeros exactly there; the reachable-set value (an
    independent method) captures no point outside B within 5 s; for zeta = -1 + eps the two
    usable arcs open around the neutral points with width asin(zeta) + pi/2 ~ sqrt(2 eps),
    and for zeta = -1 - eps there is none. Bugs caught: ``zeta < -1`` taken as the
    condition (at -1 the "arcs" branch builds zero-length arcs with repeated BUP), arcs
    centred on the wrong points, a jump instead of continuity at the boundary."""
    A = np.diag([3.0, 1.0])
    p = LinearGameProblem(A, v_P=1.0, v_E=0.5, l=0.5)
    sigma, zeta, theta = sigma_zeta_theta(p)
    assert (sigma, zeta, theta) == (2.0, -1.0, math.pi / 2)
    up = usable_part(p)
    assert up.kind == "none" and up.bup == () and not up.is_usable(np.linspace(0, 7, 200)).any()
    s = np.linspace(0.0, 2 * math.pi, 721)[:-1]
    ang = np.linspace(-math.pi, math.pi, 721)
    c = np.stack([np.cos(s), np.sin(s)], -1)
    radial = np.cos(s)[:, None] * np.cos(ang) + np.sin(s)[:, None] * np.sin(ang)
    brute = (p.v_E * radial.max(axis=1) - p.v_P * radial.max(axis=1)
             + np.einsum("ni,ij,nj->n", c, A, p.l * c))          # eq. (47) on a grid
    assert brute.min() >= -1e-12
    np.testing.assert_allclose(np.sort(s[brute < 1e-12]), [math.pi / 2, 3 * math.pi / 2])
    value = MinTimeValue.from_problem(p, horizon=5.0, n_time=251, n_angle=128)
    g = np.linspace(-1.5, 1.5, 41)
    X, Y = np.meshgrid(g, g)
    outside = np.hypot(X, Y) > p.l + 1e-9
    assert not np.isfinite(value.times(np.stack([X, Y], -1))[outside]).any()
    for eps in (1e-4, 1e-6):
        inside = usable_part(LinearGameProblem(A, v_P=1.0, v_E=0.5 - eps / 2, l=0.5))
        assert inside.kind == "arcs" and inside.zeta == pytest.approx(-1 + eps, rel=1e-9)
        for (a, b), centre in zip(inside.arcs, (math.pi / 2, 3 * math.pi / 2), strict=True):
            width = (b - a) % (2 * math.pi)
            assert width == pytest.approx(math.asin(inside.zeta) + math.pi / 2, rel=1e-9)
            assert width == pytest.approx(math.sqrt(2 * eps), rel=1e-3)
            assert ((a + width / 2) % (2 * math.pi)) == pytest.approx(centre, abs=1e-9)
        beyond = usable_part(LinearGameProblem(A, v_P=1.0, v_E=0.5 + eps / 2, l=0.5))
        assert beyond.zeta < -1 and beyond.kind == "none"


@pytest.mark.parametrize("kwargs, match", [
    (dict(A=np.zeros((2, 2))), "singular"),
    (dict(A=np.array([[1.0, np.nan], [0.0, 1.0]])), "finite"),
    (dict(A=np.eye(2), v_E=1.0, v_P=1.0), "v_E < v_P"),
    (dict(A=np.eye(2), l=0.0), "positive"),
    (dict(A=np.eye(3)), "2x2"),
])
def test_problem_validation(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        LinearGameProblem(**kwargs)


@pytest.mark.parametrize("case", [1, 2, 3, 4])
def test_rotating_the_frame_shifts_bup_and_rotates_paths(case: int) -> None:
    p, angle = paper_problem(case), 0.7
    up, upr = usable_part(p), usable_part(p.rotated(angle))
    assert upr.sigma == pytest.approx(up.sigma) and upr.zeta == pytest.approx(up.zeta)
    shifted = np.sort((np.array(up.bup) + angle) % (2 * math.pi))
    np.testing.assert_allclose(np.sort(upr.bup), shifted, atol=1e-10)
    s = np.array([up.bup[1], 0.5 * (up.arcs[0][0] + up.arcs[0][1])])
    R = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
    a = retrogressive_paths(p, s, 1.5).x
    b = retrogressive_paths(p.rotated(angle), s + angle, 1.5).x
    np.testing.assert_allclose(a @ R.T, b, atol=1e-10)


@pytest.mark.parametrize("case", [1, 2, 3, 4])
def test_exponential_rpe_matches_radau_and_closed_form_63(case: int) -> None:
    p = paper_problem(case)
    s = np.array(usable_part(p).bup[1:2]) + 0.05
    expo = retrogressive_paths(p, s, 1.0, dtau=0.05)
    radau = retrogressive_paths(p, s, 1.0, dtau=0.05, method="radau", rtol=1e-9)
    np.testing.assert_allclose(expo.x, radau.x, atol=1e-6)
    ref = rpe_closed_form(p, s[0], [0.5, 1.0])
    np.testing.assert_allclose(expo.x[0, [10, 20]], ref, atol=1e-9)


def test_printed_eq_65_holds_only_for_normal_A() -> None:
    from scipy.integrate import quad
    from scipy.linalg import expm

    def eq65(p: LinearGameProblem, s: float, tau: float) -> np.ndarray:
        c = np.array([math.cos(s), math.sin(s)])
        S = p.A + p.A.T
        f = [quad(lambda q, i=i: (expm(S * q) @ c)[i] / np.linalg.norm(expm(p.A.T * q) @ c),
                  0, tau, epsabs=1e-13)[0] for i in range(2)]
        return expm(-p.A * tau) @ (p.l * c + p.k * np.array(f))

    normal, non_normal = paper_problem(4), paper_problem(1)  # A symmetric / A A^T != A^T A
    for p, agrees in ((normal, True), (non_normal, False)):
        x = retrogressive_paths(p, [2.0], 0.6, dtau=0.01).x[0, -1]
        assert np.allclose(x, eq65(p, 2.0, 0.6), atol=1e-9) is agrees


@pytest.mark.parametrize("case", [1, 2, 3, 4])
def test_boundary_curvature_predicts_side_of_the_circle(case: int) -> None:
    p = paper_problem(case)
    bup = np.array(usable_part(p).bup)
    tau = 1e-3
    r = np.linalg.norm(retrogressive_paths(p, bup, tau, dtau=tau).x[:, 1], axis=-1)
    for s, rr in zip(bup, r, strict=True):
        kappa = boundary_curvature(p, s)
        # |x|^2 = l^2 + kappa tau^2 + O(tau^3)
        assert rr ** 2 - p.l ** 2 == pytest.approx(kappa * tau ** 2, rel=0.05, abs=1e-12)


@pytest.mark.parametrize("case", [1, 2, 3, 4])
def test_terminal_gradient_delta_solves_the_hamiltonian(case: int) -> None:
    p = paper_problem(case)
    up = usable_part(p)
    s = np.linspace(0, 2 * math.pi, 97)[up.is_usable(np.linspace(0, 2 * math.pi, 97))]
    d = delta(p, s)
    assert np.all(d > 0)  # eq. (77) is positive exactly on the usable part
    c = np.stack([np.cos(s), np.sin(s)], -1)
    np.testing.assert_allclose(optimal_hamiltonian(p, p.l * c, d[:, None] * c), 0, atol=1e-12)
    phi, psi = optimal_headings(d[:, None] * c)
    np.testing.assert_allclose(np.cos(phi - s), 1.0, atol=1e-12)  # eq. (70) with eq. (76)
    np.testing.assert_array_equal(phi, psi)
