"""The one-go Arrow line strips of the offline conversion against Rerun's own conversion."""

from __future__ import annotations

import numpy as np
import pytest
import rerun as rr

from pe_ros.viz.rerun_logger import strips_arrow


@pytest.mark.parametrize("d", [2, 3])
def test_strips_arrow_equals_rerun_conversion(d: int) -> None:
    """Catches wrong offsets (a strip's points in its neighbour), a float64 or nullable inner
    type (Rerun would not take the array as is and log nothing), or a 2D/3D mix-up: the
    array must equal what Rerun builds from the same list of strips, and pass its type
    check."""
    rng = np.random.default_rng(d)
    strips = [rng.normal(size=(k, d)) for k in (1, 6, 2, 6, 6, 3)]
    batch = rr.components.LineStrip2DBatch if d == 2 else rr.components.LineStrip3DBatch
    got = strips_arrow(strips, d)
    assert got.type == batch._ARROW_DATATYPE
    assert got.equals(batch(strips).as_arrow_array())
    assert strips_arrow([], d).equals(batch([]).as_arrow_array())
