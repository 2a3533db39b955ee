"""GriddedFlow (section 5.5's gridded wind): multilinear in space, linear in time.

Independent references: fields the scheme must reproduce exactly (linear in each variable
separately), the observed order on a smooth analytic field over three grids (against the
h^2/8 |w''| bound), finite differences of the interpolant for the Jacobian, dense sampling
for the speed bound.
"""

import numpy as np
import pytest

from pe_ros.core.domain import Box
from pe_ros.core.flow.flow_models import build_flow
from pe_ros.core.flow.gridded_flow import GriddedFlow, OutsideGridError, WindSamples

RNG_SEED = 20260513


def multilinear(x, y, z, t):
    """Linear in each of x, y, z, t separately (products allowed): reproduced exactly."""
    return np.stack([1.0 + 2.0 * x - y + 0.5 * x * y * z * t - 0.3 * z,
                     3.0 * y * z - x * t + 0.7 * x * y,
                     x * y * z + t - 2.0 * z * t], axis=-1)


def sample(field, axes, times):
    """Samples of ``field(x, y, z, t)`` at the nodes: (n_t, n_x, n_y, n_z, 3)."""
    T, X, Y, Z = np.meshgrid(times, *axes, indexing="ij")
    return field(X, Y, Z, T)


def rectilinear_axes(rng):
    """Uneven spacings (a rectilinear grid) on two axes, an even one on the third."""
    return (np.concatenate([[0.0], np.cumsum(rng.uniform(0.5, 2.0, 6))]),
            np.linspace(-2.0, 3.0, 6),
            np.concatenate([[-1.0], -1.0 + np.cumsum(rng.uniform(0.3, 1.5, 4))]))


def random_points(axes, n, rng):
    lo, hi = [a[0] for a in axes], [a[-1] for a in axes]
    return rng.uniform(lo, hi, (n, len(axes)))


def test_exact_for_fields_linear_in_each_variable() -> None:
    """Catches wrong corner weights, a swapped axis order, a cell or time interval picked
    off by one (each gives O(1) errors on this field), for one time and for a time per
    point, at random points and exactly at nodes and on the grid's faces."""
    rng = np.random.default_rng(RNG_SEED)
    axes = rectilinear_axes(rng)
    times = np.array([0.0, 0.4, 1.5, 2.0])
    flow = GriddedFlow(WindSamples(axes, sample(multilinear, axes, times), times))
    p = random_points(axes, 2000, rng)
    nodes = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    p = np.concatenate([p, nodes, [[a[-1] for a in axes], [a[0] for a in axes]]])
    t = rng.uniform(0.0, 2.0, len(p))
    scale = np.abs(multilinear(*p.T, t)).max()
    np.testing.assert_allclose(flow.velocity(p, t), multilinear(*p.T, t), rtol=0,
                               atol=1e-13 * scale)
    for tk in (0.0, 0.4, 0.77, 2.0):                      # one time for all points
        np.testing.assert_allclose(flow.velocity(p, tk), multilinear(*p.T, tk), rtol=0,
                                   atol=1e-13 * scale)
    # leading shapes are kept
    assert flow.velocity(p[:12].reshape(3, 4, 3), 0.5).shape == (3, 4, 3)


def test_exact_in_2d_and_steady() -> None:
    """The 2D (bilinear) and steady paths: catches a 3D-only index computation, and a
    steady field that fails on a time per point (float() of the times array did)."""
    rng = np.random.default_rng(RNG_SEED + 1)
    axes = rectilinear_axes(rng)[:2]
    f = lambda x, y: np.stack([1 + x - 2 * y + 0.25 * x * y, 3 * x * y - y], axis=-1)
    X, Y = np.meshgrid(*axes, indexing="ij")
    flow = GriddedFlow(WindSamples(axes, f(X, Y)))
    assert flow.is_steady and flow.dimension == 2 and flow.time_range is None
    p = random_points(axes, 500, rng)
    np.testing.assert_allclose(flow.velocity(p, 123.0), f(*p.T), atol=1e-13)
    np.testing.assert_allclose(flow.jacobian(p, 0.0)[:, 1, 0], 3 * p[:, 1], atol=1e-12)
    # a time per point on a steady field (time_vectorized callers): times are ignored
    times = rng.uniform(0.0, 50.0, len(p))
    np.testing.assert_allclose(flow.velocity(p, times), f(*p.T), atol=1e-13)
    np.testing.assert_allclose(flow.jacobian(p, times)[:, 1, 0], 3 * p[:, 1], atol=1e-12)


