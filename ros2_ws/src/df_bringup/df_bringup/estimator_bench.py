"""df_estimator_bench: df_driver's state estimator against MuJoCo's ground truth over a beam crossing.

The trial runs on the one-process fast path (df_bringup.fast_loop), the controller on the trial's
state source (motion capture by default); every control tick the estimator is fed the robot's
sensors as df_sim reads them (`sensor_reading` below: float64, before the LowState's float32
rounding): the IMU (orientation, body gyro, body specific force), the joint encoders and the
foot-force sensors, with the trial variation's noise, biases, flicker and latency
(df_sim.variation.SensorModel; levels and sources: docs/sim.md, "Trial variation";
`--no-variation`: exact sensors). It prints

    {"drift_m": {"x", "y", "z"}, "yaw_drift_deg", "velocity_rms_mps", "tick_us": {"p50", "p99"}, ...}

drift: estimate minus truth at the end of the trial, both at the time of the state the estimate
is of (the readings come with the trial's latency; the estimator is reset to the true start pose,
the odom frame = the world at the start); velocity RMS of |v_est - v_true| over every tick;
tick: wall time of one `StateEstimator.update` inside the loop (and its CPU time, `tick_cpu_us`).
"""

import argparse
import cProfile
import io
import math
import pstats
import sys
import time

import numpy as np

from df_common.bench_output import add_json_flag, print_figures
from df_common.loop_timing import as_stamped, to_ns
from df_common.rotations import quat_to_rpy, wrap_angle

from df_bringup.trial_config import TrialConfig


def sensor_reading(t: float, state, imu, torques):
    """What the simulated robot's sensors say at t, as a MeasuredState (df_driver.go2_bridge_core)
    and a MocapSample: df_sim's readings in float64, before the LowState's float32 and int16 fields
    round them (the stack itself reads them through the LowState, on every path)."""
    from df_driver.go2_bridge_core import MeasuredState
    from df_driver.state_source import MocapSample

    measured = MeasuredState(t=t, tick=0, joint_positions=state.joint_positions,
                             joint_velocities=state.joint_velocities, joint_torques=torques,
                             quaternion=imu.orientation, gyroscope=imu.angular_velocity,
                             accelerometer=imu.linear_acceleration, foot_force=state.foot_forces[:, 2].copy(),
                             foot_contact=state.foot_contact)
    mocap = MocapSample(t, state.position, state.quaternion, state.linear_velocity, state.angular_velocity)
    return measured, mocap


def run(cfg: TrialConfig, estimator_overrides: dict = None, profile: int = 0):
    from df_bringup.fast_loop import run_fast_trial
    from df_common.go2_model import load_pinocchio_model
    from df_common.validation import build_dataclass
    from df_driver.state_estimator import StateEstimator, StateEstimatorParameters

    params = build_dataclass(StateEstimatorParameters, {**_yaml_defaults(), **(estimator_overrides or {})}, strict=True)
    model = load_pinocchio_model()
    estimator = StateEstimator(params, model)
    truths = {}                # state time [ns] -> the true state then: what the delayed readings are of
    variation = []
    log = {"t": [], "p_est": [], "p_true": [], "v_est": [], "v_true": [], "yaw_est": [], "yaw_true": [],
           "wall_ns": [], "cpu_ns": [], "levels": [], "still": [], "slipping": []}
    inputs = []
    first_error = []

    def observer(sim, plan):
        now = sim.true_state()
        truths[to_ns(now.t)] = now
        robot = sim.robot_state()
        t, key = as_stamped(robot.t), to_ns(robot.t)
        truth = truths[key]
        for old in [k for k in truths if k < key]:
            del truths[old]
        m, _ = sensor_reading(t, robot, sim.imu(), sim.measured_torques())
        reading = (m.quaternion, m.gyroscope, m.accelerometer, m.joint_positions, m.joint_velocities, m.foot_force)
        if not log["t"]:
            variation.append(sim.variation)
            estimator.reset(t, position=truth.position, quaternion=truth.quaternion)
        c0, w0 = time.thread_time_ns(), time.perf_counter_ns()
        est = estimator.update(t, *reading, plan)
        w1, c1 = time.perf_counter_ns(), time.thread_time_ns()
        if profile:
            inputs.append((t, *reading, plan))
        log["wall_ns"].append(w1 - w0)
        log["cpu_ns"].append(c1 - c0)
        log["t"].append(t)
        log["p_est"].append(est.position)
        log["p_true"].append(truth.position.copy())
        log["v_est"].append(est.linear_velocity)
        log["v_true"].append(truth.linear_velocity.copy())
        log["yaw_est"].append(quat_to_rpy(est.quaternion)[2])
        log["yaw_true"].append(quat_to_rpy(truth.quaternion)[2])
        status = estimator.status
        log["levels"].append(status.level)
        log["still"].append(estimator.still)
        log["slipping"].append(bool(estimator.slipping.any()))
        if status.level >= 2 and not first_error:
            first_error.append((truth.t, status.message))

    score, _ = run_fast_trial(cfg, observer=observer)
    p_est, p_true = np.array(log["p_est"]), np.array(log["p_true"])
    v_err = np.array(log["v_est"]) - np.array(log["v_true"])
    wall_us, cpu_us = np.array(log["wall_ns"]) / 1e3, np.array(log["cpu_ns"]) / 1e3
    drift = p_est[-1] - p_true[-1]
    yaw_drift = math.degrees(wrap_angle(log["yaw_est"][-1] - log["yaw_true"][-1]))
    horizontal = np.linalg.norm((p_est - p_true)[:, 0:2], axis=1)
    result = {
        "drift_m": {"x": round(float(drift[0]), 4), "y": round(float(drift[1]), 4), "z": round(float(drift[2]), 4)},
        "yaw_drift_deg": round(yaw_drift, 3),
        "velocity_rms_mps": round(float(np.sqrt((v_err ** 2).sum(axis=1).mean())), 4),
        "tick_us": {"p50": round(float(np.percentile(wall_us, 50)), 1),
                    "p99": round(float(np.percentile(wall_us, 99)), 1)},
        "tick_cpu_us": {"p50": round(float(np.percentile(cpu_us, 50)), 1),
                        "p99": round(float(np.percentile(cpu_us, 99)), 1)},
        "max_horizontal_error_m": round(float(horizontal.max()), 4),
        "velocity_rms_per_axis_mps": [round(float(x), 4) for x in np.sqrt((v_err ** 2).mean(axis=0))],
        "distance_m": round(float(np.linalg.norm(p_true[-1, 0:2] - p_true[0, 0:2])), 3),
        "duration_s": round(float(log["t"][-1] - log["t"][0]), 3),
        "ticks": len(log["t"]),
        "trial_outcome": score.get("outcome"),
        # the states' own spacing (with state latency the first state comes twice: t[1] - t[0] is 0)
        "still_s": round(float(np.sum(log["still"])) * float(np.median(np.diff(log["t"]))), 3),
        "slip_ticks": int(np.sum(log["slipping"])),
        "learnt_gyro_bias": [round(float(x), 5) for x in estimator.gyro_bias],
        "true_gyro_bias": [round(float(x), 5) for x in variation[0].gyro_bias],
        "estimator_status": {"level": estimator.status.level, "message": estimator.status.message},
        "first_error": ({"t": round(first_error[0][0], 3), "message": first_error[0][1]} if first_error else None),
        "trial": {"map": cfg.map, "gait": cfg.gait, "duty_factor": cfg.duty_factor, "speed": cfg.speed,
                  "seed": cfg.seed, "variation": cfg.variation},
        "latency_ticks": variation[0].latency_ticks,
        "estimator_overrides": estimator_overrides or {},
    }
    if profile:
        result["profile"] = _profile(params, model, inputs, profile)
    return result


