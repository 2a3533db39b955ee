"""A bag recorded with an older ReachabilityPlan definition (before front_times and the
usable set) is written with that definition embedded, then inspected, decoded and
converted to .rrd with it, and refused for replay - not misread with this build's layout."""

from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.serde import SerdeError

from pe_ros import conversions as cv
from pe_ros.bags import BagError
from pe_ros.bags.bag_reader import BagReader
from pe_ros.bags.bag_writer import BagWriter
from pe_ros.bags.to_rrd import bag_to_rrd
from pe_ros.bags.typestore import deserialize, typestore, typestore_with
from pe_ros.topics import REACHABILITY_PLAN
from pe_ros.viz.rrd_reader import read_rrd

PLAN = "pe_ros_interfaces/msg/ReachabilityPlan"
# the definition of commit e59a1be (session 1)
OLD = """std_msgs/Header header
string evader_id
string status
float64 capture_time
geometry_msgs/Point capture_point
string[] front_ids
uint32[] front_segments
geometry_msgs/Point[] front_points
string[] path_ids
uint32[] path_lengths
geometry_msgs/Point[] path_points
"""


def _old_bag(path: Path) -> None:
    store = typestore_with({PLAN: OLD})
    T = store.types
    pt = lambda x, y: T["geometry_msgs/msg/Point"](x=x, y=y, z=0.0)  # noqa: E731
    header = T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=1, nanosec=0),
                                      frame_id="world")
    square = [pt(0, 0), pt(1, 0), pt(1, 0), pt(1, 1), pt(1, 1), pt(0, 1), pt(0, 1), pt(0, 0)]
    msg = T[PLAN](header=header, evader_id="e1", status="captured", capture_time=2.5,
                  capture_point=pt(0.5, 0.5), front_ids=["p1", "e1"],
                  front_segments=np.array([4, 2], np.uint32),
                  front_points=square + square[:4], path_ids=["p1"],
                  path_lengths=np.array([2], np.uint32), path_points=[pt(3, 3), pt(0.5, 0.5)])
    w = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    w.open()
    conn = w.add_connection(REACHABILITY_PLAN, PLAN, typestore=store)
    w.write(conn, 1_000_000_000, store.serialize_cdr(msg, PLAN))
    w.close()


def test_old_plan_bag_is_read_with_its_own_definition(tmp_path: Path) -> None:
    bag = tmp_path / "old"
    _old_bag(bag)
    with BagReader(bag) as reader:
        info = reader.topics()[REACHABILITY_PLAN]
        assert info.decodable and not info.same_definition
        ((topic, _, msg),) = list(reader.decoded())
        assert topic == REACHABILITY_PLAN and list(msg.front_ids) == ["p1", "e1"]
        snaps, paths = cv.reachability_plan_arrays(msg)
        (snap,) = snaps                     # old plans: fronts at the capture time only
        assert snap.time == 2.5 and snap.fronts["p1"].shape == (4, 2, 2)
        assert snap.fronts["e1"].shape == (2, 2, 2) and len(snap.usable) == 0
        assert np.allclose(paths["p1"], [[3, 3], [0.5, 0.5]])
        # replay puts bytes on DDS with this build's type: refused, or left out
        assert reader.select(None, replay=True) == []
        with pytest.raises(BagError, match="another definition"):
            reader.select([REACHABILITY_PLAN], replay=True)
    out = bag_to_rrd(bag, tmp_path / "old.rrd").output
    assert "/world/fronts/p1" in read_rrd(out).entity_paths


def test_bag_of_this_build_has_the_same_definition(tmp_path: Path) -> None:
    from pe_ros_interfaces.msg import ReachabilityPlan
    from rclpy.serialization import serialize_message

    w = BagWriter(tmp_path / "new")
    w.add_topic(REACHABILITY_PLAN, PLAN)
    w.write(REACHABILITY_PLAN, 1, serialize_message(ReachabilityPlan(front_times=[1.0])))
    w.close()
    with BagReader(tmp_path / "new") as reader:
        assert reader.topics()[REACHABILITY_PLAN].same_definition
        assert reader.select(None, replay=True) == [REACHABILITY_PLAN]
        # rmw's length passes this message's end by 8 bytes (no paths, as after an escape),
        # more than rosbags' own decoder accepts
        ((_, _, msg),) = list(reader.decoded())
        assert list(msg.front_times) == [1.0]
    data = serialize_message(ReachabilityPlan(front_times=[1.0]))
    with pytest.raises(SerdeError, match="size mismatch"):
        typestore().deserialize_cdr(data, PLAN)
    assert list(deserialize(typestore(), data, PLAN).front_times) == [1.0]
    with pytest.raises(SerdeError, match="size mismatch"):   # not padding: still an error
        deserialize(typestore(), data + bytes(16), PLAN)
    assert typestore() is typestore()         # the build's store is shared, not rebuilt
