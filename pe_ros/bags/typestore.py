"""The rosbags typestore of this build: ROS 2 Kilted messages plus pe_ros_interfaces."""

from __future__ import annotations

import functools
import json
import sys
from pathlib import Path

from rosbags.serde import SerdeError
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

INTERFACES = "pe_ros_interfaces"
#: the ROS 2 distribution of this build: the wheels' (ros-rclpy 9.1) and the typestore's below
DISTRO = "kilted"


def interface_msg_dir() -> Path:
    """Folder of pe_ros_interfaces' .msg files: installed share/, else the source tree."""
    for candidate in (Path(sys.prefix) / "share" / INTERFACES / "msg",
                      Path(__file__).resolve().parents[2] / "msg_defs" / INTERFACES / "msg"):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(f"cannot find the {INTERFACES} message definitions")


@functools.cache
def interface_types() -> dict:  # type: ignore[type-arg]
    """pe_ros_interfaces' types parsed from their .msg files (:func:`interface_msg_dir`)."""
    types = {}
    for path in sorted(interface_msg_dir().glob("*.msg")):
        types.update(get_types_from_msg(path.read_text(), f"{INTERFACES}/msg/{path.stem}"))
    return types


@functools.cache
def typestore() -> Typestore:
    """This build's rosbags typestore: ROS 2 Kilted plus pe_ros_interfaces, built once."""
    store = get_typestore(Stores.ROS2_KILTED)
    store.register(interface_types())
    return store


@functools.cache
def interface_fielddefs() -> dict:  # type: ignore[type-arg]
    """pe_ros_interfaces' field definitions as :func:`typestore` holds them, without building
    it: importing rosbags' ROS 2 stores (each built on the previous distribution's) was about
    a second of a cold bag conversion."""
    store = get_typestore(Stores.EMPTY)
    store.register(interface_types())
    return dict(store.fielddefs)


def is_interface(msgtype: str) -> bool:
    """Whether ``msgtype`` is one of pe_ros_interfaces' (``pe_ros_interfaces/msg/...``)."""
    return msgtype.startswith(f"{INTERFACES}/")


def known(msgtype: str) -> bool:
    """Whether this build can decode ``msgtype`` (``pkg/msg/Name``)."""
    if is_interface(msgtype):
        return (interface_msg_dir() / f"{msgtype.rsplit('/', 1)[-1]}.msg").is_file()
    return msgtype in typestore().fielddefs


@functools.cache
def build_type_hash(msgtype: str) -> str:
    """The REP 2011 RIHS01 hash of a pe_ros_interfaces type as ROS's own generator wrote it
    into this build's ``share/pe_ros_interfaces/msg/<Type>.json``; "" where there is none (a
    source tree without the built interfaces, any other package's type)."""
    if not is_interface(msgtype):
        return ""
    path = Path(sys.prefix) / "share" / INTERFACES / "msg" / f"{msgtype.rsplit('/', 1)[-1]}.json"
    try:
        hashes = json.loads(path.read_text())["type_hashes"]
        return next(str(h["hash_string"]) for h in hashes if h["type_name"] == msgtype)
    except (OSError, ValueError, KeyError, TypeError, StopIteration):
        return ""


@functools.lru_cache(maxsize=1024)
def parsed(msgtype: str, definition: str) -> dict:  # type: ignore[type-arg]
    """A bag's embedded ``definition`` of ``msgtype`` (with its dependencies) parsed by
    rosbags; cached per (type, text). Raises rosbags' parser errors."""
    return get_types_from_msg(definition, msgtype)


_BAG_STORES: list[Typestore] = []


def bag_typestore(msgtype: str, definition: str) -> Typestore:
    """A store holding a bag's embedded ``definition`` of ``msgtype`` with its dependencies
    (rosbags registered), shared by every bag whose definitions agree with it: registering
    a type compiles its decoder, a tenth of a second per conversion if every reader built
    its own. Raises rosbags' parser and type errors."""
    theirs = parsed(msgtype, definition)
    for store in _BAG_STORES:
        have = store.fielddefs
        if all(have.get(k, v) == v for k, v in theirs.items()):
            missing = {k: v for k, v in theirs.items() if k not in have}
            if missing:
                store.register(missing)
            return store
    store = get_typestore(Stores.EMPTY)
    store.register(dict(theirs))
    _BAG_STORES.append(store)
    return store


#: bytes past a message's last field that :func:`deserialize` takes as rmw's (see there)
END_SLACK = 16


def deserialize(store: Typestore, data: bytes, msgtype: str) -> object:
    """``store.deserialize_cdr`` that also takes rmw's end padding.

    The ROS 2 serializer (rmw over Fast CDR) gives a message the length of its size
    estimate, which can pass the last field (the rest is whatever was in memory); rosbags
    accepts at most 3 bytes past the last field, so e.g. a ReachabilityPlan with no paths
    (4 bytes past) failed with "size mismatch". With chapter 6's fields a ReachabilityPlan
    ends 0, 4, 8, 12 or 16 bytes early (3000 random plans: 86 %, 0.6 %, 13 %, 0.03 %,
    0.6 %). Here a message may end up to ``END_SLACK`` bytes before the data does; more is
    still an error."""
    try:
        return store.deserialize_cdr(data, msgtype)
    except SerdeError as exc:
        if "size mismatch" not in str(exc) or bytes(data[:2]) != b"\x00\x01":
            raise
        msgdef = store.get_msgdef(msgtype)
        message, pos = msgdef.deserialize_cdr_le(data[4:], 0, msgdef.cls, store)
        if len(data) - (pos + 4) > END_SLACK:
            raise
        return message


@functools.lru_cache(maxsize=1024)
def same_as_build(msgtype: str, definition: str) -> bool:
    """Whether a bag's embedded ``definition`` of ``msgtype`` (with its dependencies)
    declares the same fields as this build, compared parsed (formatting and comments do
    not count). Unknown types, and text that does not parse, count as the same: this
    build's definition is then the only one there is to decode with. Cached per (type,
    text): a bag has one schema per vehicle topic, and parsing them was half of a
    conversion. For a pe_ros_interfaces type only pe_ros_interfaces' types are compared (its
    dependencies from the ROS distribution - Header, Time, Point, ... - are taken as the
    distribution defines them): that needs no ROS 2 typestore."""
    fielddefs = interface_fielddefs() if is_interface(msgtype) else typestore().fielddefs
    if msgtype not in fielddefs or not definition.strip():
        return True
    try:
        theirs = parsed(msgtype, definition)
    except Exception:  # noqa: BLE001 - rosbags raises several parser errors
        return True
    return all(fielddefs[k] == v for k, v in theirs.items() if k in fielddefs)


def typestore_with(definitions: dict[str, str]) -> Typestore:
    """A typestore with ``definitions`` (msgtype -> embedded definition text, as in a bag)
    taking the place of this build's, and this build's types for everything else."""
    store = get_typestore(Stores.ROS2_KILTED)
    theirs: dict = {}  # type: ignore[type-arg]
    for name, text in definitions.items():
        theirs.update(get_types_from_msg(text, name))
    ours = interface_types()
    store.register({**{k: v for k, v in ours.items() if k not in theirs}, **theirs})
    return store
