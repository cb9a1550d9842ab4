"""df_campaign: the paper's table and the width/duty-factor sweep, as batches of beam trials, with
results written as markdown tables beside the paper's numbers and as PNG plots under docs/results/.

  df_campaign paper [--ros] [--trials 20] [--jobs 2]   beam 0.15 m; trot 0.5, trot 0.75, walk 0.75;
                                                       0.3, 0.4, 0.5 m/s; 20 seeded trials each
                                                       (--trials 5 --no-push: the paper's hardware table)
  df_campaign sweep [--trials 20] [--push-force 25]    widths 0.10-0.30 m x duty factors of both gaits
  df_campaign pushes [--forces 0 10 20 25] [--speed]   success against the largest push force, per gait
                                                       (beam 0.15 m, 0.3 m/s; --width 0.10 for the other)
  df_campaign trajectories [--push-force 30]           a crossing (trot 0.75) and a fall (trot 0.5, lateral
                                                       pushes): top view, height, roll -> trajectories.png

Each trial's seed draws df_sim's trial variation (start pose, sensor noise and biases, latency,
friction, payload: docs/sim.md), so the seeded trials of one cell differ; pushes are seeded too.
--no-variation turns it off (every seed of a cell the same trial). Every campaign pushes with the
paper's protocol (its Investigation 2: forces to 25 N and torques to 3 N m in any direction, held
0.1-0.4 s, envelope over the first 10 s; docs/results/README.md) unless --push says otherwise;
--no-push gives the undisturbed table of the paper's hardware trials.

Every row has an outcome (crossed, fell, fault; df_bringup.scoring). Rates are crossed out of the
trials that crossed or fell, with a Wilson 95 % interval; faults (our software, not the robot) are
counted apart, named at the top of the table, and make the command exit 1. Rows are appended to
<out>/<stem>_trials.jsonl as they finish; every file names the commit that produced its rows.

Trials run on Ray, one trial per task: a local Ray instance with --jobs CPUs (default 2, the cores
here), or the cluster at --address (every node needs this repository set up as here, scripts/setup.sh,
and the same working directory). A rerun with the same <stem>_trials.jsonl skips the trials already
in it (resume after an interruption); --fresh starts the file over."""

import argparse
import dataclasses
import json
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from df_bringup.trial_config import (PAPER_TITLE, TrialConfig, add_push_arguments, push_arguments, push_fields,
                                     trial_variation)

# The hardware table of the paper (PAPER_TITLE; Go2 on a 0.15 m beam, 5 trials per cell): successes
# out of 5 at 0.3 / 0.4 / 0.5 m/s.
PAPER_TRIALS = 5
PAPER_TABLE = {("trot", 0.5): {0.3: 4, 0.4: 4, 0.5: 4},
               ("trot", 0.75): {0.3: 5, 0.4: 5, 0.5: 5},
               ("walk", 0.75): {0.3: 5, 0.4: 5, 0.5: 5}}
PAPER_GAITS = (("trot", 0.5), ("trot", 0.75), ("walk", 0.75))
PAPER_SPEEDS = (0.3, 0.4, 0.5)
SWEEP_WIDTHS = (0.10, 0.15, 0.20, 0.25, 0.30)
SWEEP_GAITS = (("trot", 0.5), ("trot", 0.6), ("trot", 0.75), ("walk", 0.75), ("walk", 0.82), ("walk", 0.9))
PUSH_FORCES = (0.0, 10.0, 15.0, 20.0, 25.0)
# The paper's learned controller under its own pushes (PAPER_TITLE, Investigation 2, simulation),
# crossing rate pooled over speeds and gait periods: {(beam width, gait): rate}.
PAPER_LEARNED_PUSHED = {(0.15, "trot"): 0.755, (0.15, "walk"): 0.801, (0.10, "trot"): 0.27, (0.10, "walk"): 0.26}


@dataclass
class Cell:
    gait: str
    duty_factor: float
    speed: float
    width: float
    results: list = field(default_factory=list)

    def count(self, outcome: str) -> int:
        return sum(row_outcome(r) == outcome for r in self.results)

    @property
    def successes(self) -> int:
        return self.count("crossed")

    @property
    def valid(self) -> int:
        """Trials that say something about the robot: crossed or fell (faults are ours)."""
        return self.count("crossed") + self.count("fell")


def row_outcome(r: dict) -> str:
    """A row's outcome; rows written before outcomes existed: success -> crossed, "fall: ..." ->
    fell, anything else (a timeout) -> fault."""
    if r.get("outcome"):
        return r["outcome"]
    if r.get("success"):
        return "crossed"
    return "fell" if str(r.get("reason", "")).startswith("fall: ") else "fault"


def rows_commits(results) -> str:
    """The commit(s) the rows were produced by, for the head of a result file."""
    seen = []
    for r in results:
        v = r.get("code_version")
        text = (f"{v.get('commit')}{' (uncommitted changes)' if v.get('dirty') else ''}"
                if isinstance(v, dict) else str(v) if v else "not recorded (rows from before commits were recorded)")
        if text not in seen:
            seen.append(text)
    return "; ".join(seen) or "no rows"


def fault_banner(results) -> list:
    """Markdown lines that say, first thing, that trials faulted and why (empty when none did)."""
    faults = [r for r in results if row_outcome(r) == "fault"]
    if not faults:
        return []
    lines = [f"**{len(faults)} of {len(results)} trials ended in a fault of our software (not the robot); they are "
             "left out of the rates below:**", ""]
    for r in faults[:20]:
        lines.append(f"- {r.get('gait')} d={r.get('duty_factor')} {r.get('speed')} m/s "
                     f"{r.get('beam_width')} m seed {r.get('seed')}: {r.get('reason')}")
    if len(faults) > 20:
        lines.append(f"- ... and {len(faults) - 20} more (see the rows)")
    return lines + [""]


