"""Bags written by bag_writer follow rosbag2's MCAP conventions field for field and read back with
both rosbags and mcap_ros2 (in one process, from rclpy-serialized stack messages)."""

import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

pytest.importorskip("rclpy")
pytest.importorskip("df_msgs.msg")

from mcap.reader import make_reader  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402

from df_bringup.bag_reader import Bag, read_topic  # noqa: E402
from df_bringup.bag_writer import BagError, BagWriter, OfferedQos, ThreadedBagWriter  # noqa: E402
from df_bringup.msg_definitions import SEPARATOR, DefinitionNotFound, MessageDefinitions  # noqa: E402

sys.path.insert(0, str(Path(__file__).parent))
from bag_samples import trial_messages  # noqa: E402

TRIAL = {"gait": "trot", "duty_factor": 0.5, "speed": 0.4, "beam_width": 0.15, "seed": 3,
         "disturbances": [{"t": 2.0, "force": [0, 25, 0], "duration": 0.2}]}
QOS = (OfferedQos(history="keep_last", depth=10),)


def write_trial(bag_dir, duration=0.4, writer_cls=None, **kwargs):
    msgs = trial_messages(duration)
    writer = BagWriter(bag_dir, trial_metadata=TRIAL, **kwargs)
    w = writer_cls(writer) if writer_cls else writer
    for topic, type_name, msg, ns in msgs:
        w.add_topic(topic, type_name, QOS)
        w.write(topic, serialize_message(msg), ns, max(ns - 500, 0))
    return w.close(), msgs


@pytest.mark.timeout(30)
def test_bag_reads_back_with_rosbags_and_mcap_ros2_message_for_message(tmp_path):
    from mcap_ros2.reader import read_ros2_messages
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    summary, msgs = write_trial(tmp_path / "bag")
    assert summary.message_count == len(msgs)
    expected = [(topic, ns, msg) for topic, _, msg, ns in msgs]

    # rosbags: the rosbag2 directory (metadata.yaml), types registered from the bag's own definitions
    store = get_typestore(Stores.EMPTY)
    got = []
    with Reader(tmp_path / "bag") as reader:
        for conn in reader.connections:
            store.register(get_types_from_msg(conn.msgdef.data, conn.msgtype))
        for conn, t, raw in reader.messages():
            got.append((conn.topic, t, store.deserialize_cdr(raw, conn.msgtype)))
        assert reader.message_count == len(msgs)
    assert [(g[0], g[1]) for g in got] == sorted([(e[0], e[1]) for e in expected], key=lambda x: x[1])
    by_key = {(g[0], g[1]): g[2] for g in got}
    for topic, ns, msg in expected:
        if topic == "/odom":
            o = by_key[(topic, ns)]
            assert o.pose.pose.position.x == msg.pose.pose.position.x
            assert o.header.stamp.nanosec == msg.header.stamp.nanosec and o.child_frame_id == "base"
        elif topic == "/plan":
            p = by_key[(topic, ns)]
            np.testing.assert_array_equal(p.foothold, np.array(msg.foothold))
            assert p.gait.name == "trot" and list(p.foothold_valid) == list(msg.foothold_valid)

    # mcap_ros2: the .mcap file alone, decoded from the schemas
    decoded = list(read_ros2_messages(str(summary.mcap_path)))
    assert len(decoded) == len(msgs)
    plans = [d for d in decoded if d.channel.topic == "/plan"]
    want = [m for t, _, m, _ in msgs if t == "/plan"]
    assert len(plans) == len(want)
    for d, m in zip(plans, want):
        assert list(d.ros_msg.foothold) == list(m.foothold)
        assert d.ros_msg.header.stamp.sec == m.header.stamp.sec
        assert d.schema.name == "df_msgs/msg/Plan"


