"""df_sim's ROS 2 node: runs the Go2Simulation core and speaks the robot's topics.

Publishes every control tick (500 Hz of sim time): /mocap/odom (the motion-capture
stand-in: the robot state's base pose and twist), /ground_truth/odom (the true base pose and twist,
for scoring and estimator checks; not for the stack), /imu/data, /foot_contacts, and /joint_states
last (a consumer that reacts to /joint_states has the tick's other messages already sent); /clock
at clock_rate (the states carry their own stamps: the clock only drives the nodes' timers, and each
/clock message costs the sim a send to every node); /sim/status at status_rate; /diagnostics.
Subscribes /leg_command; serves /sim/reset.

Two modes (parameter `synchronous`):
- real time: ticks paced to the wall clock, leg commands applied as they arrive;
- synchronous: after publishing the state stamped t_k, wait for the LegCommand stamped t_k, then
  step. A loaded CPU slows the sim clock instead of changing the outcome. If no answer comes within
  sync_timeout wall seconds, the node says so on /diagnostics and waits on: lockstep never steps
  past a missing answer (a stack that never answers is the trial's fault to report).

With `interface: unitree_dds` the node is a Go2 on the Unitree low-level DDS interface instead
(df_sim.unitree_dds; the driver with link go2 answers it, as it answers the robot): LowCmd from
rt/lowcmd in, LowState on rt/lowstate out every tick. Synchronous (lockstep over the Go2 link: the
trials' path): after each LowState, wait for the LowCmd that echoes its tick, then step; the
LowState goes out again every GO2_RESEND_S wall while its answer is awaited (the link's samples
are best effort), /mocap/odom and /ground_truth/odom go out every tick stamped with sim time, and
/clock at clock_rate. In real time it publishes
only what the robot's surroundings would: /mocap/odom (the motion-capture stand-in: ground-truth pose
and twist, stamped with this machine's ROS clock as motion capture is), /ground_truth/odom (the same
sample) and the referee's /sim/status and /diagnostics; no /joint_states, /imu/data, /foot_contacts (the driver's), no
/leg_command, and no /clock unless publish_clock: then /mocap/odom is stamped with sim time and the
stack (and the bridge) can run on use_sim_time, also at a realtime_factor below 1 on a machine too
slow to run robot and stack at full speed.
"""

import sys
import time
from dataclasses import asdict, replace

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from df_common import msg_conversions as conv
from df_common.node_support import OK, WARN, InputWaiter, PolledSubscription, declare_node_parameters, log_at, \
    run_node, set_realtime_priority
from df_common.terrain import load_map
from df_msgs.msg import FootContacts, LegCommand, SimStatus
from df_msgs.srv import ResetSim
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState

from df_sim import render
from df_sim.pacing import CommandMatcher, RealtimeFactor, RealtimePacer
from df_sim.params import SimNodeParameters, SimParameters
from df_sim.sim_msgs import diagnostic_array, imu_as_state, sim_status_msg

# rclpy's own /clock subscription is best effort, depth 1.
CLOCK_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
# Services and parameter requests are served every this many wall seconds (an executor
# spin_once costs 0.3-0.9 ms with rclpy; /leg_command has a wait set of its own).
SERVICE_PERIOD = 0.02
# [s] wall: lockstep over the Go2 link sends a LowState again after this long without its LowCmd
# (a sample lost on the best-effort link; the link answers a tick it answered with the same LowCmd)
GO2_RESEND_S = 0.1


def _stamp_key(stamp):
    return (int(stamp.sec), int(stamp.nanosec))


