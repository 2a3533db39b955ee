"""Safe arithmetic expressions for flow components, e.g. ``"-0.2 - 0.2*cos(t)"``.

User text from scenario files is parsed with :mod:`ast` and checked against a whitelist:
numbers, the variables given by the caller (``t``, and ``x``, ``y``, ``z`` where allowed),
``+ - * / ** %``, unary signs and a fixed set of numpy functions. Nothing else (attributes,
subscripts, comprehensions, lambdas, names not listed) is accepted, and ``eval``/``exec``
are never called. Sizes are bounded so that no text can hang or crash the parser: at most
:data:`MAX_LENGTH` characters, a syntax tree at most :data:`MAX_DEPTH` deep, integer literals
up to :data:`MAX_INTEGER` in magnitude, finite float literals, ``**`` only with a constant
exponent of magnitude <= :data:`MAX_EXPONENT`, and no division or ``%`` by a literal zero.
The checked tree is turned once into a tree of closures over the
whitelisted operations, several times faster than walking the syntax tree per call (the
relay planner evaluates flows at single points thousands of times per step).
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
_BINARY: dict[type[ast.operator], Callable[[Any, Any], Any]] = {
    ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
    ast.Div: operator.truediv, ast.Pow: operator.pow, ast.Mod: operator.mod,
}
_UNARY: dict[type[ast.unaryop], Callable[[Any], Any]] = {
    ast.UAdd: operator.pos, ast.USub: operator.neg}

#: longest accepted text [characters]
MAX_LENGTH = 10_000
#: deepest accepted syntax tree (a sum of n terms is n deep)
MAX_DEPTH = 100
#: largest integer literal
MAX_INTEGER = 10**15
#: largest magnitude of a (constant) exponent of ``**``
MAX_EXPONENT = 10.0

#: a compiled expression: ``f(env)`` with ``env`` mapping variable names to values
Compiled = Callable[[Mapping[str, Any]], Any]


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
        if len(text) > MAX_LENGTH:
            raise ExpressionError(f"{text[:40]!r}...: {len(text)} characters, more than "
                                  f"{MAX_LENGTH}")
        self.text = text
        self.variables = tuple(variables)
        try:
            tree = ast.parse(text.strip(), mode="eval")
        except SyntaxError as exc:
            raise ExpressionError(f"cannot parse {text!r}: {exc.msg}") from None
        except (RecursionError, MemoryError, ValueError) as exc:
            raise ExpressionError(f"cannot parse {text[:40]!r}: {type(exc).__name__}") \
                from None
        depth = _depth(tree.body)
        if depth > MAX_DEPTH:
            raise ExpressionError(f"{text[:40]!r}: nested more than {MAX_DEPTH} deep "
                                  "(a sum of n terms is n deep)")
        self._check(tree.body)
        self.compiled: Compiled = _compile(tree.body)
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
            if isinstance(node.value, int) and abs(node.value) > MAX_INTEGER:
                raise ExpressionError(f"{self.text!r}: integer literal larger than 10^15")
            if isinstance(node.value, float) and not math.isfinite(node.value):
                raise ExpressionError(f"{self.text!r}: float literal is not finite")
        elif isinstance(node, ast.Name):
            if node.id not in self.variables and node.id not in _CONSTANTS:
                allowed = ", ".join(self.variables + tuple(_CONSTANTS))
                raise ExpressionError(
                    f"{self.text!r}: unknown name {node.id!r} (allowed: {allowed})")
        elif isinstance(node, ast.BinOp):
            if type(node.op) not in _BINARY:
                raise ExpressionError(f"{self.text!r}: operator not allowed")
            if isinstance(node.op, ast.Pow):
                exponent = _constant(node.right)
                if exponent is None or abs(exponent) > MAX_EXPONENT:
                    raise ExpressionError(f"{self.text!r}: ** needs a constant exponent of "
                                          f"magnitude <= {MAX_EXPONENT:g}")
            if isinstance(node.op, (ast.Div, ast.Mod)) and _constant(node.right) == 0:
                raise ExpressionError(f"{self.text!r}: division by zero")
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

    def __call__(self, **values: Any) -> Any:
        missing = self.used.difference(values)
        if missing:
            raise ExpressionError(f"{self.text!r}: missing value for {sorted(missing)}")
        with np.errstate(all="ignore"):
            return self.compiled(values)

    def __repr__(self) -> str:
        return f"Expression({self.text!r})"


def _depth(root: ast.AST) -> int:
    """Depth of the syntax tree under ``root``, without recursion (a deep tree must not
    raise RecursionError here)."""
    deepest, stack = 0, [(root, 1)]
    while stack:
        node, d = stack.pop()
        deepest = max(deepest, d)
        if d > MAX_DEPTH:
            break
        stack.extend((child, d + 1) for child in ast.iter_child_nodes(node)
                     if not isinstance(child, (ast.operator, ast.unaryop, ast.expr_context)))
    return deepest


def _constant(node: ast.AST) -> float | None:
    """The value of a numeric literal, optionally signed (``2``, ``-0.5``), else None."""
    sign = 1.0
    while isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.UAdd, ast.USub)):
        sign = -sign if isinstance(node.op, ast.USub) else sign
        node = node.operand
    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) \
            and not isinstance(node.value, bool):
        try:
            return sign * float(node.value)
        except OverflowError:
            return math.inf
    return None


def _compile(node: ast.AST) -> Compiled:
    """Closures for a tree already checked by :meth:`Expression._check`."""
    if isinstance(node, ast.Constant):
        assert isinstance(node.value, (int, float))   # _check admits numbers only
        c = float(node.value)
        return lambda env: c
    if isinstance(node, ast.Name):
        if node.id in _CONSTANTS:
            c = _CONSTANTS[node.id]
            return lambda env: c
        key = node.id
        return lambda env: env[key]
    if isinstance(node, ast.BinOp):
        op, a, b = _BINARY[type(node.op)], _compile(node.left), _compile(node.right)
        return lambda env: op(a(env), b(env))
    if isinstance(node, ast.UnaryOp):
        uop, a = _UNARY[type(node.op)], _compile(node.operand)
        return lambda env: uop(a(env))
    assert isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
    fn, args = _FUNCTIONS[node.func.id], [_compile(arg) for arg in node.args]
    if len(args) == 1:
        a = args[0]
        return lambda env: fn(a(env))
    return lambda env: fn(*(g(env) for g in args))
