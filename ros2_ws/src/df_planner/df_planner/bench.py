"""df_planner_bench: time FootstepPlanner.plan() on the beam scene.

A kinematic robot walks the beam at the commanded speed (standing joints, small lateral and
velocity perturbations, positions wrapping back to the start platform), one plan per 10 ms of
sim time. Prints {"plan_ms": {"p50", "p99", "max"}, ...} with --json: wall time per plan() call,
and the same in CPU time of the calling thread ("plan_cpu_ms", which a machine shared with other
work does not inflate).
"""

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from df_common.go2_model import standing_configuration
from df_common.rotations import rpy_to_quat
from df_common.terrain import beam_map_data, load_map, parse_map
from df_common.types import RobotState

from df_planner.parameters import PlannerParameters
from df_planner.planner import FootstepPlanner


def _terrain(path):
    if path:
        return load_map(path)
    default = Path("maps/beam_0.15.yaml")
    return load_map(default) if default.is_file() else parse_map(beam_map_data(0.15), "beam_0.15 (generated)")


def _figures(values):
    arr = np.asarray(values)
    return {"p50": round(float(np.percentile(arr, 50)), 4), "p99": round(float(np.percentile(arr, 99)), 4),
            "max": round(float(arr.max()), 4)}


def run(gait="trot", duty_factor=0.5, speed=0.5, horizon=16, ticks=3000, map_path=None, seed=0):
    terrain = _terrain(map_path)
    params = PlannerParameters(gait=gait, duty_factor=duty_factor, horizon=horizon)
    planner = FootstepPlanner(terrain, params)
    q_stand = standing_configuration(planner.kinematics.model)
    rng = np.random.default_rng(seed)
    rate = 100.0
    x = terrain.start.x
    times, cpu = [], []
    warmup = 50
    for i in range(ticks + warmup):
        t = i / rate
        x += speed / rate
        if x > 3.5:
            x = -0.5
        y = 0.01 * math.sin(0.7 * t)
        yaw = 0.03 * math.sin(0.5 * t)
        state = RobotState(
            t, np.array([x, y, q_stand[2] + 0.3]), rpy_to_quat((0.0, 0.0, yaw)),
            np.array([speed + 0.05 * rng.standard_normal(), 0.03 * rng.standard_normal(), 0.0]),
            np.zeros(3), q_stand[7:] + 0.02 * rng.standard_normal(12), np.zeros(12))
        c0 = time.thread_time()
        t0 = time.perf_counter()
        planner.plan(state, (speed, 0.0, 0.0))
        elapsed = time.perf_counter() - t0
        c1 = time.thread_time()
        if i >= warmup:
            times.append(elapsed * 1e3)
            cpu.append((c1 - c0) * 1e3)
    return {
        "plan_ms": _figures(times),
        "plan_cpu_ms": _figures(cpu),
        "config": {"map": terrain.name, "gait": gait, "duty_factor": duty_factor, "speed": speed,
                   "horizon": horizon, "dt": params.dt, "ticks": ticks,
                   "clipped_footholds": planner.clipped_footholds},
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    ap.add_argument("--gait", default="trot")
    ap.add_argument("--duty-factor", type=float, default=0.5)
    ap.add_argument("--speed", type=float, default=0.5)
    ap.add_argument("--horizon", type=int, default=16)
    ap.add_argument("--ticks", type=int, default=3000)
    ap.add_argument("--map", default=None, help="maps/*.yaml (default maps/beam_0.15.yaml or the generated layout)")
    args = ap.parse_args(argv)
    try:
        out = run(args.gait, args.duty_factor, args.speed, args.horizon, args.ticks, args.map)
    except ValueError as e:
        print(f"df_planner_bench: {e}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(out))
    else:
        pm, pc = out["plan_ms"], out["plan_cpu_ms"]
        print(f"plan() on {out['config']['map']}, {args.gait} d={args.duty_factor}, {args.speed} m/s, "
              f"horizon {args.horizon}, {args.ticks} ticks: p50 {pm['p50']:.3f} ms, "
              f"p99 {pm['p99']:.3f} ms, max {pm['max']:.3f} ms (CPU p50 {pc['p50']:.3f}, p99 {pc['p99']:.3f} ms)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
