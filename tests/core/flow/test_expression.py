import math

import numpy as np
import pytest

from pe_ros.core.flow.expression import Expression, ExpressionError


def test_chapter2_wind_component() -> None:
    e = Expression("-0.2 - 0.2*cos(t)")
    for t in (0.0, 1.0, math.pi, 7.3):
        assert e(t=t) == pytest.approx(-0.2 - 0.2 * math.cos(t), abs=1e-15)


def test_vectorised_over_time() -> None:
    t = np.linspace(0, 10, 101)
    np.testing.assert_allclose(Expression("0.3 + sin(2*t)**2")(t=t), 0.3 + np.sin(2 * t) ** 2)


@pytest.mark.parametrize("text", [
    "__import__('os').system('true')", "t.__class__", "open('x')", "[t for t in (1,)]",
    "lambda: 1", "x + 1", "'abc'", "t if t else 1", "",
])
def test_rejects_everything_outside_the_language(text: str) -> None:
    with pytest.raises(ExpressionError):
        Expression(text, variables=("t",))


def test_constants_and_variables() -> None:
    assert Expression("pi*x + y", variables=("x", "y"))(x=1.0, y=2.0) == pytest.approx(
        math.pi + 2.0)
    with pytest.raises(ExpressionError, match="missing"):
        Expression("t + 1")()
