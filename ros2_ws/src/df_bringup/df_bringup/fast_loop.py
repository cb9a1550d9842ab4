"""The fast path for big sweeps: the same cores the nodes run (df_sim, df_planner, df_mpc,
df_driver), composed in one process and stepped in lockstep with MuJoCo, no DDS. The timing rule is
the nodes' own (df_common.loop_timing), and the parameters come from the same config files, so a
trial here and through the ROS nodes in synchronous mode compute the same thing."""

import math
import time
import traceback

import numpy as np

from df_bringup.scoring import ContactOnsets, Fault, TrialTrace, score_trial
from df_bringup.scripted_teleop import TwistSchedule, schedule_time_at
from df_common.loop_timing import as_stamped, to_ns
from df_common.validation import build_dataclass
from df_bringup.trial_config import (TrialConfig, driver_overrides, loop_timing, mpc_overrides, node_parameters,
                                     planner_overrides, sim_parameters)


VIDEO_FPS = 20.0            # frames per second of sim time
VIDEO_SIZE = (480, 270)     # width, height [px]: a 12 s crossing is a GIF of a few MB
# [ns] true poses and measured joints kept this long for the touchdowns: beyond the state latency
# (at most a few ticks) and ContactOnsets' confirmation (TOUCHDOWN_TICKS)
TOUCHDOWN_HISTORY_NS = 50_000_000


def exception_fault(t: float, source: str, e: BaseException) -> Fault:
    """An exception raised by a core, with where it was raised (the innermost frame)."""
    where = traceback.extract_tb(e.__traceback__)[-1] if e.__traceback__ else None
    at = f" ({where.filename.rsplit('/', 1)[-1]}:{where.lineno} in {where.name})" if where else ""
    return Fault(t, source, "exception", f"{type(e).__name__}: {e}{at}")


def sensor_reading(t: float, state, imu, torques):
    """What the robot's sensors say of the simulated robot at t, as the driver's state source takes
    it (df_driver.go2_bridge_core.MeasuredState): the numbers df_sim publishes on /joint_states,
    /imu/data and /foot_contacts (the foot sensors' normal force), and on /mocap/odom."""
    from df_driver.go2_bridge_core import MeasuredState
    from df_driver.state_source import MocapSample

    measured = MeasuredState(t=t, tick=0, joint_positions=state.joint_positions,
                             joint_velocities=state.joint_velocities, joint_torques=torques,
                             quaternion=imu.orientation, gyroscope=imu.angular_velocity,
                             accelerometer=imu.linear_acceleration, foot_force=state.foot_forces[:, 2].copy(),
                             foot_contact=state.foot_contact)
    mocap = MocapSample(t, state.position, state.quaternion, state.linear_velocity, state.angular_velocity)
    return measured, mocap


def driver_fault(t: float, status) -> Fault:
    """The leg controller at ERROR: it caught an exception of its own ("driver error (...)") or
    refused its inputs, and damps the legs. Either way the trial from here on is not the robot's."""
    kind = "exception" if status.reason.startswith("driver error (") else "node_error"
    return Fault(t, "driver", kind, status.reason)


