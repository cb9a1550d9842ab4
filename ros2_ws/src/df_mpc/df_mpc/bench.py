"""df_mpc_bench: time and accuracy of the MPC on a rolling-horizon sequence of problems.

The problems come from a rigid-body closed loop (RigidBodySim + SimplePlanner + the MPC under
test) walking at 0.4 m/s with a trot (d = 0.5) and a walk (d = 0.75), swing time 0.15 s, under
random body pushes, so that friction or force bounds are active in a good share of them. Every
recorded problem (state, plan) is then solved again, in the same order, by a second MPC with tight
OSQP tolerances, and the applied forces u0 are compared.

    df_mpc_bench                         # horizons 10, 16, 20: a table
    df_mpc_bench --horizon 16 --json     # one JSON object
    df_mpc_bench --set osqp_eps_abs=1e-4 --set osqp_eps_rel=1e-4   # any MpcParameters field
"""

import argparse
import gc
import json
import sys
import time
from collections import Counter

import numpy as np

from df_common.gait import make_gait
from df_common.validation import parse_assignment
from df_mpc.centroidal_model import body_model_from_urdf
from df_mpc.closed_loop import ClosedLoop, SimplePlanner
from df_mpc.mpc import CentroidalMpc
from df_mpc.parameters import MpcParameters
from df_mpc.rigid_body_sim import Push, RigidBodySim

GAITS = (("trot", 0.5), ("walk", 0.75))
SPEED = 0.4          # [m/s] the paper table's middle speed
SWING_TIME = 0.15    # [s] df_planner's default swing time (config/df_planner.yaml)
TIGHT = dict(osqp_eps_abs=1e-9, osqp_eps_rel=1e-9, osqp_max_iter=1_000_000, max_solve_ms=1000.0,
             accept_inaccurate=False, osqp_check_termination=25)


def random_pushes(rng, duration, t0=0.5):
    """Pushes of 40-120 N for 0.05-0.2 s every 0.3-0.8 s, mostly sideways: hard enough that
    friction or force bounds are active in about 40 % of the problems, never a fall here."""
    pushes, t = [], t0
    while t < duration:
        heading = rng.choice([np.pi / 2, -np.pi / 2]) + rng.uniform(-0.6, 0.6)
        magnitude = rng.uniform(40.0, 120.0)
        length = rng.uniform(0.05, 0.2)
        pushes.append(Push(t, length, magnitude * np.array([np.cos(heading), np.sin(heading), 0.0])))
        t += length + rng.uniform(0.3, 0.8)
    return pushes


class CpuTimedMpc:
    """The MPC with each solve's CPU time (this thread's) recorded: a figure that the other jobs
    on a shared machine do not inflate, beside the wall-clock total_time_ms."""

    def __init__(self, mpc: CentroidalMpc):
        self.mpc = mpc
        self.cpu_ms = []

    def solve(self, state, plan):
        t0 = time.thread_time()
        sol = self.mpc.solve(state, plan)
        self.cpu_ms.append((time.thread_time() - t0) * 1e3)
        return sol

    def __getattr__(self, name):
        return getattr(self.mpc, name)


def record_problems(params: MpcParameters, body, iterations: int, rate_hz: float, seed: int, cpu_ms=None):
    """Run the closed loop; return the MPC problems it posed and the solutions it got."""
    rng = np.random.default_rng(seed)
    problems, solutions, falls = [], [], 0
    mpc = CpuTimedMpc(CentroidalMpc(params, body))
    per_gait = iterations // len(GAITS)
    for name, duty in GAITS:
        gait = make_gait(name, duty, SWING_TIME)
        done = 0
        while done < per_gait:
            planner = SimplePlanner(body, gait, params.horizon, params.dt, speed=SPEED)
            sim = RigidBodySim(body)
            sim.reset([0.0, 0.0, planner.height])
            loop = ClosedLoop(mpc, planner, sim, rate_hz)
            mpc.reset()
            duration = (per_gait - done) / rate_hz
            pushes = random_pushes(rng, duration)

            def keep(state, plan, sol):
                problems.append((state, plan))
                solutions.append(sol)

            steps = int(round(duration * rate_hz))
            for _ in range(steps):
                loop.run(1.0 / rate_hz, pushes=pushes, on_solve=keep)
                done += 1
                if abs(sim.rpy[0]) > 0.6 or abs(sim.rpy[1]) > 0.6 or abs(sim.base_position[2] - planner.height) > 0.12:
                    falls += 1       # toppled by a push: start that gait again
                    break
    if cpu_ms is not None:
        cpu_ms.extend(mpc.cpu_ms)
    return problems, solutions, mpc.fallback_count, falls


