"""Safe arithmetic expressions for flow components, e.g. ``"-0.2 - 0.2*cos(t)"``.

User text from scenario files is parsed with :mod:`ast` and evaluated by walking a
whitelisted tree: numbers, the variables given by the caller (``t``, and ``x``, ``y``, ``z``
where allowed), ``+ - * / ** %``, unary signs and a fixed set of numpy functions. Nothing
else (attributes, subscripts, comprehensions, lambdas, names not listed) is accepted, and
``eval``/``exec`` are never called.
"""

from __future__ import annotations

import ast
import math
import operator
from collections.abc import Callable, Iterable, Mapping
from typing import Any

import numpy as np

_FUNCTIONS: dict[str, Callable[..., Any]] = {
    "sin": np.sin, "cos": np.cos, "tan": np.tan,
    "arcsin": np.arcsin, "arccos": np.arccos, "arctan": np.arctan, "arctan2": np.arctan2,
    "asin": np.arcsin, "acos": np.arccos, "atan": np.arctan, "atan2": np.arctan2,
    "sinh": np.sinh, "cosh": np.cosh, "tanh": np.tanh,
    "exp": np.exp, "log": np.log, "sqrt": np.sqrt, "abs": np.abs,
    "min": np.minimum, "max": np.maximum, "sign": np.sign,
}
_CONSTANTS = {"pi": math.pi, "e": math.e}
_BINARY = {
    ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
    ast.Div: operator.truediv, ast.Pow: operator.pow, ast.Mod: operator.mod,
}
_UNARY = {ast.UAdd: operator.pos, ast.USub: operator.neg}


class ExpressionError(ValueError):
    """The text is not a valid expression in the allowed language."""


class Expression:
    """A parsed expression; call it with the variables as keyword arguments.

    >>> Expression("-0.2 - 0.2*cos(t)", variables=("t",))(t=0.0)
    -0.4
    """

    def __init__(self, text: str, *, variables: Iterable[str] = ("t",)) -> None:
        if not isinstance(text, str) and isinstance(text, (int, float)):
            text = repr(float(text))
        if not isinstance(text, str) or not text.strip():
            raise ExpressionError("expected a non-empty expression string")
        self.text = text
        self.variables = tuple(variables)
        try:
            tree = ast.parse(text.strip(), mode="eval")
        except SyntaxError as exc:
            raise ExpressionError(f"cannot parse {text!r}: {exc.msg}") from None
        self._check(tree.body)
        self._tree = tree.body
        self.functions = frozenset(
            n.func.id for n in ast.walk(tree.body)
            if isinstance(n, ast.Call) and isinstance(n.func, ast.Name)
        )
        self.used = frozenset(
            n.id for n in ast.walk(tree.body) if isinstance(n, ast.Name) and n.id in self.variables
        )

    def _check(self, node: ast.AST) -> None:
        if isinstance(node, ast.Constant):
            if not isinstance(node.value, (int, float)) or isinstance(node.value, bool):
                raise ExpressionError(f"{self.text!r}: only numeric constants are allowed")
        elif isinstance(node, ast.Name):
            if node.id not in self.variables and node.id not in _CONSTANTS:
                allowed = ", ".join(self.variables + tuple(_CONSTANTS))
                raise ExpressionError(
                    f"{self.text!r}: unknown name {node.id!r} (allowed: {allowed})")
        elif isinstance(node, ast.BinOp):
            if type(node.op) not in _BINARY:
                raise ExpressionError(f"{self.text!r}: operator not allowed")
            self._check(node.left)
            self._check(node.right)
        elif isinstance(node, ast.UnaryOp):
            if type(node.op) not in _UNARY:
                raise ExpressionError(f"{self.text!r}: operator not allowed")
            self._check(node.operand)
        elif isinstance(node, ast.Call):
            if not isinstance(node.func, ast.Name) or node.func.id not in _FUNCTIONS:
                raise ExpressionError(
                    f"{self.text!r}: only these functions are allowed: {', '.join(_FUNCTIONS)}"
                )
            if node.keywords:
                raise ExpressionError(f"{self.text!r}: keyword arguments are not allowed")
            for arg in node.args:
                self._check(arg)
        else:
            raise ExpressionError(f"{self.text!r}: {type(node).__name__} is not allowed")

    def _eval(self, node: ast.AST, env: Mapping[str, Any]) -> Any:
        if isinstance(node, ast.Constant):
            return float(node.value)
        if isinstance(node, ast.Name):
            return env[node.id] if node.id in env else _CONSTANTS[node.id]
        if isinstance(node, ast.BinOp):
            return _BINARY[type(node.op)](self._eval(node.left, env), self._eval(node.right, env))
        if isinstance(node, ast.UnaryOp):
            return _UNARY[type(node.op)](self._eval(node.operand, env))
        assert isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
        return _FUNCTIONS[node.func.id](*(self._eval(a, env) for a in node.args))

    def __call__(self, **values: Any) -> Any:
        missing = self.used.difference(values)
        if missing:
            raise ExpressionError(f"{self.text!r}: missing value for {sorted(missing)}")
        with np.errstate(all="ignore"):
            return self._eval(self._tree, values)

    def __repr__(self) -> str:
        return f"Expression({self.text!r})"
