"""df_push_tuning: the controller against the paper's pushes on the fast path, on a tuning set of
seeds (100.. by default; campaigns report on seeds 0.., `df_campaign pushes`).

  df_push_tuning evaluate [--set df_mpc.f_min=5 df_planner.body_height_offset=-0.03 ...]
                          [--seeds 100 106] [--gaits walk:0.75 trot:0.75] [--speed 0.3]
  df_push_tuning tune --trials 8 [--seeds 100 104] [--gaits ...] [--storage sqlite:///tuning.db]

Each trial pushes with the paper's protocol (25 N, 3 N m, df_bringup.trial_config) on the 0.15 m
beam. evaluate prints one JSON line for one parameter set: crossings, trials, the mean fraction of
the course walked, the rows. tune searches SPACE with Optuna (TPE, seeded, after 4 random
trials), maximizing crossings + that fraction (a tie-break), and prints the best set beside the
config's own (config_values: run `evaluate` with no --set on the same seeds for its score).
Values go in as config overrides of one trial (fast_loop.LockstepTrial's `overrides`), never
written to the config files; df_mpc.roll_weight / df_mpc.y_weight set entries of state_weights."""

import argparse
import json
import sys
import time

from df_bringup.trial_config import TrialConfig
from df_common.validation import parse_assignment

# (package, parameter, low, high, log scale): what the tuner may change.
SPACE = (
    ("df_mpc", "f_min", 0.0, 15.0, False),
    ("df_mpc", "disturbance_time_constant", 0.02, 0.2, True),
    ("df_mpc", "roll_weight", 0.1, 5.0, True),
    ("df_mpc", "y_weight", 5.0, 80.0, True),
    ("df_planner", "body_height_offset", -0.05, 0.0, False),
    ("df_planner", "lateral_position_gain", 0.0, 0.6, False),
)
DEFAULT_GAITS = (("walk", 0.75), ("trot", 0.75))
STATE_WEIGHT_INDEX = {"roll_weight": 0, "y_weight": 4}     # BODY_STATE_FIELDS order


def overrides_from(values: dict) -> dict:
    """{package: {parameter: value}} for LockstepTrial from {"pkg.param": value}; the MPC's
    roll_weight / y_weight become its state_weights entries."""
    from df_bringup.trial_config import node_parameters

    out = {}
    weights = None
    for key, v in values.items():
        pkg, name = key.split(".", 1)
        if pkg == "df_mpc" and name in STATE_WEIGHT_INDEX:
            if weights is None:
                weights = list(node_parameters("df_mpc")["state_weights"])
            weights[STATE_WEIGHT_INDEX[name]] = float(v)
            continue
        out.setdefault(pkg, {})[name] = v
    if weights is not None:
        out.setdefault("df_mpc", {})["state_weights"] = tuple(weights)
    return out


def _trial(job):
    """One pushed trial of the tuning set (a worker process's unit): (gait, d, seed, result)."""
    from df_bringup.fast_loop import run_fast_trial

    g, d, seed, speed, beam, overrides = job
    # the start offsets are the sim's trial variation of the seed, as in the campaigns
    cfg = TrialConfig(map=beam, gait=g, duty_factor=d, speed=speed, seed=seed, push="paper")
    result, _ = run_fast_trial(cfg, overrides=overrides)
    terrain = cfg.terrain()
    return g, d, seed, result, terrain.goal_x - terrain.start.x


def evaluate(values: dict, seeds, gaits, speed: float = 0.3, beam: str = "maps/beam_0.15.yaml", log=None,
             jobs: int = 1):
    """(crossed, trials, mean distance fraction, rows) of one parameter set; `jobs` trials at once
    (worker processes: each trial is a whole simulation, independent of the others)."""
    overrides = overrides_from(values)
    work = [(g, d, seed, speed, beam, overrides) for g, d in gaits for seed in seeds]
    if jobs > 1:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(max_workers=jobs) as pool:
            done = list(pool.map(_trial, work))
    else:
        done = [_trial(job) for job in work]
    rows, crossed, frac = [], 0, 0.0
    for g, d, seed, result, course in done:
        ok = result["outcome"] == "crossed"
        crossed += ok
        frac += 1.0 if ok else min(1.0, result.get("distance_m", 0.0) / course)
        rows.append(dict(gait=g, duty_factor=d, seed=seed, outcome=result["outcome"], reason=result["reason"],
                         distance_m=result.get("distance_m")))
        if log:
            log(f"  {g} {d} seed {seed}: {result['outcome']} {result['reason']}")
    n = len(rows)
    return crossed, n, frac / max(n, 1), rows


