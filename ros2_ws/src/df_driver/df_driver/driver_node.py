"""driver_node: the rclpy wiring of LegController and the owner of the robot link.

It computes the robot state with df_driver.state_source (parameter `state_source`: mocap,
estimator or fused; docs/driver.md "State sources") and publishes the state it used on /odom
(nav_msgs/Odometry, odom -> base, twist in the base frame: REP-105).

df_driver.robot_link runs the 2 ms loop in a thread of its own (rt/lowstate in, LegController,
rt/lowcmd out, no rclpy in between) behind the safety rules of df_driver.go2_bridge_core (go2.*
parameters), with the real Go2 and with df_sim as a Go2 (interface unitree_dds). This node's ROS
thread takes /plan, /mpc/forces, /mocap/odom (motion capture), /driver/mode, /e_stop and the
services /driver/set_mode (df_msgs/SetMode) and /driver/e_stop (std_srvs/Trigger), and publishes,
from the ticks the loop hands back: /robot_state (df_msgs/RobotState) once per MPC period for the
planner and the MPC, and for bags and viewers /odom, /joint_states, /foot_contacts, /leg_command
(and /imu/data while it has a subscriber) at go2.state_rate_hz.

synchronous (lockstep with df_sim's Go2, as every trial runs: robot_link.Lockstep): the loop runs
on the LowStates' own clock, sends /robot_state (and /odom) for each MPC tick's state before it
answers it, answers each state with the /plan and /mpc/forces the loop-timing rule names, waiting
for them, and hands every state to the bag topics.

It reports the effective mode and why on /diagnostics, once per change and every
diagnostics_period, the link's state ("df_driver: go2 link") and the state source's status
("df_driver: state source"). Parameters: DriverParameters, DriverNodeParameters,
StateSourceParameters and (go2.*) BridgeParameters, defaults in config/df_driver.yaml (key
driver_node).
"""

import sys
from collections import deque

import numpy as np
from df_msgs.msg import FootContacts, LegCommand as LegCommandMsg, MpcForces, Plan as PlanMsg
from df_msgs.msg import RobotState as RobotStateMsg
from df_msgs.srv import SetMode
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Bool, String
from std_srvs.srv import Trigger

from df_common import msg_conversions as conv
from df_common.go2_model import load_pinocchio_model
from df_common.loop_timing import LoopTiming, MpcTickGate
from df_common.node_support import ERROR, OK, WARN, DiagnosticsReporter, InputLoop, declare_dataclass_parameters, \
    log_at, log_parameters, run_node, set_realtime_priority
from df_common.types import MODE_NAMES

from df_driver.go2_bridge_core import ACTIVE, DAMPING, E_STOP, WAITING_FOR_STATE, BridgeParameters, Go2Bridge, \
    JointLimits
from df_driver.input_selection import InputSelector
from df_driver.leg_controller import LegController
from df_driver.parameters import DriverNodeParameters, DriverParameters
from df_driver.robot_link import Go2Link, Lockstep
from df_driver.sensor_readings import mocap_from_odom
from df_driver.state_source import StateSource, StateSourceParameters

LINK_LEVELS = {ACTIVE: OK, WAITING_FOR_STATE: WARN, DAMPING: WARN, E_STOP: ERROR}
# The link thread must get the interpreter within a fraction of its 2 ms period when a LowState
# wakes it; Python's default switch interval (5 ms) would let the ROS thread keep it longer.
LINK_SWITCH_INTERVAL_S = 0.0002
# FIFO levels the link thread stands above the rest of the driver process, when real time
LINK_PRIORITY_ABOVE_NODE = 5
# The ROS thread publishes the link's ticks for bags in batches this often: off the 2 ms path.
BAG_PUBLISH_PERIOD_S = 0.01
# History of the bag topics' publishers: a second of states at 500 Hz, so that a batch never
# overwrites a state a reliable reader (the recorder) has not yet acknowledged (lockstep: every
# state reaches the bag)
BAG_TOPIC_DEPTH = 500


