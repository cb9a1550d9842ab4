"""Which seeds' pushes exceed what the feet on a beam can hold: for each seed, the largest roll
moment a push of the trial's protocol puts on the robot about the beam's axis, held for at least
--min-hold seconds, beside the outcomes of a campaign's rows (docs/results/README.md, "Which pushes
fell the robot").

A push (F, tau) on the trunk's centre of mass, held while the feet stand, tips the robot about the
beam's axis (world x) by M = tau_x - h F_y (h: the CoM's height over the feet; the feet's lateral
reaction -F_y acts h below the CoM). Two feet at +-w from the axis, each pushing at least f_min,
hold at most (m g - 2 f_min) w with the CoM over the axis: about 6.9 N m for the Go2 on the 0.15 m
beam (m g 158 N, w 0.05 m, f_min 10.4 N); the script prints it and how many seeds exceed it.

The pushes are drawn by df_sim's own PushGenerator from the trial's sim parameters
(df_bringup.trial_config.sim_parameters), so they are the trial's pushes to the sample.

    python scripts/push_severity.py --seeds 0 20 --rows docs/results/pushes_trials.jsonl
"""

import argparse
import dataclasses
import json

import numpy as np

from df_bringup.trial_config import TrialConfig, node_parameters, sim_parameters
from df_mpc.centroidal_model import body_model_from_urdf
from df_sim.disturbances import PushGenerator


def worst_moment(seed: int, cfg: TrialConfig, height: float, min_hold: float, duration: float, dt: float = 0.002):
    """(|M| [N m], time after release [s], hold [s]) of the push with the largest roll moment held
    for at least min_hold, with the envelope applied."""
    pushes = PushGenerator(sim_parameters(dataclasses.replace(cfg, seed=seed)))   # reset to the seed, t = 0
    segments = {}                      # push number: [start, end, largest |M|] (the envelope grows)
    for t in np.arange(0.0, duration, dt):
        force, torque = pushes.wrench(float(t))
        moment = abs(float(torque[0]) - height * float(force[1]))
        seg = segments.setdefault(pushes.pushes_drawn, [float(t), float(t), 0.0])
        seg[1], seg[2] = float(t) + dt, max(seg[2], moment)
    held = [(m, start, end - start) for start, end, m in segments.values() if end - start >= min_hold]
    return max(held) if held else (0.0, 0.0, 0.0)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, nargs=2, default=(0, 20), metavar=("FIRST", "END"))
    ap.add_argument("--push-force", type=float, default=25.0, help="largest push force [N] (the paper's 25)")
    ap.add_argument("--height", type=float, default=0.28, help="CoM height over the feet [m]")
    ap.add_argument("--min-hold", type=float, default=0.15, help="pushes held at least this long [s]")
    ap.add_argument("--duration", type=float, default=14.0, help="seconds after release [s]")
    ap.add_argument("--stance", type=float, default=0.05,
                    help="stance feet at +-this from the axis [m] (df_planner: 0.05 on 0.15 m, 0.025 on 0.10 m)")
    ap.add_argument("--rows", help="a campaign's _trials.jsonl: its outcomes per seed beside the moments")
    a = ap.parse_args(argv)
    cfg = TrialConfig(map="maps/beam_0.15.yaml", push="paper", push_force=a.push_force)
    outcomes = {}
    if a.rows:
        with open(a.rows) as f:
            for line in f:
                r = json.loads(line)
                outcomes.setdefault(int(r["seed"]), {})[f"{r['gait']} {r['duty_factor']}"] = r["outcome"]
    cells = sorted({c for o in outcomes.values() for c in o})
    print("seed | largest held roll moment N m | at s | held s" + "".join(f" | {c}" for c in cells))
    above = 0
    body, f_min = body_model_from_urdf(), float(node_parameters("df_mpc")["f_min"])
    capacity = (body.mass * body.gravity - 2.0 * f_min) * a.stance
    for seed in range(*a.seeds):
        m, t, hold = worst_moment(seed, cfg, a.height, a.min_hold, a.duration)
        above += m > capacity
        marks = "".join(f" | {outcomes.get(seed, {}).get(c, '-')}" for c in cells)
        print(f"{seed} | {m:.2f} | {t:.1f} | {hold:.2f}{marks}")
    print(f"two feet at +-{a.stance} m with f_min {f_min:g} N hold (m g - 2 f_min) w = {capacity:.2f} N m "
          f"(m {body.mass:.2f} kg); seeds with a push above it held {a.min_hold:g} s or more: "
          f"{above} of {len(range(*a.seeds))}")


if __name__ == "__main__":
    main()