def trial_configs(kind: str, trials: int, push: dict, speed: float, maps_dir: Path, forces=PUSH_FORCES,
                  width: float = 0.15, first_seed: int = 0, variation: bool = True):
    """The campaign's trials; `push` the TrialConfig push fields (push_arguments). The pushes campaign
    runs each gait at each largest force of `forces` (0: no pushes) with push's other fields. The
    start offsets are the sim's to draw (trial variation), not the campaign's."""
    out = []
    if kind == "paper":
        cells = [(g, d, v, 0.15, push) for g, d in PAPER_GAITS for v in PAPER_SPEEDS]
    elif kind == "pushes":
        cells = [(g, d, speed, width, dict(push, push_force=float(f))) for f in forces for g, d in PAPER_GAITS]
    else:
        cells = [(g, d, speed, w, push) for w in SWEEP_WIDTHS for g, d in SWEEP_GAITS]
    for g, d, v, w, cell_push in cells:
        for seed in range(first_seed, first_seed + trials):
            out.append(TrialConfig(map=str(maps_dir / f"beam_{w:.2f}.yaml"), gait=g, duty_factor=d, speed=v,
                                   seed=seed, variation=variation, **cell_push))
    return out


def _run_one(args):
    import math
    import traceback

    from df_bringup.recording import code_version
    from df_bringup.scoring import Fault

    cfg, ros = args
    width = _beam_width(cfg)
    try:
        if ros:
            from df_bringup.trial import run_ros_trial
            # without the viewer nodes: a campaign's bags are scored, not watched (a sixth of the CPU)
            result = run_ros_trial(cfg, log=lambda s: None, viewers=False)
        else:
            from df_bringup.fast_loop import run_fast_trial
            result, _ = run_fast_trial(cfg)
            result["path"] = "fast"
    except Exception as e:  # noqa: BLE001 - one trial's failure must not end the campaign unrecorded
        fault = Fault(-math.inf, "campaign", "exception", f"{type(e).__name__}: {e}")
        result = {"outcome": "fault", "reason": fault.describe(), "success": False, "faults": [fault.as_dict()],
                  "distance_m": 0.0, "traceback": traceback.format_exc()[-2000:],
                  "path": "ros_nodes" if ros else "fast"}
    result.setdefault("code_version", code_version())
    result.update(gait=cfg.gait, duty_factor=cfg.duty_factor, speed=cfg.speed, seed=cfg.seed,
                  beam_width=width, state_source=cfg.state_source, **push_fields(cfg))
    if "variation" not in result:
        try:
            result["variation"] = trial_variation(cfg)
        except Exception as e:  # noqa: BLE001 - the row is recorded whatever broke
            result["variation"] = {"enabled": cfg.variation, "error": f"{type(e).__name__}: {e}"}
    return result


def _beam_width(cfg) -> float:
    try:
        return cfg.terrain().beam_width
    except Exception:  # noqa: BLE001 - an unreadable map is the trial's fault, recorded in its row
        return float("nan")


def trial_key(gait, duty_factor, speed, beam_width, seed, push, push_force, push_torque, variation,
              state_source) -> tuple:
    """What identifies one trial of a campaign (for resuming): its cell, seed, push protocol
    (trial_config.push_fields), variation switch and state source."""
    return (str(gait), round(float(duty_factor), 4), round(float(speed), 4), round(float(beam_width), 3), int(seed),
            str(push), round(float(push_force or 0.0), 3), round(float(push_torque or 0.0), 3), bool(variation),
            str(state_source))


def config_key(cfg) -> tuple:
    pushed = push_fields(cfg)
    return trial_key(cfg.gait, cfg.duty_factor, cfg.speed, _beam_width(cfg), cfg.seed, pushed["push"],
                     pushed["push_force"], pushed["push_torque"], cfg.variation, cfg.state_source)


def row_key(r: dict) -> tuple:
    """A row's trial_key; rows from before variation, push kinds or state sources were recorded
    count as without variation, lateral pushes (or none) and motion capture."""
    push = r.get("push") or ("lateral" if r.get("push_force") else "none")
    return trial_key(r.get("gait"), r.get("duty_factor"), r.get("speed"), r.get("beam_width", float("nan")),
                     r.get("seed"), push, r.get("push_force"), r.get("push_torque"),
                     (r.get("variation") or {}).get("enabled", False), r.get("state_source") or "mocap")


def read_rows(path: Path) -> list:
    """The rows of a <stem>_trials.jsonl (none if it does not exist); a line cut short by an
    interrupted run is dropped (that trial runs again)."""
    if path is None or not Path(path).is_file():
        return []
    rows = []
    for line in Path(path).read_text().splitlines():
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return rows


class ProgressBar:
    """Trials done of the campaign, crossings, faults, and the time left at this run's own pace
    (trials resumed from an earlier run count as done, not as fast)."""

    def __init__(self, total: int, stream=sys.stderr):
        self.total, self.done, self.ok, self.t0, self.stream = total, 0, 0, time.monotonic(), stream
        self.faults = 0
        self.resumed = 0

    def update(self, success: bool, fault: bool = False, resumed: bool = False):
        self.done += 1
        self.resumed += bool(resumed)
        self.ok += bool(success)
        self.faults += bool(fault)
        frac = self.done / self.total
        elapsed = time.monotonic() - self.t0
        ran = self.done - self.resumed
        eta = elapsed / ran * (self.total - self.done) if ran > 0 else 0
        bar = "#" * int(30 * frac)
        self.stream.write(f"\r[{bar:<30}] {self.done}/{self.total} trials, {self.ok} crossed, {self.faults} faults, "
                          f"{elapsed:5.0f} s elapsed, ~{eta:4.0f} s left")
        self.stream.flush()
        if self.done == self.total:
            self.stream.write("\n")


