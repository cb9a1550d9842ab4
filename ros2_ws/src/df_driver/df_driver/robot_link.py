"""The robot link: the driver process's 2 ms loop with the Go2, ROS-free.

One thread owns it, as Quad-SDK's robot_driver owns its hardware interface and ros2_control runs
read, update and write in one cycle:

    LowState (rt/lowstate, raw CDR)  ->  the safety core's checks (df_driver.go2_bridge_core: CRC,
    finite values, watchdogs)  ->  the robot state (df_driver.state_source: joints, IMU and foot
    forces of that LowState; base pose and twist from the newest motion-capture sample or the
    estimator, as `state_source` says)  ->  LegController with the newest
    plan and MPC forces  ->  the safety core's gating (silent until stand-up, gain ramp, URDF
    limits)  ->  LowCmd (rt/lowcmd), written before the next LowState is due.

No rclpy call sits between a LowState and its LowCmd. The node's ROS thread hands plans, forces,
motion capture, mode requests and e-stops in through the methods below (each under one lock), and
gets every answered tick back through `on_tick`, called after the LowCmd went out (docs/architecture.md,
"Who owns the 2 ms loop").

A LowState that does not come is the safety core's business: after `state_timeout` it damps. A
link whose thread fails (an exception, the DDS write failing) latches the e-stop, tries to send
50 ms of damping, and reports `failed`; the node then stops with an error.

Lockstep (`lockstep=Lockstep(...)`: df_sim as the Go2 in synchronous mode, and the one-process fast
path) runs the same turn on the simulation's clock, so that what it computes never depends on the
wall clock (docs/interfaces.md, "Lockstep over the Go2 link"):
- the clock of the safety core and the stamp of the state are the LowState's own tick;
- the state waits for the motion-capture sample of its own stamp;
- on an MPC tick the state goes to the planner and the MPC (`on_mpc_state`) before it is answered,
  and every state waits for the plan and forces the loop-timing rule names (InputSelector in
  synchronous mode), however long that takes; while it waits, the MPC tick's state goes out again
  every LOCKSTEP_RESEND_S wall (a message lost before DDS matched cannot stall the trial);
- a LowState of a tick already answered (the simulated Go2 sends it again when no answer came) gets
  the same LowCmd again, nothing recomputed."""

import math
import threading
import time
from collections import deque
from dataclasses import dataclass

from df_common.loop_timing import as_stamped
from df_common.node_support import set_realtime_priority
from df_common.types import RobotState
from df_driver.go2_bridge_core import Go2Bridge, MeasuredState
from df_driver.state_source import MocapSample, StateSource
from df_go2.dds import ChannelError

ANSWER_DEADLINE_S = 0.002      # a LowState counts as answered when its LowCmd went out this soon after it was sent
DAMPING_ON_FAILURE_S = 0.05    # damping frames sent when the link fails, as the bridge sends on exit
LOCKSTEP_RESEND_S = 0.25       # [s] wall: lockstep's MPC-tick state goes out again this often while awaited
_SAME_STAMP_S = 1e-6           # [s] stamps this close are one instant (nanosecond stamps through float seconds)


class LockstepStall(RuntimeError):
    """Lockstep inputs that cannot come: the link's turn was called from the thread that would
    deliver them (the one-process fast path), so waiting would never end."""


@dataclass
class Lockstep:
    """What the link needs to run in lockstep with a simulated Go2 (see the module docstring).
    on_mpc_state(state): hand an MPC tick's state to the planner and the MPC (the node publishes
    /robot_state; the fast path plans and solves at once). start_ready(): False while the first
    state must not yet be answered (the recorder not yet listening): the simulated Go2 holds the
    robot and sends its first state again."""
    gate: object                    # df_common.loop_timing.MpcTickGate (exact): which states are MPC ticks
    on_mpc_state: object
    start_ready: object = None


