"""The simulated Go2's side of the Unitree low-level DDS interface, for df_sim's
`interface: unitree_dds` (instead of "ros"): the stack then reaches the simulation exactly as it
reaches the real robot, through df_driver's robot link (driver_node with link go2).

It takes LowCmd samples from `rt/lowcmd`, accepts only those with the Go2's header bytes
(0xFE 0xEF, level_flag 0xFF) and a correct CRC (as the robot does; unitree_mujoco does not check),
converts them to a df_common LegCommand in stack order, and publishes LowState on `rt/lowstate`
from a RobotState plus IMU data (with its CRC), normally once per 2 ms control tick.

Use from the sim node:
    go2 = SimulatedGo2Dds(DdsParameters(interface="lo", domain_id=1, peers=("127.0.0.1",)))
    each control tick:  cmd = go2.poll(t)      # newest accepted LegCommand or None
                        go2.publish_state(state, accel_body, joint_torques)
    at exit:            go2.close()
Lockstep (synchronous): publish_state, then `poll_answer` until the LowCmd echoing that state's tick
comes (df_go2.frames), then step; `republish` sends the same LowState again. The one-process fast
path passes the robot end of df_go2.memory_channel instead of DDS parameters: the same frames,
checks and echoes, no DDS.
The protocol carries no driver mode, so LegCommand.mode is inferred: MODE_PASSIVE (no gains, no
torque), MODE_DAMPING (kp 0, kd > 0, no torque) or MODE_WALK (anything else).
"""

import threading
import time
from dataclasses import dataclass

import numpy as np

from df_common.rotations import matrix_to_rpy, matrix_to_rpy_floats, quat_to_matrix, quat_to_matrix_floats
from df_common.types import RobotState
from df_go2.frames import LowCmdReader, LowStateWriter
from df_go2.dds import DdsParameters, LowLevelChannel

INT16_MAX = np.iinfo(np.int16).max


@dataclass
class LowCmdCounts:
    received: int = 0
    accepted: int = 0
    bad_header: int = 0         # wrong head bytes or level_flag
    bad_crc: int = 0
    malformed: int = 0          # not a LowCmd sample (size, encapsulation)
    non_finite: int = 0
    states_published: int = 0   # LowStates followed by another (so whether they were answered in time is known)
    states_answered: int = 0    # ... answered by an accepted LowCmd echoing their tick before the next went out


