"""Declared, described, validated parameters of a node, and what a live change may do.

One :class:`Parameters` per node (``parameters_of(node)``; ``common.declare_scenario`` uses
the same one) declares each parameter with a descriptor and, optionally, a check, and
answers every ``ros2 param set`` (one on-set-parameters callback for the node):

- a parameter declared ``live=False`` (the default: read at start) is ``read_only`` in its
  descriptor, whose ``additional_constraints`` say ``"read at start only (<restart hint>)"``;
  rclpy refuses a change (``"Trying to set a read-only parameter: <name>."``);
- a ``live=True`` one whose ``check`` fails is refused with ``"<name> <reason>"``;
- otherwise the node's ``apply`` hook (if any) gets the whole batch of live changes and may
  still refuse it with a reason (then it must have changed nothing); on success rclpy stores
  the new values.

A :func:`greater_than` / :func:`at_least` check also puts its bound into the descriptor as an
``IntegerRange`` / ``FloatingPointRange`` (what ``ros2 param describe`` and rqt show; rclpy
then enforces it too), a :func:`one_of` check its choices into ``additional_constraints``.

Parameters not declared here (``use_sim_time``, ones a node declares by hand) are left to
rclpy and to the node's own callbacks. A value given at start (``-p name:=value``,
``parameter_overrides``) that fails its check raises ``ValueError("<name> <reason>")``,
which ``common.run_node`` prints as one ``error:`` line (exit 2).

A node with live parameters (the planner's shape)::

    params = parameters_of(self, apply=self._apply_live,
                           restart_hint="restart the node; ~/reset loads another scenario")
    self.mode = params.declare("mode", "", "planner mode; empty = the scenario's")
    for name, (field, text) in REACH_PARAMETERS.items():
        params.declare(name, getattr(d, field), f"reachability: {text}", live=True)
    self.front_count = params.declare("front_snapshots", 5, "...", check=at_least(1),
                                      live=True)

    def _apply_live(self, changes: dict[str, object]) -> str | None:
        # every value passed its check; build the new settings or return why not
        ...

and to report values in force without going through the hooks (after ``~/reset``):
``params.report({"replan_period": 0.2})``.
"""

from __future__ import annotations

import copy
import math
import sys
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.node import Node
from rclpy.parameter import Parameter

#: ``check(value)``: None if the value is valid, else the reason, phrased to follow the
#: parameter's name ("must be > 0, got -1.0")
Check = Callable[[Any], "str | None"]
#: ``apply(changes)``: take a batch of checked live changes (name -> value); None on
#: success, else the reason for refusing the whole batch (nothing changed)
Apply = Callable[[dict[str, Any]], "str | None"]

_ATTRIBUTE = "_pe_parameters"


@dataclass(frozen=True)
class Bound:
    """A :data:`Check` with a lower bound (``strict``: > bound, else >= bound) that the
    descriptor shows as a range."""

    bound: float
    strict: bool

    def __call__(self, v: Any) -> str | None:
        ok = v > self.bound if self.strict else v >= self.bound
        return None if ok else f"must be {self.text}, got {v}"

    @property
    def text(self) -> str:
        return f"{'>' if self.strict else '>='} {self.bound:g}"

    def describe(self, descriptor: ParameterDescriptor, kind: type) -> None:
        """Put the bound into ``descriptor`` as the range of a ``kind`` (int or float)
        parameter (ROS ranges are closed: a strict float bound is shown as its closure and
        refused by the check)."""
        if kind is int:
            low = math.floor(self.bound) + 1 if self.strict else math.ceil(self.bound)
            descriptor.integer_range = [IntegerRange(from_value=int(low),
                                                     to_value=sys.maxsize, step=0)]
        elif kind is float:
            descriptor.floating_point_range = [FloatingPointRange(
                from_value=float(self.bound), to_value=math.inf, step=0.0)]


@dataclass(frozen=True)
class Choices:
    """A :data:`Check` refusing values not in ``choices``."""

    choices: tuple[object, ...]

    def __call__(self, v: Any) -> str | None:
        return None if v in self.choices else f"must be {self.text}, got {v!r}"

    @property
    def text(self) -> str:
        return "one of " + " | ".join(str(c) for c in self.choices)


def greater_than(bound: float) -> Check:
    """A :data:`Check` refusing values <= ``bound`` ("must be > 0, got -1.0"); a range in
    the descriptor."""
    return Bound(bound, strict=True)


