"""fleet_sim's guards on ``/<id>/cmd_vel`` and the fleet-wide ``/pe/fleet/command``: who may
command a vehicle, and who went silent.

**Assigned commanders** (:func:`assigned_commanders`). The run decides who steers each
vehicle, exactly as ``pe-ros launch`` starts the nodes:

- a pursuer: ``planner`` (unless the scenario has ``planner.commands: false``) and
  ``gtddp_controller`` (scenarios with ``controller.type: gtddp``);
- an ``external`` evader listed in ``controller.optimal_evaders``: ``gtddp_controller``;
- any other ``external`` evader: nobody, unless fleet_sim's ``evader_commanders`` parameter
  names the node(s) that steer it. Such an evader moves with u = 0 (as offline) and the run
  does not wait for it in lockstep.

fleet_sim's parameters ``pursuer_commanders`` / ``evader_commanders`` (string arrays) replace
these for every pursuer / every external evader; ``"*"`` accepts any publisher (the behaviour
before issue 15). A name without a slash is a node in fleet_sim's own namespace, ``ns/name``
one in ``/ns``.

:class:`CommandGuard` identifies the sender of each message by its publisher GID (rclpy's
``MessageInfo``) and the ROS graph (``get_publishers_info_by_topic``: GID -> node). This keeps
out a process that publishes on the topic by mistake or by a naive attack (zero commands from
a stranger node froze every pursuer); node names are not authenticated, so a process that
names itself ``planner`` is not kept out: that takes SROS2 (docs/threat_model.md). A
fleet-wide command (``pe_ros_interfaces/FleetCommand``, one message for many vehicles) is
checked the same way, vehicle by vehicle (:meth:`CommandGuard.may_command`): from its sender
only the rows of the vehicles that sender is assigned to are taken.

**Stall** (:class:`StallWatch`): a commanded vehicle that has not answered the states
published for ``stall_timeout`` wall seconds ends the run with the status ``stalled`` naming
its silent commanders (a SIGKILLed planner left fleet_sim stepping once per lockstep timeout
for ever).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence

from rclpy.node import Node

from ..core.sim.scenario import PURSUER, Scenario

#: a commander entry that accepts any publisher
ANYONE = "*"
#: publisher GIDs remembered at most (then forgotten and looked up again)
MAX_KNOWN_PUBLISHERS = 4096
#: the name the graph gives a node whose name has not been discovered yet
UNKNOWN_NODE = "_NODE_NAME_UNKNOWN_"
#: distinct senders counted in :attr:`CommandGuard.ignored` (more share ``"<other>"``)
MAX_COUNTED_SENDERS = 64


def assigned_commanders(scenario: Scenario, *, pursuers: Sequence[str] = (),
                        evaders: Sequence[str] = ()) -> dict[str, tuple[str, ...]]:
    """Vehicle id -> node names allowed to publish its ``cmd_vel`` (module docstring), for
    every pursuer and ``external`` evader; ``pursuers`` / ``evaders`` (non-empty) replace the
    scenario's choice. An empty tuple: nobody is assigned."""
    ctrl = scenario.controller.kind == "gtddp"
    default = (("planner",) if scenario.planner.commands else ()) + (
        ("gtddp_controller",) if ctrl else ())
    out: dict[str, tuple[str, ...]] = {}
    for v in scenario.vehicles:
        if v.role == PURSUER:
            out[v.id] = tuple(pursuers) or default
        elif v.behaviour.kind == "external":
            steered = ctrl and v.id in scenario.controller.optimal_evaders
            out[v.id] = tuple(evaders) or (("gtddp_controller",) if steered else ())
    return out


def qualified(name: str, namespace: str) -> str:
    """``/ns/name`` of a commander entry: ``name`` (in ``namespace``), ``ns/name`` or
    ``/ns/name``; :data:`ANYONE` stays as it is."""
    name = name.strip()
    if name == ANYONE:
        return name
    if "/" in name.strip("/"):
        return "/" + name.strip("/")
    return namespace.rstrip("/") + "/" + name.strip("/")


def _node_of(namespace: str, name: str) -> str:
    return namespace.rstrip("/") + "/" + name


