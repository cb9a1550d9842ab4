"""driver_node: the rclpy wiring of LegController. It answers every robot state (/joint_states +
/odom + /foot_contacts of one stamp) with one /leg_command stamped with that state's time, using
the /plan and /mpc/forces the loop-timing rule names (synchronous) or the newest (real time); takes
mode requests on /driver/mode (std_msgs/String) and /driver/set_mode (df_msgs/srv/SetMode); reports
the effective mode and why on /diagnostics, once per change and every diagnostics_period.

Parameters: the fields of DriverParameters and DriverNodeParameters (config/df_driver.yaml, key
driver_node). Run with use_sim_time:=true in simulation; the controller itself only uses the
stamps of the messages.
"""

import time
from collections import deque

import numpy as np
from df_msgs.msg import FootContacts, LegCommand as LegCommandMsg, MpcForces, Plan as PlanMsg
from df_msgs.srv import SetMode
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from df_common import msg_conversions as conv
from df_common.go2_model import load_pinocchio_model
from df_common.loop_timing import LoopTiming
from df_common.node_support import DiagnosticsReporter, InputLoop, PolledSubscription, \
    declare_dataclass_parameters, log_at, log_parameters, run_node
from df_common.types import MODE_NAMES

from df_driver.input_selection import InputSelector
from df_driver.leg_controller import LEVEL_OK, LEVEL_WARN, LegController
from df_driver.parameters import DriverNodeParameters, DriverParameters
from df_driver.state_sync import StateSync