def run_campaign(configs, ros: bool, jobs: int, rows_path: Path = None, address: str = None, stream=sys.stderr):
    """Runs the trials on Ray, one trial per task, and returns the campaign's rows: those already in
    rows_path for these configs (resumed: not run again) and the new ones, each appended to rows_path
    (JSONL) as it finishes. A local Ray instance with `jobs` CPUs, or the cluster at `address`; Ray is
    shut down at the end, whatever happened."""
    wanted = {config_key(c): c for c in configs}
    results = [r for r in read_rows(rows_path) if row_key(r) in wanted]
    finished = {row_key(r) for r in results}
    todo = [c for k, c in wanted.items() if k not in finished]
    bar = ProgressBar(len(wanted), stream=stream)
    for r in results:
        bar.update(row_outcome(r) == "crossed", row_outcome(r) == "fault", resumed=True)
    if results:
        stream.write(f"\nresuming: {len(results)} of {len(wanted)} trials already in {rows_path}\n")
    if not todo:
        return results

    def done(r):
        results.append(r)
        if rows_path is not None:
            with open(rows_path, "a") as f:
                f.write(json.dumps(r, default=float) + "\n")
        bar.update(row_outcome(r) == "crossed", row_outcome(r) == "fault")

    import ray

    if address:
        ray.init(address=address, include_dashboard=False, log_to_driver=False)
    else:
        ray.init(num_cpus=max(1, int(jobs)), include_dashboard=False, log_to_driver=False)
    try:
        task = ray.remote(num_cpus=1, max_retries=0)(_run_one)
        pending = {task.remote((cfg, ros)): cfg for cfg in todo}
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            for ref in ready:
                cfg = pending.pop(ref)
                try:
                    done(ray.get(ref))
                except Exception as e:  # noqa: BLE001 - a task that died (worker lost): its trial faulted
                    done(_task_fault(cfg, ros, e))
    finally:
        ray.shutdown()
    return results


def _task_fault(cfg, ros: bool, e: BaseException) -> dict:
    """The row of a trial whose Ray task died without a result (its worker process was lost)."""
    import math

    from df_bringup.recording import code_version
    from df_bringup.scoring import Fault

    fault = Fault(-math.inf, "campaign", "node_died", f"Ray task lost: {type(e).__name__}: {str(e)[:500]}")
    return {"outcome": "fault", "reason": fault.describe(), "success": False, "faults": [fault.as_dict()],
            "distance_m": 0.0, "path": "ros_nodes" if ros else "fast", "code_version": code_version(),
            "gait": cfg.gait, "duty_factor": cfg.duty_factor, "speed": cfg.speed, "seed": cfg.seed,
            "beam_width": _beam_width(cfg), "variation": {"enabled": cfg.variation}, "state_source": cfg.state_source,
            **push_fields(cfg)}


def group(results):
    cells = {}
    for r in results:
        key = (r["gait"], r["duty_factor"], r["speed"], round(r["beam_width"], 3))
        cells.setdefault(key, Cell(*key)).results.append(r)
    return cells


def pushes_text(results) -> str:
    """What pushed the trials of these rows, from their push fields."""
    kinds = sorted({(r.get("push") or ("lateral" if r.get("push_force") else "none")) for r in results})
    force = max([float(r.get("push_force") or 0.0) for r in results] + [0.0])
    torque = max([float(r.get("push_torque") or 0.0) for r in results] + [0.0])
    if kinds == ["none"] or force == 0:
        return "no pushes"
    parts = []
    if "paper" in kinds:
        parts.append(f"the paper's pushes (forces up to {force:g} N and torques up to {torque:g} N m in any "
                     "direction, each held 0.1-0.4 s, envelope growing over the first 10 s)")
    if "lateral" in kinds:
        parts.append(f"sustained lateral pushes up to {force:g} N, each held 0.1-0.4 s")
    return " and ".join(parts)


def wall_sentence(results, wall_s: float, resumed: int) -> str:
    """How long the run took, for the trials it ran itself (resumed rows took an earlier run's time)."""
    if wall_s is None:       # replotted rows of a run that wrote no report
        text = f"Ran {len(results) - resumed} trials (the run's wall time is not recorded with its rows)"
    else:
        text = f"Ran {len(results) - resumed} trials in {wall_s / 60:.1f} min wall on this machine"
    return text + (f" ({resumed} more resumed from an earlier run's rows)" if resumed else "")