def smooth(x, y, z, t):
    return np.stack([np.sin(0.9 * x) * np.cos(0.7 * y) + 0.3 * np.sin(z + t),
                     np.cos(0.5 * x * y) + np.sin(2.0 * t) * z,
                     np.exp(-0.2 * z) * np.sin(x - y + t)], axis=-1)


def test_second_order_over_three_grids() -> None:
    """Space and time steps halved twice: the max error falls ~4x each time (observed order
    2: 1.97, 1.89 here) and stays below the h^2/8 |w''| bound of the docstring, per
    component, for a time per point and for one time (both code paths). A first-order
    scheme (nearest node, a fraction measured from the wrong node, half-cell shifted axes)
    gives order ~1 or no convergence."""
    rng = np.random.default_rng(RNG_SEED + 2)
    lo, hi, t_end = np.array([0.0, 0.0, 0.0]), np.array([4.0, 3.0, 2.0]), 2.0
    p = rng.uniform(lo, hi, (4000, 3))
    t = rng.uniform(0.0, t_end, 4000)
    # max |d2 w_c / d s_k^2| on the box, per component c (rows) and variable x, y, z, t
    second = np.array([[0.81, 0.49, 0.3, 0.3],           # u
                       [(0.5 * 3.0) ** 2, (0.5 * 4.0) ** 2, 0.0, 4.0 * 2.0],   # v
                       [1.0, 1.0, 0.04, 1.0]])           # w
    errors = []
    for n in (9, 17, 33):
        axes = tuple(np.linspace(a, b, n) for a, b in zip(lo, hi))
        times = np.linspace(0.0, t_end, n)
        flow = GriddedFlow(WindSamples(axes, sample(smooth, axes, times), times))
        err = np.abs(flow.velocity(p, t) - smooth(*p.T, t)).max(axis=0)     # per component
        err_one_time = np.abs(flow.velocity(p, 0.9) - smooth(*p.T, 0.9)).max(axis=0)
        steps = np.append((hi - lo) / (n - 1), t_end / (n - 1))
        bound = second @ steps**2 / 8.0
        assert np.all(err <= bound) and np.all(err_one_time <= bound), (n, err, bound)
        errors.append(max(err.max(), err_one_time.max()))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all((orders > 1.8) & (orders < 2.3)), (errors, orders)


def fd_of_interpolant(flow, p, t, h=1e-6):
    cols = []
    for j in range(p.shape[-1]):
        e = np.zeros(p.shape[-1])
        e[j] = h
        cols.append((flow.velocity(p + e, t) - flow.velocity(p - e, t)) / (2 * h))
    return np.stack(cols, axis=-1)


