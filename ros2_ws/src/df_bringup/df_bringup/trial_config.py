"""What defines one beam trial, shared by the ROS path (df_trial) and the one-process fast path,
and how each core's parameters are built from the packages' own config/*.yaml plus the trial's
choices. ROS-free."""

import argparse
import dataclasses
import math
import os
from dataclasses import dataclass
from pathlib import Path

import yaml

from df_common.gait import make_gait
from df_common.loop_timing import LoopTiming
from df_common.terrain import load_map, resolve_map_path
from df_common.validation import build_dataclass, parse_assignment

# A trial's time limit (max_time 0): the start and the twist's ramp, then the walk from the start to
# the goal at the commanded speed TIME_LIMIT_WALK_FACTOR times over (a walk slower than commanded,
# a robot stopping to recover, still finishes), plus TIME_LIMIT_MARGIN_S [s] to pass the goal line.
TIME_LIMIT_WALK_FACTOR = 1.6
TIME_LIMIT_MARGIN_S = 2.0

# package -> (config file, node name in it)
CONFIG_FILES = {
    "df_sim": ("df_sim.yaml", "sim_node"),
    "df_planner": ("df_planner.yaml", "planner_node"),
    "df_mpc": ("df_mpc.yaml", "mpc_node"),
    "df_driver": ("df_driver.yaml", "driver_node"),
}


# The paper this stack reproduces and extends (README.md): its Go2 hardware table and its
# robustness study, Investigation 2, are where every PAPER_* number comes from.
PAPER_TITLE = "Duty Factor Predicts Robust Constrained Quadrupedal Locomotion Across Gait Types"

# Push protocols (docs/results/README.md, "Pushes"):
#   paper    the paper's Investigation 2: force up to push_force (25 N) and torque up to push_torque
#            (3 N m at 25 N, scaled with push_force), each in a uniform random 3-D direction with a
#            uniform magnitude, held 0.1-0.4 s and then redrawn; an envelope grows linearly from 0 at
#            the robot's release to 1 at PAPER_ENVELOPE_S
#   lateral  sustained pushes along world y only, magnitude up to push_force, no torque, envelope
#            from df_sim's config (1 s quiet, 2 s ramp)
#   none     no pushes (the paper's undisturbed hardware table)
PUSH_PROTOCOLS = ("paper", "lateral", "none")
COMMAND_LINE_PUSH = "paper"  # the protocol of df_trial and df_campaign unless --push / --no-push says otherwise
PAPER_PUSH_FORCE = 25.0      # [N] the paper's largest push force (Investigation 2)
PAPER_PUSH_TORQUE = 3.0      # [N m] its largest push torque
PAPER_ENVELOPE_S = 10.0      # [s] the envelope grows over the first 10 s


@dataclass
class TrialConfig:
    map: str = "maps/beam_0.15.yaml"
    gait: str = "trot"
    duty_factor: float = 0.75
    speed: float = 0.4                 # constant forward twist [m/s]
    seed: int = 0
    swing_time: float = 0.15           # [s], held fixed: T = swing_time / (1 - d)
    lateral_offset: float = 0.0        # start offset from the beam axis [m]
    yaw_offset: float = 0.0            # start yaw [rad]
    push: str = "none"                 # push protocol (PUSH_PROTOCOLS); df_trial and df_campaign default to
                                       # COMMAND_LINE_PUSH ("paper"), a TrialConfig built in code to none
    push_force: float = 25.0           # the pushes' largest force [N]; 0: no pushes
    push_torque: float = 3.0           # "paper": the largest torque at push_force 25 N [N m] (scaled with it)
    push_duration_min: float = 0.1     # each push held for a random time in [min, max] [s]
    push_duration_max: float = 0.4     # [s]
    twist_start: float = 0.5           # sim time the twist begins [s] (standing before)
    twist_ramp: float = 0.5            # [s] to reach the speed
    max_time: float = 0.0              # 0: from the distance to the goal and the speed
    teleop_rate_hz: float = 20.0       # how often the teleop updates the twist (sim time)
    state_source: str = "mocap"        # the driver's state_source: mocap | estimator | fused (docs/driver.md)
    variation: bool = True             # df_sim's trial variation (start pose, sensors, friction, payload,
                                       # latency) drawn from the seed; False: a deterministic trial

    def __post_init__(self):
        make_gait(self.gait, self.duty_factor, self.swing_time)     # GaitError (ValueError) if impossible
        for name in ("speed", "lateral_offset", "yaw_offset", "push_force", "twist_start", "twist_ramp", "max_time"):
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"{name} must be a finite number, got {v!r}")
        if not 0.0 < self.speed <= 1.0:
            raise ValueError(f"speed must be in (0, 1] m/s, got {self.speed}")
        if self.push not in PUSH_PROTOCOLS:
            raise ValueError(f"push must be one of {PUSH_PROTOCOLS}, got {self.push!r}")
        if self.push_force < 0:
            raise ValueError(f"push_force must be >= 0 N, got {self.push_force}")
        from df_driver.state_source import STATE_SOURCES

        if self.state_source not in STATE_SOURCES:
            raise ValueError(f"state_source must be one of {STATE_SOURCES}, got {self.state_source!r}")
        if not isinstance(self.push_torque, (int, float)) or not 0 <= self.push_torque < math.inf:
            raise ValueError(f"push_torque must be a finite number >= 0 N m, got {self.push_torque!r}")
        if not resolve_map_path(self.map).is_file():
            raise ValueError(f"map file not found: {self.map}")

    @property
    def pushed(self) -> bool:
        return self.push != "none" and self.push_force > 0

    def push_description(self) -> str:
        """One line for tables and logs: what pushed the robot."""
        if not self.pushed:
            return "no pushes"
        held = f"each held {self.push_duration_min:g}-{self.push_duration_max:g} s"
        if self.push == "lateral":
            return f"lateral pushes up to {self.push_force:g} N, {held}"
        return (f"the paper's pushes: forces up to {self.push_force:g} N and torques up to "
                f"{push_fields(self)['push_torque']:g} N m in any direction, {held}, "
                f"envelope growing over the first {PAPER_ENVELOPE_S:g} s")

    def terrain(self):
        return load_map(self.map)

    def time_limit(self) -> float:
        if self.max_time > 0:
            return self.max_time
        t = self.terrain()
        walk = (t.goal_x - t.start.x) / self.speed
        return self.twist_start + self.twist_ramp + walk * TIME_LIMIT_WALK_FACTOR + TIME_LIMIT_MARGIN_S

    def metadata(self) -> dict:
        d = dataclasses.asdict(self)
        t = self.terrain()
        d["beam_width"] = t.beam_width
        d["map_name"] = t.name
        return d


