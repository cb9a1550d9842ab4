"""planner_node: /joint_states, /odom, /foot_contacts and /cmd_vel in; /plan out on every MPC tick
(df_common.loop_timing: the state ticks whose index is a multiple of mpc_every, 125 Hz of sim time
by default), stamped with the state's time. With match_stamps false (hardware, real time) it
plans at that rate of its clock from the newest state instead; the terrain it plans on latched (transient local) on
/terrain/map (std_msgs/String: the map YAML) and /terrain/traversability (nav_msgs/OccupancyGrid:
0 the foot fits, 100 not); /diagnostics on change and every diagnostics_period.

The computing is FootstepPlanner's (df_planner.planner); this node converts messages and reports.
A /cmd_vel older than cmd_vel_timeout (sim time) counts as a zero twist; a NaN or infinite one is
refused (zero twist until a valid one comes). gait, duty_factor and swing_time may be set at run
time: the change takes effect at the next gait cycle boundary; an invalid value is refused with
the reason.
"""

from pathlib import Path

from df_common import msg_conversions as conv
from df_common.loop_timing import LoopTiming, stamp_ns
from df_common.node_support import ERROR, OK, WARN, DiagnosticsReporter, InputLoop, declare_dataclass_parameters, \
    log_parameters, run_node, subscribe_robot_state
from df_common.terrain import load_map
from df_msgs.msg import Plan as PlanMsg
from geometry_msgs.msg import Twist
from nav_msgs.msg import OccupancyGrid
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from df_planner.body_reference import TwistError, validate_twist
from df_planner.parameters import RUNTIME_PARAMETERS, NodeParameters, PlannerParameters, parameter_defaults
from df_planner.planner import FootstepPlanner, PlanningError
from df_planner.terrain_msgs import map_text_msg, occupancy_grid_msg, twist_from_msg

ZERO_TWIST = (0.0, 0.0, 0.0)