def test_jacobian_is_the_derivative_of_the_interpolant() -> None:
    """Against central differences of velocity() inside cells, and the analytic derivative
    of a multilinear field: catches a transposed J (dw_j/dx_i), a wrong slope sign or
    spacing, a Jacobian from another cell than velocity's."""
    rng = np.random.default_rng(RNG_SEED + 3)
    axes = rectilinear_axes(rng)
    times = np.array([0.0, 1.0, 2.5])
    flow = GriddedFlow(WindSamples(axes, sample(smooth, axes, times), times))
    p = random_points(axes, 400, rng)
    for t in (0.3, rng.uniform(0.0, 2.5, len(p))):
        J = flow.jacobian(p, t)
        assert J.shape == (400, 3, 3)
        np.testing.assert_allclose(J, fd_of_interpolant(flow, p, t), rtol=0, atol=2e-7)
    lin = GriddedFlow(WindSamples(axes, sample(multilinear, axes, times), times))
    x, y, z = p.T
    t = 0.6
    exact = np.stack([np.stack([2 + 0.5 * y * z * t, -1 + 0.5 * x * z * t, 0.5 * x * y * t - 0.3]),
                      np.stack([-t + 0.7 * y, 3 * z + 0.7 * x, 3 * y + 0 * x]),
                      np.stack([y * z, x * z, x * y - 2 * t])])      # (i, j, n)
    np.testing.assert_allclose(lin.jacobian(p, t), np.moveaxis(exact, -1, 0), atol=1e-12)


def test_jacobian_on_a_cell_face_is_the_upper_cells() -> None:
    """At an interior node the interpolant has a kink; the docstring promises the cell above
    the face (the one velocity() uses there): equal to a one-sided difference from above,
    not the one from below. Catches a cell choice that differs between the two methods."""
    x = np.array([0.0, 1.0, 3.0])
    vals = np.zeros((3, 2, 2))
    vals[:, :, 0] = np.array([0.0, 1.0, 5.0])[:, None]      # u = x on [0, 1], slope 2 after
    flow = GriddedFlow(WindSamples((x, np.array([0.0, 1.0])), vals))
    p = np.array([[1.0, 0.5]])
    assert flow.jacobian(p, 0.0)[0, 0, 0] == pytest.approx(2.0)
    assert flow.jacobian(np.array([[3.0, 0.5]]), 0.0)[0, 0, 0] == pytest.approx(2.0)
    assert flow.jacobian(np.array([[0.999, 0.5]]), 0.0)[0, 0, 0] == pytest.approx(1.0)


def test_speed_bound_covers_the_interpolant_and_uses_the_cells_meeting_the_domain() -> None:
    """Dense samples of |w| never exceed speed_bound(domain). A spike at a node just outside
    the domain, in a cell that reaches into it, must count: a bound over the nodes inside
    the domain only would be below what the interpolant reaches inside it (caught here),
    while a node two cells away must not count (a loose bound = the global max)."""
    x = np.linspace(0.0, 10.0, 11)
    vals = np.ones((11, 11, 2)) * np.array([0.6, 0.8])       # |w| = 1
    vals[2, 5] = [30.0, 40.0]                                 # |w| = 50 at x = 2
    vals[9, 5] = [0.0, 100.0]                                 # |w| = 100 at x = 9
    flow = GriddedFlow(WindSamples((x, x), vals))
    domain = Box((2.5, 0.0), (6.0, 10.0))                     # cell [2, 3] meets it
    bound = flow.speed_bound(domain)
    assert bound == pytest.approx(50.0)
    assert flow.speed_bound() == pytest.approx(100.0)
    g = np.linspace(0.0, 1.0, 201)
    pts = np.stack(np.meshgrid(2.5 + 3.5 * g, 10.0 * g, indexing="ij"), -1).reshape(-1, 2)
    sampled = np.linalg.norm(flow.velocity(pts, 0.0), axis=-1).max()
    assert sampled > 20.0           # the spike reaches into the domain ...
    assert sampled <= bound         # ... and the bound holds


def test_speed_bound_holds_over_time_on_random_fields() -> None:
    """Random samples, random points and times, domain smaller than the grid: catches a
    bound taken from one time only or from a slice that misses the domain's edge cells."""
    rng = np.random.default_rng(RNG_SEED + 4)
    axes = rectilinear_axes(rng)
    times = np.array([0.0, 0.5, 1.0])
    vals = rng.normal(size=(3,) + tuple(a.size for a in axes) + (3,))
    flow = GriddedFlow(WindSamples(axes, vals, times), time_outside="hold")
    lo = np.array([a[1] + 0.1 for a in axes])
    hi = np.array([a[-2] - 0.1 for a in axes])
    bound = flow.speed_bound(Box(tuple(lo), tuple(hi)))
    pts = rng.uniform(lo, hi, (20000, 3))
    sampled = np.linalg.norm(flow.velocity(pts, rng.uniform(-1.0, 3.0, len(pts))), axis=-1)
    assert sampled.max() <= bound <= flow.speed_bound()


