"""Bags carry what rosbag2 writes: the distribution and REP 2011 type hashes (issue 16)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader
from rosbags.rosbag2 import Reader

from pe_ros.bags.bag_reader import BagReader
from pe_ros.bags.bag_writer import BagWriter
from pe_ros.bags.typestore import DISTRO, typestore

TYPES = {"/chatter": "std_msgs/msg/String", "/pe/fleet/state": "pe_ros_interfaces/msg/FleetState",
         "/p1/odom": "nav_msgs/msg/Odometry"}


def ros_generated_hash(msgtype: str) -> str:
    """The RIHS01 hash ROS's own generator (rosidl_generator_type_description) wrote for
    ``msgtype`` into ``share/<pkg>/msg/<Type>.json`` when the package was built: the second
    method, independent of rosbags' hashing."""
    pkg, _, name = msgtype.split("/")
    path = Path(sys.prefix) / "share" / pkg / "msg" / f"{name}.json"
    if not path.exists():
        pytest.skip(f"{path} is not installed (a build without type descriptions)")
    hashes = json.loads(path.read_text())["type_hashes"]
    return next(h["hash_string"] for h in hashes if h["type_name"] == msgtype)


def write_bag(path: Path) -> Path:
    store = typestore()
    w = BagWriter(path)
    for topic, msgtype in TYPES.items():
        w.add_topic(topic, msgtype)
    msg = store.types["std_msgs/msg/String"](data="hello")
    w.write("/chatter", 7, bytes(store.serialize_cdr(msg, "std_msgs/msg/String")))
    w.close()
    return path


@pytest.mark.parametrize("env_distro", [None, "jazzy"])
def test_bag_records_the_distribution_and_rosbag2s_type_hashes(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, env_distro: str | None) -> None:
    """Catches: ``ros_distro`` left as rosbags' "rosbags" (or not ``$ROS_DISTRO`` when a ROS
    installation sets it) in metadata.yaml or in the MCAP's ``rosbag2`` record; an MCAP channel
    without rosbag2's ``topic_type_hash`` entry (rosbags writes only the QoS offers); a hash
    that is not the one ROS's generator computed for the type (custom and standard types)."""
    if env_distro is None:
        monkeypatch.delenv("ROS_DISTRO", raising=False)
    else:
        monkeypatch.setenv("ROS_DISTRO", env_distro)
    expected_distro = env_distro or DISTRO
    bag = write_bag(tmp_path / "bag")
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["version"] == 9 and info["storage_identifier"] == "mcap"
    assert info["ros_distro"] == expected_distro
    yaml_hashes = {t["topic_metadata"]["name"]: t["topic_metadata"]["type_description_hash"]
                   for t in info["topics_with_message_count"]}
    with (bag / "bag.mcap").open("rb") as f:
        reader = make_reader(f)
        channels = {c.topic: c for c in reader.get_summary().channels.values()}
        records = {m.name: m.metadata for m in reader.iter_metadata()}
    serialized = yaml.safe_load(records["rosbag2"]["serialized_metadata"])
    assert serialized["ros_distro"] == expected_distro
    for topic, msgtype in TYPES.items():
        ros_hash = ros_generated_hash(msgtype)
        assert yaml_hashes[topic] == ros_hash, topic
        assert channels[topic].metadata["topic_type_hash"] == ros_hash, topic
        assert "offered_qos_profiles" in channels[topic].metadata
    with Reader(bag) as rd:             # rosbags reads it back: distro, hashes, the message
        assert rd.ros_distro == expected_distro
        assert {c.topic: c.digest for c in rd.connections} == yaml_hashes
        assert [(c.topic, t) for c, t, _ in rd.messages()] == [("/chatter", 7)]
    with BagReader(bag) as ours:
        assert [m.data for _, _, m in ours.decoded(["/chatter"])] == ["hello"]  # type: ignore[attr-defined]


def test_a_channel_type_hash_decides_the_definition(tmp_path: Path) -> None:
    """Catches the channel's ``topic_type_hash`` not read from the channel or compared the
    wrong way round: a bag whose channel carries this build's hash has this build's
    definition (fast decoders, replayable); one carrying the hash of another definition (an
    older FlowGrid with one field less) is read with its own embedded definition."""
    from pe_ros.bags.typestore import build_type_hash, typestore_with

    flow = "pe_ros_interfaces/msg/FlowGrid"
    ours = typestore().generate_msgdef(flow, ros_version=2)[0]
    old_text = "\n".join(line for line in ours.split("\n===")[0].splitlines()
                         if not line.startswith("float64 speed_bound"))
    assert old_text != ours.split("\n===")[0], "FlowGrid has no speed_bound field any more"
    old_store = typestore_with({flow: old_text})
    old_def = old_store.generate_msgdef(flow, ros_version=2)[0]
    old_hash = old_store.hash_rihs01(flow)
    assert old_hash != build_type_hash(flow) != ""
    w = BagWriter(tmp_path / "bag")
    w.add_topic("/pe/flow/grid", flow)
    w._connections["/old/flow"] = w._writer.add_connection(
        "/old/flow", flow, msgdef=old_def, rihs01=old_hash)
    w.close()
    with BagReader(tmp_path / "bag") as reader:
        info = reader.topics()
        assert info["/pe/flow/grid"].type_hash == build_type_hash(flow)
        assert info["/pe/flow/grid"].same_definition
        assert info["/old/flow"].type_hash == old_hash
        assert not info["/old/flow"].same_definition
        assert reader.select(None, replay=True) == ["/pe/flow/grid"]
