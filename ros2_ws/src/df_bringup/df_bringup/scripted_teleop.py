"""A scripted teleop: publishes a constant geometry_msgs/Twist on /cmd_vel from a start time (sim
time) on, ramped over a configurable time, as trials need. Any teleop can replace it."""

import math

from geometry_msgs.msg import Twist
from rclpy.node import Node

from df_common.node_support import InputLoop, log_parameters, run_node


class TwistSchedule:
    """Twist at time t: zero before `start`, ramped linearly to the target over `ramp` seconds."""

    def __init__(self, vx: float, vy: float = 0.0, wz: float = 0.0, start: float = 0.0, ramp: float = 0.5):
        for name, v in (("vx", vx), ("vy", vy), ("wz", wz), ("start", start), ("ramp", ramp)):
            if not math.isfinite(v):
                raise ValueError(f"scripted teleop: {name} must be finite, got {v}")
        if ramp < 0:
            raise ValueError(f"scripted teleop: ramp must be >= 0 s, got {ramp}")
        self.target = (vx, vy, wz)
        self.start, self.ramp = start, ramp

    def at(self, t: float):
        if t < self.start:
            return (0.0, 0.0, 0.0)
        s = 1.0 if self.ramp == 0 else min(1.0, (t - self.start) / self.ramp)
        return tuple(s * v for v in self.target)


class ScriptedTeleop(Node):
    def __init__(self):
        super().__init__("scripted_teleop")
        p = {n: self.declare_parameter(n, d).value for n, d in
             (("linear_x", 0.4), ("linear_y", 0.0), ("angular_z", 0.0), ("start_time", 1.0),
              ("ramp_time", 0.5), ("rate_hz", 20.0))}
        log_parameters(self)
        self.schedule = TwistSchedule(p["linear_x"], p["linear_y"], p["angular_z"], p["start_time"], p["ramp_time"])
        self.pub = self.create_publisher(Twist, "/cmd_vel", 10)
        # On sim time an executor would take each 500 Hz /clock message with a callback of its own;
        # the input loop takes them itself and ticks at rate_hz of that clock.
        self.loop = InputLoop(self)
        self.loop.every(1.0 / p["rate_hz"], self._tick)

    def _tick(self):
        t = self.get_clock().now().nanoseconds * 1e-9
        vx, vy, wz = self.schedule.at(t)
        msg = Twist()
        msg.linear.x, msg.linear.y, msg.angular.z = vx, vy, wz
        self.pub.publish(msg)


def main(args=None):
    raise SystemExit(run_node(ScriptedTeleop, args, run=lambda node: node.loop.spin()))