def add_push_arguments(ap: argparse.ArgumentParser):
    """--push, --push-force, --push-torque, --push-duration, --no-push (df_trial and df_campaign)."""
    d = TrialConfig.__dataclass_fields__
    ap.add_argument("--push", choices=PUSH_PROTOCOLS, default=COMMAND_LINE_PUSH,
                    help="push protocol: paper (default: the paper's forces and torques in any direction, "
                         "10 s envelope), lateral (sustained lateral pushes), none")
    ap.add_argument("--no-push", dest="push", action="store_const", const="none", help="same as --push none")
    ap.add_argument("--push-force", type=float, default=d["push_force"].default,
                    help="largest push force [N] (default 25); 0: no pushes")
    ap.add_argument("--push-torque", type=float, default=d["push_torque"].default,
                    help="paper protocol: largest torque at 25 N [N m], scaled with --push-force (default 3)")
    ap.add_argument("--push-duration", type=float, nargs=2, metavar=("MIN", "MAX"),
                    default=(d["push_duration_min"].default, d["push_duration_max"].default),
                    help="each push held for a random time in [MIN, MAX] s (default 0.1 0.4)")


def push_arguments(a) -> dict:
    """TrialConfig's push fields from add_push_arguments' options."""
    return dict(push=a.push, push_force=a.push_force, push_torque=a.push_torque,
                push_duration_min=a.push_duration[0], push_duration_max=a.push_duration[1])


def share_config(package: str, filename: str) -> Path:
    """<prefix>/share/<package>/config/<filename> of the installed package, else the source tree's."""
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        p = Path(prefix) / "share" / package / "config" / filename
        if prefix and p.is_file():
            return p
    src = Path(__file__).resolve().parents[2] / package / "config" / filename
    if src.is_file():
        return src
    raise FileNotFoundError(f"{package}/config/{filename} not found (source scripts/env.sh)")


def node_parameters(package: str) -> dict:
    filename, node = CONFIG_FILES[package]
    data = yaml.safe_load(share_config(package, filename).read_text()) or {}
    return dict((data.get(node) or {}).get("ros__parameters") or {})


def loop_timing(overrides: dict | None = None) -> LoopTiming:
    """The loop timing every node uses (their config files must agree; checked here), with a trial's
    overrides ({"df_driver": {"latency_ticks": 4}}, as `df_trial --set` gives them) over the files."""
    o = overrides or {}
    sim, planner, mpc, driver = ({**node_parameters(pkg), **o.get(pkg, {})}
                                 for pkg in ("df_sim", "df_planner", "df_mpc", "df_driver"))
    control_dt = float(sim.get("control_dt", 0.002))
    every = {n: int(p["mpc_every"]) for n, p in (("planner", planner), ("mpc", mpc), ("driver", driver))
             if "mpc_every" in p}
    if len(set(every.values())) > 1:
        raise ValueError(f"mpc_every differs between config files: {every}")
    for name, p in (("planner", planner), ("mpc", mpc), ("driver", driver)):
        if "control_dt" in p and abs(float(p["control_dt"]) - control_dt) > 1e-12:
            raise ValueError(f"control_dt of {name} ({p['control_dt']}) differs from df_sim's ({control_dt})")
    return LoopTiming(control_dt=control_dt, mpc_every=next(iter(every.values()), 4),
                      latency_ticks=int(driver.get("latency_ticks", 1)))


