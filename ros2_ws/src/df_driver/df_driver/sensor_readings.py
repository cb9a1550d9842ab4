"""Motion capture (/mocap/odom, nav_msgs/Odometry) as the state source's MocapSample
(df_driver.state_source); the robot's own sensors come as a MeasuredState from each LowState
(df_driver.go2_bridge_core)."""

from df_common import msg_conversions as conv
from df_common.validation import all_finite

from df_driver.state_source import MocapSample


def mocap_from_odom(msg):
    """A MocapSample of an Odometry (twist in the base frame, REP-105), or None if not finite."""
    t, position, quaternion, v, w = conv.odom_in_world(msg)
    if not all_finite(t, position, quaternion, v, w):
        return None
    return MocapSample(t, position, quaternion, v, w)