def _percentiles(values):
    v = np.asarray(values, dtype=float)
    return {"p50": float(np.percentile(v, 50)), "p95": float(np.percentile(v, 95)),
            "p99": float(np.percentile(v, 99)), "max": float(v.max())}


def active_constraints(forces, contact, params, tol=0.01):
    """Steps (N,) where a stance foot is on its friction pyramid or a normal-force bound (tol N)."""
    fz = forces[:, :, 2]
    on_bound = (np.abs(fz - params.f_min) < tol) | (np.abs(fz - params.f_max) < tol) \
        | (np.abs(np.abs(forces[:, :, 0]) - params.mu * fz) < tol) \
        | (np.abs(np.abs(forces[:, :, 1]) - params.mu * fz) < tol)
    return np.any(on_bound & contact, axis=1)


def bench_horizon(horizon: int, iterations: int = 600, rate_hz: float = 125.0, seed: int = 1,
                  overrides: dict = None, body=None) -> dict:
    """The benchmark of one horizon: the closed loop's own solves timed, then the same problems
    solved tight for the u0 error and the share of problems with active constraints."""
    body = body if body is not None else body_model_from_urdf()
    params = MpcParameters(**{**dict(horizon=horizon), **(overrides or {})})
    gc.collect()
    cpu_ms = []
    problems, solutions, fallbacks, falls = record_problems(params, body, iterations, rate_hz, seed, cpu_ms)
    tight, _ = replay(MpcParameters(**{**params.__dict__, **TIGHT}), body, problems)
    probe = CentroidalMpc(params, body)
    errors, active, active_u0 = [], 0, 0
    for (state, plan), sol, ref in zip(problems, solutions, tight):
        errors.append(float(np.max(np.linalg.norm(sol.forces[0] - ref.forces[0], axis=1))))
        steps = active_constraints(ref.forces, probe.linearize(state, plan).contact, params)
        active += bool(steps.any())
        active_u0 += bool(steps[0])
    return {
        "horizon": horizon,
        "total_ms": _percentiles([s.total_time_ms for s in solutions]),
        "solve_ms": _percentiles([s.solve_time_ms for s in solutions]),
        "total_cpu_ms": _percentiles(cpu_ms),
        "u0_error_N": {"p50": float(np.percentile(errors, 50)), "p99": float(np.percentile(errors, 99)),
                       "max": float(np.max(errors))},
        "active_fraction": active / len(problems),
        "fallbacks": int(fallbacks),
        "problems": len(problems),
        "iterations": _percentiles([s.iterations for s in solutions]),
        "active_u0_fraction": active_u0 / len(problems),
        "statuses": dict(Counter(s.status for s in solutions)),
        "falls": int(falls),
        "tight_iterations_p50": float(np.percentile([s.iterations for s in tight], 50)),
        "rate_hz": rate_hz,
        "osqp": {k: v for k, v in params.__dict__.items() if k.startswith("osqp") or k == "max_solve_ms"},
    }


def replay(params: MpcParameters, body, problems, cpu_ms=None):
    """Solve a recorded sequence of problems in order with a fresh MPC (warm starts as in use)."""
    mpc = CpuTimedMpc(CentroidalMpc(params, body))
    out = []
    for state, plan in problems:
        if state.t == 0.0:
            mpc.reset()
        out.append(mpc.solve(state, plan))
    if cpu_ms is not None:
        cpu_ms.extend(mpc.cpu_ms)
    return out, mpc.fallback_count