def _yaml_defaults() -> dict:
    """The estimator's block of df_driver's config file (driver_node's state_estimator)."""
    import yaml

    from df_bringup.trial_config import share_config

    values = yaml.safe_load(share_config("df_driver", "df_driver.yaml").read_text())
    return values["driver_node"]["ros__parameters"]["state_estimator"]


def _profile(params, model, inputs, top):
    """Replay the trial's sensor readings through a fresh estimator under cProfile."""
    from df_driver.state_estimator import StateEstimator

    est = StateEstimator(params, model)
    est.reset(inputs[0][0])
    prof = cProfile.Profile()
    prof.enable()
    for args in inputs:
        est.update(*args)
    prof.disable()
    out = io.StringIO()
    pstats.Stats(prof, stream=out).sort_stats("tottime").print_stats(top)
    print(out.getvalue(), file=sys.stderr)
    stats = pstats.Stats(prof).stats
    n = len(inputs)
    rows = sorted(((v[2], k) for k, v in stats.items()), reverse=True)[:top]
    return [{"function": f"{k[0].rsplit('/', 1)[-1]}:{k[1]}({k[2]})", "tottime_us_per_tick": round(tt / n * 1e6, 2)}
            for tt, k in rows]


def main(argv=None):
    ap = argparse.ArgumentParser(prog="df_estimator_bench", description=__doc__.split("\n\n")[0])
    add_json_flag(ap)
    ap.add_argument("--map", default="maps/beam_0.15.yaml")
    ap.add_argument("--gait", default="trot")
    ap.add_argument("--duty-factor", type=float, default=0.75)
    ap.add_argument("--speed", type=float, default=0.4)
    ap.add_argument("--seed", type=int, default=0, help="trial seed: the trial variation and sensor noise it draws")
    ap.add_argument("--no-variation", action="store_true",
                    help="no trial variation: exact sensors without latency (and the nominal start, friction, mass)")
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                    help="override an estimator parameter (YAML value), e.g. --set foot_radius=0")
    ap.add_argument("--profile", type=int, default=0, metavar="N",
                    help="replay the readings under cProfile and report the N costliest functions")
    args = ap.parse_args(argv)
    import yaml

    overrides = {}
    for item in args.set:
        name, _, value = item.partition("=")
        overrides[name] = yaml.safe_load(value)
    cfg = TrialConfig(map=args.map, gait=args.gait, duty_factor=args.duty_factor, speed=args.speed, seed=args.seed,
                      variation=not args.no_variation)
    result = run(cfg, overrides, profile=args.profile)
    print_figures(result, args.json, _summary)
    return 0


def _summary(result) -> str:
    d = result["drift_m"]
    return (f"drift x {d['x']:+.4f} y {d['y']:+.4f} z {d['z']:+.4f} m, yaw {result['yaw_drift_deg']:+.3f} deg, "
            f"velocity RMS {result['velocity_rms_mps']:.4f} m/s, tick p50 {result['tick_us']['p50']} us "
            f"p99 {result['tick_us']['p99']} us over {result['distance_m']} m")


if __name__ == "__main__":
    raise SystemExit(main())
