"""Publishes every sample df_msgs message until killed (a separate process for the DDS test)."""

import sys
from pathlib import Path

import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy

sys.path.insert(0, str(Path(__file__).parent))
from msg_samples import sample_messages  # noqa: E402


def main():
    rclpy.init()
    node = rclpy.create_node("df_msgs_sample_publisher")
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    msgs = sample_messages()
    pubs = {topic: node.create_publisher(type(m), topic, qos) for topic, m in msgs.items()}
    print("publishing", flush=True)
    try:
        while rclpy.ok():
            for topic, m in msgs.items():
                pubs[topic].publish(m)
            rclpy.spin_once(node, timeout_sec=0.05)
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