class LockstepTrial:
    def __init__(self, cfg: TrialConfig, video: str = None, video_fps: float = VIDEO_FPS,
                 video_size=VIDEO_SIZE, overrides: dict = None):
        """`overrides` {package: {parameter: value}} replace config values of df_sim, df_planner,
        df_mpc or df_driver (a tuner's trial settings, one variation component pinned); the trial's
        own choices still win."""
        if video:
            from df_sim import render

            render.configure_headless_gl()     # before mujoco's first import in this process
        from df_common.go2_kinematics import Go2Kinematics
        from df_driver.leg_controller import LegController
        from df_driver.parameters import DriverParameters
        from df_driver.state_source import StateSource, StateSourceParameters
        from df_mpc.centroidal_model import body_model_from_urdf
        from df_mpc.mpc import CentroidalMpc
        from df_mpc.parameters import MpcParameters
        from df_planner.parameters import PlannerParameters
        from df_planner.planner import FootstepPlanner
        from df_sim.simulation import Go2Simulation

        self.cfg = cfg
        extra = {pkg: dict(v) for pkg, v in (overrides or {}).items()}
        unknown = set(extra) - {"df_sim", "df_planner", "df_mpc", "df_driver"}
        if unknown:
            raise ValueError(f"overrides for unknown packages {sorted(unknown)} (df_sim, df_planner, df_mpc, "
                             "df_driver)")
        self.terrain = cfg.terrain()
        self.timing = loop_timing()
        self.sim = Go2Simulation(self.terrain, sim_parameters(cfg, extra.get("df_sim")))
        self.planner = FootstepPlanner(self.terrain, build_dataclass(
            PlannerParameters, node_parameters("df_planner"),
            **{**extra.get("df_planner", {}), **planner_overrides(cfg)}))
        self.mpc = CentroidalMpc(build_dataclass(MpcParameters, node_parameters("df_mpc"),
                                                 **{**extra.get("df_mpc", {}), **mpc_overrides(cfg)}),
                                 body_model_from_urdf())
        driver = node_parameters("df_driver")
        self.driver = LegController(build_dataclass(DriverParameters, driver, **extra.get("df_driver", {})))
        self.state_source = StateSource(build_dataclass(StateSourceParameters, driver, **driver_overrides(cfg)),
                                        odom_max_age=float(driver.get("odom_max_age", 0.05)),
                                        control_dt=self.timing.control_dt)
        self.kinematics = Go2Kinematics()
        self.teleop = TwistSchedule(cfg.speed, 0.0, 0.0, cfg.twist_start, cfg.twist_ramp)
        self.recorder = None
        if video:
            # RenderUnavailable (no GL backend, no ffmpeg for .mp4) and ValueError (not .gif/.mp4)
            # name what is missing; raised here, before the trial runs.
            self.recorder = render.TrialRecorder(self.sim.model, video, fps=video_fps, width=int(video_size[0]),
                                                 height=int(video_size[1]), track_body=self.sim.scene.base_body)

    def twist_at(self, t: float):
        """The teleop's twist as the planner sees it: updated every 1/teleop_rate_hz of sim time."""
        return self.teleop.at(schedule_time_at(t, 1.0 / self.cfg.teleop_rate_hz))

    def run(self, progress=None, observer=None):
        try:
            return self._run(progress, observer)
        finally:
            if self.recorder is not None:
                self.recorder.close()

    def _run(self, progress, observer=None):
        from df_common.types import ERROR

        sim, timing = self.sim, self.timing
        limit = self.cfg.time_limit()
        outputs = {}             # MPC tick time (ns) -> (plan, solution)
        ts, pos, quat, push = [], [], [], []
        mpc_t, solve, total, cmd_t, ages, fallback_t = [], [], [], [], [], []
        touchdowns, faults = [], []
        # touchdowns as the bag scorer places them (bag_scoring.touchdowns_from_bag): the recent true
        # base poses by time (the bag's /ground_truth/odom) and the measured joints at each change of
        # the measured contact flags, by the state's stamp (its /joint_states and /foot_contacts)
        onsets, truth_poses, joints_at, was_contact = ContactOnsets(), {}, {}, None
        wall0 = time.perf_counter()
        source = self.state_source
        while True:
            robot = sim.robot_state()
            truth = sim.true_state()
            t = as_stamped(robot.t)               # the time a node reads from the state's stamp
            measured, mocap = sensor_reading(t, robot, sim.imu(), sim.measured_torques())
            source.set_mocap(mocap)
            state, problem = source.update(t, measured)
            ts.append(truth.t)
            pos.append(truth.position.copy())
            quat.append(truth.quaternion.copy())
            push.append(sim.push_force)
            if self.recorder is not None:
                self.recorder.maybe_capture(sim.data, truth.t)
            # touchdowns: the onsets of the measured flags (ContactOnsets) at their state's stamp, each
            # foot placed by that state's measured joints on the true base pose of that time, as the
            # bag scorer does, so that both paths count the same touchdowns
            truth_poses[to_ns(truth.t)] = (truth.position.copy(), truth.quaternion.copy())
            stamp = to_ns(t)
            if not np.array_equal(robot.foot_contact, was_contact):
                joints_at[stamp] = robot.joint_positions.copy()
                was_contact = robot.foot_contact.copy()
            for onset, leg in onsets.update(stamp, robot.foot_contact):
                if onset in truth_poses:
                    feet = self.kinematics.foot_positions(*truth_poses[onset], joints_at[onset])
                    touchdowns.append((onset * 1e-9, leg, tuple(float(v) for v in feet[leg])))
            for history in (truth_poses, joints_at):
                for old in [k for k in history if k < stamp - TOUCHDOWN_HISTORY_NS]:
                    del history[old]
            status = sim.fall_status()
            if state is None and not faults:
                faults.append(Fault(t, "driver", "node_error", f"no robot state: {problem}"))
            if status.fallen or faults or truth.position[0] >= self.terrain.goal_x or truth.t >= limit:
                break
            # An exception of a core ends the trial as a fault of that core: through the nodes the
            # node would die or publish nothing, and the robot's fate after it is not the gait's.
            if timing.is_mpc_tick(t):
                try:
                    plan = self.planner.plan(state, self.twist_at(t))
                except Exception as e:  # noqa: BLE001 - any exception is the planner's fault
                    faults.append(exception_fault(t, "planner", e))
                    continue
                try:
                    sol = self.mpc.solve(state, plan)
                except Exception as e:  # noqa: BLE001
                    faults.append(exception_fault(t, "mpc", e))
                    continue
                outputs[timing.tick_index(t)] = (plan, sol)
                mpc_t.append(t)
                solve.append(sol.solve_time_ms)
                total.append(sol.total_time_ms)
                if sol.fallback:
                    fallback_t.append(t)
            m = timing.mpc_tick_for(t)
            plan = sol = None
            if m is not None:
                key = timing.tick_index(m)
                plan, sol = outputs.get(key, (None, None))
                for old in [k for k in outputs if k < key]:
                    del outputs[old]
            cmd = self.driver.step(state, plan, sol, state_fault=source.fault)
            source.plan_applied(plan)
            if self.driver.status.level >= ERROR:
                faults.append(driver_fault(t, self.driver.status))
            if np.isfinite(cmd.forces_t):
                ages.append((t - cmd.forces_t) * 1e3)
            else:
                self.mpc.forces_not_applied()
            cmd_t.append(t)
            if observer is not None:
                observer(sim, plan)          # each tick: the sim at t (before stepping), the plan applied
            sim.set_command(cmd)
            try:
                sim.step_control()
            except Exception as e:  # noqa: BLE001
                faults.append(exception_fault(t, "sim", e))
            if progress is not None and len(ts) % 250 == 0:
                progress(truth.t, truth.position[0])
        status = sim.fall_status()
        trace = TrialTrace(t=np.array(ts), base_position=np.array(pos), base_quaternion=np.array(quat),
                           push_force=np.array(push), fallen=status.fallen,
                           fall_reason=status.reason, fall_time=status.time if status.fallen else math.nan,
                           fall_source="sim", faults=faults, fallback_times=np.array(fallback_t),
                           time_limit=limit, touchdowns=touchdowns, solve_ms=np.array(solve), total_ms=np.array(total),
                           fallbacks=self.mpc.fallback_count, mpc_times=np.array(mpc_t),
                           command_times=np.array(cmd_t), force_age_ms=np.array(ages))
        result = score_trial(trace, self.terrain)
        result["path"] = "fast"
        result["variation"] = dict(self.sim.variation_summary(), enabled=self.sim.params.variation.enabled)
        result["wall_s"] = round(time.perf_counter() - wall0, 2)
        result["realtime_factor"] = round(float(ts[-1]) / max(result["wall_s"], 1e-9), 3)
        if self.recorder is not None:
            result["video"] = self.recorder.path
            result["video_frames"] = self.recorder.frames_written
        return result, trace


def run_fast_trial(cfg: TrialConfig, progress=None, video: str = None, observer=None, overrides: dict = None):
    """One trial on the fast path: (score dict, TrialTrace). `video`: also render it to this .gif.
    `observer(sim, plan)`: called every control tick before the sim steps (e.g. df_estimator_bench).
    `overrides`: {package: {parameter: value}} over the config files (LockstepTrial)."""
    return LockstepTrial(cfg, video=video, overrides=overrides).run(progress, observer)
