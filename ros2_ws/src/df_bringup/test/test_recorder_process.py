"""The installed recorder_node, as a process of its own, records every message another process
publishes at 500 Hz - 1 kHz on five stack topics (and the latched terrain map) and leaves a valid
bag after SIGINT or SIGTERM, even when stopped mid-stream. Read back with rosbags and mcap_ros2."""

import json
import os
import re
import signal
import sys
import time
from pathlib import Path

import pytest

rclpy = pytest.importorskip("rclpy")
pytest.importorskip("df_msgs.msg")

from df_bringup.bag_load_publisher import LOAD_TOPICS, seq_of  # noqa: E402
from df_bringup.bag_reader import Bag  # noqa: E402
from df_bringup.recording import trial_metadata_argument  # noqa: E402
from df_common.process_testing import ManagedProcess, loopback_env, node_executable  # noqa: E402
from df_common.terrain import beam_map_data  # noqa: E402

LOAD = ["joint_states", "imu", "odom", "foot_contacts", "leg_command"]
TRIAL = {"gait": "walk", "duty_factor": 0.75, "speed": 0.3, "beam_width": 0.15, "seed": 11,
         "disturbances": "lateral push 25 N", "note": "it's quoted"}


def recorder(bag_dir, log_dir, *params):
    exe = node_executable("df_bringup", "recorder_node")
    config = exe.parents[2] / "share" / "df_bringup" / "config" / "df_bringup.yaml"
    argv = [exe, "--ros-args", "--params-file", config, "-p", f"bag_dir:={bag_dir}"]
    for p in params:
        argv += ["-p", p]
    return ManagedProcess(argv, env=loopback_env(), name="recorder", log_dir=log_dir)


def publisher(log_dir, count, rate):
    return ManagedProcess([sys.executable, "-m", "df_bringup.bag_load_publisher", "--count", count,
                           "--rate", rate, "--topics", *LOAD], env=loopback_env(), name="publisher", log_dir=log_dir)


def sequences(bag_dir):
    """{topic: [sequence numbers in log-time order]} read with rosbags' rosbag2 Reader, types
    registered from the bag's own definitions; and the same read with mcap_ros2."""
    from mcap_ros2.reader import read_ros2_messages
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.EMPTY)
    by_rosbags, other = {}, {}
    with Reader(bag_dir) as reader:
        for conn in reader.connections:
            store.register(get_types_from_msg(conn.msgdef.data, conn.msgtype))
        for conn, _, raw in reader.messages():
            msg = store.deserialize_cdr(raw, conn.msgtype)
            if hasattr(msg, "header") and conn.topic != "/diagnostics":
                by_rosbags.setdefault(conn.topic, []).append(msg.header.stamp)
            else:
                other.setdefault(conn.topic, []).append(msg)
    by_mcap_ros2 = {}
    for m in read_ros2_messages(str(next(Path(bag_dir).glob("*.mcap")))):
        if m.channel.topic in by_rosbags:
            by_mcap_ros2.setdefault(m.channel.topic, []).append(m.ros_msg.header.stamp)
    return by_rosbags, by_mcap_ros2, other