def sim_overrides(cfg: TrialConfig) -> dict:
    """The trial's sim parameters, named as the sim node's ROS parameters."""
    o = {"seed": int(cfg.seed), "lateral_offset": cfg.lateral_offset, "yaw_offset": cfg.yaw_offset}
    if not cfg.variation:
        o["variation.enabled"] = False
    if not cfg.pushed:
        return o
    o.update(push_enabled=True, push_force_min=0.0, push_force_max=float(cfg.push_force),
             push_duration_min=cfg.push_duration_min, push_duration_max=cfg.push_duration_max)
    if cfg.push == "lateral":
        o.update(push_lateral_only=True, push_torque_max=0.0)
    else:
        o.update(push_lateral_only=False, push_start_time=0.0, push_ramp_time=PAPER_ENVELOPE_S,
                 push_torque_max=push_fields(cfg)["push_torque"])
    return o


def push_fields(cfg: TrialConfig) -> dict:
    """The push protocol of a trial, for its result row: push, push_force (0 without pushes),
    push_torque (the largest torque applied) [N, N m]."""
    if not cfg.pushed:
        return {"push": "none", "push_force": 0.0, "push_torque": 0.0}
    torque = 0.0 if cfg.push == "lateral" else cfg.push_torque * cfg.push_force / PAPER_PUSH_FORCE
    return {"push": cfg.push, "push_force": float(cfg.push_force), "push_torque": float(torque)}


def sim_parameters(cfg: TrialConfig, extra: dict = None):
    """df_sim's SimParameters of the trial: config/df_sim.yaml with `extra` ({parameter: value},
    nested ones as "variation.latency_min_ticks") over it and the trial's own overrides over both."""
    from df_sim.params import SimParameters

    return build_dataclass(SimParameters, node_parameters("df_sim"), **{**(extra or {}), **sim_overrides(cfg)})


def parse_overrides(items) -> dict:
    """PACKAGE.PARAMETER=VALUE items (df_trial --fast --set) as {package: {parameter: value}}; the
    value is read as YAML (2 an integer, 0.9 a float, true, [1, 2]); PARAMETER may be nested
    (df_sim.variation.latency_min_ticks=2)."""
    out = {}
    form = f"PACKAGE.PARAMETER=VALUE with PACKAGE one of {sorted(CONFIG_FILES)}"
    for item in items or []:
        key, value = parse_assignment(item, form)
        package, _, name = key.partition(".")
        if package not in CONFIG_FILES or not name:
            raise ValueError(f"--set takes {form}, got {item!r}")
        out.setdefault(package, {})[name] = value
    return out


def trial_variation(cfg: TrialConfig) -> dict:
    """What df_sim draws for this trial's seed (start offsets, friction, payload, latency), for its
    result: the sim draws the same from the same parameters in every path."""
    from df_sim.variation import TrialVariation

    p = sim_parameters(cfg)
    return dict(TrialVariation.draw(p.variation, cfg.seed).as_dict(), enabled=p.variation.enabled)


def planner_overrides(cfg: TrialConfig) -> dict:
    return {"gait": cfg.gait, "duty_factor": float(cfg.duty_factor), "swing_time": float(cfg.swing_time)}


def driver_overrides(cfg: TrialConfig) -> dict:
    """The driver node's parameters a trial chooses."""
    return {"state_source": cfg.state_source}


# The link's settings that differ from the robot's defaults for df_sim's Go2, in every trial (the
# lockstep nodes, the fast path, the real-time configuration), and why:
SIM_LINK_SETTINGS = {
    # the simulated Go2 starts standing, held at the start pose (a real one starts lying): a 1 s
    # gain ramp from zero lets it sag onto the platform before the stand-up holds it
    "go2.gain_ramp_time": 0.05,
    # the driver's swing gains reach swing_joint_kp_max 250 N m/rad (docs/hardware.md, step 8);
    # the robot default of 100 clips them during swing
    "go2.kp_max": 250.0,
}


def sim_link_parameters(extra: dict = None):
    """The safety core's BridgeParameters of a trial's link to df_sim's Go2: config/df_driver.yaml's
    go2 block with SIM_LINK_SETTINGS (and `extra` {"go2.name": value}) over it."""
    from df_driver.go2_bridge_core import BridgeParameters

    settings = {k.split(".", 1)[1]: v for k, v in {**SIM_LINK_SETTINGS, **(extra or {})}.items()}
    return build_dataclass(BridgeParameters, node_parameters("df_driver").get("go2") or {}, **settings)


def mpc_overrides(cfg: TrialConfig) -> dict:
    """In a trial the wall clock must not change the outcome (synchronous sim, or the fast path on
    a loaded machine): the MPC's wall-time budget is lifted and its iteration limit bounds a solve."""
    return {"max_solve_ms": 1000.0}
