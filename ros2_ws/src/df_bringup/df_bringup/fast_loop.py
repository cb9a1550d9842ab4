"""The fast path for big sweeps: the same cores the nodes run (df_sim, df_planner, df_mpc,
df_driver), composed in one process and stepped in lockstep with MuJoCo, no DDS. The timing rule is
the nodes' own (df_common.loop_timing), and the parameters come from the same config files, so a
trial here and through the ROS nodes in synchronous mode compute the same thing.

The robot end is the nodes' too: df_sim's simulated Go2 (df_sim.unitree_dds) writes each state as
a LowState and takes each LowCmd, and the driver's robot link (df_driver.robot_link, in lockstep)
answers it through the safety core, over df_go2.memory_channel instead of DDS: the float32 and
int16 fields of the Go2's frames, the CRCs and the safety core's gating are the same here as
through the nodes and on the robot."""

import math
import time
import traceback

import numpy as np

from df_bringup.scoring import ContactOnsets, Fault, TrialTrace, score_trial
from df_bringup.scripted_teleop import TwistSchedule, schedule_time_at
from df_common.loop_timing import as_stamped, to_ns
from df_common.validation import build_dataclass
from df_bringup.trial_config import (TrialConfig, driver_overrides, loop_timing, mpc_overrides, node_parameters,
                                     planner_overrides, sim_link_parameters, sim_parameters)


VIDEO_FPS = 20.0            # frames per second of sim time
VIDEO_SIZE = (480, 270)     # width, height [px]: a 12 s crossing is a GIF of a few MB
# [ns] true poses and measured joints kept this long for the touchdowns: beyond the state latency
# (at most a few ticks) and ContactOnsets' confirmation (TOUCHDOWN_TICKS)
TOUCHDOWN_HISTORY_NS = 50_000_000


class _CoreFault(Exception):
    """A core's exception inside the link's turn, carried out of it as the trial's fault."""

    def __init__(self, fault: Fault):
        super().__init__(fault.detail)
        self.fault = fault