def latched_map_publisher():
    """A transient-local /terrain/map in this process, published before the recorder starts."""
    import yaml
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    rclpy.init()
    node = rclpy.create_node("test_map_publisher")
    pub = node.create_publisher(String, "/terrain/map", QoSProfile(
        depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    text = yaml.safe_dump(beam_map_data(0.15))
    pub.publish(String(data=text))
    return node, text


@pytest.mark.dds
@pytest.mark.timeout(90)
@pytest.mark.parametrize("take,count,rate", [("poll", 2000, 1000.0), ("callback", 500, 500.0)])
def test_recorder_records_every_message_in_order_and_closes_the_bag_on_sigint(tmp_path, take, count, rate):
    node, map_text = latched_map_publisher()
    bag_dir = tmp_path / "bag"
    try:
        with recorder(bag_dir, tmp_path, f"take:={take}", trial_metadata_argument(TRIAL)) as rec, \
                publisher(tmp_path, count, rate) as pub:
            assert pub.proc.wait(timeout=60) == 0, pub.output() + rec.output()
            result = json.loads(pub.output().strip().splitlines()[-1])
            assert result["all_acked"] and result["achieved_rate_hz"] > 0.9 * rate
            assert rec.alive(), rec.output()
            assert rec.stop() == 0, rec.output()
        log = rec.log_path.read_text()
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    assert "bag closed" in log, log
    by_rosbags, by_mcap_ros2, other = sequences(bag_dir)
    for kind in LOAD:
        topic = LOAD_TOPICS[kind][0]
        seqs = [seq_of(s.sec, s.nanosec, rate) for s in by_rosbags[topic]]
        assert seqs == list(range(count)), f"{topic}: {len(seqs)} of {count}, in order: {seqs == sorted(seqs)}"
        assert [seq_of(s.sec, s.nanosec, rate) for s in by_mcap_ros2[topic]] == seqs
    assert [m.data for m in other["/terrain/map"]] == [map_text]      # transient local: recorded late
    bag = Bag(bag_dir)
    meta = bag.trial_metadata()
    assert {k: meta[k] for k in TRIAL} == TRIAL
    assert re.fullmatch(r"[0-9a-f]{40}", meta["code_version"]["commit"])
    assert json.loads(bag.custom_data()["df_recorder"])["lost_messages"] == {}
    assert bag.info["message_count"] == sum(len(v) for v in by_rosbags.values()) + \
        sum(len(v) for v in other.values())


@pytest.mark.dds
@pytest.mark.timeout(90)
def test_sigterm_in_mid_stream_leaves_a_valid_bag_without_gaps(tmp_path):
    """SIGTERM (what a process manager sends) while messages stream in; SIGINT is the test above."""
    bag_dir = tmp_path / "bag"
    count, rate = 3000, 1000.0
    with recorder(bag_dir, tmp_path) as rec, publisher(tmp_path, count, rate) as pub:
        assert pub.wait_for_output("publishing", 30), pub.output() + rec.output()
        time.sleep(0.6)
        os.killpg(rec.proc.pid, signal.SIGTERM)
        assert rec.proc.wait(timeout=20) == 0, rec.output()
    by_rosbags, by_mcap_ros2, _ = sequences(bag_dir)
    n = []
    for kind in LOAD:
        topic = LOAD_TOPICS[kind][0]
        seqs = [seq_of(s.sec, s.nanosec, rate) for s in by_rosbags[topic]]
        assert seqs == list(range(len(seqs))), f"{topic}: a gap or reordering"
        assert len(by_mcap_ros2[topic]) == len(seqs)
        n.append(len(seqs))
    assert 200 < min(n) and max(n) < count, n       # interrupted while publishing
    assert max(n) - min(n) <= 50, n                   # the topics stop together (one poll, ~10 ms)
    assert Bag(bag_dir).complete


@pytest.mark.dds
@pytest.mark.timeout(60)
def test_recorder_refuses_bad_parameters_and_existing_bags_with_a_clear_error(tmp_path):
    with recorder(tmp_path / "a", tmp_path, "topics:=['/odom']") as rec:
        rec.proc.wait(timeout=30)
    assert rec.proc.returncode == 1
    assert "topics: entry '/odom' must be 'topic pkg/msg/Type" in rec.log_path.read_text()
    (tmp_path / "used").mkdir()
    (tmp_path / "used" / "metadata.yaml").write_text("x")
    with recorder(tmp_path / "used", tmp_path) as rec:
        rec.proc.wait(timeout=30)
    assert rec.proc.returncode == 1 and "already exists" in rec.log_path.read_text()
    assert (tmp_path / "used" / "metadata.yaml").read_text() == "x"