def paper_markdown(results, command: str, wall_s: float, resumed: int = 0) -> str:
    from df_bringup.success_statistics import fisher_exact, format_rate

    cells = group(results)
    lines = ["# The paper's table in simulation", ""] + fault_banner(results) + [
             f"Command: `{command}`", "",
             f"Commit: {rows_commits(results)}", "",
             f"{wall_sentence(results, wall_s, resumed)} "
             f"(path: {results[0].get('path', '?') if results else '?'}).", "",
             "Crossed out of the trials that crossed or fell, per cell, with the Wilson 95 % interval, beside "
             f"the Go2 hardware table of *{PAPER_TITLE}* (out of {PAPER_TRIALS}, no pushes); "
             f"beam 0.15 m, sim: {pushes_text(results)}; "
             f"{variation_sentence(results)} Faults (our software) are counted apart.", "",
             "| gait | duty factor | speed [m/s] | sim crossed [95 % CI] | faults | paper [95 % CI] | "
             "mean distance [m] | min foothold margin [m] | fall reasons |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for g, d in PAPER_GAITS:
        for v in PAPER_SPEEDS:
            c = cells.get((g, d, v, 0.15))
            if c is None:
                continue
            dist = np.mean([r.get("distance_m", 0.0) for r in c.results])
            margins = [r["foothold_margin_min_m"] for r in c.results if r.get("foothold_margin_min_m") is not None]
            reasons = sorted({_fall_kind(r) for r in c.results if row_outcome(r) == "fell"})
            lines.append(f"| {g} | {d} | {v} | {format_rate(c.successes, c.valid)} | {c.count('fault')} | "
                         f"{format_rate(PAPER_TABLE[(g, d)][v], PAPER_TRIALS)} | {dist:.2f} | "
                         f"{min(margins) if margins else float('nan'):.3f} | {'; '.join(reasons) or '-'} |")
    base = ("trot", 0.5)
    others = [gd for gd in PAPER_GAITS if gd != base and gd[1] == 0.75]
    lines += ["", f"Fisher's exact test (two-sided) of {base[0]} {base[1]} against each 0.75 gait, per speed: "
              "p-value of the sim's counts and, for comparison, of the paper's.", "",
              "| speed [m/s] | comparison | sim | p (sim) | paper | p (paper) |",
              "| --- | --- | --- | --- | --- | --- |"]
    for v in PAPER_SPEEDS:
        a = cells.get((base[0], base[1], v, 0.15))
        for gd in others:
            b = cells.get((gd[0], gd[1], v, 0.15))
            if a is None or b is None:
                continue
            pa, pb = PAPER_TABLE[base][v], PAPER_TABLE[gd][v]
            lines.append(f"| {v} | {base[0]} {base[1]} vs {gd[0]} {gd[1]} | {a.successes}/{a.valid} vs "
                         f"{b.successes}/{b.valid} | {fisher_exact(a.successes, a.valid, b.successes, b.valid):.3g} | "
                         f"{pa}/{PAPER_TRIALS} vs {pb}/{PAPER_TRIALS} | "
                         f"{fisher_exact(pa, PAPER_TRIALS, pb, PAPER_TRIALS):.3g} |")
    return "\n".join(lines) + "\n"


def variation_sentence(results) -> str:
    """Whether the rows' trials had df_sim's trial variation (rows before it: the old start offsets)."""
    flags = {(r.get("variation") or {}).get("enabled") for r in results}
    if flags == {True}:
        return ("each seed draws its trial variation (start pose, sensor noise and biases, latency, friction, "
                "payload; docs/sim.md).")
    if flags == {False}:
        return "no trial variation (--no-variation): every seed of a cell is the same trial."
    return "rows with and without trial variation (or from before it was recorded) are mixed."


def _fall_kind(r) -> str:
    """A fall's reason without its figures ("roll", "floor contact: FL_calf", "FR foot slipped off beam")."""
    reason = str(r.get("reason", "")).removeprefix("fall: ")
    reason = reason.split(" at t = ")[0]
    for sep in (" ", ":"):
        head = reason.split(sep)[0]
        if head in ("roll", "pitch", "base"):
            return head
    return reason.split(": ")[0] if "slipped" in reason else reason


def sweep_markdown(results, command: str, wall_s: float, push_force: float, resumed: int = 0) -> str:
    from df_bringup.success_statistics import format_rate

    by = {(k[0], k[1], k[3]): c for k, c in group(results).items()}     # a sweep runs one speed
    widths = sorted({k[2] for k in by})
    gaits = sorted({(k[0], k[1]) for k in by}, key=lambda gd: (gd[1], gd[0]))
    head = "| gait | duty factor | " + " | ".join(f"{w:.2f} m" for w in widths) + " |"
    title = ["# Success against duty factor and beam width, with pushes", ""]
    lines = title + fault_banner(results) + [
             f"Command: `{command}`", "",
             f"Commit: {rows_commits(results)}", "",
             f"{wall_sentence(results, wall_s, resumed)}; {pushes_text(results)} (df_sim disturbances); "
             f"{variation_sentence(results)} "
             "Crossed out of the trials that crossed or fell [Wilson 95 % interval]; faults apart.", "",
             head, "| --- | --- | " + " | ".join("---" for _ in widths) + " |"]
    for g, d in gaits:
        row = []
        for w in widths:
            c = by.get((g, d, w))
            row.append((format_rate(c.successes, c.valid)
                        + (f", {c.count('fault')} faults" if c.count("fault") else "")) if c else "-")
        lines.append(f"| {g} | {d} | " + " | ".join(row) + " |")
    return "\n".join(lines + duty_factor_effect(by, widths, gaits)) + "\n"


def duty_factor_effect(by, widths, gaits) -> list:
    """The sweep's duty-factor effect per width (`by`: its cells by gait, duty factor and width): the
    lowest duty factor's cell against each other gait's, with the difference of their rates and
    Fisher's exact test (two-sided)."""
    from df_bringup.success_statistics import fisher_exact

    if len(gaits) < 2:
        return []
    base, others = gaits[0], gaits[1:]
    lines = ["", f"The duty-factor effect per width: each gait's rate less {base[0]} {base[1]}'s (the lowest "
             "duty factor), and the p-value of Fisher's exact test (two-sided) of the two cells.", "",
             "| beam | " + " | ".join(f"{g} {d} vs {base[0]} {base[1]}" for g, d in others) + " |",
             "| --- | " + " | ".join("---" for _ in others) + " |"]
    for w in widths:
        a = by.get((base[0], base[1], w))
        row = []
        for g, d in others:
            b = by.get((g, d, w))
            if a is None or b is None or not a.valid or not b.valid:
                row.append("-")
                continue
            diff = b.successes / b.valid - a.successes / a.valid
            row.append(f"{diff * 100:+.0f} pts, p = {fisher_exact(a.successes, a.valid, b.successes, b.valid):.2g}")
        lines.append(f"| {w:.2f} m | " + " | ".join(row) + " |")
    return lines


def force_counts(rows, gait: str, duty_factor: float, force: float):
    """(crossed, crossed or fell, faults) of the rows of one gait at one largest push force."""
    sel = [row_outcome(r) for r in rows if (r["gait"], r["duty_factor"]) == (gait, duty_factor)
           and float(r.get("push_force") or 0.0) == force]
    return sel.count("crossed"), sel.count("crossed") + sel.count("fell"), sel.count("fault")


def pushes_markdown(results, command: str, wall_s: float) -> str:
    """Success against the largest push force, one row per gait, beside the paper's learned
    controller under its own pushes (25 N, 3 N m; pooled over its speeds and periods)."""
    from df_bringup.success_statistics import format_rate

    widths = sorted({round(r["beam_width"], 3) for r in results})
    forces = sorted({float(r.get("push_force") or 0.0) for r in results})
    speeds = sorted({r["speed"] for r in results})
    lines = ["# Success against push force", ""] + fault_banner(results) + [
        f"Command: `{command}`", "",
        f"Commit: {rows_commits(results)}", "",
        f"{len(results)} trials{'' if wall_s is None else f' in {wall_s / 60:.1f} min wall'}; "
        f"beam {', '.join(f'{w:.2f}' for w in widths)} m, "
        f"{', '.join(f'{v:g}' for v in speeds)} m/s; {pushes_text(results)}, the largest force (and torque, in "
        "proportion: 3 N m at 25 N) per column. Crossed out of the trials that crossed or fell [Wilson 95 % "
        "interval]; faults apart. Last column: the paper's learned controller under its pushes (25 N, 3 N m), "
        f"pooled over its speeds and gait periods (*{PAPER_TITLE}*, Investigation 2, simulation).", ""]
    for w in widths:
        rows = [r for r in results if round(r["beam_width"], 3) == w]
        lines += [f"## Beam {w:.2f} m", "",
                  "| gait | duty factor | " + " | ".join(f"{f:g} N" for f in forces) + " | paper, learned (25 N) |",
                  "| --- | --- | " + " | ".join("---" for _ in forces) + " | --- |"]
        for g, d in sorted({(r["gait"], r["duty_factor"]) for r in rows}, key=lambda gd: (gd[0], gd[1])):
            cells = []
            for f in forces:
                ok, n, nf = force_counts(rows, g, d, f)
                cells.append((format_rate(ok, n) if n else "-") + (f", {nf} faults" if nf else ""))
            ref = PAPER_LEARNED_PUSHED.get((w, g))
            lines.append(f"| {g} | {d} | " + " | ".join(cells) + f" | {f'{ref * 100:.1f} %' if ref else '-'} |")
        lines.append("")
    return "\n".join(lines)


def plot_pushes(results, path: Path, title: str):
    """Success rate against the largest push force, one line per gait (Wilson 95 % intervals), one
    panel per beam width; the paper's learned controller at 25 N as crosses."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from df_bringup.success_statistics import wilson_interval

    widths = sorted({round(r["beam_width"], 3) for r in results})
    fig, axes = plt.subplots(1, len(widths), figsize=(max(6.4, 5.0 * len(widths)), 3.8), sharey=True, squeeze=False)
    colors = {("trot", 0.5): "tab:red", ("trot", 0.75): "tab:blue", ("walk", 0.75): "tab:orange"}
    for ax, w in zip(axes[0], widths):
        rows = [r for r in results if round(r["beam_width"], 3) == w]
        for i, (g, d) in enumerate(sorted({(r["gait"], r["duty_factor"]) for r in rows})):
            pts = []
            for f in sorted({float(r.get("push_force") or 0.0) for r in rows}):
                ok, n, _ = force_counts(rows, g, d, f)
                if n:
                    pts.append((f + 0.3 * (i - 1), ok, n))
            if not pts:
                continue
            lo_hi = np.array([wilson_interval(ok, n) for _, ok, n in pts])
            rate = np.array([ok / n for _, ok, n in pts])
            ax.errorbar([p[0] for p in pts], rate, yerr=[rate - lo_hi[:, 0], lo_hi[:, 1] - rate],
                        fmt="o-" if g == "trot" else "s--", color=colors.get((g, d)), capsize=3,
                        label=f"{g} d={d} (ours)")
        for g, marker in (("trot", "x"), ("walk", "+")):
            ref = PAPER_LEARNED_PUSHED.get((w, g))
            if ref is not None:
                ax.plot([25.6], [ref], marker, color="k", ms=10, mew=2, label=f"paper, learned, {g} (pooled)")
        ax.set_title(f"beam {w:.2f} m", fontsize=9)
        ax.set_xlabel("largest push force [N] (torque 3 N m at 25 N)")
        ax.set_ylim(-0.05, 1.05)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="lower left")
    axes[0][0].set_ylabel("success rate")
    fig.suptitle(title, fontsize=10)
    fig.text(0.99, 0.01, f"commit {rows_commits(results)[:60]}", ha="right", va="bottom", fontsize=6, color="0.4")
    fig.tight_layout(rect=(0, 0.02, 1, 0.95))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def success_rates(results):
    """{(width, gait, duty factor): (crossed, crossed or fell)} pooled over speeds and seeds."""
    out = {}
    for r in results:
        key = (round(r["beam_width"], 3), r["gait"], r["duty_factor"])
        ok, n = out.get(key, (0, 0))
        o = row_outcome(r)
        out[key] = (ok + (o == "crossed"), n + (o in ("crossed", "fell")))
    return out


def plot_success(results, path: Path, title: str, reference=None):
    """Success rate (crossed out of crossed or fell) against duty factor with Wilson 95 % intervals
    as error bars, one panel per beam width, solid trot, dashed walk; `reference` {(gait, d):
    (successes, trials)} is drawn as black crosses with their intervals (the paper's hardware).
    The rows' commit is written under the plot."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from df_bringup.success_statistics import wilson_interval

    def bars(ax, pts, fmt, color, label, **kw):
        lo_hi = np.array([wilson_interval(ok, n) for _, ok, n in pts])
        rate = np.array([ok / n for _, ok, n in pts])
        ax.errorbar([p[0] for p in pts], rate, yerr=[rate - lo_hi[:, 0], lo_hi[:, 1] - rate], fmt=fmt,
                    color=color, capsize=3, label=label, **kw)

    rates = success_rates(results)
    widths = sorted({k[0] for k in rates})
    fig, axes = plt.subplots(1, len(widths), figsize=(max(6.4, 2.7 * len(widths)), 3.6), sharey=True,
                             squeeze=False)
    for ax, w in zip(axes[0], widths):
        for gait, style, color in (("trot", "o-", "tab:blue"), ("walk", "s--", "tab:orange")):
            pts = sorted((d, ok, n) for (ww, g, d), (ok, n) in rates.items() if ww == w and g == gait and n)
            if pts:
                counts = sorted({n for _, _, n in pts})
                bars(ax, pts, style, color, f"{gait} ({'/'.join(map(str, counts))} trials/point, 95 % CI)")
        if reference and w == 0.15:
            ref = sorted(((k[1], ok, n) for k, (ok, n) in reference.items()))
            bars(ax, ref, "x", "k", "paper, Go2 hardware (95 % CI)", ms=9, mew=2, alpha=0.7)
        ax.set_title(f"beam {w:.2f} m", fontsize=9)
        ax.set_xlabel("duty factor")
        ax.set_ylim(-0.05, 1.05)
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("success rate")
    handles = {}
    for ax in axes[0]:
        for h, label in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(label, h)
    fig.suptitle(title, fontsize=10, y=0.98)
    fig.text(0.99, 0.01, f"commit {rows_commits(results)[:60]}", ha="right", va="bottom", fontsize=6, color="0.4")
    fig.legend(list(handles.values()), list(handles.keys()), loc="upper center", bbox_to_anchor=(0.5, 0.91),
               ncol=3, fontsize=7, frameon=False)
    fig.tight_layout(rect=(0, 0, 1, 0.82))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def paper_reference():
    """{(gait, d): (successes, trials)} of the paper's hardware table, pooled over its speeds."""
    return {gd: (sum(v.values()), PAPER_TRIALS * len(v)) for gd, v in PAPER_TABLE.items()}


def draw_top_view(ax, traces, terrain):
    """Top view on `ax`: the map's boxes, each trace's base path (touchdowns as dots, a fall as x),
    and where a trace holds pushes, an arrow at each push's onset (0.5 cm per N)."""
    import matplotlib.pyplot as plt

    for b in terrain.boxes:
        ax.add_patch(plt.Rectangle((b.x_min, b.y_min), b.length, b.width, color="0.85" if b.kind != "beam" else "tan"))
    y_lim = 0.3
    for label, trace, color in traces:
        xy = trace.base_position[:, :2]
        ax.plot(xy[:, 0], xy[:, 1], color=color, lw=1.5, label=f"base: {label}")
        y_lim = max(y_lim, float(np.abs(xy[:, 1]).max()) + 0.05) if len(xy) else y_lim
        if trace.touchdowns:
            td = np.array([p for _, _, p in trace.touchdowns])
            ax.plot(td[:, 0], td[:, 1], ".", color=color, ms=3)
        k = push_onsets(trace)
        if k.size:      # arrows ending at the base, along the push (its peak over the push)
            f = np.array([push_peak(trace, i) for i in k]) * 0.005
            ax.quiver(xy[k, 0], xy[k, 1] - f, np.zeros_like(f), f, angles="xy", scale_units="xy", scale=1.0,
                      color=color, width=0.003, alpha=0.8)
        if trace.fallen:
            k = min(np.searchsorted(trace.t, trace.fall_time), len(trace.t) - 1)
            ax.plot(*trace.base_position[k, :2], "x", color=color, ms=10, mew=2)
    ax.set_xlim(-0.8, terrain.goal_x + 0.3)
    ax.set_ylim(-y_lim, y_lim)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m] (along the beam)")
    ax.set_ylabel("y [m]")


def push_onsets(trace, threshold: float = 1.0):
    """Sample indices where a push begins: the force on the trunk jumps by more than `threshold`
    N to a push of more than `threshold` N (the pushes follow one another without a gap)."""
    if len(trace.push_force) != len(trace.t) or not len(trace.t):
        return np.zeros(0, dtype=int)
    f = trace.push_force
    jump = np.linalg.norm(np.diff(f, axis=0, prepend=np.zeros((1, 3))), axis=1) > threshold
    return np.flatnonzero(jump & (np.linalg.norm(f, axis=1) > threshold))


def push_peak(trace, start: int, threshold: float = 1.0) -> float:
    """The lateral force of the push that begins at sample `start`, at its largest magnitude [N]."""
    later = push_onsets(trace, threshold)
    later = later[later > start]
    end = int(later[0]) if later.size else len(trace.t)
    fy = trace.push_force[start:end, 1]
    return float(fy[np.argmax(np.abs(fy))])


def plot_trajectories(traces, terrain, path: Path, title: str):
    """Top view of base paths and touchdowns over the beam: crossing(s) and fall(s)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 3.2))
    draw_top_view(ax, traces, terrain)
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_trajectory_panels(traces, terrain, path: Path, title: str, max_roll: float = None):
    """The top view (first row) over the base height, roll and lateral push against time (second
    row) of the same traces; a fall's time is marked x in each."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from df_common.rotations import quat_to_rpy

    fig = plt.figure(figsize=(11, 6.6))
    grid = fig.add_gridspec(2, 3, height_ratios=(1.0, 1.1))
    top = fig.add_subplot(grid[0, :])
    draw_top_view(top, traces, terrain)
    fig.suptitle(title, fontsize=11)
    top.legend(fontsize=8, loc="lower left", bbox_to_anchor=(0.0, 1.01), ncol=1, frameon=False)
    top.text(1.0, 1.03, "dots: measured touchdowns   x: fall\narrows: lateral pushes (0.5 cm per N)",
             transform=top.transAxes, ha="right", va="bottom", fontsize=8, color="0.25")
    axes = [fig.add_subplot(grid[1, i]) for i in range(3)]
    for label, trace, color in traces:
        t = trace.t
        roll = (np.array([quat_to_rpy(q)[0] for q in trace.base_quaternion])
                if len(trace.base_quaternion) == len(t) else np.full(len(t), np.nan))
        push = trace.push_force[:, 1] if len(trace.push_force) == len(t) else np.zeros(len(t))
        short = label.split(":")[0]
        for ax, series in zip(axes, (trace.base_position[:, 2], roll, push)):
            ax.plot(t, series, color=color, lw=1.0, label=short)
            if trace.fallen:
                k = min(np.searchsorted(t, trace.fall_time), len(t) - 1)
                ax.plot(t[k], series[k], "x", color=color, ms=8, mew=2)
    if max_roll:
        limit = [axes[1].axhline(sign * max_roll, color="0.4", ls="--", lw=0.8) for sign in (1, -1)]
        axes[1].legend(limit[:1], [f"fall limit \u00b1{max_roll:g} rad"], fontsize=7, loc="lower right")
    for ax, ylabel, name in zip(axes, ("base height z [m]", "roll [rad]", "lateral push $F_y$ [N]"),
                                ("base height", "base roll", "lateral push on the trunk (world y)")):
        ax.set_xlabel("sim time [s]")
        ax.set_ylabel(ylabel)
        ax.set_title(name, fontsize=9)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


CROSSING = dict(gait="trot", duty_factor=0.75, speed=0.4, seed=0)
FALL = dict(gait="trot", duty_factor=0.5, speed=0.4)


def trajectory_trials(maps_dir: Path, push_force: float, max_seeds: int, log=lambda s: None):
    """(a) the crossing: trot d=0.75 at 0.4 m/s, seed 0, 0.15 m beam, no pushes; (b) the first seed
    of trot d=0.5 at 0.4 m/s under sustained lateral pushes that falls (seeds 0..max_seeds-1; the
    last one run if none falls). Fast path, one trial at a time. Returns [(cfg, result, trace)]."""
    from df_bringup.fast_loop import run_fast_trial

    beam = str(maps_dir / "beam_0.15.yaml")

    def one(**kw):
        push = "lateral" if kw.get("push_force") else "none"
        cfg = TrialConfig(map=beam, push=push, **kw)
        result, trace = run_fast_trial(cfg)
        result.update(path="fast", gait=cfg.gait, duty_factor=cfg.duty_factor, speed=cfg.speed, seed=cfg.seed,
                      beam_width=cfg.terrain().beam_width, **push_fields(cfg))
        log(f"{cfg.gait} d={cfg.duty_factor} seed {cfg.seed} push {cfg.push_force:g} N: "
            f"{'crossed' if result['success'] else result['reason']} ({result['wall_s']:.0f} s wall)")
        return cfg, result, trace

    out = [one(**CROSSING)]
    for seed in range(max_seeds):
        fall = one(seed=seed, push_force=push_force, **FALL)
        if fall[2].fallen:
            break
    out.append(fall)
    return out


def trajectories_markdown(trials, command: str, png: str, seeds_tried: int, max_seeds: int) -> str:
    (ca, ra, _), (cb, rb, tb) = trials
    lines = ["# Two trials on the 0.15 m beam: a crossing and a fall", "",
             f"Command: `{command}`", "",
             f"Plot: [{png}]({png}) (top: base paths, measured touchdowns as dots, push onsets as arrows, "
             "fall as x; bottom: base height, roll and lateral push against sim time).", "",
             f"(a) crossing: {ca.gait} d={ca.duty_factor} at {ca.speed} m/s, seed {ca.seed}, no pushes: "
             f"{'crossed' if ra['success'] else ra['reason']} in {ra['time_s']:.2f} s.", "",
             f"(b) fall: {cb.gait} d={cb.duty_factor} at {cb.speed} m/s, sustained lateral pushes up to "
             f"{cb.push_force:g} N (each held {cb.push_duration_min:g}-{cb.push_duration_max:g} s), seed {cb.seed} "
             f"(seeds are tried from 0 up to {max_seeds - 1} until one falls; {seeds_tried} run): "
             + (f"{rb['reason']} at {rb['time_s']:.2f} s after {rb['distance_m']:.2f} m." if tb.fallen
                else f"no fall in seeds 0-{seeds_tried - 1}; the last shown ({rb['reason'] or 'crossed'})."), "",
             "Both have the trial variation of their seed (df_sim, docs/sim.md) and run on the fast path.", "",
             "## Scores (JSON)", "", "(a)", "", "```json", json.dumps(ra, indent=1, default=float), "```", "",
             "(b)", "", "```json", json.dumps(rb, indent=1, default=float), "```", ""]
    return "\n".join(lines)


def run_trajectories(out: Path, maps_dir: Path, push_force: float, max_seeds: int, command: str) -> int:
    from df_bringup.trial_config import node_parameters

    t0 = time.monotonic()
    trials = trajectory_trials(maps_dir, push_force, max_seeds, log=lambda s: print(s, file=sys.stderr))
    (ca, ra, ta), (cb, rb, tb) = trials
    terrain = ca.terrain()
    traces = [(f"{c.gait} d={c.duty_factor} {c.speed} m/s seed {c.seed}"
               + (f", lateral pushes <= {c.push_force:g} N" if c.pushed else "")
               + f": {'crossed' if r['success'] else r['reason']}", t, color)
              for (c, r, t), color in zip(trials, ("tab:blue", "tab:red"))]
    png = out / "trajectories.png"
    plot_trajectory_panels(traces, terrain, png, f"{terrain.name}: a crossing and a fall (fast path)",
                           max_roll=float(node_parameters("df_sim").get("fall_max_roll", 0.0)) or None)
    seeds_tried = cb.seed + 1
    md = trajectories_markdown(trials, command, png.name, seeds_tried, max_seeds)
    (out / "trajectories.md").write_text(md)
    print(md)
    print(f"wrote {png}, {out / 'trajectories.md'} in {(time.monotonic() - t0) / 60:.1f} min", file=sys.stderr)
    return 0


def main(argv=None):
    ap = argparse.ArgumentParser(prog="df_campaign", description=__doc__.split("\n\n")[0])
    ap.add_argument("kind", choices=("paper", "sweep", "pushes", "trajectories", "replot"))
    ap.add_argument("--from", dest="from_jsonl", default=None,
                    help="replot: the <stem>_trials.jsonl of an earlier run (rewrites its .md and .png)")
    ap.add_argument("--trials", type=int, default=20,
                    help="seeded trials per cell (default 20; 5 is the paper's protocol)")
    ap.add_argument("--ros", action="store_true",
                    help="run every trial through the ROS nodes (records bags; without the viewer nodes' TF and "
                         "plan markers)")
    ap.add_argument("--jobs", type=int, default=None,
                    help="trials at once on the local Ray instance (default 2 on the fast path, 1 with --ros)")
    ap.add_argument("--address", default=None,
                    help="run on the Ray cluster at this address (e.g. ray://head:10001 or auto) instead of locally")
    ap.add_argument("--fresh", action="store_true",
                    help="start the rows file over instead of resuming the trials already in it")
    add_push_arguments(ap)      # paper, sweep, pushes: the paper's protocol unless --push / --no-push
    ap.add_argument("--forces", type=float, nargs="+", default=list(PUSH_FORCES), metavar="N",
                    help="pushes: the largest push forces to run, one column each (default 0 10 15 20 25)")
    ap.add_argument("--width", type=float, default=0.15, help="pushes: beam width [m] (maps/beam_<W>.yaml)")
    ap.add_argument("--first-seed", type=int, default=0,
                    help="seeds first-seed .. first-seed + trials - 1 (a report set apart from a tuning set)")
    ap.add_argument("--max-seeds", type=int, default=8, help="trajectories: seeds tried for the fall")
    ap.add_argument("--speed", type=float, default=None, help="sweep, pushes: forward speed [m/s] (0.4, 0.3)")
    ap.add_argument("--gaits", nargs="+", default=None, metavar="GAIT:D",
                    help="only these gaits, e.g. trot:0.75 walk:0.75 (default: the campaign's own)")
    ap.add_argument("--state-source", choices=("mocap", "estimator", "fused"), default="mocap",
                    help="the state the stack walks on (the driver's state_source; docs/driver.md)")
    ap.add_argument("--no-variation", action="store_true",
                    help="no trial variation (df_sim, docs/sim.md): every seed of a cell is the same trial")
    ap.add_argument("--out", default=None,
                    help="folder for the table (.md), the rows (_trials.jsonl) and the plots (.png) "
                         "(default <root>/docs/results)")
    a = ap.parse_args(argv)
    try:
        gaits = None if a.gaits is None else {(g.split(":")[0], float(g.split(":")[1])) for g in a.gaits}
    except (IndexError, ValueError):
        ap.error(f"--gaits takes GAIT:DUTY_FACTOR entries, got {a.gaits}")
    root = Path(os.environ.get("DF_ROOT", Path.cwd()))
    out = Path(a.out) if a.out else root / "docs" / "results"
    out.mkdir(parents=True, exist_ok=True)
    command = "df_campaign " + " ".join(argv if argv is not None else sys.argv[1:])
    if a.kind == "trajectories":      # its fall: sustained lateral pushes, 30 N unless --push-force says
        forced = any(x == "--push-force" or x.startswith("--push-force=") for x in (argv or sys.argv[1:]))
        return run_trajectories(out, root / "maps", a.push_force if forced else 30.0, max(1, a.max_seeds), command)
    push_force = a.push_force
    if a.kind == "replot":
        if not a.from_jsonl:
            ap.error("replot needs --from <stem>_trials.jsonl")
        src = Path(a.from_jsonl)
        results = [json.loads(line) for line in src.read_text().splitlines() if line.strip()]
        stem = src.name[:-len("_trials.jsonl")]
        # The run's own command and wall time, from the report it wrote.
        import re
        old_md = (src.parent / f"{stem}.md").read_text() if (src.parent / f"{stem}.md").is_file() else ""
        m_cmd = re.search(r"Command: `([^`]*)`", old_md)
        m_wall = re.search(r"in ([0-9.]+) min wall", old_md)
        return write_results(stem.split("_")[0], stem, src.parent, results, m_cmd.group(1) if m_cmd else command,
                             float(m_wall.group(1)) * 60 if m_wall else None, push_force)
    trials = a.trials
    if trials < 1:
        ap.error("--trials must be at least 1")
    jobs = a.jobs or (1 if a.ros else 2)
    speed = a.speed if a.speed is not None else (0.3 if a.kind == "pushes" else 0.4)
    configs = [dataclasses.replace(c, state_source=a.state_source)
               for c in trial_configs(a.kind, trials, push_arguments(a), speed, root / "maps", forces=a.forces,
                                      width=a.width, first_seed=a.first_seed, variation=not a.no_variation)]
    if gaits is not None:
        configs = [c for c in configs if (c.gait, c.duty_factor) in gaits]
        if not configs:
            ap.error(f"no trial of the {a.kind} campaign has a gait in {sorted(gaits)}")
    pushed = a.push != "none" and a.push_force > 0
    stem = (f"{a.kind}{'_ros' if a.ros else ''}{'_' + a.push if pushed and a.kind != 'pushes' else ''}"
            f"{'_w%.2f' % a.width if a.kind == 'pushes' and a.width != 0.15 else ''}"
            f"{'_' + '_'.join(sorted(a.gaits)).replace(':', '') if a.gaits else ''}")
    stem += "" if a.state_source == "mocap" else f"_{a.state_source}"
    rows = out / f"{stem}_trials.jsonl"
    if a.fresh:
        rows.write_text("")         # else the trials already in it are kept and skipped
    wanted = {config_key(c) for c in configs}
    foreign = [r for r in read_rows(rows) if row_key(r) not in wanted]
    if foreign:
        ap.error(f"{rows} holds {len(foreign)} rows of trials that are not in this campaign (another --trials, "
                 "--no-variation, or rows from before trial variation): --fresh to start it over, or --out DIR")
    resumed = sum(row_key(r) in wanted for r in read_rows(rows))
    t0 = time.monotonic()
    results = run_campaign(configs, a.ros, jobs, rows_path=rows, address=a.address)
    wall = time.monotonic() - t0
    return write_results(a.kind, stem, out, results, command, wall, push_force, resumed)


def write_results(kind, stem, out: Path, results, command: str, wall, push_force: float, resumed: int = 0) -> int:
    """<stem>.md and <stem>_success.png from the trials' results (wall None: not known, a replot of
    rows whose run wrote no report)."""
    push_force = max([float(r.get("push_force") or 0.0) for r in results] + [0.0]) or push_force
    if kind == "paper":
        md = paper_markdown(results, command, wall, resumed)
        plot_success(results, out / f"{stem}_success.png",
                     "Paper table in sim: success rate vs duty factor (0.15 m, pooled over 0.3-0.5 m/s)",
                     reference=paper_reference())
    elif kind == "pushes":
        md = pushes_markdown(results, command, wall)
        plot_pushes(results, out / f"{stem}_success.png", "Success against the largest push force (fast path)")
    else:
        md = sweep_markdown(results, command, wall, push_force, resumed)
        plot_success(results, out / f"{stem}_success.png",
                     f"Success vs duty factor per beam width, pushes up to {push_force:g} N")
    (out / f"{stem}.md").write_text(md)
    print(md)
    print(f"wrote {out / (stem + '.md')}, {out / (stem + '_success.png')} ({len(results)} trials)", file=sys.stderr)
    faults = sum(row_outcome(r) == "fault" for r in results)
    if faults:
        print(f"df_campaign: {faults} of {len(results)} trials ended in a fault (see the top of {stem}.md)",
              file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