def tolerance_study(horizon: int = 16, iterations: int = 600, rate_hz: float = 125.0, seed: int = 1,
                    candidates=None, body=None):
    """One recorded problem sequence (closed loop with the default MPC), solved by each candidate
    OSQP setting; u0 error against the tight solve of the same problems."""
    body = body if body is not None else body_model_from_urdf()
    base = MpcParameters(horizon=horizon)
    problems, _, _, _ = record_problems(base, body, iterations, rate_hz, seed)
    tight, _ = replay(MpcParameters(**{**base.__dict__, **TIGHT}), body, problems)
    reference = np.array([s.forces[0] for s in tight])
    candidates = candidates or [dict(osqp_eps_abs=e, osqp_eps_rel=e, osqp_scaling=s)
                                for s in (0, 3, 10) for e in (1e-3, 3e-4, 1e-4, 5e-5)]
    rows = []
    for cand in candidates:
        params = MpcParameters(**{**base.__dict__, "max_solve_ms": 1000.0, **cand})
        cpu = []
        sols, fallbacks = replay(params, body, problems, cpu)
        err = np.max(np.linalg.norm(np.array([s.forces[0] for s in sols]) - reference, axis=2), axis=1)
        rows.append({"settings": cand, "iterations": _percentiles([s.iterations for s in sols]),
                     "solve_ms": _percentiles([s.solve_time_ms for s in sols]),
                     "total_ms": _percentiles([s.total_time_ms for s in sols]), "total_cpu_ms": _percentiles(cpu),
                     "u0_error_N": _percentiles(err), "fallbacks": fallbacks})
    return rows


def _parse_overrides(items):
    out = {}
    names = MpcParameters.__dataclass_fields__
    for item in items or []:
        form = f"NAME=VALUE with NAME one of {sorted(names)}"
        try:
            key, value = parse_assignment(item, form)
        except ValueError as e:
            raise SystemExit(str(e)) from None
        if key not in names:
            raise SystemExit(f"--set takes {form}, got {item!r}")
        out[key] = tuple(value) if isinstance(value, list) else value
    return out


HEADER = ("  N  runs | total ms p50    p95    p99    max | cpu ms p99 | solve ms p50   p99 | iters p50 p99 |"
          " u0 err N p99    max | active | fallbacks")


def _row(r):
    t, s, e, it = r["total_ms"], r["solve_ms"], r["u0_error_N"], r["iterations"]
    return (f"{r['horizon']:>3} {r['problems']:>5} |    "
            f"{t['p50']:6.2f} {t['p95']:6.2f} {t['p99']:6.2f} {t['max']:6.2f} |"
            f"     {r['total_cpu_ms']['p99']:6.2f} |      {s['p50']:6.2f} {s['p99']:5.2f} |    "
            f"{it['p50']:5.0f} {it['p99']:3.0f} |"
            f"        {e['p99']:6.3f} {e['max']:6.3f} |   {r['active_fraction']:4.2f} | {r['fallbacks']:9d}")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--horizon", type=int, help="one horizon (default: 10, 16 and 20)")
    parser.add_argument("--json", action="store_true", help="one JSON object per horizon")
    parser.add_argument("--iterations", type=int, default=600, help="MPC problems per horizon (default 600)")
    parser.add_argument("--rate", type=float, default=125.0, help="MPC rate of the closed loop [Hz] (the stack: 125)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--set", action="append", metavar="NAME=VALUE", help="override an MpcParameters field")
    parser.add_argument("--tolerance-study", action="store_true",
                        help="solve one recorded sequence with several OSQP tolerances (docs/mpc.md)")
    args = parser.parse_args(argv)
    if args.tolerance_study:
        for row in tolerance_study(args.horizon or 16, args.iterations, args.rate, args.seed):
            if args.json:
                print(json.dumps(row))
            else:
                it, t, c, e = row["iterations"], row["total_ms"], row["total_cpu_ms"], row["u0_error_N"]
                print(f"{json.dumps(row['settings'])}: iterations p50 {it['p50']:.0f} p99 {it['p99']:.0f} | "
                      f"total ms p50 {t['p50']:.2f} p99 {t['p99']:.2f} | cpu ms p99 {c['p99']:.2f} | "
                      f"u0 error N p50 {e['p50']:.3f} p99 {e['p99']:.3f} max {e['max']:.3f}")
            sys.stdout.flush()
        return
    overrides = _parse_overrides(args.set)
    try:
        MpcParameters(**overrides)
    except ValueError as e:
        raise SystemExit(f"--set: {e}")
    horizons = [args.horizon] if args.horizon else [10, 16, 20]
    body = body_model_from_urdf()
    if not args.json:
        print(HEADER)
    for n in horizons:
        r = bench_horizon(n, args.iterations, args.rate, args.seed, overrides, body)
        print(json.dumps(r) if args.json else _row(r))
        sys.stdout.flush()


if __name__ == "__main__":
    main()