@pytest.mark.timeout(30)
def test_bag_follows_rosbag2_mcap_conventions(tmp_path):
    summary, msgs = write_trial(tmp_path / "bag")
    defs = MessageDefinitions()
    with open(summary.mcap_path, "rb") as f:
        reader = make_reader(f)
        header = reader.get_header()
        mcap_summary = reader.get_summary()
        records = {m.name: m.metadata for m in reader.iter_metadata()}
    assert header.profile == "ros2"
    assert summary.mcap_path.name == "bag_0.mcap"          # <bag dir name>_0.mcap, like rosbag2
    for schema in mcap_summary.schemas.values():
        pkg, ns, name = schema.name.split("/")                # "pkg/msg/Type"
        assert ns == "msg" and schema.encoding == "ros2msg"
        assert schema.data.decode() == defs.full_text(schema.name)
    for channel in mcap_summary.channels.values():
        assert channel.message_encoding == "cdr"
        assert set(channel.metadata) == {"offered_qos_profiles", "topic_type_hash"}
        type_name = mcap_summary.schemas[channel.schema_id].name
        assert channel.metadata["topic_type_hash"] == defs.type_hash(type_name)
        assert channel.metadata["topic_type_hash"].startswith("RIHS01_")
        qos = yaml.safe_load(channel.metadata["offered_qos_profiles"])
        assert list(qos[0]) == ["history", "depth", "reliability", "durability", "deadline", "lifespan",
                                "liveliness", "liveliness_lease_duration", "avoid_ros_namespace_conventions"]
        assert qos[0]["history"] == "keep_last" and qos[0]["depth"] == 10
        assert qos[0]["deadline"] == {"sec": 9223372036, "nsec": 854775807}  # RMW_DURATION_INFINITE
    assert mcap_summary.statistics.message_count == len(msgs)

    info = yaml.safe_load((tmp_path / "bag" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert list(info) == ["version", "storage_identifier", "duration", "starting_time", "message_count",
                          "topics_with_message_count", "compression_format", "compression_mode",
                          "relative_file_paths", "files", "custom_data", "ros_distro"]
    assert info["version"] == 9 and info["storage_identifier"] == "mcap"
    times = [ns for *_, ns in msgs]
    assert info["starting_time"]["nanoseconds_since_epoch"] == min(times)
    assert info["duration"]["nanoseconds"] == max(times) - min(times)
    assert info["relative_file_paths"] == ["bag_0.mcap"] and info["files"][0]["path"] == "bag_0.mcap"
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]}
    assert counts == {topic: sum(1 for m in msgs if m[0] == topic) for topic in counts}
    assert sum(counts.values()) == info["message_count"] == len(msgs)
    tm = info["topics_with_message_count"][0]["topic_metadata"]
    assert tm["offered_qos_profiles"][0]["history"] == "keep_last" and tm["serialization_format"] == "cdr"
    # rosbag2's MCAP storage also writes the bag metadata into the file, as record "rosbag2"
    assert yaml.safe_load(records["rosbag2"]["serialized_metadata"]) == info


@pytest.mark.timeout(30)
def test_definition_text_is_rosbag2_concatenation_that_parses_to_the_jazzy_types():
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    defs = MessageDefinitions()
    text = defs.full_text("nav_msgs/msg/Odometry")
    parts = text.split("\n" + SEPARATOR)
    assert parts[0] == defs.msg_text("nav_msgs/msg/Odometry")
    names = [p.split("\n", 1)[0].removeprefix("MSG: ") for p in parts[1:]]
    # depth first, each dependency once, siblings in sorted order
    assert names == ["geometry_msgs/PoseWithCovariance", "geometry_msgs/Pose", "geometry_msgs/Point",
                     "geometry_msgs/Quaternion", "geometry_msgs/TwistWithCovariance", "geometry_msgs/Twist",
                     "geometry_msgs/Vector3", "std_msgs/Header", "builtin_interfaces/Time"]
    jazzy = get_typestore(Stores.ROS2_JAZZY)
    for type_name in ("nav_msgs/msg/Odometry", "sensor_msgs/msg/JointState", "visualization_msgs/msg/MarkerArray",
                      "nav_msgs/msg/OccupancyGrid", "diagnostic_msgs/msg/DiagnosticArray"):
        parsed = get_types_from_msg(defs.full_text(type_name), type_name)
        for name, fields in parsed.items():
            assert fields == jazzy.fielddefs[name], name
        assert defs.type_hash(type_name) == jazzy.hash_rihs01(type_name)
    with pytest.raises(DefinitionNotFound, match="no_such_msgs/msg/Thing"):
        defs.full_text("no_such_msgs/msg/Thing")