def test_no_extrapolation_outside_the_grid() -> None:
    """A point beyond the grid (or NaN) raises instead of returning the edge's value;
    rounding-level excursions are on the edge. Catches a silent clamp."""
    axes = (np.linspace(0.0, 10.0, 6), np.linspace(0.0, 5.0, 4))
    X, Y = np.meshgrid(*axes, indexing="ij")
    flow = GriddedFlow(WindSamples(axes, np.stack([X, Y], -1)))
    with pytest.raises(OutsideGridError, match=r"outside the grid \(x in \[0, 10\]"):
        flow.velocity(np.array([[10.5, 1.0]]), 0.0)
    with pytest.raises(OutsideGridError):
        flow.jacobian(np.array([[1.0, -0.01]]), 0.0)
    with pytest.raises(OutsideGridError):
        flow.velocity(np.array([[np.nan, 1.0]]), 0.0)
    np.testing.assert_allclose(flow.velocity(np.array([[10.0 + 1e-12, 5.0]]), 0.0),
                               [[10.0, 5.0]])


def test_time_outside_the_record() -> None:
    """'error' raises past the record, 'hold' keeps the end snapshots, 'periodic' repeats
    the record (w(t + P) = w(t)) and refuses a record that does not end where it began."""
    axes = (np.linspace(0.0, 1.0, 3), np.linspace(0.0, 1.0, 3))
    times = np.array([0.0, 1.0, 2.0])
    amp = np.array([1.0, 3.0, 1.0])                           # periodic: last == first
    vals = amp[:, None, None, None] * np.ones((3, 3, 3, 2))
    p = np.array([[0.3, 0.6]])
    strict = GriddedFlow(WindSamples(axes, vals, times))
    assert strict.time_range == (0.0, 2.0)
    with pytest.raises(OutsideGridError, match=r"time 2.5 s is outside .*\[0, 2\] s"):
        strict.velocity(p, 2.5)
    with pytest.raises(OutsideGridError):
        strict.velocity(p, np.array([1.0]) * np.inf)
    hold = GriddedFlow(WindSamples(axes, vals, times), time_outside="hold")
    assert hold.velocity(p, 7.0)[0, 0] == pytest.approx(1.0)
    periodic = GriddedFlow(WindSamples(axes, vals, times), time_outside="periodic")
    for t in (0.5, 1.25):
        np.testing.assert_allclose(periodic.velocity(p, t + 2.0), periodic.velocity(p, t))
        np.testing.assert_allclose(periodic.velocity(p, t + 6.0), strict.velocity(p, t))
    vals[-1] *= 2.0
    with pytest.raises(ValueError, match="periodic record must end with its first snapshot"):
        GriddedFlow(WindSamples(axes, vals, times), time_outside="periodic")
    with pytest.raises(ValueError, match="time_outside must be one of"):
        GriddedFlow(WindSamples(axes, vals, times), time_outside="wrap")


def test_time_vectorised_calls_equal_point_by_point_calls() -> None:
    """The contract's time_vectorized flag: a time per point gives what a call per point
    gives (the two code paths: corner sums and scipy's compiled order-1 spline)."""
    rng = np.random.default_rng(RNG_SEED + 5)
    axes = rectilinear_axes(rng)
    times = np.array([0.0, 0.7, 1.1, 3.0])
    flow = GriddedFlow(WindSamples(axes, sample(smooth, axes, times), times))
    p = random_points(axes, 50, rng)
    t = rng.uniform(0.0, 3.0, 50)
    one_by_one = np.array([flow.velocity(p[k], float(t[k])) for k in range(50)])
    np.testing.assert_allclose(flow.velocity(p, t), one_by_one, rtol=0, atol=1e-13)
    jac = np.array([flow.jacobian(p[k], float(t[k])) for k in range(50)])
    np.testing.assert_allclose(flow.jacobian(p, t), jac, rtol=0, atol=1e-12)


