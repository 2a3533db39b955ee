"""Flow grids of a bag decoded as columns (``cdr_columns.flow_layout``, ``to_rrd._flow_grids``)
against the rosbags typestore decode with ``conversions.flow_grid_arrays``, the path the live
bridge's sink takes (issue 17)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from pe_ros import conversions as cv
from pe_ros.bags.cdr_columns import flow_layout
from pe_ros.bags.to_rrd import _flow_grids
from pe_ros.bags.typestore import deserialize, typestore

FG = "pe_ros_interfaces/msg/FlowGrid"
_DECODER = SimpleNamespace(decode=lambda msgtype, data: deserialize(typestore(), data, msgtype))


def _flow_grid(rng: np.random.Generator, step: int, *, model: str = "uniform_time_varying",
               shape: tuple[int, int, int] = (4, 3, 1), origin: float = -1.0,
               noise: int = 0) -> bytes:
    T = typestore().types
    d = 3 if shape[2] > 1 else 2
    n = int(np.prod(shape))
    msg = T[FG](
        header=T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](
            sec=step // 2, nanosec=(step % 2) * 500_000_000 + 7), frame_id="world"),
        model=model, dimension=d,
        origin=np.array([origin, -2.0, 0.0 if d == 2 else -0.5]),
        spacing=np.array([0.5, 0.25, 0.0 if d == 2 else 0.1]),
        shape=np.array(shape, dtype=np.uint32), speed_bound=1.5,
        u=rng.normal(size=n), v=rng.normal(size=n),
        w=rng.normal(size=n) if d == 3 else np.empty(0),
        noise_dimension=noise, diffusion=rng.normal(size=n * d * noise))
    return bytes(typestore().serialize_cdr(msg, FG))


def test_flow_columns_equal_the_typestore_decode() -> None:
    """Catches a misplaced velocity column (model names of every length mod 8 shift u, v, w;
    an empty w in 2D has no alignment padding, a stochastic flow's diffusion follows w), a run
    that goes on past a grid of another origin or shape (its points would be the first
    grid's), stamps to seconds done otherwise than ``seconds_from_stamp``, and rmw's end
    padding or big-endian data not falling back to the typestore."""
    rng = np.random.default_rng(11)
    payloads = []
    for k in range(30):                       # runs of 4: model lengths 1..8, 2D and 3D
        kind = k // 4 % 3
        payloads.append(_flow_grid(rng, k, model="m" * (1 + k // 4 % 8),
                                   shape=(4, 3, 1) if kind != 2 else (3, 2, 2),
                                   noise=1 if kind == 1 else 0))
    payloads[9] += bytes(8)                   # rmw's size estimate past the last field
    # the same bytes but for the grid's origin: only the structure check can split the run
    payloads += [_flow_grid(rng, 30 + k, model="m" * 8, noise=1, origin=-1.25)
                 for k in range(2)]           # as messages 28, 29 (kind 1) otherwise
    be = deserialize(typestore(), payloads[0], FG)
    payloads.append(bytes(typestore().serialize_cdr(be, FG, little_endian=False)))
    parsed = [flow_layout(data) is not None for data in payloads]
    assert parsed == [True] * 32 + [False]    # only big-endian data takes the typestore
    got = _flow_grids(_DECODER, FG, payloads, True)                 # type: ignore[arg-type]
    assert len(got) == len(payloads)
    for k, data in enumerate(payloads):
        msg = deserialize(typestore(), data, FG)
        points, velocities = cv.flow_grid_arrays(msg)              # type: ignore[arg-type]
        dim, t, got_points, got_velocities = got[k]
        assert dim == msg.dimension, k                             # type: ignore[attr-defined]
        assert t == cv.seconds_from_stamp(msg.header.stamp), k     # type: ignore[attr-defined]
        np.testing.assert_array_equal(got_points, points, err_msg=str(k))
        np.testing.assert_array_equal(got_velocities, velocities, err_msg=str(k))


def test_flow_layout_refuses_counts_that_are_not_the_grids() -> None:
    """Catches a grid whose u has another length than its shape's node count read as columns
    of the shape's length (the typestore path must take it and say what it makes of it)."""
    rng = np.random.default_rng(2)
    msg = deserialize(typestore(), _flow_grid(rng, 0), FG)
    msg.u = msg.u[:-1]                                             # type: ignore[attr-defined]
    assert flow_layout(bytes(typestore().serialize_cdr(msg, FG))) is None
    assert flow_layout(_flow_grid(rng, 1)) is not None
