"""The node's module imports and declares every parameter of the dataclasses (needs rclpy and the
built df_msgs; skipped where they are not on the path)."""

import dataclasses

import pytest

pytest.importorskip("rclpy")
pytest.importorskip("df_msgs.msg")


def test_node_declares_every_parameter_with_the_dataclass_default():
    import rclpy

    from df_mpc.mpc_node import MpcNode
    from df_mpc.parameters import MpcNodeParameters, MpcParameters

    rclpy.init()
    try:
        node = MpcNode()
        names = [f.name for f in dataclasses.fields(MpcParameters)] + \
            [f.name for f in dataclasses.fields(MpcNodeParameters) if f.name != "mpc"]
        for name in names:
            assert node.has_parameter(name), name
        assert node.params == MpcNodeParameters()
        node.destroy_node()
    finally:
        rclpy.try_shutdown()
