"""The direct FleetState decoder against the rosbags typestore (an independent decoder)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pe_ros import conversions as cv
from pe_ros.bags.fleet_state_cdr import fleet_snapshot_from_cdr
from pe_ros.bags.typestore import typestore

FS = "pe_ros_interfaces/msg/FleetState"


def _message(rng: np.random.Generator, dim: int, n: int, frame: str):  # noqa: ANN202
    store = typestore()
    T = store.types
    vehicles = [T["pe_ros_interfaces/msg/VehicleState"](
        id=("p" if k % 3 else "evader-") + str(k) * (k % 4), role=k % 2,
        position=T["geometry_msgs/msg/Point"](*rng.normal(size=3)),
        velocity=T["geometry_msgs/msg/Vector3"](*rng.normal(size=3)),
        control=T["geometry_msgs/msg/Vector3"](*rng.normal(size=3)),
        max_speed=float(rng.uniform(0, 3)), captured=bool(k % 3 == 0)) for k in range(n)]
    header = T["std_msgs/msg/Header"](
        stamp=T["builtin_interfaces/msg/Time"](sec=int(rng.integers(0, 2**31)),
                                               nanosec=int(rng.integers(0, 10**9))),
        frame_id=frame)
    return T[FS](header=header, dimension=dim, step=int(rng.integers(0, 2**63)),
                 capture_radius=float(rng.uniform(0, 1)), vehicles=vehicles)


@pytest.mark.parametrize(("dim", "n", "frame"), [(2, 13, "world"), (3, 5, "map"), (2, 0, ""),
                                                 (3, 1, "a-longer-frame-name")])
def test_direct_decoder_equals_the_typestore_path(dim: int, n: int, frame: str) -> None:
    """Catches a misplaced alignment (ids of every length mod 4, empty and odd frame ids), a
    swapped field, a wrong role mapping or dimension slice: any of them changes a value of the
    snapshot that ``snapshot_from_msg`` builds from the rosbags-decoded message."""
    rng = np.random.default_rng(dim * 100 + n)
    msg = _message(rng, dim, n, frame)
    data = bytes(typestore().serialize_cdr(msg, FS))
    got = fleet_snapshot_from_cdr(data)
    want = cv.snapshot_from_msg(typestore().deserialize_cdr(data, FS))
    assert got is not None
    for f in dataclasses.fields(want):
        a, b = getattr(got, f.name), getattr(want, f.name)
        if isinstance(b, np.ndarray):
            assert a.dtype == b.dtype and a.shape == b.shape, f.name
            np.testing.assert_array_equal(a, b, err_msg=f.name)
        else:
            assert a == b, f.name


def test_unexpected_bytes_fall_back() -> None:
    """Catches the decoder returning garbage instead of None for a cut message or big-endian
    data (the caller must then take the typestore path, which reports the error)."""
    data = bytes(typestore().serialize_cdr(_message(np.random.default_rng(1), 2, 4, "w"), FS))
    assert fleet_snapshot_from_cdr(data[: len(data) // 2]) is None
    assert fleet_snapshot_from_cdr(b"\x00\x00" + data[2:]) is None
    assert fleet_snapshot_from_cdr(data + bytes(40)) is None