class SimNode(Node):
    def __init__(self):
        super().__init__("sim_node")
        self.config, self.sim_params = declare_node_parameters(self, SimNodeParameters(), SimParameters())
        terrain = load_map(self.config.map)
        if self.config.record_video:
            render.configure_headless_gl()
        # The core imports mujoco, after the GL backend for off-screen rendering has been chosen.
        from df_sim.simulation import Go2Simulation

        self.sim = Go2Simulation(terrain, self.sim_params)
        self.dt = self.sim_params.control_dt

        self._open_interface()
        self.create_service(ResetSim, "sim/reset", self._on_reset)
        self.executor_ = SingleThreadedExecutor()
        self.executor_.add_node(self)
        self._next_service = 0.0

        self.matcher = CommandMatcher()
        self.rtf = RealtimeFactor(window=1.0)
        self._pending = None            # synchronous mode: (stamp key, LegCommand) last received
        self._last_answer = None        # (stamp key of the state answered, LegCommand)
        self._stalled = False
        self._clock_offset = 0.0        # stamps of /sim/status and /diagnostics minus sim time [s]
        self._reset_happened = False
        self.stale_commands = 0
        self.stalls = 0
        self._ticks = 0
        self._status_every = max(1, int(round(1.0 / (self.config.status_rate * self.dt))))
        self._odom_every = max(1, int(round(1.0 / (self.config.odom_rate * self.dt)))) if self.go2 is not None else 1
        self._clock_every = max(1, int(round(1.0 / (self.config.clock_rate * self.dt))))
        self._last_report = None
        self._last_rejection = ""
        self._was_fallen = False
        self._next_diag = time.monotonic()
        self._next_view = 0.0

        self._open_views()
        self._log_start(terrain)

    def _open_interface(self):
        """Publishers and the command input of the configured interface: Unitree DDS (rt/lowcmd,
        rt/lowstate, /clock only if asked) or ROS (/clock, the state topics, /leg_command)."""
        self.go2 = None                 # interface unitree_dds: the robot end of rt/lowcmd, rt/lowstate
        self._commands = None           # interface ros: the /leg_command waiter
        self.pub_odom = self.create_publisher(Odometry, "mocap/odom", 10)
        self.pub_truth = self.create_publisher(Odometry, "ground_truth/odom", 10)
        self.pub_status = self.create_publisher(SimStatus, "sim/status", 10)
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.pub_clock = None
        if self.config.interface == "unitree_dds":
            self.go2 = _open_go2_dds(self.config.dds)
            if self.config.publish_clock or self.config.synchronous:
                self.pub_clock = self.create_publisher(Clock, "/clock", CLOCK_QOS)
        else:
            self.pub_clock = self.create_publisher(Clock, "/clock", CLOCK_QOS)
            self.pub_joints = self.create_publisher(JointState, "joint_states", 10)
            self.pub_imu = self.create_publisher(Imu, "imu/data", 10)
            self.pub_feet = self.create_publisher(FootContacts, "foot_contacts", 10)
            self._commands = PolledSubscription(self, LegCommand, "leg_command", 10)
            self._command_waiter = InputWaiter(self, [self._commands])

    def _open_views(self):
        """The video recorder and the live viewer, where configured and available."""
        self.recorder = None
        if self.config.record_video:
            try:
                self.recorder = render.TrialRecorder(
                    self.sim.model, self.config.record_video, self.config.video_fps,
                    self.config.video_width, self.config.video_height, track_body=self.sim.scene.base_body)
            except (render.RenderUnavailable, ValueError) as e:
                self.get_logger().error(f"no video: {e}")
        self.viewer = None
        if self.config.viewer:
            try:
                self.viewer = render.Viewer(self.sim.model, self.sim.data)
            except render.RenderUnavailable as e:
                self.get_logger().warning(f"no viewer: {e}")

    def _log_start(self, terrain):
        """One line saying what runs and what the simulator waits for."""
        mode = "synchronous" if self.config.synchronous else "real time"
        if self.go2 is not None:
            d = self.config.dds
            source = (f"LowCmd on rt/lowcmd (Unitree DDS: interface {d.interface}, domain {d.domain_id}, "
                      f"peers {list(d.peers)})")
        else:
            source = "/leg_command"
        self.get_logger().info(
            f"Go2 on {terrain.name} ({self.config.map}), {mode}, physics {self.sim_params.timestep * 1e3:g} ms, "
            f"control {self.dt * 1e3:g} ms; waiting for {source}"
            + (" (robot held at the start pose until then)" if self.sim_params.hold_until_first_command else ""))

    # ------------------------------------------------------------------ callbacks
    def _on_leg_command(self, msg) -> None:
        try:
            cmd = conv.leg_command_from_msg(msg)
        except Exception as e:  # a malformed message must not take the simulator down
            self.sim.reject_command(f"leg command not convertible: {e}")
            return
        if self.config.synchronous:
            self._pending = (_stamp_key(msg.header.stamp), cmd)
        else:
            self.sim.set_command(cmd)

    def _on_reset(self, request, response):
        try:
            self.sim.reset(int(request.seed), float(request.lateral_offset), float(request.yaw_offset))
        except ValueError as e:
            response.success = False
            response.message = f"reset refused: {e}"
            self.get_logger().warning(response.message)
            return response
        self._pending = None
        self._last_answer = None
        self._stalled = False
        self._reset_happened = True
        self._was_fallen = False
        self._publish_state()
        self._publish_status()
        response.success = True
        response.message = (f"trial restarted at t={self.sim.time:.3f} s: seed {self.sim.seed}, lateral offset "
                            f"{self.sim.lateral_offset:.3f} m, yaw offset {self.sim.yaw_offset:.3f} rad")
        self.get_logger().info(response.message)
        return response

    # ------------------------------------------------------------------ publishing
    def _publish_state(self) -> None:
        state, imu = self.sim.robot_state(), self.sim.imu()
        if self.pub_clock is not None and int(round(self.sim.time / self.dt)) % self._clock_every == 0:
            clock = Clock()
            clock.clock = conv.time_to_msg(self.sim.time)
            self.pub_clock.publish(clock)
        if self.go2 is not None:
            # The robot's state goes out as LowState first (the bridge stamps what it publishes with
            # its own clock); /mocap/odom, as motion capture, carries this machine's clock at
            # measurement (sim time when /clock is published).
            self.go2.publish_reading(state, imu, self.sim.measured_torques())
            if self.config.synchronous:
                # lockstep: motion capture of the state's own stamp (the link waits for it), every tick
                self.pub_odom.publish(conv.odom_msg(state))
                self.pub_truth.publish(conv.odom_msg(self.sim.true_state()))
                return
            if self._ticks % self._odom_every == 0:
                measured = self.sim.time if self.pub_clock is not None else \
                    conv.time_from_msg(self.get_clock().now().to_msg())
                self.pub_odom.publish(conv.odom_msg(replace(state, t=measured)))
                self.pub_truth.publish(conv.odom_msg(replace(self.sim.true_state(), t=measured)))
            return
        self.pub_odom.publish(conv.odom_msg(state))
        self.pub_truth.publish(conv.odom_msg(self.sim.true_state()))
        self.pub_imu.publish(conv.imu_msg(imu_as_state(state, imu), imu.linear_acceleration))
        self.pub_feet.publish(conv.foot_contacts_msg(state))
        joints = conv.joint_state_msg(state, effort=self.sim.measured_torques())
        self.pub_joints.publish(joints)
        self.matcher.published(_stamp_key(joints.header.stamp))

    def _publish_status(self) -> None:
        self.pub_status.publish(sim_status_msg(self.sim.status(), self.config.synchronous, self.rtf.value,
                                               self._clock_offset))

    def _report(self, level: int, message: str) -> None:
        """Log and publish a diagnostic when the level or message changes."""
        if (level, message) == self._last_report:
            return
        self._last_report = (level, message)
        log_at(self, level, message)
        self._publish_diagnostics()

    def _publish_diagnostics(self) -> None:
        st = self.sim.status()
        level, message = self._last_report or (OK, "starting")
        values = {
            "mode": "synchronous" if self.config.synchronous else "real time",
            "sim_time": f"{st.t:.3f}", "realtime_factor": f"{self.rtf.value:.3f}",
            "watchdog_active": st.watchdog_active, "holding_start_pose": st.holding,
            "fallen": st.fallen, "fall_reason": st.fall_reason,
            "accepted_commands": st.accepted_commands, "rejected_commands": st.rejected_commands,
            "stale_commands": self.stale_commands, "stalls": self.stalls, "seed": st.seed,
            "push_force": " ".join(f"{v:.1f}" for v in st.push_force), "interface": self.config.interface}
        if self.go2 is not None:
            values.update({f"lowcmd_{k}": v for k, v in asdict(self.go2.counts).items()})
        self.pub_diag.publish(diagnostic_array(st.t + self._clock_offset, level, message, values))
        self._next_diag = time.monotonic() + self.config.diagnostics_period

    def _after_tick(self) -> None:
        self._ticks += 1
        self._publish_state()
        fall = self.sim.fall_status()
        now = time.monotonic()
        if fall.fallen and not self._was_fallen:
            self._was_fallen = True
            self.get_logger().warning(f"robot fell at t={fall.time:.3f} s: {fall.reason}")
            self._publish_status()
        elif self._ticks % self._status_every == 0:
            self.rtf.update(now, self.sim.time)
            self._publish_status()
        if self.sim.last_rejection != self._last_rejection:
            self._last_rejection = self.sim.last_rejection
            if self._last_rejection:
                self.get_logger().warning(f"{self._last_rejection} (previous command kept; "
                                          f"{self.sim.rejected_commands} rejected since reset)")
        if not self.config.synchronous:
            if self.sim.watchdog_active:
                self._report(WARN, f"no leg command for {self.sim_params.watchdog_timeout:.2f} s: "
                                     "watchdog damping (kp 0)")
            elif self.sim.holding:
                self._report(WARN, "waiting for the first leg command (robot held at the start pose)")
            else:
                self._report(OK, "running in real time")
        if now >= self._next_diag:
            self._publish_diagnostics()
        if self.recorder is not None:
            self.recorder.maybe_capture(self.sim.data, self.sim.time)
        if self.viewer is not None and now >= self._next_view:
            self.viewer.sync()
            self._next_view = now + 1.0 / 60.0

    # ------------------------------------------------------------------ loops
    def _serve_others(self) -> None:
        """Services (/sim/reset) and parameter requests, every SERVICE_PERIOD wall seconds."""
        now = time.monotonic()
        if now >= self._next_service:
            self._next_service = now + SERVICE_PERIOD
            self.executor_.spin_once(timeout_sec=0.0)

    def _receive_commands(self, timeout: float) -> bool:
        """Hand every /leg_command message waiting to _on_leg_command; if there is none, wait up to
        timeout seconds for one. True when at least one arrived. With unitree_dds: apply the newest
        LowCmd (checked header and CRC) the same way."""
        if self.go2 is not None:
            cmd = self.go2.poll(self.sim.time, timeout=min(max(timeout, 0.0), SERVICE_PERIOD))
            if cmd is not None:
                self.sim.set_command(cmd)
            return cmd is not None
        got = False
        for attempt in range(2):
            while True:
                msg = self._commands.take()
                if msg is None:
                    break
                self._on_leg_command(msg)
                got = True
            if got or attempt == 1 or timeout <= 0:
                return got
            self._command_waiter.wait(min(timeout, SERVICE_PERIOD))
        return got

    def run(self) -> None:
        try:
            if self.go2 is None or self.pub_clock is not None:
                # (a Go2 on the wall clock says nothing before it is switched on: its referee's
                # stamps then start on the clock of its motion capture)
                self._publish_state()
                self._publish_status()
            if self.config.synchronous:
                self._run_synchronous()
            else:
                self._run_realtime()
        except _rclpy.RCLError:
            if self.context.ok():
                raise
            # SIGINT shut the context down in the middle of a tick: a normal stop.

    def _run_realtime(self) -> None:
        if self.config.realtime_priority:
            refused = set_realtime_priority(self.config.realtime_priority)
            if refused:
                self.get_logger().warning(f"realtime_priority: {refused}")
        self._wait_for_listeners()
        if self.go2 is not None and self.pub_clock is None:
            # The referee's topics on the clock of the robot's surroundings (motion capture's /odom):
            # this machine's, from the moment the robot is switched on.
            self._clock_offset = conv.time_from_msg(self.get_clock().now().to_msg()) - self.sim.time
        pacer = RealtimePacer(max_lag=0.1, factor=self.config.realtime_factor)
        while rclpy.ok():
            due = pacer.deadline(time.monotonic(), self.sim.time + self.dt)
            while rclpy.ok():
                self._receive_commands(due - time.monotonic())
                self._serve_others()
                if time.monotonic() >= due:
                    break
            self.sim.step_control()
            self._after_tick()

    def _run_synchronous(self) -> None:
        while rclpy.ok():
            command = self._wait_for_answer()
            if command is not None and self.sim.holding and not self._consumers_listening():
                command = None      # a state consumer would miss the start: keep holding
            if command is not None:
                self.sim.set_command(command)
                if self._stalled:
                    self._stalled = False
                    self._report(OK, f"stack answering again at t={self.sim.time:.3f} s: lockstep resumed")
                elif self._last_report is None or self._last_report[0] != OK:
                    self._report(OK, "running in lockstep with the stack")
            elif self.sim.holding:
                # Before the first command the clock stands still and the start state is sent again,
                # so a trial starts at t = 0 however long the stack takes to come up.
                if not self._stalled:
                    self._stalled = True
                    self._report(WARN, "waiting for the first leg command (robot held at the start "
                                       f"pose, clock held at t={self.sim.time:.3f} s)")
                self._publish_state()
                if time.monotonic() >= self._next_diag:
                    self._publish_status()
                    self._publish_diagnostics()
                self._serve_others()
                continue
            else:
                # Lockstep never steps on without the stack's answer: what a trial computes must not
                # depend on the wall clock. A long wait is reported; a stack that never answers is
                # the trial's to judge (df_trial's wall limit makes it a fault).
                if not self._stalled:
                    self._stalled = True
                    self.stalls += 1
                    self._report(WARN, (
                        f"no leg command for the state at t={self.sim.time:.3f} s within "
                        f"{self.config.sync_timeout:g} s wall: waiting for it (lockstep)"))
                if time.monotonic() >= self._next_diag:
                    self._publish_status()
                    self._publish_diagnostics()
                self._serve_others()
                continue
            self.sim.step_control()
            self._after_tick()

    def _wait_for_listeners(self) -> None:
        """unitree_dds with start_subscribers: the robot is switched on (LowState, the clock) only once
        /mocap/odom and /sim/status each have that many subscribers, so that a recorder started before it
        has the trial from its first tick (a robot's start does not wait for discovery)."""
        n = self.config.start_subscribers
        if self.go2 is None or n == 0:
            return
        pubs = (self.pub_odom, self.pub_status)
        if all(p.get_subscription_count() >= n for p in pubs):
            return
        self.get_logger().warning(f"waiting for {n} subscribers of /mocap/odom and /sim/status before switching "
                                  "the robot on")
        while rclpy.ok() and not all(p.get_subscription_count() >= n for p in pubs):
            self._serve_others()
            time.sleep(0.01)

    def _consumers_listening(self) -> bool:
        n = self.config.start_subscribers
        pubs = (self.pub_odom, self.pub_status) if self.go2 is not None else (self.pub_joints, self.pub_odom,
                                                                             self.pub_feet)
        return all(p.get_subscription_count() >= n for p in pubs)

    def _wait_timeout(self) -> float:
        if not self._stalled:
            return self.config.sync_timeout
        return 0.05 if self.sim.holding else self.dt   # held at the start: offer the start state every 50 ms

    def _wait_for_go2_answer(self):
        """Lockstep over the Go2 link: the LegCommand of the LowCmd echoing the last LowState's tick,
        or None after the timeout; the LowState goes out again every GO2_RESEND_S meanwhile."""
        deadline = time.monotonic() + self._wait_timeout()
        resend = time.monotonic() + GO2_RESEND_S
        while rclpy.ok():
            if self._reset_happened:
                self._reset_happened = False
                deadline = time.monotonic() + self.config.sync_timeout
            remaining = deadline - time.monotonic()
            command = self.go2.poll_answer(self.sim.time, timeout=min(max(remaining, 0.0), SERVICE_PERIOD))
            if command is not None:
                return command
            now = time.monotonic()
            if now >= resend and not self.sim.holding:
                self.go2.republish()
                resend = now + GO2_RESEND_S
            if now >= deadline:
                return None
            self._serve_others()
        return None

    def _wait_for_answer(self):
        """The command answering the last published state, or None after the timeout (one control
        tick of wall time while stalled)."""
        if self.go2 is not None:
            return self._wait_for_go2_answer()
        if self._last_answer is not None and self._last_answer[0] == self.matcher.latest:
            # The state went out again with the same stamp (latency_ticks after a reset): the
            # answer already given still answers it.
            return self._last_answer[1]
        deadline = time.monotonic() + self._wait_timeout()
        while rclpy.ok():
            if self._reset_happened:
                self._reset_happened = False
                deadline = time.monotonic() + self.config.sync_timeout
            pending = self._pending
            if pending is not None:
                key, command = pending
                self._pending = None
                if self.matcher.answers_latest(key) or (self._stalled and self.matcher.answers_recent(key)):
                    self._last_answer = (self.matcher.latest, command)
                    return command
                self.stale_commands += 1
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return None
            self._receive_commands(remaining)
            self._serve_others()
        return None

    def close(self) -> None:
        if self.recorder is not None:
            try:
                path = self.recorder.close()
                self.get_logger().info(f"video written to {path}")
            except Exception as e:  # never lose the shutdown to a failing video write
                self.get_logger().error(f"video not written: {e}")
            self.recorder = None
        if self.viewer is not None:
            self.viewer.close()
            self.viewer = None
        if self._commands is not None:
            self._command_waiter.destroy()
        if self.go2 is not None:
            self.go2.close()
            self.go2 = None


def _open_go2_dds(dds):
    """The simulated Go2's DDS channel; ValueError (the node stops with it) when it does not open."""
    from df_go2.dds import ChannelError
    from df_sim.unitree_dds import SimulatedGo2Dds

    try:
        return SimulatedGo2Dds(dds)
    except ChannelError as e:
        raise ValueError(f"cannot open the Go2 DDS channel: {e}") from e


def main(args=None):
    return run_node(SimNode, args, run=lambda node: node.run())


if __name__ == "__main__":
    sys.exit(main())