@pytest.mark.parametrize("change,message", [
    (lambda a, v, t: ((a[0][::-1],) + a[1:], v, t), r"axis x is not strictly increasing"),
    (lambda a, v, t: ((a[0], np.array([0.0, 2.0, 1.0, 3.0])) + a[2:], v, t),
     r"axis y is not strictly increasing \(y\[1\] = 2, y\[2\] = 1\)"),
    (lambda a, v, t: (a, v[..., :2], t), r"the samples have shape"),
    (lambda a, v, t: (a, v, np.array([0.0, 0.0])), r"axis time is not strictly increasing"),
    (lambda a, v, t: (a, np.where(np.arange(3) == 1, np.nan, v), t),
     r"^v has 32 NaN or infinite sample\(s\), the first at time=0, x=0, y=0, z=0$"),
])
def test_bad_samples_name_what_is_wrong(change, message) -> None:
    """Each invalid input names the axis or component (and the first bad node)."""
    axes = (np.arange(2.0), np.arange(4.0), np.arange(2.0))
    vals = np.zeros((2, 2, 4, 2, 3))
    with pytest.raises(ValueError, match=message):
        WindSamples(*change(axes, vals, np.array([0.0, 1.0])))


def test_coverage_of_a_domain_and_of_a_run() -> None:
    """check_covers names every axis the grid does not span; check_time_covers refuses a
    run longer than a strict record and accepts it when the record is extended."""
    axes = (np.linspace(0.0, 100.0, 3), np.linspace(0.0, 128.0, 3), np.linspace(0.0, 50.0, 2))
    vals = np.zeros((2, 3, 3, 2, 3))
    flow = GriddedFlow(WindSamples(axes, vals, np.array([0.0, 4.0])))
    flow.check_covers(Box((0.0, 0.0, 0.0), (100.0, 128.0, 50.0)))
    with pytest.raises(OutsideGridError) as info:
        flow.check_covers(Box((0.0, 0.0, 0.0), (128.0, 128.0, 60.0)))
    assert str(info.value) == ("the grid's x 0..100 m does not cover the domain's x 0..128 m; "
                               "z 0..50 m does not cover the domain's z 0..60 m")
    flow.check_time_covers(4.0)
    with pytest.raises(OutsideGridError, match=r"sampled times 0..4 s do not cover the "
                                               r"run's 0..10 s"):
        flow.check_time_covers(10.0)
    GriddedFlow(WindSamples(axes, vals, np.array([0.0, 4.0])),
                time_outside="hold").check_time_covers(10.0)


def test_build_flow_gridded_reads_through_the_given_reader() -> None:
    """The model name is wired; the core reads no file itself; unknown options are named."""
    axes = (np.arange(3.0), np.arange(3.0))
    samples = WindSamples(axes, np.ones((3, 3, 2)))
    seen = []
    reader = lambda path: seen.append(path) or samples
    flow = build_flow("gridded", {"file": "/data/w.nc", "time_outside": "hold"},
                      read_samples=reader)
    assert isinstance(flow, GriddedFlow) and seen == ["/data/w.nc"]
    assert flow.name == "gridded:w.nc" and flow.time_outside == "hold"
    with pytest.raises(ValueError, match="no reader"):
        build_flow("gridded", {"file": "w.nc"})
    with pytest.raises(KeyError):
        build_flow("gridded", {}, read_samples=reader)
    with pytest.raises(ValueError, match="unknown parameter 'velocity'"):
        build_flow("gridded", {"file": "w.nc", "velocity": 1}, read_samples=reader)