def parse_set(items) -> dict:
    """PACKAGE.PARAMETER=VALUE items as {"PACKAGE.PARAMETER": value} (df_common.validation.parse_assignment)."""
    out = {}
    for item in items or []:
        key, value = parse_assignment(item, "PACKAGE.PARAMETER=VALUE")
        if "." not in key:
            raise ValueError(f"--set takes PACKAGE.PARAMETER=VALUE, got {item!r}")
        out[key] = value
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(prog="df_push_tuning", description=__doc__.split("\n\n")[0])
    ap.add_argument("mode", choices=("evaluate", "tune"))
    ap.add_argument("--set", nargs="*", default=[], metavar="PKG.PARAM=VALUE", help="parameter values")
    ap.add_argument("--seeds", type=int, nargs=2, default=(100, 106), metavar=("FIRST", "END"),
                    help="seeds FIRST..END-1 (the tuning set; default 100 106)")
    ap.add_argument("--gaits", nargs="+", default=[f"{g}:{d}" for g, d in DEFAULT_GAITS], metavar="GAIT:D")
    ap.add_argument("--speed", type=float, default=0.3)
    ap.add_argument("--trials", type=int, default=8, help="tune: Optuna trials")
    ap.add_argument("--storage", default=None, help="tune: Optuna storage URL (default in memory)")
    ap.add_argument("--jobs", type=int, default=1, help="trials at once (worker processes; 2 uses both cores here)")
    a = ap.parse_args(argv)
    gaits = [(g.split(":")[0], float(g.split(":")[1])) for g in a.gaits]
    seeds = range(*a.seeds)
    log = lambda s: print(s, file=sys.stderr, flush=True)   # noqa: E731
    t0 = time.monotonic()
    if a.mode == "evaluate":
        values = parse_set(a.set)
        ok, n, frac, rows = evaluate(values, seeds, gaits, a.speed, log=log, jobs=a.jobs)
        print(json.dumps(dict(values=values, crossed=ok, trials=n, distance_fraction=round(frac, 3),
                              wall_s=round(time.monotonic() - t0, 1), rows=rows)))
        return 0
    print(json.dumps(dict(tune(a.trials, seeds, gaits, a.speed, a.storage, log, a.jobs), config=config_values())))
    return 0


def config_values() -> dict:
    """SPACE's parameters at their config-file values."""
    from df_bringup.trial_config import node_parameters

    out = {}
    for pkg, name, _, _, _ in SPACE:
        params = node_parameters(pkg)
        out[f"{pkg}.{name}"] = float(params["state_weights"][STATE_WEIGHT_INDEX[name]]
                                     if name in STATE_WEIGHT_INDEX else params.get(name, 0.0))
    return out


def tune(n_trials: int, seeds, gaits, speed: float, storage=None, log=print, jobs: int = 1) -> dict:
    import optuna

    def objective(trial):
        values = {f"{pkg}.{name}": trial.suggest_float(f"{pkg}.{name}", lo, hi, log=log_scale)
                  for pkg, name, lo, hi, log_scale in SPACE}
        ok, n, frac, _ = evaluate(values, seeds, gaits, speed, jobs=jobs)
        log(f"trial {trial.number}: {ok}/{n} crossed, course fraction {frac:.3f}: {values}")
        trial.set_user_attr("crossed", ok)
        trial.set_user_attr("trials", n)
        return ok + frac

    sampler = optuna.samplers.TPESampler(seed=0, n_startup_trials=4)
    study = optuna.create_study(direction="maximize", sampler=sampler,
                                storage=storage, study_name="push_tuning", load_if_exists=True)
    if not study.trials:
        study.enqueue_trial(config_values())      # the shipped values are the first point judged
    study.optimize(objective, n_trials=n_trials)
    best = study.best_trial
    return dict(best_value=best.value, crossed=best.user_attrs.get("crossed"), of=best.user_attrs.get("trials"),
                params=best.params, trials=[dict(number=t.number, value=t.value, params=t.params)
                                            for t in study.trials])


if __name__ == "__main__":
    sys.exit(main())