class CommandGuard:
    """Accepts a vehicle's command only from its assigned commanders (module docstring).

    ``commanders``: vehicle id -> entries (``name``, ``ns/name`` or ``"*"``), qualified in
    ``node``'s namespace. :attr:`ignored` counts the commands refused per sender.
    """

    def __init__(self, node: Node, commanders: Mapping[str, Iterable[str]]) -> None:
        ns = node.get_namespace()
        self.node = node
        self.commanders = {vid: frozenset(qualified(n, ns) for n in names)
                           for vid, names in commanders.items()}
        self._senders: dict[bytes, str] = {}       # publisher GID -> /ns/name
        self.ignored: dict[str, int] = {}

    def names(self, vehicle_id: str) -> str:
        """The commanders of ``vehicle_id`` for a log line (``"nobody"`` if none)."""
        names = sorted(n.lstrip("/") for n in self.commanders.get(vehicle_id, ()))
        return " or ".join(names) or "nobody"

    def sender(self, topic: str, info: Mapping | None) -> str | None:
        """``/ns/name`` of the node whose publisher sent a message on ``topic`` (``info``:
        the subscription's ``MessageInfo``), or None if the graph does not know it (yet)."""
        gid = (info or {}).get("publisher_gid") or {}
        data = gid.get("data")
        if data is None:
            return None
        key = bytes(data)
        found = self._senders.get(key)
        if found is None:
            if len(self._senders) >= MAX_KNOWN_PUBLISHERS:
                self._senders.clear()
            for pub in self.node.get_publishers_info_by_topic(topic):
                # a node's name arrives after its endpoints: do not remember an unknown one
                if pub.node_name and pub.node_name != UNKNOWN_NODE:
                    self._senders[bytes(pub.endpoint_gid)] = _node_of(pub.node_namespace,
                                                                     pub.node_name)
            found = self._senders.get(key)
        return found

    def check(self, vehicle_id: str, topic: str, info: Mapping | None) -> str | None:
        """None if the message may command ``vehicle_id``; else why not (and counted)."""
        verdict = self.verdict(vehicle_id, topic, info)
        if verdict is True:
            return None
        return self.refuse(vehicle_id, self.sender(topic, info))

    def verdict(self, key: str, topic: str, info: Mapping | None) -> bool | None:
        """True if the sender is one of ``key``'s commanders, False if it is another node,
        None if the graph does not name the sender (yet)."""
        allowed = self.commanders.get(key, frozenset())
        if ANYONE in allowed:
            return True
        who = self.sender(topic, info)
        return None if who is None else who in allowed

    def refuse(self, key: str, who: str | None, what: str = "a command for") -> str:
        """Count a refused message of ``who`` (None: unidentified) and say why."""
        name = who or "<unidentified>"
        if name not in self.ignored and len(self.ignored) >= MAX_COUNTED_SENDERS:
            name = "<other>"
        self.ignored[name] = self.ignored.get(name, 0) + 1
        src = f"node {who.lstrip('/')}" if who else "a publisher the ROS graph does not name"
        verb = "command it" if what == "a command for" else "publish it"
        return f"ignored {what} {key} from {src}: only {self.names(key)} may {verb}"

    def present(self, vehicle_id: str, topic: str) -> bool:
        """An allowed commander has a publisher on ``topic`` (any publisher for ``"*"``)."""
        allowed = self.commanders.get(vehicle_id, frozenset())
        pubs = self.node.get_publishers_info_by_topic(topic)
        if ANYONE in allowed:
            return bool(pubs)
        return any(_node_of(p.node_namespace, p.node_name) in allowed for p in pubs)

    def may_command(self, sender: str | None, vehicle_ids: Sequence[str]) -> list[bool]:
        """For a fleet-wide command (``/pe/fleet/command``) from ``sender`` (:meth:`sender`
        of the topic; None: unidentified): whether it may command each of ``vehicle_ids``.
        The same rule as :meth:`verdict`, per vehicle of the message: a vehicle that accepts
        anyone (``"*"``) takes it even from an unidentified sender."""
        out = []
        for vid in vehicle_ids:
            allowed = self.commanders.get(vid, frozenset())
            out.append(ANYONE in allowed or (sender is not None and sender in allowed))
        return out

    def publishers(self, topic: str) -> frozenset[str]:
        """``/ns/name`` of every node with a publisher on ``topic``."""
        return frozenset(_node_of(p.node_namespace, p.node_name)
                         for p in self.node.get_publishers_info_by_topic(topic))

    def present_among(self, vehicle_id: str, publishers: frozenset[str]) -> bool:
        """:meth:`present` for a set of publishing nodes already looked up (one graph query
        for a fleet-wide topic instead of one per vehicle)."""
        allowed = self.commanders.get(vehicle_id, frozenset())
        return bool(publishers) and (ANYONE in allowed or bool(allowed & publishers))

    def report(self) -> str:
        """One line on the commands refused so far (empty if none)."""
        if not self.ignored:
            return ""
        total = sum(self.ignored.values())
        who = ", ".join(f"{k.lstrip('/')}: {n}" for k, n in sorted(self.ignored.items()))
        return f"{total} commands from publishers not assigned were ignored ({who})"


class StallWatch:
    """Which commanded vehicles have not answered the published states for ``timeout``
    wall seconds (``timeout <= 0``: never stalled). Wall times are arguments."""

    def __init__(self, timeout: float, vehicles: Iterable[str]) -> None:
        self.timeout = timeout
        self.vehicles = tuple(vehicles)
        self.waiting: dict[str, float] = {}        # vehicle -> first unanswered publish
        # at most the earliest time in ``waiting``: silent() asked at every timer tick walks
        # the vehicles only once one may be silent (1000 vehicles, 200 ticks a second)
        self._oldest = float("inf")

    def published(self, now: float) -> None:
        """A state went out at ``now``: every vehicle not already waiting waits from now."""
        for v in self.vehicles:
            self.waiting.setdefault(v, now)
        self._oldest = min(self._oldest, now)

    def command(self, vehicle_id: str) -> None:
        """``vehicle_id`` answered."""
        self.waiting.pop(vehicle_id, None)

    def silent(self, now: float) -> tuple[str, ...]:
        """The vehicles silent for at least ``timeout`` at ``now``, sorted."""
        if self.timeout <= 0 or now - self._oldest < self.timeout:
            return ()
        self._oldest = min(self.waiting.values(), default=float("inf"))
        return tuple(sorted(v for v, t in self.waiting.items() if now - t >= self.timeout))


def stall_reason(silent: Sequence[str], guard: CommandGuard, timeout: float) -> str:
    """The run status ``stalled: ...`` naming the silent commanders and their vehicles
    (at most 8 ids per commander, then how many more)."""
    by: dict[str, list[str]] = {}
    for v in silent:
        by.setdefault(guard.names(v), []).append(v)
    parts = []
    for who, ids in sorted(by.items()):
        shown = ", ".join(ids[:8]) + (f" and {len(ids) - 8} more" if len(ids) > 8 else "")
        parts.append(f"{who} ({shown})")
    return f"stalled: no command for {timeout:g} s from " + "; ".join(parts)