@dataclass
class LinkStats:
    low_states: int = 0             # valid LowStates taken
    answered: int = 0               # ... whose LowCmd went out within ANSWER_DEADLINE_S of the LowState's sending
    superseded: int = 0             # ... taken with a newer one at once (the loop was late): never answered
    low_cmds: int = 0               # LowCmd samples written
    resent: int = 0                 # ... of them without a new LowState (the last command again, or damping)
    state_problems: int = 0         # ticks without a usable robot state (answered with damping)
    last_state_problem: str = ""
    long_waits: int = 0             # lockstep: waits for the state's inputs longer than LOCKSTEP_RESEND_S wall
    waiting_for: str = ""           # lockstep: what the state being answered waits for ("" when none)

    @property
    def answered_share(self) -> float:
        return self.answered / self.low_states if self.low_states else math.nan


@dataclass
class Tick:
    """What one answered LowState gave: handed to on_tick after its LowCmd was written."""
    state: RobotState               # None when no usable state could be assembled
    measured: MeasuredState
    command: object                 # the controller's LegCommand (None without a state)
    answer_s: float                 # LowState sent -> LowCmd written [s] (nan without a source timestamp)
    plan: object = None             # the plan the command applied
    mpc_tick: bool = False          # the state went to the planner and the MPC