@pytest.mark.timeout(30)
def test_reader_decodes_fastdds_padding_that_rosbags_rejects(tmp_path):
    from rosbags.serde import SerdeError
    from rosbags.typesys import Stores, get_typestore
    from sensor_msgs.msg import JointState

    msg = JointState(name=["a", "b"], position=[1.0, 2.0], velocity=[3.0, 4.0])  # no efforts
    data = serialize_message(msg)
    with pytest.raises(SerdeError, match="size mismatch"):
        get_typestore(Stores.ROS2_JAZZY).deserialize_cdr(data, "sensor_msgs/msg/JointState")
    with BagWriter(tmp_path / "bag") as w:
        w.add_topic("/joint_states", "sensor_msgs/msg/JointState")
        w.write("/joint_states", data, 5)
    [(t, got)] = read_topic(tmp_path / "bag", "/joint_states")
    assert t == 5 and list(got.name) == ["a", "b"] and list(got.velocity) == [3.0, 4.0] and len(got.effort) == 0


@pytest.mark.timeout(30)
def test_trial_metadata_is_in_the_mcap_record_and_in_metadata_yaml(tmp_path):
    write_trial(tmp_path / "bag")
    bag = Bag(tmp_path / "bag")
    assert bag.trial_metadata() == TRIAL
    with open(bag.files[0].path, "rb") as f:
        records = {m.name: m.metadata for m in make_reader(f).iter_metadata()}
    assert records["df_trial"]["gait"] == '"trot"' and records["df_trial"]["duty_factor"] == "0.5"
    import json
    assert json.loads(bag.custom_data()["df_trial"]) == TRIAL


@pytest.mark.timeout(30)
def test_threaded_writer_writes_the_same_messages(tmp_path):
    write_trial(tmp_path / "direct")
    write_trial(tmp_path / "threaded", writer_cls=ThreadedBagWriter)
    a = [(t, m.header.stamp.nanosec if hasattr(m, "header") else 0)
         for t, _, m in Bag(tmp_path / "direct").messages()]
    b = [(t, m.header.stamp.nanosec if hasattr(m, "header") else 0)
         for t, _, m in Bag(tmp_path / "threaded").messages()]
    assert a == b and len(a) > 100


@pytest.mark.timeout(30)
@pytest.mark.parametrize("compression", ["lz4", "zstd"])
def test_compressed_bags_read_back(tmp_path, compression):
    summary, msgs = write_trial(tmp_path / "bag", compression=compression)
    assert len(read_topic(tmp_path / "bag", "/odom")) == sum(1 for m in msgs if m[0] == "/odom")


@pytest.mark.timeout(30)
def test_unfinished_bag_of_a_killed_recorder_reads_up_to_its_last_chunk(tmp_path):
    msgs = trial_messages(0.4)
    w = BagWriter(tmp_path / "bag", chunk_size=4096, trial_metadata=TRIAL)
    for topic, type_name, msg, ns in msgs:
        w.add_topic(topic, type_name)
        w.write(topic, serialize_message(msg), ns)
    w._file.flush()  # what a SIGKILL leaves on disk: finished chunks, no summary, no metadata.yaml
    partial = (tmp_path / "bag" / "bag_0.mcap").read_bytes()
    w.close()
    (tmp_path / "killed").mkdir()
    (tmp_path / "killed" / "killed_0.mcap").write_bytes(partial)
    bag = Bag(tmp_path / "killed")
    assert not bag.complete
    assert bag.trial_metadata() == TRIAL        # written first, so it survives
    odom = [(t, m) for topic, t, m in bag.messages(["/odom"])]
    all_odom = [ns for topic, _, _, ns in msgs if topic == "/odom"]
    assert 0 < len(odom) < len(all_odom)
    assert [t for t, _ in odom] == all_odom[:len(odom)]   # a gap-free prefix


