"""mpc_node: the ROS wiring of CentroidalMpc.

Subscribes /joint_states, /odom, /foot_contacts (the robot state) and /plan. On every MPC tick of
df_common.loop_timing (every mpc_every-th state tick: 125 Hz of sim time by default) it solves
from that tick's state against the plan stamped with the same time (match_stamps, simulation: it
waits for that plan) or the newest plan (hardware), and publishes /mpc/forces (df_msgs/MpcForces)
stamped with the state's time. In real time (match_stamps false) it solves at that rate of its
clock from the newest state (taken when solving) against the newest plan. Missing, stale or
unusable inputs: nothing is published, the reason goes to the log once and to /diagnostics (when
it changes and every diagnostics_period).
"""

from df_common import msg_conversions as conv
from df_common.loop_timing import LoopTiming, stamp_ns
from df_common.node_support import OK, WARN, DiagnosticsReporter, InputLoop, declare_dataclass_parameters, \
    log_parameters, run_node, subscribe_robot_state
from df_msgs.msg import MpcForces
from df_msgs.msg import Plan as PlanMsg
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from df_mpc.centroidal_model import body_model_from_urdf
from df_mpc.monitor import MpcMonitor, input_problem
from df_mpc.mpc import CentroidalMpc, MpcInputError, MpcSolveError
from df_mpc.parameters import MpcNodeParameters, MpcParameters, check_node_and_mpc


class MpcNode(Node):
    def __init__(self):
        super().__init__("mpc_node")
        self.config = declare_dataclass_parameters(self, MpcNodeParameters())
        mpc_params = declare_dataclass_parameters(self, MpcParameters())
        check_node_and_mpc(self.config, mpc_params)
        log_parameters(self)
        self.mpc = CentroidalMpc(mpc_params, body_model_from_urdf())
        self.timing = LoopTiming(control_dt=self.config.control_dt, mpc_every=self.config.mpc_every)
        self.monitor = MpcMonitor()
        self.diagnostics = DiagnosticsReporter(self, "df_mpc: mpc_node")

        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self.pub_forces = self.create_publisher(MpcForces, "/mpc/forces", reliable)
        # States and plans are taken by the node's own loop; the diagnostics timer and parameter
        # requests are served every 20 ms by an executor.
        self.loop = InputLoop(self)
        # Simulation: each MPC tick's own state. Real time (hardware): solve at rate_hz of the
        # node's clock from the newest state.
        subscribe_robot_state(self.loop, self.config.match_stamps,
                              (self._on_joint_state, self._on_odom, self._on_foot_contacts),
                              self.config.rate_hz, self._solve_newest, reliable)
        self.loop.subscribe(PlanMsg, "/plan", self._on_plan, reliable)
        self.create_timer(self.config.diagnostics_period, self._publish_diagnostics,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))

        self._joint_state = self._odom = self._contacts = None
        self._plan_msg = None
        self._plan = None                 # core Plan of _plan_msg, converted when first needed
        self._last_block = None           # MPC tick block last solved
        self._pending = None              # (block, t_ns, joint_state, odom, contacts) to solve
        self._sim_time = bool(self.get_parameter("use_sim_time").value)
        self.monitor.set_condition("waiting for /joint_states, /odom and /plan")
        self.get_logger().info(
            f"MPC horizon {mpc_params.horizon} x {mpc_params.dt} s on every {self.config.mpc_every}th state "
            f"tick ({self.config.rate_hz:g} Hz of sim time), body {self.mpc.body.mass:.3f} kg from the URDF")

    # --- inputs ---------------------------------------------------------------------------------

    def _on_joint_state(self, msg):
        self._joint_state = msg
        self._capture_tick()
        self._try_solve()

    def _on_odom(self, msg):
        self._odom = msg
        self._capture_tick()
        self._try_solve()

    def _on_foot_contacts(self, msg):
        self._contacts = msg

    def _on_plan(self, msg):
        self._plan_msg = msg
        self._plan = None
        if self.config.match_stamps:
            self._try_solve()

    def _solve_newest(self, js, odom, contacts):
        """Real time: solve from the newest state against the newest plan."""
        if contacts is not None:
            self._contacts = contacts
        if odom is not None:
            self._odom = odom
        if js is not None:
            self._joint_state = js
        self._capture_tick()
        self._try_solve()

    # --- the MPC tick ---------------------------------------------------------------------------

    def _capture_tick(self):
        """Keep the state of the newest MPC tick until it is solved: its plan may arrive after the
        next state ticks (the driver applies forces a tick later, so the sim runs ahead by one)."""
        js, odom = self._joint_state, self._odom
        if js is None or odom is None:
            return
        t_ns = stamp_ns(js.header.stamp)
        # Simulation: the MPC tick's own state. Without match_stamps (hardware) state stamps fall
        # anywhere in a tick: each new state taken at a solve is solved from.
        if self.config.match_stamps and not self.timing.is_mpc_tick(t_ns * 1e-9):
            return
        block = self.timing.tick_index(t_ns * 1e-9) // self.timing.mpc_every if self.config.match_stamps else t_ns
        if block == self._last_block or (self._pending is not None and self._pending[0] == block):
            return
        odom_ns = stamp_ns(odom.header.stamp)
        if self.config.match_stamps and odom_ns != t_ns:
            return                         # the other half of this tick has not arrived yet
        skew = abs(t_ns - odom_ns) * 1e-9
        if skew > self.config.max_odom_skew:
            self._report(f"/odom is {skew:.3f} s apart from /joint_states (max {self.config.max_odom_skew:.3f}): "
                         "no forces published")
            return
        self._pending = (block, t_ns, js, odom, self._contacts)

    def _try_solve(self):
        if self._pending is None:
            return
        block, t_ns, js, odom, contacts = self._pending
        t = t_ns * 1e-9
        if self.config.match_stamps and self._plan_msg is not None:
            plan_ns = stamp_ns(self._plan_msg.header.stamp)
            if plan_ns != t_ns and t - plan_ns * 1e-9 <= self.config.max_plan_age:
                return                     # this tick's plan is still to come
        try:
            state = conv.robot_state_from_msgs(js, odom, contacts)
            if self._plan is None and self._plan_msg is not None:
                self._plan = conv.plan_from_msg(self._plan_msg)
        except ValueError as e:
            self._report(f"inputs refused: {e}: no forces published")
            return
        # The state's age against the clock is measured in sim time only: on hardware the robot's
        # stamps and this machine's clock need not share a time base (the odom skew still applies).
        now = self.get_clock().now().nanoseconds * 1e-9 if self._sim_time else t
        problem = input_problem(max(now, t), state, self._plan, self.config)
        if problem is not None:
            self._report(problem)
            return
        try:
            sol = self.mpc.solve(state, self._plan)
        except (MpcInputError, MpcSolveError) as e:
            self._report(str(e))
            return
        self._last_block = block
        self._pending = None
        self.pub_forces.publish(conv.mpc_solution_to_msg(sol))
        self.monitor.record(sol)
        self._report(None)

    # --- reporting ------------------------------------------------------------------------------

    def _report(self, condition):
        self.monitor.set_condition(condition)
        level, message = self.monitor.headline()
        if self.diagnostics.is_news(level, message):
            self._publish_diagnostics()

    def _publish_diagnostics(self):
        level, message, values = self.monitor.summary()
        self.diagnostics.report(level if level in (OK, WARN) else WARN, message, values)


def main(args=None):
    return run_node(MpcNode, args=args, run=lambda node: node.loop.spin())


if __name__ == "__main__":
    raise SystemExit(main())
