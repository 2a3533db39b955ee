import numpy as np

from pe_ros.core.level_set.contour import zero_contour


def test_circle_contour_lies_on_the_circle_and_closes() -> None:
    x = np.linspace(-2, 2, 81)
    y = np.linspace(-2, 2, 81)
    X, Y = np.meshgrid(x, y, indexing="ij")
    phi = np.hypot(X - 0.3, Y + 0.2) - 1.1
    segs = zero_contour(x, y, phi)
    r = np.hypot(segs[..., 0] - 0.3, segs[..., 1] + 0.2)
    assert np.max(np.abs(r - 1.1)) < 0.01            # linear interpolation error, h = 0.05
    length = np.linalg.norm(segs[:, 1] - segs[:, 0], axis=1).sum()
    assert abs(length - 2 * np.pi * 1.1) < 0.02       # the front is closed and complete
    # every endpoint is shared by exactly two segments (a closed curve)
    ends = np.round(segs.reshape(-1, 2), 9)
    _, counts = np.unique(ends, axis=0, return_counts=True)
    assert np.all(counts == 2)


def test_no_zero_level_no_segments() -> None:
    x = np.linspace(0, 1, 5)
    assert zero_contour(x, x, np.ones((5, 5))).shape == (0, 2, 2)