def exception_fault(t: float, source: str, e: BaseException) -> Fault:
    """An exception raised by a core, with where it was raised (the innermost frame)."""
    where = traceback.extract_tb(e.__traceback__)[-1] if e.__traceback__ else None
    at = f" ({where.filename.rsplit('/', 1)[-1]}:{where.lineno} in {where.name})" if where else ""
    return Fault(t, source, "exception", f"{type(e).__name__}: {e}{at}")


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
        from df_common.loop_timing import MpcTickGate
        from df_driver.go2_bridge_core import Go2Bridge, JointLimits
        from df_driver.input_selection import InputSelector
        from df_driver.leg_controller import LegController
        from df_driver.robot_link import Go2Link, Lockstep
        from df_go2.memory_channel import memory_channel_pair
        from df_sim.unitree_dds import SimulatedGo2Dds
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
        self.timing = loop_timing(extra)
        self.sim = Go2Simulation(self.terrain, sim_parameters(cfg, extra.get("df_sim")))
        self.planner = FootstepPlanner(self.terrain, build_dataclass(
            PlannerParameters, node_parameters("df_planner"),
            **{**extra.get("df_planner", {}), **planner_overrides(cfg)}))
        mpc_params = build_dataclass(MpcParameters, node_parameters("df_mpc"),
                                     **{**extra.get("df_mpc", {}), **mpc_overrides(cfg)})
        self.mpc = CentroidalMpc(mpc_params, body_model_from_urdf(inertia=mpc_params.inertia_model))
        driver = node_parameters("df_driver")
        self.driver = LegController(build_dataclass(DriverParameters, driver, **extra.get("df_driver", {})))
        self.state_source = StateSource(build_dataclass(StateSourceParameters, driver, **driver_overrides(cfg)),
                                        odom_max_age=float(driver.get("odom_max_age", 0.05)),
                                        control_dt=self.timing.control_dt)
        self.kinematics = Go2Kinematics()
        self.teleop = TwistSchedule(cfg.speed, 0.0, 0.0, cfg.twist_start, cfg.twist_ramp)
        # the robot end and the driver's link, as through the nodes (df_sim, df_driver), in memory
        controller_end, robot_end = memory_channel_pair()
        self.go2 = SimulatedGo2Dds(channel=robot_end)
        go2 = {f"go2.{k}": v for k, v in extra.get("df_driver", {}).items() if k.startswith("go2.")}
        self.link = Go2Link(controller_end, Go2Bridge(sim_link_parameters(go2), JointLimits.from_urdf()),
                            self.driver, InputSelector(self.timing, synchronous=True), self.state_source,
                            lockstep=Lockstep(MpcTickGate(self.timing, exact=True), self._plan_and_solve))
        self._mpc_log = None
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

    def _plan_and_solve(self, state):
        """The link's on_mpc_state: plan and solve from the MPC tick's state at once, as planner_node
        and mpc_node do when its /robot_state comes, and hand both to the link. An exception of a
        core ends the trial as a fault of that core: through the nodes the node would die or publish
        nothing, and the robot's fate after it is not the gait's."""
        t, log = state.t, self._mpc_log
        try:
            plan = self.planner.plan(state, self.twist_at(t))
        except Exception as e:  # noqa: BLE001 - any exception is the planner's fault
            raise _CoreFault(exception_fault(t, "planner", e)) from e
        try:
            sol = self.mpc.solve(state, plan)
        except Exception as e:  # noqa: BLE001
            raise _CoreFault(exception_fault(t, "mpc", e)) from e
        self.link.add_plan(plan)
        self.link.add_forces(sol)
        log["mpc_t"].append(t)
        log["solve"].append(sol.solve_time_ms)
        log["total"].append(sol.total_time_ms)
        if sol.fallback:
            log["fallback_t"].append(t)

    def _apply(self, answer, t, faults):
        """The simulated Go2 takes the LowCmd answering its state and steps (or the trial faults)."""
        if answer is None:
            faults.append(Fault(t, "driver", "node_error", "the robot link sent no LowCmd for the state "
                                                          f"({self.link.bridge.status.message})"))
            return
        self.sim.set_command(answer)
        try:
            self.sim.step_control()
        except Exception as e:  # noqa: BLE001
            faults.append(exception_fault(t, "sim", e))

    def _run(self, progress, observer=None):
        from df_common.types import ERROR
        from df_driver.state_source import MocapSample

        sim, link, go2 = self.sim, self.link, self.go2
        limit = self.cfg.time_limit()
        ts, pos, quat, push = [], [], [], []
        log = self._mpc_log = {"mpc_t": [], "solve": [], "total": [], "fallback_t": []}
        cmd_t, ages, touchdowns, faults = [], [], [], []
        # touchdowns as the bag scorer places them (bag_scoring.touchdowns_from_bag): the recent true
        # base poses by time (the bag's /ground_truth/odom) and the measured joints at each change of
        # the measured contact flags, by the state's stamp (the driver's /joint_states and /foot_contacts)
        onsets, truth_poses, joints_at, was_contact = ContactOnsets(), {}, {}, None
        last_plan = None
        wall0 = time.perf_counter()
        while True:
            robot = sim.robot_state()
            truth = sim.true_state()
            t = as_stamped(robot.t)               # the time a node reads from the state's stamp
            imu = sim.imu()
            # what df_sim's node sends each tick: the LowState, and motion capture of the same stamp
            go2.publish_reading(robot, imu, sim.measured_torques())
            link.set_mocap(MocapSample(t, robot.position, robot.quaternion, robot.linear_velocity,
                                       robot.angular_velocity))
            ts.append(truth.t)
            pos.append(truth.position.copy())
            quat.append(truth.quaternion.copy())
            push.append(sim.push_force)
            if self.recorder is not None:
                self.recorder.maybe_capture(sim.data, truth.t)
            truth_poses[to_ns(truth.t)] = (truth.position.copy(), truth.quaternion.copy())
            status = sim.fall_status()
            if status.fallen or faults or truth.position[0] >= self.terrain.goal_x or truth.t >= limit:
                break
            try:
                tick = link.step(timeout=0.0)
            except _CoreFault as e:
                faults.append(e.fault)
                continue
            if tick is None:
                # the state of a tick already answered (with state latency, the first one comes again
                # while the sim steps): the link sent the same LowCmd again, and the simulated Go2
                # applies the answer it has, as through the nodes
                if observer is not None:
                    observer(sim, last_plan)     # the sim steps this tick too
                self._apply(go2.poll_answer(t), t, faults)
                continue
            state = tick.state
            if state is None:
                faults.append(Fault(t, "driver", "node_error", f"no robot state: {link.stats.last_state_problem}"))
                continue
            # touchdowns: the onsets of the measured flags (ContactOnsets) at their state's stamp, each
            # foot placed by that state's measured joints on the true base pose of that time, as the
            # bag scorer does, so that both paths count the same touchdowns
            stamp = to_ns(t)
            if not np.array_equal(state.foot_contact, was_contact):
                joints_at[stamp] = state.joint_positions.copy()
                was_contact = state.foot_contact.copy()
            for onset, leg in onsets.update(stamp, state.foot_contact):
                if onset in truth_poses:
                    feet = self.kinematics.foot_positions(*truth_poses[onset], joints_at[onset])
                    touchdowns.append((onset * 1e-9, leg, tuple(float(v) for v in feet[leg])))
            for history in (truth_poses, joints_at):
                for old in [k for k in history if k < stamp - TOUCHDOWN_HISTORY_NS]:
                    del history[old]
            if self.driver.status.level >= ERROR:
                faults.append(driver_fault(t, self.driver.status))
            cmd = tick.command
            if np.isfinite(cmd.forces_t):
                ages.append((t - cmd.forces_t) * 1e3)
            cmd_t.append(t)
            last_plan = tick.plan
            if observer is not None:
                observer(sim, tick.plan)     # each tick: the sim at t (before stepping), the plan applied
            self._apply(go2.poll_answer(t), t, faults)
            if progress is not None and len(ts) % 250 == 0:
                progress(truth.t, truth.position[0])
        mpc_t, solve, total, fallback_t = (log[k] for k in ("mpc_t", "solve", "total", "fallback_t"))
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