class SimulatedGo2Dds:
    """The robot end of rt/lowcmd and rt/lowstate. `poll`/`publish_state` are meant to be called
    from one thread (the sim loop); `start_state_loop` runs publish_state at a fixed rate instead."""

    def __init__(self, dds: DdsParameters = None, on_leg_command=None, channel=None):
        """dds: the Unitree DDS domain to open the robot's end on; or channel: an open robot end
        (df_go2.memory_channel) instead."""
        if (dds is None) == (channel is None):
            raise ValueError("give the DDS parameters or an open channel, not both")
        self.counts = LowCmdCounts()
        self._on_leg_command = on_leg_command
        self._reader = LowCmdReader()
        self._writer = LowStateWriter()
        self._last_tick = None             # tick of the LowState last published
        self._answered = False             # ... answered by a LowCmd echoing it (df_go2.frames) before the next
        self._lock = threading.Lock()
        self._loop = None
        self._stop = threading.Event()
        self.echo = 0                      # LowCmd.reserve of the newest accepted command, sent back
        self._answer = None                # lockstep: the accepted LegCommand echoing the last tick
        self._last_sample = None           # the LowState last published
        self.channel = LowLevelChannel(dds, role="robot") if channel is None else channel

    # --- commands ---------------------------------------------------------------------------

    def check_low_cmd(self, sample, t: float = 0.0):
        """(LegCommand, echo, None) for an acceptable LowCmd sample, (None, None, reason) otherwise;
        counts (df_go2.frames.LowCmdReader: header, level_flag, CRC, finite values)."""
        self.counts.received += 1
        cmd, echo, kind, why = self._reader.read(sample, t)
        if cmd is None:
            setattr(self.counts, kind, getattr(self.counts, kind) + 1)
            return None, None, why
        self.counts.accepted += 1
        return cmd, echo, None

    def poll(self, t: float, timeout: float = 0.0):
        """Take every LowCmd received since the last poll (waiting up to `timeout` s for one); returns
        the newest accepted one as a LegCommand (and calls on_leg_command for each), or None."""
        if timeout > 0.0:
            self.channel.wait(timeout)
        newest = None
        for sample in self.channel.take():
            cmd, echo, _ = self.check_low_cmd(sample, t)
            if cmd is None:
                continue
            newest = cmd
            with self._lock:
                self.echo = echo
                if echo == self._last_tick:
                    self._answered = True
                    self._answer = cmd
            if self._on_leg_command is not None:
                self._on_leg_command(cmd)
        return newest

    def poll_answer(self, t: float, timeout: float = 0.0):
        """Lockstep: the LegCommand of the accepted LowCmd that echoes the last published LowState's
        tick (waiting up to `timeout` s for LowCmds), or None while none has come."""
        if self._answer is None:
            self.poll(t, timeout)
        return self._answer

    # --- state ------------------------------------------------------------------------------

    def publish_state(self, state: RobotState, linear_acceleration_body, joint_torques=None, tick=None):
        """Publish one LowState: joints (stack order in, Go2 order out), IMU (quaternion w, x, y, z,
        body-frame gyro and specific force, rpy), foot forces (world z of state.foot_forces, N),
        the robot tick (ms) and the CRC (df_go2.frames.LowStateWriter). The IMU's orientation and
        angular velocity (world frame) are state.quaternion and state.angular_velocity."""
        R = quat_to_matrix(state.quaternion)
        self._publish(state, state.quaternion, R.T @ np.asarray(state.angular_velocity, dtype=float),
                      linear_acceleration_body, matrix_to_rpy(R), joint_torques, tick)

    def publish_reading(self, state: RobotState, imu, joint_torques=None):
        """publish_state with the IMU's own reading (df_sim's ImuReading: orientation, body-frame
        angular velocity and specific force), as the simulated robot measures it each tick."""
        rpy = matrix_to_rpy_floats(quat_to_matrix_floats(imu.orientation))
        self._publish(state, imu.orientation, imu.angular_velocity, imu.linear_acceleration, rpy, joint_torques,
                      None)

    def _publish(self, state, quaternion, gyro_body, accel_body, rpy, joint_torques, tick):
        forces = np.asarray(state.foot_forces, dtype=float)[:, 2]
        fz = np.minimum(np.maximum(np.rint(np.where(np.isfinite(forces), forces, 0.0)), 0.0), INT16_MAX)
        tick = (int(round(state.t * 1000.0)) if tick is None else int(tick)) & 0xFFFFFFFF
        with self._lock:
            echo = self.echo
            if self._last_tick is not None:
                self.counts.states_published += 1
                self.counts.states_answered += self._answered
            if tick != self._last_tick:
                self._answer = None
            self._last_tick, self._answered = tick, self._answer is not None
        sample = self._writer.encode(state.joint_positions, state.joint_velocities,
                                     0.0 if joint_torques is None else joint_torques, quaternion, gyro_body,
                                     accel_body, rpy, fz, tick, echo)
        self._last_sample = sample
        self.channel.write(sample)

    def republish(self):
        """Send the last LowState again (lockstep: its answer did not come; the link answers a tick
        it answered before with the same LowCmd)."""
        if self._last_sample is not None:
            self.channel.write(self._last_sample)

    def start_state_loop(self, source, rate_hz: float = 500.0):
        """Publish `source()` -> (RobotState, accel_body, joint_torques) at rate_hz in a thread."""
        if self._loop is not None:
            raise RuntimeError("state loop already running")
        period = 1.0 / rate_hz

        def run():
            next_t = time.monotonic()
            while not self._stop.is_set():
                state, accel, torques = source()
                self.publish_state(state, accel, torques)
                next_t += period
                delay = next_t - time.monotonic()
                if delay > 0:
                    self._stop.wait(delay)
                else:
                    next_t = time.monotonic()

        self._stop.clear()
        self._loop = threading.Thread(target=run, name="go2_lowstate", daemon=True)
        self._loop.start()

    def close(self):
        self._stop.set()
        if self._loop is not None:
            self._loop.join(timeout=2.0)
            self._loop = None
        self.channel.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
