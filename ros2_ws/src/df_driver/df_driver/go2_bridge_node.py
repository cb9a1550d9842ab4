"""go2_bridge_node: the real Go2 (or df_sim with interface unitree_dds) in place of df_sim's ROS side.

ROS side:  /leg_command (df_msgs/LegCommand) in; /joint_states, /foot_contacts and (while it
           has subscribers) /imu/data out at up to state_rate_hz, one per LowState; /odom (motion
           capture, nav_msgs/Odometry) watched for freshness only, taken at each diagnostics report
           (the bridge does not publish /odom); /e_stop (std_msgs/Bool, true = stop) and
           /bridge/e_stop (std_srvs/Trigger): soft e-stop, latched until restart; /diagnostics.
Robot side: CycloneDDS 0.10 on the configured interface and domain, rt/lowcmd out at rate_hz,
           rt/lowstate in (raw samples through df_driver.unitree.codec).
All logic and safety rules are in df_driver.unitree.bridge_core; this node only wires it up.
"""

import threading
import time

from nav_msgs.msg import Odometry
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Bool
from std_srvs.srv import Trigger

import numpy as np

from df_common import msg_conversions as conv
from df_common.node_support import ERROR, OK, WARN, DiagnosticsReporter, InputLoop, PolledSubscription, \
    declare_dataclass_parameters, log_parameters, run_node
from df_common.rotations import quat_to_matrix
from df_common.types import RobotState
from df_driver.unitree.bridge_core import ACTIVE, DAMPING, E_STOP, WAITING_FOR_STATE, BridgeParameters, \
    Go2Bridge, JointLimits
from df_driver.unitree.dds import ChannelError, LowLevelChannel
from df_msgs.msg import FootContacts, LegCommand as LegCommandMsg

ODOM_STALE_S = 0.2
RCLError = _rclpy.RCLError
LEVELS = {ACTIVE: OK, WAITING_FOR_STATE: WARN, DAMPING: WARN, E_STOP: ERROR}


