"""Every df_msgs message published in one process arrives field for field in another, over DDS
on loopback, after publisher and subscriber have matched."""

import sys
import time
from pathlib import Path

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
pytest.importorskip("df_msgs.msg")

from df_common.process_testing import ManagedProcess, loopback_env  # noqa: E402

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE))
from msg_samples import message_fields, sample_messages  # noqa: E402


@pytest.mark.dds
@pytest.mark.timeout(60)
def test_every_df_msgs_message_arrives_field_for_field_in_another_process():
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    expected = sample_messages()
    received = {}
    rclpy.init()
    node = rclpy.create_node("df_msgs_sample_receiver")
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    subs = [node.create_subscription(type(m), topic, lambda msg, t=topic: received.setdefault(t, msg), qos)
            for topic, m in expected.items()]
    try:
        with ManagedProcess([sys.executable, HERE / "msg_publisher.py"], env=loopback_env()) as pub:
            deadline = time.monotonic() + 30
            while len(received) < len(expected) and time.monotonic() < deadline:
                rclpy.spin_once(node, timeout_sec=0.05)
                assert pub.alive(), pub.output()
            assert all(s.get_publisher_count() >= 1 for s in subs), "publisher never matched"
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    assert set(received) == set(expected), f"missing {set(expected) - set(received)}"
    for topic, msg in expected.items():
        want, got = message_fields(msg), message_fields(received[topic])
        assert want.keys() == got.keys()
        for field, value in want.items():
            if isinstance(value, list) and value and isinstance(value[0], float):
                np.testing.assert_array_equal(np.array(got[field]), np.array(value), err_msg=f"{topic} {field}")
            else:
                assert got[field] == value, f"{topic} {field}: {got[field]!r} != {value!r}"