class DriverNode(Node):
    def __init__(self):
        super().__init__("driver_node")
        core = declare_dataclass_parameters(self, DriverParameters())
        self.config = declare_dataclass_parameters(self, DriverNodeParameters())
        self.state_params = declare_dataclass_parameters(self, StateSourceParameters())
        self.go2_params = declare_dataclass_parameters(self, BridgeParameters(), prefix="go2.")
        log_parameters(self)
        cfg = self.config
        model = load_pinocchio_model()
        self.controller = LegController(core, model)
        self.state_source = StateSource(self.state_params, model, cfg.odom_max_age, self.go2_params.foot_force_scale,
                                        cfg.control_dt)
        self.timing = LoopTiming(control_dt=cfg.control_dt, mpc_every=cfg.mpc_every, latency_ticks=cfg.latency_ticks)
        self.inputs = InputSelector(self.timing, cfg.synchronous, cfg.sync_wait_timeout)
        # lockstep: exactly the MPC ticks; real time: one state per MPC period of the state clock
        self.state_gate = MpcTickGate(self.timing, exact=cfg.synchronous)
        self.diagnostics = DiagnosticsReporter(self, "df_driver: leg controller")   # logs once per change
        self.source_diagnostics = DiagnosticsReporter(self, "df_driver: state source")
        self._input_note = ""             # a plan/forces/state message that did not convert, a timeout
        self._tick_ms = deque(maxlen=1000)
        self._commands = 0
        self.link = None
        self.exit_code = 0

        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self.pub_robot_state = self.create_publisher(RobotStateMsg, "robot_state", reliable)
        self.pub_odom = self.create_publisher(Odometry, "odom", 10)
        # Plans, forces, mode requests and motion capture are taken by the node's own loop;
        # services, parameters and timers are served every 20 ms by an executor.
        self.loop = InputLoop(self)
        self.loop.subscribe(PlanMsg, "plan", self._on_plan, reliable)
        self.loop.subscribe(MpcForces, "mpc/forces", self._on_forces, reliable)
        self.loop.subscribe(String, "driver/mode", self._on_mode_topic, reliable)
        self.create_service(SetMode, "driver/set_mode", self._on_set_mode)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(cfg.diagnostics_period, self._report, clock=steady)
        self._start_go2_link(model, reliable)

    # === the robot link ===========================================================================

    def _start_go2_link(self, model, reliable):
        from df_go2.dds import ChannelError, LowLevelChannel

        p = self.go2_params
        best_effort = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
        bag = QoSProfile(depth=BAG_TOPIC_DEPTH, reliability=ReliabilityPolicy.RELIABLE)
        self.pub_command = self.create_publisher(LegCommandMsg, "leg_command", bag)
        self.pub_joints = self.create_publisher(JointState, "joint_states", bag)
        self.pub_contacts = self.create_publisher(FootContacts, "foot_contacts", bag)
        self.pub_imu = self.create_publisher(Imu, "imu/data", bag)
        lockstep = self.config.synchronous
        # lockstep: every motion-capture sample counts (each state waits for the one of its stamp)
        self.loop.subscribe(Odometry, "mocap/odom", self._on_mocap, reliable if lockstep else best_effort)
        self.loop.subscribe(Bool, "e_stop", self._on_e_stop_topic, 10)
        self.create_service(Trigger, "driver/e_stop", self._on_e_stop_service)
        self.link_diagnostics = DiagnosticsReporter(self, "df_driver: go2 link")
        self.loop.every(0.02, self._watch_link)
        # lockstep: every state reaches the bag (a trial is scored from them, as the fast path counts);
        # real time: go2.state_rate_hz, with 10 % slack (a state a little early counts for its period),
        # at most 1 s of them kept should the ROS thread stall
        self._bag_gap = 0.0 if lockstep else 0.9 / p.state_rate_hz
        self._last_bag_t = -float("inf")
        self._bag_ticks = deque() if lockstep else deque(maxlen=int(p.state_rate_hz))
        self.loop.every(BAG_PUBLISH_PERIOD_S, self._publish_bag_topics)
        self._last_link_state = None
        try:
            channel = LowLevelChannel(p.dds, role="controller")
        except ChannelError as e:
            raise ValueError(f"cannot open the Go2 DDS channel: {e}") from e
        bridge = Go2Bridge(p, JointLimits.from_urdf(model))
        clock = self.get_clock()
        step = None
        if lockstep:
            step = Lockstep(gate=self.state_gate, on_mpc_state=self._send_mpc_state, start_ready=self._bag_listening)
        self.link = Go2Link(channel, bridge, self.controller, self.inputs, self.state_source,
                            stamp=None if lockstep else (lambda: clock.now().nanoseconds * 1e-9),
                            on_tick=self._on_link_tick, lockstep=step)
        sys.setswitchinterval(LINK_SWITCH_INTERVAL_S)
        prio = self.config.realtime_priority
        if prio:
            # The link thread at realtime_priority, the rest of the process (this ROS thread, the DDS
            # receive threads) just below it: a LowState that wakes the link never waits for a core
            # that this node's own executor holds at the same FIFO priority (docs/driver.md).
            refused = set_realtime_priority(max(1, prio - LINK_PRIORITY_ABOVE_NODE))
            if refused:
                self.get_logger().warning(f"realtime_priority: {refused}")
        self.link.start(realtime_priority=prio)
        d = p.dds
        self.get_logger().info(
            f"Go2 link: rt/lowstate -> leg controller -> rt/lowcmd in thread go2_link, on interface {d.interface}, "
            f"domain {d.domain_id}, peers {list(d.peers)}, multicast {d.allow_multicast}; nothing is sent before "
            "LowState arrives and the controller stands up"
            + ("; lockstep: on the LowStates' clock, each state answered with the plan and forces the loop-timing "
               "rule names" if lockstep else ""))

    def _send_mpc_state(self, state):
        """Lockstep, in the link thread, before the state is answered: /robot_state for the planner
        and the MPC (they work while the sim steps), and /odom with it (the state the stack used, at
        their rate)."""
        self.pub_robot_state.publish(conv.robot_state_to_msg(state))
        self.pub_odom.publish(conv.odom_msg(state))

    def _bag_listening(self) -> bool:
        """Lockstep: the first state is answered once the bag topics have start_subscribers (the
        recorder): the trial is in the bag from its first tick."""
        n = self.config.start_subscribers
        return all(pub.get_subscription_count() >= n for pub in (self.pub_joints, self.pub_contacts, self.pub_command))

    def _on_link_tick(self, tick):
        """In the link thread, after the tick's LowCmd went out: /robot_state at once when due (the
        planner and the MPC wait for it; in lockstep it went out before the answer); the bag topics
        are left to the ROS thread."""
        state = tick.state
        if state is None:
            return
        if self.link.lockstep is None and self.state_gate.due(state.t):
            state.mpc_forces_applied = self.link.take_forces_applied()
            self.pub_robot_state.publish(conv.robot_state_to_msg(state))
        if state.t - self._last_bag_t >= self._bag_gap or state.t < self._last_bag_t:
            self._last_bag_t = state.t
            self._bag_ticks.append(tick)
        self._commands += 1
        self._tick_ms.append(0.0 if not self.link.tick_us else self.link.tick_us[-1] * 1e-3)

    def _publish_bag_topics(self):
        """In the ROS thread: the ticks the link handed over, as /joint_states, /foot_contacts,
        /leg_command and (while subscribed) /imu/data, each with the state's stamp."""
        imu = self.pub_imu.get_subscription_count() > 0
        odom = self.link.lockstep is None          # lockstep: /odom went out with /robot_state
        while self._bag_ticks:
            tick = self._bag_ticks.popleft()
            state, m = tick.state, tick.measured
            if odom:
                self.pub_odom.publish(conv.odom_msg(state))
            self.pub_joints.publish(conv.joint_state_msg(state, effort=m.joint_torques))
            self.pub_contacts.publish(conv.foot_contacts_msg(state))
            if tick.command is not None:
                self.pub_command.publish(conv.leg_command_to_msg(tick.command))
            if imu:
                self.pub_imu.publish(conv.imu_msg(state, m.accelerometer))

    def _on_mocap(self, msg):
        sample = mocap_from_odom(msg)
        if sample is None:
            self._note("/mocap/odom with a non-finite pose or twist: ignored")
            return
        self.link.set_mocap(sample)

    def _on_e_stop_topic(self, msg):
        if msg.data:
            self.link.e_stop("e-stop on /e_stop")
            self._report_link()

    def _on_e_stop_service(self, _request, response):
        self.link.e_stop("e-stop by /driver/e_stop")
        self._report_link()
        response.success = True
        response.message = "damping on all motors, latched until the driver restarts"
        return response

    def _watch_link(self):
        """Every 20 ms: a change of the link's state is reported at once; a link that failed stops the node."""
        if not self.link.alive and self.link.error:
            self._report_link()
            self.get_logger().error(f"{self.link.error}: the robot was sent damping; stopping")
            self.exit_code = 3
            self.loop.stop()
            return
        state = self.link.bridge.status.state
        if state != self._last_link_state:
            self._last_link_state = state
            self._report_link()
        if self.diagnostics.is_news(*self._headline()):
            self._report()
        self._report_state_source_if_news()

    def _report_link(self):
        bridge, _, stats = self.link.snapshot()
        state, message = bridge.pop("state"), bridge.pop("message")
        level = LINK_LEVELS.get(state, OK)
        if self.link.error:
            level, message = ERROR, self.link.error
        elif state == WAITING_FOR_STATE:
            d = self.go2_params.dds
            message = (f"no LowState from the Go2 yet: check interface {d.interface}, domain {d.domain_id}, "
                       f"peers {list(d.peers)}, and that the robot is on")
        mocap = self.state_source.mocap
        odom_age = None if mocap is None else self.get_clock().now().nanoseconds * 1e-9 - mocap.t
        if state == ACTIVE and self.state_source.source != "estimator" and \
                (odom_age is None or odom_age > self.config.odom_max_age):
            level = max(level, WARN)
            message += f"; /mocap/odom (motion capture) is {'missing' if odom_age is None else f'{odom_age:.2f} s old'}"
        answer = np.array(self.link.answer_ms) if self.link.answer_ms else np.full(1, np.nan)
        ticks = np.array(self.link.tick_us) if self.link.tick_us else np.full(1, np.nan)
        values = dict(bridge, state=state, odom_age_s="never" if odom_age is None else f"{odom_age:.3f}",
                      link_alive=self.link.alive, link_priority_refused=self.link.priority_refused,
                      low_states_taken=stats.low_states,
                      answered_within_2ms=stats.answered, answered_share=f"{stats.answered_share:.4f}",
                      superseded=stats.superseded, resent=stats.resent, state_problems=stats.state_problems,
                      lockstep_long_waits=stats.long_waits, lockstep_waiting_for=stats.waiting_for,
                      last_state_problem=stats.last_state_problem,
                      answer_ms_p50=f"{np.percentile(answer, 50):.3f}",
                      answer_ms_p99=f"{np.percentile(answer, 99):.3f}",
                      tick_us_p50=f"{np.percentile(ticks, 50):.0f}", tick_us_p99=f"{np.percentile(ticks, 99):.0f}")
        self.link_diagnostics.report(level, message, values)

    # === inputs, modes, diagnostics ===============================================================

    def _on_plan(self, msg):
        self._take_input(msg, conv.plan_from_msg, "/plan", "add_plan")

    def _on_forces(self, msg):
        self._take_input(msg, conv.mpc_solution_from_msg, "/mpc/forces", "add_forces")

    def _take_input(self, msg, from_msg, topic, add):
        """A /plan or /mpc/forces message, converted by from_msg, to the `add` method of the Go2
        link; a malformed one is noted and ignored."""
        try:
            value = from_msg(msg)
        except (ValueError, TypeError) as e:
            self._note(f"{topic} message malformed ({e}): ignored")
            return
        getattr(self.link, add)(value)

    def _note(self, text):
        if text != self._input_note:
            log_at(self, WARN, text)
        self._input_note = text

    def _request(self, mode):
        ok, message = self.link.request_mode(mode)
        if ok and mode == "stand_up" and self.state_source.fault:
            # a new stand-up after a state-source fault starts the estimator again (robot still, on its feet)
            self.state_source.reset()
        log_at(self, OK if ok else WARN, f"mode request {mode!r}: {message}")
        return ok, message

    def _on_mode_topic(self, msg):
        self._request(msg.data)

    def _on_set_mode(self, request, response):
        response.success, response.message = self._request(request.mode)
        return response

    def _headline(self):
        """(level, message) of the current status."""
        st = self.controller.status
        level = st.level
        if self._commands == 0:
            message = f"waiting for {self.link.stats.waiting_for or 'the first LowState'}"
        else:
            message = f"{st.mode_name}: {st.reason}" if st.reason else st.mode_name
            if st.requested != st.mode and not st.reason:
                message += f" (requested {MODE_NAMES.get(st.requested, str(st.requested))})"
        if self._input_note:
            level = max(level, WARN)
            message += f"; {self._input_note}"
        return level, message

    def _report(self):
        st = self.controller.status
        requested = MODE_NAMES.get(st.requested, str(st.requested))
        level, message = self._headline()
        self._input_note = ""             # reported once; set again if it recurs
        ticks = np.array(self._tick_ms) if self._tick_ms else np.zeros(1)
        self.diagnostics.report(level, message, {
            "mode": st.mode_name,
            "requested_mode": requested,
            "plan_age_s": f"{st.plan_age:.3f}",
            "forces_age_s": f"{st.forces_age:.3f}",
            "swing_legs": " ".join(str(leg) for leg in st.swing_legs),
            "commands": self._commands,
            "long_waits": self.inputs.timeouts,
            "tick_ms_p50": f"{np.percentile(ticks, 50):.3f}",
            "tick_ms_p99": f"{np.percentile(ticks, 99):.3f}",
        })
        self._report_link()
        self._report_state_source()

    def _report_state_source_if_news(self):
        if self.source_diagnostics.is_news(*self.state_source.status):
            self._report_state_source()

    def _report_state_source(self):
        level, message = self.state_source.status
        values = {"state_source": self.state_source.source}
        est = self.state_source.estimator
        if est is not None:
            values.update(position_std_m=" ".join(f"{x:.4f}" for x in est.position_std),
                          velocity_std_mps=" ".join(f"{x:.4f}" for x in est.velocity_std),
                          contact_trust=" ".join(f"{x:.2f}" for x in est.contact_trust),
                          gyro_bias=" ".join(f"{x:.5f}" for x in est.gyro_bias),
                          faults="; ".join(est.status.faults))
        self.source_diagnostics.report(level, message or self.state_source.source, values)

    def run(self):
        self.loop.spin()
        return self.exit_code

    def close(self):
        """End the loop; if commands were being sent, end with 50 ms of damping."""
        if self.link is not None:
            self.link.stop()
            self.link.channel.close()


def main(args=None):
    raise SystemExit(run_node(DriverNode, args, run=lambda node: node.run()))


if __name__ == "__main__":
    main()