@pytest.mark.timeout(30)
def test_writer_errors_name_the_problem(tmp_path):
    (tmp_path / "used").mkdir()
    (tmp_path / "used" / "x").write_text("x")
    with pytest.raises(BagError, match="already exists"):
        BagWriter(tmp_path / "used")
    with pytest.raises(BagError, match="compression"):
        BagWriter(tmp_path / "c", compression="gzip")
    with BagWriter(tmp_path / "b") as w:
        w.add_topic("/odom", "nav_msgs/msg/Odometry")
        with pytest.raises(BagError, match="/odom is already in the bag as nav_msgs/msg/Odometry"):
            w.add_topic("/odom", "sensor_msgs/msg/Imu")
        with pytest.raises(BagError, match="/imu was not added"):
            w.write("/imu", b"\x00\x01\x00\x00", 1)
        with pytest.raises(ValueError, match="pkg/msg/Type"):
            w.add_topic("/x", "Odometry")
        with pytest.raises(BagError, match="times must be"):
            w.write("/odom", b"\x00\x01\x00\x00", -1)
    with pytest.raises(BagError, match="closed"):
        w.write("/odom", b"", 1)
    with pytest.raises(BagError, match="reliability"):
        OfferedQos(reliability="sometimes")


def _shape(node):
    """The key structure of a YAML tree (mappings by key, lists by their first element)."""
    if isinstance(node, dict):
        return {k: _shape(v) for k, v in node.items()}
    if isinstance(node, list):
        return [_shape(node[0])] if node else []
    return type(node).__name__


@pytest.mark.timeout(30)
def test_metadata_yaml_has_the_structure_rosbags_writes_for_rosbag2_version_9(tmp_path):
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore
    from std_msgs.msg import String

    data = serialize_message(String(data="hello"))
    infinite = QosTime(9223372036, 854775807)
    qos = Qos(QosHistory.KEEP_LAST, 10, QosReliability.RELIABLE, QosDurability.VOLATILE, infinite, infinite,
              QosLiveliness.AUTOMATIC, infinite, False)
    with Writer(tmp_path / "theirs", version=9, storage_plugin=StoragePlugin.MCAP) as w:
        w.set_custom_data("k", "v")
        conn = w.add_connection("/chatter", "std_msgs/msg/String", typestore=get_typestore(Stores.ROS2_JAZZY),
                                offered_qos_profiles=[qos])
        w.write(conn, 7, data)
    with BagWriter(tmp_path / "ours", custom_data={"k": "v"}) as w:
        w.add_topic("/chatter", "std_msgs/msg/String", [OfferedQos(history="keep_last", depth=10)])
        w.write("/chatter", data, 7)
    theirs = yaml.safe_load((tmp_path / "theirs" / "metadata.yaml").read_text())
    ours = yaml.safe_load((tmp_path / "ours" / "metadata.yaml").read_text())
    assert _shape(ours) == _shape(theirs)
    t_info, o_info = theirs["rosbag2_bagfile_information"], ours["rosbag2_bagfile_information"]
    assert o_info["topics_with_message_count"] == t_info["topics_with_message_count"]   # QoS, hash, counts
    for key in ("version", "storage_identifier", "duration", "starting_time", "message_count", "custom_data"):
        assert o_info[key] == t_info[key], key