class PlannerNode(Node):
    def __init__(self):
        super().__init__("planner_node")
        self.config = declare_dataclass_parameters(self, NodeParameters())
        planner_params = declare_dataclass_parameters(self, PlannerParameters())
        log_parameters(self)
        map_path = Path(self.config.map)
        terrain = load_map(map_path)          # MapError (a ValueError): run_node says why and exits 1
        self.planner = FootstepPlanner(terrain, planner_params)
        self.timing = LoopTiming(control_dt=self.config.control_dt, mpc_every=self.config.mpc_every)
        self._gait_values = {name: getattr(planner_params, name) for name in RUNTIME_PARAMETERS}

        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.pub_plan = self.create_publisher(PlanMsg, "/plan", reliable)
        self.pub_map = self.create_publisher(String, "/terrain/map", latched)
        self.pub_grid = self.create_publisher(OccupancyGrid, "/terrain/traversability", latched)
        self.diagnostics = DiagnosticsReporter(self, "df_planner: planner")
        # The 500 Hz states are taken by the node's own loop; parameter changes and the diagnostics
        # timer are served every 20 ms by an executor.
        self.loop = InputLoop(self)
        # Simulation: each MPC tick's own state. Real time (hardware): plan at plan_rate of the
        # node's clock from the newest state.
        subscribe_robot_state(self.loop, self.config.match_stamps,
                              (self._on_joint_state, self._on_odom, self._on_foot_contacts),
                              self.config.plan_rate, self._plan_newest, reliable)
        # /cmd_vel in the loop too: a twist takes effect at the next state it meets, not up to
        # 20 ms (several sim ticks) later
        self.loop.subscribe(Twist, "/cmd_vel", self._on_cmd_vel, reliable)

        stamp = self.get_clock().now().to_msg()
        self.pub_map.publish(map_text_msg(map_path.read_text()))
        self.pub_grid.publish(occupancy_grid_msg(self.planner.raster, stamp, self.config.frame_id))

        self._joint_state = None
        self._odom = None
        self._contacts = None
        self._twist = ZERO_TWIST
        self._twist_time = None          # state time at which the last valid /cmd_vel arrived
        self._twist_note = "no /cmd_vel yet: zero twist"
        self._latest_state_t = None
        self._last_block = None          # MPC tick block of the last plan
        self._level, self._message = OK, "waiting for /joint_states and /odom"
        self._plans = 0
        self._errors = 0
        self._last_plan = None
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.create_timer(self.config.diagnostics_period, self._publish_diagnostics,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        g = self.planner.requested_gait
        self.get_logger().info(
            f"planning on {terrain.name} ({map_path}, raster {self.planner.raster.shape[1]} x "
            f"{self.planner.raster.shape[0]} cells of {self.planner.raster.resolution * 100:g} cm) at "
            f"{self.config.plan_rate:g} Hz of sim time; gait {g.name} d={g.duty_factor:g}, starting in stand")
        if self.planner.map_notes:
            self.get_logger().warning(self.planner.map_notes)

    # ------------------------------------------------------------------ inputs
    def _on_joint_state(self, msg):
        self._joint_state = msg
        self._latest_state_t = stamp_ns(msg.header.stamp) * 1e-9
        self._try_plan()

    def _on_odom(self, msg):
        self._odom = msg
        self._try_plan()

    def _on_foot_contacts(self, msg):
        self._contacts = msg

    def _plan_newest(self, js, odom, contacts):
        if odom is not None:
            self._odom = odom
        if contacts is not None:
            self._contacts = contacts
        if js is not None:
            self._on_joint_state(js)

    def _on_cmd_vel(self, msg):
        # Its age is measured in the states' time base (sim time, or the robot's), from the newest
        # state seen when it arrived (or from the next one).
        try:
            self._twist = tuple(validate_twist(twist_from_msg(msg)).tolist())
            self._twist_time = self._latest_state_t
            self._twist_note = ""
        except TwistError as e:
            self._twist = ZERO_TWIST
            self._twist_time = None
            self._twist_note = f"/cmd_vel {e}; zero twist until a valid one arrives"

    def _on_set_parameters(self, params):
        changes = {p.name: p.value for p in params}
        mine = set(changes) & set(parameter_defaults())
        if not mine:
            return SetParametersResult(successful=True)
        static = sorted(mine - set(RUNTIME_PARAMETERS))
        if static:
            return SetParametersResult(successful=False, reason=(
                f"{', '.join(static)} {'is' if len(static) == 1 else 'are'} read at start-up: restart "
                f"planner_node to change {'it' if len(static) == 1 else 'them'} (only "
                f"{', '.join(RUNTIME_PARAMETERS)} change at run time)"))
        values = dict(self._gait_values)
        values.update({k: changes[k] for k in mine})
        try:
            self.planner.set_gait(values["gait"], values["duty_factor"], values["swing_time"])
        except (TypeError, ValueError) as e:
            self.get_logger().warning(f"gait change refused: {e}")
            return SetParametersResult(successful=False, reason=str(e))
        self._gait_values = values
        self.get_logger().info(f"gait {values['gait']} d={values['duty_factor']} swing {values['swing_time']} s "
                               "requested: takes effect at the next gait cycle boundary")
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------------ planning
    def _try_plan(self):
        js, odom = self._joint_state, self._odom
        if js is None or odom is None:
            return
        t_ns = stamp_ns(js.header.stamp)
        # Simulation: once per MPC tick block. Real time: each poll of the timer with a new state
        # (state stamps then fall anywhere, and a late poll must not lose a plan).
        block = self.timing.tick_index(t_ns * 1e-9) // self.timing.mpc_every if self.config.match_stamps else t_ns
        if block == self._last_block:
            return
        odom_ns = stamp_ns(odom.header.stamp)
        if self.config.match_stamps and odom_ns != t_ns:
            return                        # the other half of this tick has not arrived yet
        t = t_ns * 1e-9
        skew = abs(t - odom_ns * 1e-9)
        if skew > self.config.max_odom_skew:
            self._report(WARN, f"/odom is {skew:.3f} s apart from /joint_states (max "
                               f"{self.config.max_odom_skew:.3f}): not planning")
            return
        self._last_block = block
        twist, twist_note = self._twist, self._twist_note
        if self._twist_time is None and self._twist != ZERO_TWIST:
            self._twist_time = t
        elif self._twist_time is not None and t < self._twist_time:
            self._twist_time = t              # the state clock went back (a simulator reset)
        if self._twist_time is not None and t - self._twist_time > self.config.cmd_vel_timeout:
            twist = ZERO_TWIST
            twist_note = (f"/cmd_vel is {t - self._twist_time:.2f} s old (max {self.config.cmd_vel_timeout:.2f}): "
                          "zero twist")
        try:
            state = conv.robot_state_from_msgs(js, odom, self._contacts)
            plan = self.planner.plan(state, twist)
        except (PlanningError, ValueError) as e:
            self._errors += 1
            self._report(ERROR, f"no plan at t={t:.3f}: {e}")
            return
        self.pub_plan.publish(conv.plan_to_msg(plan))
        self._plans += 1
        self._last_plan = plan
        notes = [plan.status] + ([twist_note] if twist_note else [])
        level = WARN if twist_note.startswith("/cmd_vel") or not plan.foothold_valid.all() else OK
        self._report(level, "; ".join(notes))

    # ------------------------------------------------------------------ diagnostics
    def _report(self, level, message):
        self._level, self._message = level, message
        if self.diagnostics.is_news(level, message):
            self._publish_diagnostics()

    def _publish_diagnostics(self):
        values = {"plans": self._plans, "errors": self._errors,
                  "clipped_footholds": self.planner.clipped_footholds,
                  "requested_gait": f"{self.planner.requested_gait.name} d={self.planner.requested_gait.duty_factor:g}",
                  "twist": " ".join(f"{v:.3f}" for v in self._twist)}
        if self._last_plan is not None:
            values["plan_t0"] = f"{self._last_plan.t0:.3f}"
            values["gait_phase"] = f"{self._last_plan.gait_phase:.3f}"
        self.diagnostics.report(self._level, self._message, values)


def main(args=None):
    return run_node(PlannerNode, args=args, run=lambda node: node.loop.spin())


if __name__ == "__main__":
    raise SystemExit(main())