class Go2BridgeNode(Node):
    def __init__(self):
        super().__init__("go2_bridge_node")
        self.params = declare_dataclass_parameters(self, BridgeParameters())  # ValueError if malformed
        log_parameters(self)
        self.core = Go2Bridge(self.params, JointLimits.from_urdf())
        self._lock = threading.Lock()
        self._running = True
        self._last_odom = None
        self._report_lock = threading.Lock()
        try:
            self.channel = LowLevelChannel(self.params.dds, role="controller")
        except ChannelError as e:
            raise ValueError(f"cannot open the Go2 DDS channel: {e}") from e

        self.pub_joints = self.create_publisher(JointState, "/joint_states", 10)
        self.pub_imu = self.create_publisher(Imu, "/imu/data", 10)
        self.pub_contacts = self.create_publisher(FootContacts, "/foot_contacts", 10)
        fast = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
        # /leg_command (500 Hz) and /e_stop are taken by the node's own loop; the e-stop service and
        # the diagnostics timer are served every 20 ms by an executor.
        self.loop = InputLoop(self)
        self.loop.subscribe(LegCommandMsg, "/leg_command", self._on_leg_command, fast)
        self._odom = PolledSubscription(self, Odometry, "/odom", fast)   # its age only, read at each report
        self.loop.subscribe(Bool, "/e_stop", self._on_e_stop_topic, 10)
        self.create_service(Trigger, "/bridge/e_stop", self._on_e_stop_service)
        self.diagnostics = DiagnosticsReporter(self, "go2_bridge")
        self.create_timer(0.5, self._report)

        self._state_thread = threading.Thread(target=self._state_loop, name="go2_lowstate", daemon=True)
        self._command_thread = threading.Thread(target=self._command_loop, name="go2_lowcmd", daemon=True)
        self._state_thread.start()
        self._command_thread.start()
        d = self.params.dds
        self.get_logger().info(f"bridging rt/lowcmd, rt/lowstate on interface {d.interface}, domain {d.domain_id}, "
                               f"peers {list(d.peers)}, multicast {d.allow_multicast}; nothing is sent "
                               "before LowState arrives and a stand-up is requested")

    # --- robot side (threads) ---------------------------------------------------------------

    def _state_loop(self):
        # Every LowState is checked (the safety rules need each); the ROS side gets at most
        # state_rate_hz of them. 10 % slack: a LowState a little early still counts for its period.
        min_gap = 0.9 / self.params.state_rate_hz
        last_published = -float("inf")
        while self._running:
            if not self.channel.wait(0.1):
                continue
            measured = None
            with self._lock:
                for sample in self.channel.take():
                    measured = self.core.on_low_state(time.monotonic(), sample) or measured
            if measured is not None and measured.t - last_published < min_gap:
                continue
            if measured is not None and self._running:
                last_published = measured.t
                try:
                    self._publish_state(measured)
                except RCLError:
                    if self.context.ok():
                        raise
                    return                       # SIGINT shut the context down: the node is stopping

    def _command_loop(self):
        period = 1.0 / self.params.rate_hz
        next_t = time.monotonic()
        last_state = None
        while self._running:
            with self._lock:
                sample = self.core.step(time.monotonic())
                state = self.core.status.state
            if sample is not None:
                self.channel.write(sample)
            if state != last_state:              # report a change at once, not at the next 2 Hz tick
                last_state = state
                try:
                    self._report()
                except RCLError:
                    if self.context.ok():
                        raise                    # else SIGINT shut the context down: close() takes over
            next_t += period
            delay = next_t - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            else:
                next_t = time.monotonic()

    def _publish_state(self, m):
        stamp_t = conv.time_from_msg(self.get_clock().now().to_msg())
        R = quat_to_matrix(m.quaternion)
        forces = np.zeros((4, 3))
        forces[:, 2] = m.foot_force * self.params.foot_force_scale
        state = RobotState(t=stamp_t, position=np.zeros(3), quaternion=m.quaternion,
                           linear_velocity=np.zeros(3), angular_velocity=R @ m.gyroscope,
                           joint_positions=m.joint_positions, joint_velocities=m.joint_velocities,
                           foot_contact=m.foot_contact, foot_forces=forces)
        self.pub_joints.publish(conv.joint_state_msg(state, effort=m.joint_torques))
        if self.pub_imu.get_subscription_count():   # nothing in the stack reads it; a recorder may
            self.pub_imu.publish(conv.imu_msg(state, m.accelerometer))
        self.pub_contacts.publish(conv.foot_contacts_msg(state))

    # --- ROS side ---------------------------------------------------------------------------

    def _on_leg_command(self, msg):
        cmd = conv.leg_command_from_msg(msg)
        with self._lock:
            self.core.on_leg_command(time.monotonic(), cmd)

    def _on_e_stop_topic(self, msg):
        if msg.data:
            with self._lock:
                self.core.e_stop("e-stop on /e_stop")

    def _on_e_stop_service(self, _request, response):
        with self._lock:
            self.core.e_stop("e-stop by /bridge/e_stop")
        response.success = True
        response.message = "damping on all motors, latched until the bridge restarts"
        return response

    def _report(self):
        with self._report_lock:
            self._report_locked()

    def _report_locked(self):
        with self._lock:
            s = self.core.status
            state, message = s.state, s.message
            values = {k: v for k, v in s.__dict__.items() if k not in ("state", "message")}
        level = LEVELS.get(state, OK)
        if state == WAITING_FOR_STATE:
            d = self.params.dds
            message = (f"no LowState from the Go2 yet: check interface {d.interface}, domain {d.domain_id}, "
                       f"peers {list(d.peers)}, and that the robot is on")
        taken = self._odom.take_latest()
        if taken is not None:
            received_ns = taken[1] or time.time_ns()
            self._last_odom = time.monotonic() - max(0.0, (time.time_ns() - received_ns) * 1e-9)
        odom_age = None if self._last_odom is None else time.monotonic() - self._last_odom
        values["odom_age_s"] = "never" if odom_age is None else f"{odom_age:.3f}"
        if state == ACTIVE and (odom_age is None or odom_age > ODOM_STALE_S):
            level = max(level, WARN)
            message += f"; /odom (motion capture) is {'missing' if odom_age is None else f'{odom_age:.2f} s old'}"
        self.diagnostics.report(level, message, values)

    def close(self):
        """Stop the threads; if commands were being sent, end with 50 ms of damping."""
        self._running = False
        for th in (self._command_thread, self._state_thread):
            th.join(timeout=1.0)
        with self._lock:
            was_sending = self.core.status.low_cmds_sent > 0
            if was_sending:
                self.core.e_stop("bridge shutting down")
        if was_sending:
            period = 1.0 / self.params.rate_hz
            for _ in range(max(1, int(0.05 / period))):
                with self._lock:
                    sample = self.core.step(time.monotonic())
                if sample is not None:
                    self.channel.write(sample)
                time.sleep(period)
        self.channel.close()


def main(args=None):
    return run_node(Go2BridgeNode, args=args, run=lambda node: node.loop.spin())


if __name__ == "__main__":
    raise SystemExit(main())