def at_least(bound: float) -> Check:
    """A :data:`Check` refusing values < ``bound`` ("must be >= 1, got 0"); a range in the
    descriptor."""
    return Bound(bound, strict=False)


def one_of(*choices: object) -> Check:
    """A :data:`Check` refusing values not in ``choices`` ("must be one of a | b, got 'c'");
    the choices in the descriptor's constraints."""
    return Choices(tuple(choices))


class Parameters:
    """The parameters of ``node`` declared through this helper; see the module docstring."""

    def __init__(self, node: Node, *, apply: Apply | None = None,
                 restart_hint: str = "restart the node") -> None:
        self.node = node
        self.apply = apply
        self.restart_hint = restart_hint
        self.checks: dict[str, Check | None] = {}
        self.live: set[str] = set()
        self._reporting = False
        node.add_on_set_parameters_callback(self._on_set)

    def declare(self, name: str, default: Any, description: str = "", *,
                check: Check | None = None, live: bool = False) -> Any:
        """Declare ``name`` with ``default`` (a value, or a ``Parameter.Type`` for a
        parameter without one, whose value is then None unless given) and return its value
        at start, converted to the default's type (bool, int, float, str). Raises
        ValueError if that value fails ``check``."""
        # declared plain first: a bad value given at start gets our one-line reason, not
        # rclpy's range exception; then the full descriptor (range, read_only)
        value = self.node.declare_parameter(
            name, default, ParameterDescriptor(description=description)).value
        if type(default) in (bool, int, float, str) and value is not None:
            value = type(default)(value)          # (a Parameter.Type is an int too)
        reason = check(value) if check is not None and value is not None else None
        if reason:
            raise ValueError(f"{name} {reason}")
        texts = [check.text] if isinstance(check, (Bound, Choices)) else []
        if not live:
            texts.append(f"read at start only ({self.restart_hint})")
        descriptor = copy.deepcopy(self.node.describe_parameter(name))   # the declared type
        descriptor.read_only = not live
        descriptor.additional_constraints = "; ".join(texts)
        if isinstance(check, Bound):
            check.describe(descriptor, type(default))
        if value is not None:
            self.node.set_descriptor(name, descriptor)
        self.checks[name] = check
        if live:
            self.live.add(name)
        return value

    def report(self, values: Mapping[str, Any]) -> None:
        """Set live parameters to the values in force (so ``ros2 param get`` shows them)
        without the checks or the ``apply`` hook; only the ones that differ are set (a
        read-at-start one is read_only: ValueError)."""
        fixed = sorted(set(values) - self.live)
        if fixed:
            raise ValueError(f"read-only parameters cannot be reported: {', '.join(fixed)}")
        changed = [Parameter(k, value=v) for k, v in values.items()
                   if self.node.get_parameter(k).value != v]
        if not changed:
            return
        self._reporting = True
        try:
            self.node.set_parameters(changed)
        finally:
            self._reporting = False

    def _on_set(self, params: Iterable[Parameter]) -> SetParametersResult:
        if self._reporting:
            return SetParametersResult(successful=True)
        changes: dict[str, Any] = {}
        for prm in params:
            if prm.name not in self.checks:
                continue                      # not ours: rclpy's or the node's own
            if prm.name not in self.live:     # read_only: rclpy refuses before us
                return _refuse(f"{prm.name} is read at start only ({self.restart_hint})")
            check = self.checks[prm.name]
            reason = check(prm.value) if check is not None else None
            if reason:
                return _refuse(f"{prm.name} {reason}")
            changes[prm.name] = prm.value
        if changes and self.apply is not None:
            reason = self.apply(changes)
            if reason:
                return _refuse(reason)
        return SetParametersResult(successful=True)


def _refuse(reason: str) -> SetParametersResult:
    return SetParametersResult(successful=False, reason=reason)


def parameters_of(node: Node, *, apply: Apply | None = None,
                  restart_hint: str | None = None) -> Parameters:
    """The node's :class:`Parameters`, made on first use; ``apply`` and ``restart_hint``
    are set when given (a node passes them before declaring its live parameters)."""
    params = node.__dict__.get(_ATTRIBUTE)
    if params is None:
        params = Parameters(node)
        setattr(node, _ATTRIBUTE, params)
    if apply is not None:
        params.apply = apply
    if restart_hint is not None:
        params.restart_hint = restart_hint
    return params