class DriverNode(Node):
    def __init__(self):
        super().__init__("driver_node")
        core = declare_dataclass_parameters(self, DriverParameters())
        self.config = declare_dataclass_parameters(self, DriverNodeParameters())
        log_parameters(self)
        cfg = self.config
        self.controller = LegController(core, load_pinocchio_model())
        self.sync = StateSync(cfg.match_stamps, cfg.contacts_timeout, cfg.odom_max_age)
        timing = LoopTiming(control_dt=cfg.control_dt, mpc_every=cfg.mpc_every, latency_ticks=cfg.latency_ticks)
        self.inputs = InputSelector(timing, cfg.synchronous, cfg.sync_wait_timeout)
        self.diagnostics = DiagnosticsReporter(self, "df_driver: leg controller")   # logs once per change
        self._pending = None              # (StateMessages, RobotState or None, wall time it came)
        self._input_note = ""             # a plan/forces/state message that did not convert, a timeout
        self._tick_ms = deque(maxlen=1000)
        self._commands = 0

        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        # Without match_stamps (real time, hardware) only the newest state counts: a driver that falls
        # behind skips to it instead of working through a queue of old states.
        state_qos = reliable if cfg.match_stamps else QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)
        self.pub_command = self.create_publisher(LegCommandMsg, "/leg_command", reliable)
        # States, plans, forces and mode requests are taken by the node's own loop; the service,
        # parameters and the timers are served every 20 ms by an executor.
        self.loop = InputLoop(self)
        self.loop.subscribe(JointState, "/joint_states", self._on_joint_states, state_qos)
        if cfg.match_stamps:
            self._polled = ()
            self.loop.subscribe(Odometry, "/odom", self._on_odom, state_qos)
            self.loop.subscribe(FootContacts, "/foot_contacts", self._on_foot_contacts, state_qos)
        else:
            # Each joint state is a state with the newest odometry and contacts: those are taken when
            # it comes rather than each costing a callback of their own.
            self._polled = ((PolledSubscription(self, Odometry, "/odom", state_qos), self.sync.add_odom),
                            (PolledSubscription(self, FootContacts, "/foot_contacts", state_qos),
                             self.sync.add_foot_contacts))
        self.loop.subscribe(PlanMsg, "/plan", self._on_plan, reliable)
        self.loop.subscribe(MpcForces, "/mpc/forces", self._on_forces, reliable)
        self.loop.subscribe(String, "/driver/mode", self._on_mode_topic, reliable)
        self.create_service(SetMode, "/driver/set_mode", self._on_set_mode)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(cfg.diagnostics_period, self._report, clock=steady)
        if cfg.synchronous:
            self.create_timer(min(0.02, cfg.sync_wait_timeout / 4), self._try_answer, clock=steady)

    # --- inputs ----------------------------------------------------------------------------------
    def _on_joint_states(self, msg):
        for polled, add in self._polled:
            taken = polled.take_latest()
            if taken is not None:
                add(conv.time_from_msg(taken[0].header.stamp), taken[0])
        self._state(self.sync.add_joint_state(conv.time_from_msg(msg.header.stamp), msg))

    def _on_odom(self, msg):
        self._state(self.sync.add_odom(conv.time_from_msg(msg.header.stamp), msg))

    def _on_foot_contacts(self, msg):
        self._state(self.sync.add_foot_contacts(conv.time_from_msg(msg.header.stamp), msg))

    def _on_plan(self, msg):
        try:
            self.inputs.add_plan(conv.plan_from_msg(msg))
        except (ValueError, TypeError) as e:
            self._note(f"/plan message malformed ({e}): ignored")
        self._try_answer()

    def _on_forces(self, msg):
        try:
            self.inputs.add_forces(conv.mpc_solution_from_msg(msg))
        except (ValueError, TypeError) as e:
            self._note(f"/mpc/forces message malformed ({e}): ignored")
        self._try_answer()

    def _note(self, text):
        if text != self._input_note:
            log_at(self, LEVEL_WARN, text)
        self._input_note = text

    # --- the tick --------------------------------------------------------------------------------
    def _state(self, messages):
        if messages is None:
            return
        try:
            state = conv.robot_state_from_msgs(messages.joint_state, messages.odom, messages.foot_contacts)
        except (ValueError, TypeError, IndexError) as e:
            self._note(f"robot state messages malformed ({e}): damping")
            state = None                  # the controller answers a missing state with damping
        self._pending = (messages, state, time.monotonic())
        self._try_answer()

    def _try_answer(self):
        if self._pending is None:
            return
        messages, state, since = self._pending
        ready, plan, forces, note = self.inputs.select(messages.stamp, time.monotonic() - since)
        if not ready:
            return
        self._pending = None
        if note:
            self._note(note)
        t0 = time.perf_counter()
        cmd = self.controller.step(state, plan, forces)
        self._tick_ms.append((time.perf_counter() - t0) * 1e3)
        cmd.t = messages.stamp            # the command answers exactly this state's stamp
        self.pub_command.publish(conv.leg_command_to_msg(cmd))
        self._commands += 1
        if self.diagnostics.is_news(*self._headline()):
            self._report()

    # --- modes -----------------------------------------------------------------------------------
    def _request(self, mode):
        ok, message = self.controller.request_mode(mode)
        log_at(self, LEVEL_OK if ok else LEVEL_WARN, f"mode request {mode!r}: {message}")
        return ok, message

    def _on_mode_topic(self, msg):
        self._request(msg.data)

    def _on_set_mode(self, request, response):
        response.success, response.message = self._request(request.mode)
        return response

    # --- diagnostics -----------------------------------------------------------------------------
    def _headline(self):
        """(level, message) of the current status."""
        st = self.controller.status
        level = st.level
        if self._commands == 0:
            message = f"waiting for {self.sync.waiting_for or 'the first robot state'}"
        else:
            message = f"{st.mode_name}: {st.reason}" if st.reason else st.mode_name
            if st.requested != st.mode and not st.reason:
                message += f" (requested {MODE_NAMES.get(st.requested, str(st.requested))})"
        if self._input_note:
            level = max(level, LEVEL_WARN)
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
            "states_dropped": self.sync.dropped,
            "sync_timeouts": self.inputs.timeouts,
            "tick_ms_p50": f"{np.percentile(ticks, 50):.3f}",
            "tick_ms_p99": f"{np.percentile(ticks, 99):.3f}",
        })


def main(args=None):
    raise SystemExit(run_node(DriverNode, args, run=lambda node: node.loop.spin()))


if __name__ == "__main__":
    main()
