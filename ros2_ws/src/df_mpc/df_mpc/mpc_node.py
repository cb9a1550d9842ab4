"""mpc_node: the ROS wiring of CentroidalMpc.

Subscribes /joint_states, /odom, /foot_contacts (robot state) and /plan; every 1 / rate_hz of the
node's clock (sim time in simulation: use_sim_time) it solves from the newest state and plan and
publishes /mpc/forces (df_msgs/MpcForces). Missing, stale or unusable inputs: nothing is
published and the reason is logged once and put on /diagnostics (1 Hz)."""

import dataclasses

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from df_msgs.msg import FootContacts, MpcForces
from df_msgs.msg import Plan as PlanMsg
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from df_common.msg_conversions import mpc_solution_to_msg, plan_from_msg, robot_state_from_msgs
from df_mpc.centroidal_model import body_model_from_urdf
from df_mpc.monitor import MpcMonitor, input_problem
from df_mpc.mpc import CentroidalMpc, MpcInputError, MpcSolveError
from df_mpc.parameters import MpcNodeParameters, MpcParameters

LEVELS = {0: DiagnosticStatus.OK, 1: DiagnosticStatus.WARN, 2: DiagnosticStatus.ERROR}


def _ros_value(value):
    return list(value) if isinstance(value, tuple) else value


class MpcNode(Node):
    def __init__(self):
        super().__init__("mpc_node")
        self.params = self._declare_parameters()
        self.mpc = CentroidalMpc(self.params.mpc, body_model_from_urdf())
        self.monitor = MpcMonitor()
        self._joint_state = self._odom = self._contacts = None
        self._plan_msg = None
        self._plan = None
        self._last_state_t = None

        sensor_qos = QoSProfile(depth=5, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.BEST_EFFORT)
        self.create_subscription(JointState, "/joint_states", self._on_joint_state, sensor_qos)
        self.create_subscription(Odometry, "/odom", self._on_odom, sensor_qos)
        self.create_subscription(FootContacts, "/foot_contacts", self._on_contacts, sensor_qos)
        self.create_subscription(PlanMsg, "/plan", self._on_plan, sensor_qos)
        self.forces_pub = self.create_publisher(MpcForces, "/mpc/forces", 10)
        self.diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.create_timer(1.0 / self.params.rate_hz, self._tick)
        self.create_timer(1.0, self._publish_diagnostics)
        self.get_logger().info(
            f"MPC horizon {self.params.mpc.horizon} x {self.params.mpc.dt} s at {self.params.rate_hz} Hz, "
            f"mass {self.mpc.body.mass:.3f} kg")

    def _declare_parameters(self) -> MpcNodeParameters:
        values = {}
        node_fields = [f for f in dataclasses.fields(MpcNodeParameters) if f.name != "mpc"]
        for f in node_fields + list(dataclasses.fields(MpcParameters)):
            default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
            values[f.name] = self.declare_parameter(f.name, _ros_value(default)).value
        mpc_names = {f.name for f in dataclasses.fields(MpcParameters)}
        mpc_values = {k: (tuple(v) if k == "state_weights" else v) for k, v in values.items() if k in mpc_names}
        try:
            return MpcNodeParameters(**{f.name: values[f.name] for f in node_fields}, mpc=MpcParameters(**mpc_values))
        except ValueError as e:
            self.get_logger().fatal(f"invalid parameter: {e}")
            raise

    # --- inputs ---------------------------------------------------------------------------------

    def _on_joint_state(self, msg):
        self._joint_state = msg

    def _on_odom(self, msg):
        self._odom = msg

    def _on_contacts(self, msg):
        self._contacts = msg

    def _on_plan(self, msg):
        self._plan_msg = msg
        self._plan = None            # converted on first use

    def _report(self, condition):
        text = self.monitor.set_condition(condition)
        if text is not None:
            (self.get_logger().warn if condition else self.get_logger().info)(text)

    # --- the control step -----------------------------------------------------------------------

    def _tick(self):
        now = self.get_clock().now().nanoseconds * 1e-9
        state = None
        if self._joint_state is not None and self._odom is not None:
            try:
                state = robot_state_from_msgs(self._joint_state, self._odom, self._contacts)
            except ValueError as e:
                self._report(f"robot state refused: {e}: no forces published")
                return
        if self._plan is None and self._plan_msg is not None:
            try:
                self._plan = plan_from_msg(self._plan_msg)
            except ValueError as e:
                self._report(f"plan refused: {e}: no forces published")
                return
        problem = input_problem(now, state, self._plan, self.params)
        if problem is not None:
            self._report(problem)
            return
        if state.t == self._last_state_t:
            return                    # nothing new since the last solve
        try:
            sol = self.mpc.solve(state, self._plan)
        except (MpcInputError, MpcSolveError) as e:
            self._report(f"{e}")
            return
        self._last_state_t = state.t
        self._report(None)
        self.forces_pub.publish(mpc_solution_to_msg(sol))
        self.monitor.record(sol)

    def _publish_diagnostics(self):
        level, message, values = self.monitor.summary()
        status = DiagnosticStatus(level=LEVELS[level], name="df_mpc: mpc_node", message=message,
                                  hardware_id="go2",
                                  values=[KeyValue(key=k, value=v) for k, v in values.items()])
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.get_clock().now().to_msg()
        self.diag_pub.publish(array)


def main(args=None):
    rclpy.init(args=args)
    node = None
    try:
        node = MpcNode()
        rclpy.spin(node)
    except KeyboardInterrupt:
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