class Go2Link:
    """Built from an open channel (df_go2.dds.LowLevelChannel, role "controller"), the safety core,
    the leg controller, the input selector and the state source; `start()` runs the loop in its
    thread, `stop()` ends it with 50 ms of damping if commands were being sent.

    `clock()` is the safety core's monotonic clock [s]; `stamp()` the stack's clock that stamps the
    state (the node's ROS clock: wall time, or sim time on /clock)."""

    def __init__(self, channel, bridge: Go2Bridge, controller, selector, state_source: StateSource,
                 stamp=None, on_tick=None, clock=time.monotonic, tick_times: int = 2000, lockstep: Lockstep = None):
        if lockstep is None and stamp is None:
            raise ValueError("a real-time link needs the stack's clock (stamp)")
        self.channel = channel
        self.lockstep = lockstep
        self.bridge = bridge
        self.controller = controller
        self.selector = selector
        self.state_source = state_source
        self.stamp = stamp
        self.on_tick = on_tick
        self.clock = clock
        self.period = 1.0 / bridge.params.rate_hz
        self.stats = LinkStats()
        self.tick_us = deque(maxlen=tick_times)     # LowState taken -> LowCmd written, this loop's own work
        self.answer_ms = deque(maxlen=tick_times)   # LowState sent -> LowCmd written
        self.error = ""                  # why the link failed ("" while it runs or stopped cleanly)
        self.priority_refused = ""       # why the loop thread's SCHED_FIFO was refused, if it was
        # serialises the ROS thread's inputs with the loop; lockstep waits on it for them (reentrant:
        # the fast path's on_mpc_state hands plan and forces in from inside the turn)
        self.lock = threading.Condition(threading.RLock())
        self._running = False
        self._thread = None
        self._last_write = -math.inf
        self._answered_tick = None       # lockstep: the tick last answered, and its LowCmd
        self._answer = None
        self._mpc_state = None           # lockstep: the last MPC tick's state (sent again while awaited)
        self._forces_missed = True       # a command since the last MPC-tick state applied no MPC forces

    # --- inputs from the ROS thread -------------------------------------------------------------

    def add_plan(self, plan):
        with self.lock:
            self.selector.add_plan(plan)
            self.lock.notify_all()

    def add_forces(self, forces):
        with self.lock:
            self.selector.add_forces(forces)
            self.lock.notify_all()

    def set_mocap(self, sample: MocapSample):
        if self.lockstep is None:
            self.state_source.set_mocap(sample)      # replaced whole: the loop never sees half of one
            return
        with self.lock:
            self.state_source.set_mocap(sample)
            self.lock.notify_all()

    def request_mode(self, mode):
        with self.lock:
            return self.controller.request_mode(mode)

    def e_stop(self, reason: str):
        with self.lock:
            self.bridge.e_stop(reason)

    def snapshot(self):
        """(bridge status copy, controller status, stats copy) for diagnostics, consistent with each other."""
        with self.lock:
            return (dict(self.bridge.status.__dict__), self.controller.status, LinkStats(**self.stats.__dict__))

    # --- the loop -------------------------------------------------------------------------------

    @property
    def alive(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def start(self, realtime_priority: int = 0):
        """Start the loop thread; with realtime_priority (1-99) it puts itself on SCHED_FIFO at that
        level (refused without the permission: `priority_refused` says why)."""
        if self._thread is not None:
            raise RuntimeError("the robot link is already running")
        self._running = True
        self._thread = threading.Thread(target=self._run, args=(realtime_priority,), name="go2_link", daemon=True)
        self._thread.start()

    def stop(self, timeout: float = 1.0):
        """End the loop; if LowCmds were being sent, end with DAMPING_ON_FAILURE_S of damping."""
        self._running = False
        if self._thread is not None:
            self._thread.join(timeout=timeout)
        if not self.error:
            self._damp_out("driver shutting down")

    def _run(self, realtime_priority: int = 0):
        if realtime_priority:
            self.priority_refused = set_realtime_priority(realtime_priority, this_thread_only=True)
        try:
            while self._running:
                self.step()
        except Exception as e:          # the robot must not be left with its last command
            if isinstance(e, LockstepStall) and not self._running:
                return                  # stopped while a lockstep state waited for its inputs: stop() damps
            self.error = f"robot link failed: {type(e).__name__}: {e}"
            self._damp_out(self.error)

    def step(self, timeout: float = None):
        """One turn: wait for a LowState (at most one command period), answer the newest valid one,
        or resend what the safety core says when none came. Returns the Tick, or None."""
        if self.channel.closed:
            raise ChannelError("the Go2 DDS channel was closed under the running link")
        got = self.channel.wait(self.period if timeout is None else timeout)
        samples = self.channel.take_timed() if got else []
        t_taken = time.perf_counter()
        lockstep = self.lockstep is not None
        with self.lock:
            now = None if lockstep else self.clock()
            measured, sent_ns = None, 0
            for data, source_ns in samples:
                checked = self.bridge.on_low_state(now, data)
                if checked is not None:
                    if measured is not None:
                        self.stats.superseded += 1
                    measured, sent_ns = checked, source_ns
            if lockstep:
                if measured is None:
                    return None          # the robot's clock stands still with its states: nothing is due
                now = measured.t
                if measured.tick == self._answered_tick:
                    low_cmd, tick = self._answer, None   # asked again: the same answer
                    self.stats.resent += low_cmd is not None
                elif self._answered_tick is None and self.lockstep.start_ready is not None \
                        and not self.lockstep.start_ready():
                    return None          # the simulated Go2 holds the robot and sends this state again
                else:
                    low_cmd, tick = self._answer_state(measured, now)
            elif measured is None:
                if now - self._last_write < self.period:
                    return None
                # the robot went quiet: the watchdog decides (damping after state_timeout)
                low_cmd = self.bridge.step(now)
                if low_cmd is not None:
                    self.stats.resent += 1
                tick = None
            else:
                low_cmd, tick = self._answer_state(measured, now)
        if low_cmd is not None:
            self.channel.write(low_cmd)
            self._last_write = self.clock()
            self.stats.low_cmds += 1
        if tick is None:
            return None
        self.tick_us.append((time.perf_counter() - t_taken) * 1e6)
        if sent_ns:
            tick.answer_s = (time.time_ns() - sent_ns) * 1e-9
            self.answer_ms.append(tick.answer_s * 1e3)
            if low_cmd is not None and tick.answer_s <= ANSWER_DEADLINE_S:
                self.stats.answered += 1
        if self.on_tick is not None:
            self.on_tick(tick)
        return tick

    def _answer_state(self, measured, now):
        """(LowCmd sample or None, Tick) for a new LowState (called under the lock)."""
        self.stats.low_states += 1
        source = self.state_source
        lockstep = self.lockstep
        if lockstep is None:
            stamp = self.stamp()
        else:
            stamp = as_stamped(measured.t)
            self._wait_for(lambda: source.mocap is not None and abs(source.mocap.t - stamp) <= _SAME_STAMP_S,
                           "/mocap/odom of", stamp)
        state, problem = source.update(stamp, measured)
        plan, mpc_tick = None, False
        if state is None:
            # no command for this state (as for a state never received): the safety core's
            # command watchdog damps if it lasts (watchdog_timeout)
            self.stats.state_problems += 1
            self.stats.last_state_problem = problem
            self._forces_missed = True
            cmd = None
        else:
            if lockstep is None:
                plan, forces = self.selector.newest()
            else:
                mpc_tick = lockstep.gate.due(stamp)
                if mpc_tick:
                    state.mpc_forces_applied = self.take_forces_applied()
                    self._mpc_state = state
                    lockstep.on_mpc_state(state)
                plan, forces = self._lockstep_inputs(stamp)
            cmd = self.controller.step(state, plan, forces, state_fault=source.fault)
            source.plan_applied(plan)
            self.bridge.on_leg_command(now, cmd)
            if not math.isfinite(cmd.forces_t):
                self._forces_missed = True
        low_cmd = self.bridge.step(now)
        if lockstep is not None:
            self._answered_tick, self._answer = measured.tick, low_cmd
        return low_cmd, Tick(state, measured, cmd, math.nan, plan, mpc_tick)

    def take_forces_applied(self) -> bool:
        """Whether every command since the last call applied MPC forces (the MPC-tick state's
        `mpc_forces_applied`: the MPC's wrench observer restarts when not); starts the count again."""
        applied, self._forces_missed = not self._forces_missed, False
        return applied

    def _lockstep_inputs(self, stamp):
        """The plan and forces the loop-timing rule names for the state at `stamp`, waited for."""
        ok, plan, forces, _ = self.selector.select(stamp)
        if ok:
            return plan, forces           # the common case: nothing to wait for
        since = time.monotonic()
        selected = {}

        def ready():
            ok, plan, forces, _ = self.selector.select(stamp, time.monotonic() - since)
            selected["inputs"] = (plan, forces)
            return ok

        self._wait_for(ready, "/plan and /mpc/forces for", stamp, resend=True)
        return selected["inputs"]

    def _wait_for(self, ready, what: str, stamp: float, resend: bool = False):
        """Wait (under the lock, which the wait releases) until ready(); every LOCKSTEP_RESEND_S wall
        the wait is counted once and, with resend, the MPC tick's state goes out again. `what` (of or
        for) the state at `stamp` names it in the stats and errors."""
        if ready():
            return
        what = f"{what} the state at {stamp:.3f} s"
        if self._thread is None or threading.current_thread() is not self._thread:
            raise LockstepStall(f"lockstep: no {what}, and nothing else can deliver it")
        self.stats.waiting_for = what
        counted = False
        while not ready():
            if not self._running:
                raise LockstepStall(f"lockstep: the link stopped while waiting for {what}")
            if not self.lock.wait(LOCKSTEP_RESEND_S) and not ready():
                if not counted:
                    counted = True
                    self.stats.long_waits += 1
                if resend and self._mpc_state is not None:
                    self.lockstep.on_mpc_state(self._mpc_state)
        self.stats.waiting_for = ""

    def _damp_out(self, reason):
        """Latch the e-stop and send DAMPING_ON_FAILURE_S worth of damping frames, if anything was ever sent."""
        with self.lock:
            if self.bridge.status.low_cmds_sent == 0:
                return
            self.bridge.e_stop(reason)
        # a count, not a duration: a loaded machine that oversleeps still sends every frame
        frames = max(1, math.ceil(DAMPING_ON_FAILURE_S / self.period))
        due = time.monotonic()
        for _ in range(frames):
            with self.lock:
                sample = self.bridge.step(self.clock())
            try:
                if sample is not None:
                    self.channel.write(sample)
            except Exception:            # the channel itself failed: nothing more can be sent
                return
            due += self.period
            time.sleep(max(0.0, due - time.monotonic()))
