"""Where a fast-path tick goes: CPU time per call of each core over one full trial.

    python scripts/fast_path_tick_costs.py [--gait trot --duty-factor 0.75 --speed 0.4 --seed 0 --push paper]

Wraps the cores' entry points of one df_bringup.fast_loop.LockstepTrial with CPU-time counters
(time.thread_time_ns, which other processes on the machine inflate little) and prints one JSON
line: per core the calls, the mean and p99 CPU us per call and the share of the whole loop."""

import argparse
import json
import time

import numpy as np

from df_bringup.fast_loop import LockstepTrial
from df_bringup.trial_config import TrialConfig


def timed(record, fn):
    def wrapper(*args, **kwargs):
        t0 = time.thread_time_ns()
        try:
            return fn(*args, **kwargs)
        finally:
            record.append(time.thread_time_ns() - t0)
    return wrapper


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gait", default="trot")
    ap.add_argument("--duty-factor", type=float, default=0.75)
    ap.add_argument("--speed", type=float, default=0.4)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--push", default="paper")
    a = ap.parse_args()
    trial = LockstepTrial(TrialConfig(gait=a.gait, duty_factor=a.duty_factor, speed=a.speed, seed=a.seed,
                                      push=a.push))
    records = {}
    for core, obj, name in (("sim.step_control", trial.sim, "step_control"),
                            ("sim.set_command", trial.sim, "set_command"),
                            ("state_source.update", trial.state_source, "update"),
                            ("planner.plan", trial.planner, "plan"),
                            ("mpc.solve", trial.mpc, "solve"),
                            ("driver.step", trial.driver, "step"),
                            # the Go2 link's frames (the fast path runs the nodes' robot link and simulated Go2)
                            ("go2.publish_reading (LowState out)", trial.go2, "publish_reading"),
                            ("go2.poll_answer (LowCmd in)", trial.go2, "poll_answer"),
                            ("bridge.on_low_state (LowState read)", trial.link.bridge, "on_low_state"),
                            ("bridge.step (gating, LowCmd built)", trial.link.bridge, "step")):
        records[core] = []
        setattr(obj, name, timed(records[core], getattr(obj, name)))
    wall, cpu = time.perf_counter(), time.thread_time_ns()
    result, trace = trial.run()
    wall, cpu = time.perf_counter() - wall, (time.thread_time_ns() - cpu) * 1e-3
    ticks = len(trace.t)
    out = {"trial": f"{a.gait} {a.duty_factor} {a.speed} seed {a.seed} push {a.push}", "outcome": result["outcome"],
           "sim_s": round(float(trace.t[-1]), 3), "ticks": ticks, "wall_s": round(wall, 2),
           "cpu_s": round(cpu * 1e-6, 2), "cpu_us_per_tick": round(cpu / ticks, 1),
           "cpu_realtime_factor": round(float(trace.t[-1]) / (cpu * 1e-6), 3)}
    accounted = 0.0
    for core, rec in records.items():
        us = np.array(rec) * 1e-3
        accounted += us.sum()
        out[core] = {"calls": len(us), "mean_us": round(float(us.mean()), 1),
                     "p99_us": round(float(np.percentile(us, 99)), 1),
                     "us_per_tick": round(float(us.sum()) / ticks, 1), "share": round(float(us.sum()) / cpu, 3)}
    out["loop_rest"] = {"us_per_tick": round((cpu - accounted) / ticks, 1), "share": round(1 - accounted / cpu, 3)}
    print(json.dumps(out))


if __name__ == "__main__":
    main()
