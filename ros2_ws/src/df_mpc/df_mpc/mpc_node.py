"""mpc_node: the ROS wiring of CentroidalMpc.

Subscribes /robot_state (df_msgs/RobotState, published by df_driver once per MPC tick of
df_common.loop_timing: 125 Hz by default) and /plan. match_stamps (simulation): it solves from each
state against the plan stamped with the same time, waiting for that plan; without (real time,
hardware) from the newest state against the newest plan. /mpc/forces (df_msgs/MpcForces) is
stamped with the state's time. Missing, stale or unusable inputs: nothing is published, the reason
goes to the log once and to /diagnostics (when it changes and every diagnostics_period).
"""

from df_common import msg_conversions as conv
from df_common.loop_timing import LoopTiming, stamp_ns
from df_common.node_support import OK, WARN, DiagnosticsReporter, InputLoop, declare_dataclass_parameters, \
    log_parameters, run_node, set_realtime_priority
from df_msgs.msg import MpcForces, RobotState as RobotStateMsg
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
        self.mpc = CentroidalMpc(mpc_params, body_model_from_urdf(inertia=mpc_params.inertia_model))
        self.timing = LoopTiming(control_dt=self.config.control_dt, mpc_every=self.config.mpc_every)
        self.monitor = MpcMonitor()
        self.diagnostics = DiagnosticsReporter(self, "df_mpc: mpc_node")

        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self.pub_forces = self.create_publisher(MpcForces, "mpc/forces", reliable)
        # States and plans are taken by the node's own loop; the diagnostics timer and parameter
        # requests are served every 20 ms by an executor.
        self.loop = InputLoop(self)
        # Simulation: every state (each is an MPC tick). Real time: only the newest counts.
        newest = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)
        state_qos = reliable if self.config.match_stamps else newest
        self.loop.subscribe(RobotStateMsg, "robot_state", self._on_robot_state, state_qos)
        self.loop.subscribe(PlanMsg, "plan", self._on_plan, reliable)
        self.create_timer(self.config.diagnostics_period, self._publish_diagnostics,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))

        self._plan_msg = None
        self._plan = None                 # core Plan of _plan_msg, converted when first needed
        self._last_block = None           # MPC tick block last solved
        self._pending = None              # (block, t_ns, RobotState message) to solve
        self._last_solved_ns, self._last_forces_msg = None, None   # the state last solved, its forces
        self._sim_time = bool(self.get_parameter("use_sim_time").value)
        self.monitor.set_condition("waiting for /robot_state and /plan")
        if self.config.realtime_priority:
            refused = set_realtime_priority(self.config.realtime_priority)
            if refused:
                self.get_logger().warning(f"realtime_priority: {refused}")
        self.get_logger().info(
            f"MPC horizon {mpc_params.horizon} x {mpc_params.dt} s on each /robot_state (every "
            f"{self.config.mpc_every}th state tick, {self.config.rate_hz:g} Hz), body {self.mpc.body.mass:.3f} kg "
            "from the URDF")

    # --- inputs ---------------------------------------------------------------------------------

    def _on_robot_state(self, msg):
        t_ns = stamp_ns(msg.header.stamp)
        # Simulation: once per MPC tick block (a state sent again after a reset is solved once).
        # Real time: every new state (the driver sends one per MPC period of its clock).
        block = self.timing.tick_index(t_ns * 1e-9) // self.timing.mpc_every if self.config.match_stamps else t_ns
        if block != self._last_block:
            self._pending = (block, t_ns, msg)
        elif t_ns == self._last_solved_ns and self._last_forces_msg is not None:
            # the same state again (lockstep's start, until plan and forces reached the driver): its
            # forces again, for a subscriber that had not matched when they first went out
            self.pub_forces.publish(self._last_forces_msg)
        self._try_solve()

    def _on_plan(self, msg):
        self._plan_msg = msg
        self._plan = None
        if self.config.match_stamps:
            self._try_solve()

    # --- the MPC tick ---------------------------------------------------------------------------

    def _try_solve(self):
        if self._pending is None:
            return
        block, t_ns, state_msg = self._pending
        t = t_ns * 1e-9
        if self.config.match_stamps and self._plan_msg is not None:
            plan_ns = stamp_ns(self._plan_msg.header.stamp)
            if plan_ns != t_ns and t - plan_ns * 1e-9 <= self.config.max_plan_age:
                return                     # this tick's plan is still to come
        try:
            state = conv.robot_state_from_msg(state_msg)
            if self._plan is None and self._plan_msg is not None:
                self._plan = conv.plan_from_msg(self._plan_msg)
        except ValueError as e:
            self._report(f"inputs refused: {e}: no forces published")
            return
        # The state's age against the clock is measured in sim time only: on hardware the robot's
        # stamps and this machine's clock need not share a time base.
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
        self._last_solved_ns, self._last_forces_msg = t_ns, conv.mpc_solution_to_msg(sol)
        self.pub_forces.publish(self._last_forces_msg)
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
