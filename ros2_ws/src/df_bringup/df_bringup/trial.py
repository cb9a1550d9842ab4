"""df_trial: one beam trial through the ROS nodes (df_sim in synchronous mode, planner, MPC,
driver, scripted teleop, recorder as separate processes), scored from its bag alone.

Prints one JSON line: success, distance_m, time_s, reason, foothold margins, solve-time statistics,
rates, the bag's path. Exits 0 whether the robot fell or not; non-zero only when the trial could
not run (a node died, the stack never started, bad arguments)."""

import argparse
import json
import os
import sys
import time
from datetime import datetime
from pathlib import Path

from df_bringup.process_group import NodeSpec, ProcessGroup
from df_bringup.trial_config import TrialConfig, mpc_overrides, planner_overrides, share_config, sim_overrides
from df_common.loop_timing import stamp_seconds
from df_common.process_testing import loopback_env
from df_common.terrain import resolve_map_path


class TrialError(RuntimeError):
    """The trial could not run (as opposed to: the robot fell)."""


def add_trial_arguments(ap: argparse.ArgumentParser):
    d = TrialConfig.__dataclass_fields__
    ap.add_argument("--map", default=d["map"].default, help="terrain file (maps/*.yaml)")
    ap.add_argument("--gait", choices=("trot", "walk"), default=d["gait"].default)
    ap.add_argument("--duty-factor", type=float, default=d["duty_factor"].default)
    ap.add_argument("--speed", type=float, default=d["speed"].default, help="forward twist [m/s]")
    ap.add_argument("--seed", type=int, default=d["seed"].default)
    ap.add_argument("--swing-time", type=float, default=d["swing_time"].default, help="[s]")
    ap.add_argument("--lateral-offset", type=float, default=0.0, help="start offset from the beam axis [m]")
    ap.add_argument("--yaw-offset", type=float, default=0.0, help="start yaw [rad]")
    ap.add_argument("--push-force", type=float, default=0.0, help="largest push force [N]; 0: no pushes")
    ap.add_argument("--push-all-directions", action="store_true", help="pushes in any horizontal direction (default lateral)")
    ap.add_argument("--push-duration", type=float, nargs=2, default=(0.1, 0.4), metavar=("MIN", "MAX"))
    ap.add_argument("--max-time", type=float, default=0.0, help="sim seconds; 0: from distance and speed")


def config_from_args(a) -> TrialConfig:
    return TrialConfig(map=a.map, gait=a.gait, duty_factor=a.duty_factor, speed=a.speed, seed=a.seed,
                       swing_time=a.swing_time, lateral_offset=a.lateral_offset, yaw_offset=a.yaw_offset,
                       push_force=a.push_force, push_lateral_only=not a.push_all_directions,
                       push_duration_min=a.push_duration[0], push_duration_max=a.push_duration[1],
                       max_time=a.max_time)


def code_version() -> str:
    import subprocess

    root = Path(__file__).resolve().parents[4]
    try:
        out = subprocess.run(["git", "-C", str(root), "describe", "--always", "--dirty", "--tags"],
                             capture_output=True, text=True, timeout=5)
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def default_bag_dir(cfg: TrialConfig) -> Path:
    root = Path(os.environ.get("DF_ROOT", Path.cwd())) / "bags"
    stamp = datetime.now().strftime("%Y%m%d_%H%M%S_%f")[:-3]
    name = f"{stamp}_{cfg.gait}{cfg.duty_factor:.2f}_v{cfg.speed:.2f}_{Path(cfg.map).stem}_s{cfg.seed}"
    return root / name


def node_specs(cfg: TrialConfig, bag_dir: Path, metadata: dict):
    map_path = str(resolve_map_path(cfg.map).resolve())
    common = {"use_sim_time": True}
    # The sim holds t = 0 until planner, MPC, driver and recorder all listen to its state.
    sim_params = dict(common, map=map_path, synchronous=True, start_subscribers=4, **sim_overrides(cfg))
    return {
        "recorder_node": NodeSpec("df_bringup", "recorder_node", params_files=[share_config("df_bringup", "df_bringup.yaml")],
                                  parameters=dict(common, bag_dir=str(bag_dir), trial_metadata=json.dumps(metadata))),
        "planner_node": NodeSpec("df_planner", "planner_node", params_files=[share_config("df_planner", "df_planner.yaml")],
                                 parameters=dict(common, map=map_path, **planner_overrides(cfg))),
        "mpc_node": NodeSpec("df_mpc", "mpc_node", params_files=[share_config("df_mpc", "df_mpc.yaml")],
                             parameters=dict(common, **mpc_overrides(cfg))),
        "driver_node": NodeSpec("df_driver", "driver_node", params_files=[share_config("df_driver", "df_driver.yaml")],
                                parameters=dict(common, synchronous=True)),
        "scripted_teleop": NodeSpec("df_bringup", "scripted_teleop",
                                    parameters=dict(common, linear_x=cfg.speed, start_time=cfg.twist_start,
                                                    ramp_time=cfg.twist_ramp, rate_hz=cfg.teleop_rate_hz)),
        "sim_node": NodeSpec("df_sim", "sim_node", params_files=[share_config("df_sim", "df_sim.yaml")],
                             parameters=sim_params),
    }


class StatusWatcher:
    """Follows /sim/status from the trial process: the trial ends at a fall, at the goal, or at the
    time limit (sim time)."""

    def __init__(self, goal_x: float):
        import rclpy
        from df_msgs.msg import SimStatus

        self.goal_x = goal_x
        self.last = None
        self.node = rclpy.create_node("df_trial_watcher")
        self.node.create_subscription(SimStatus, "/sim/status", self._on_status, 50)

    def _on_status(self, msg):
        self.last = msg

    def sim_time(self) -> float:
        if self.last is None:
            return -1.0
        return stamp_seconds(self.last.header.stamp)

    def spin(self, seconds: float):
        import rclpy

        rclpy.spin_once(self.node, timeout_sec=seconds)

    def graph_ready(self, expected) -> bool:
        """Every topic has at least the (publishers, subscribers) expected, as seen from here."""
        return all(self.node.count_publishers(t) >= p and self.node.count_subscribers(t) >= n
                   for t, (p, n) in expected.items())

    def done(self, limit: float) -> bool:
        s = self.last
        return s is not None and (s.fallen or s.base_x >= self.goal_x or self.sim_time() >= limit)


def run_ros_trial(cfg: TrialConfig, bag_dir: Path = None, log=print, wall_timeout: float = None,
                  domain_id: int = None, plot=None) -> dict:
    """Runs one trial through the nodes and returns its score (from the bag)."""
    import rclpy

    from df_bringup.bag_scoring import trace_from_bag
    from df_bringup.scoring import score_trial

    terrain = cfg.terrain()
    limit = cfg.time_limit()
    bag_dir = Path(bag_dir) if bag_dir else default_bag_dir(cfg)
    bag_dir.parent.mkdir(parents=True, exist_ok=True)
    metadata = dict(cfg.metadata(), code_version=code_version(), path="ros_nodes", time_limit=limit)
    env = loopback_env(domain_id)
    os.environ["ROS_DOMAIN_ID"] = env["ROS_DOMAIN_ID"]
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    specs = node_specs(cfg, bag_dir, metadata)
    logs = bag_dir.parent / (bag_dir.name + "_logs")
    wall_timeout = wall_timeout or 120.0 + limit * 20.0
    rclpy.init(args=[])
    watcher = StatusWatcher(terrain.goal_x)
    group = ProcessGroup(logs, env=env, echo=lambda s: log(s))
    wall0 = time.monotonic()
    try:
        for name in ("recorder_node", "planner_node", "mpc_node", "driver_node", "scripted_teleop"):
            proc = group.start(specs[name])
            if not proc.wait_for_output("parameters:", timeout=60):
                raise TrialError(f"{name} did not start:\n{proc.output()[-2000:]}")
        # Plans and forces must reach their consumers from the first tick on.
        expected = {"/plan": (1, 3), "/mpc/forces": (1, 2), "/cmd_vel": (1, 2)}
        deadline = time.monotonic() + 30
        while not watcher.graph_ready(expected):
            watcher.spin(0.05)
            if time.monotonic() > deadline:
                raise TrialError("the nodes did not discover each other within 30 s (DDS on loopback?)")
        watcher.spin(0.5)
        group.start(specs["sim_node"])
        while not watcher.done(limit):
            watcher.spin(0.05)
            dead = group.dead()
            if dead:
                name, rc = dead
                raise TrialError(f"{name} exited with code {rc} at sim time {watcher.sim_time():.3f} s; "
                                 f"log: {logs / (name + '.log')}")
            if time.monotonic() - wall0 > wall_timeout:
                raise TrialError(f"trial did not finish within {wall_timeout:.0f} s wall "
                                 f"(sim time {watcher.sim_time():.2f} s of {limit:.2f} s)")
        wall = time.monotonic() - wall0
        sim_t = watcher.sim_time()
    finally:
        codes = group.stop_all()
        watcher.node.destroy_node()
        rclpy.try_shutdown()
    if codes.get("recorder_node", 0) != 0:
        raise TrialError(f"recorder exited with code {codes['recorder_node']}: the bag may be incomplete "
                         f"(log {logs / 'recorder_node.log'})")
    trace = trace_from_bag(bag_dir)
    result = score_trial(trace, terrain)
    if plot:
        from df_bringup.campaign import plot_trajectories

        outcome = "crossed" if result["success"] else result["reason"]
        plot_trajectories([(f"{cfg.gait} d={cfg.duty_factor} {cfg.speed} m/s: {outcome}", trace, "tab:blue")],
                          terrain, Path(plot), f"{terrain.name}: base path and measured touchdowns ({bag_dir.name})")
        result["plot"] = str(plot)
    result.update(bag=str(bag_dir), wall_s=round(wall, 2), realtime_factor=round(sim_t / wall, 3) if wall > 0 else None,
                  gait=cfg.gait, duty_factor=cfg.duty_factor, speed=cfg.speed, seed=cfg.seed,
                  beam_width=terrain.beam_width, path="ros_nodes")
    return result


def main(argv=None):
    ap = argparse.ArgumentParser(prog="df_trial", description=__doc__.split("\n\n")[0])
    add_trial_arguments(ap)
    ap.add_argument("--bag", default=None, help="bag directory (default bags/<time>_<trial>)")
    ap.add_argument("--fast", action="store_true", help="run the cores in one process (no DDS, no bag)")
    ap.add_argument("--json", action="store_true", help="print only the JSON line")
    ap.add_argument("--plot", default=None, help="write a top-view PNG of the base path and touchdowns here")
    ap.add_argument("--video", default=None, metavar="PATH",
                    help="with --fast: render the trial off screen to this .gif (480x270, 20 fps)")
    a = ap.parse_args(argv)
    if a.video and not a.fast:
        ap.error("--video needs --fast (through the ROS nodes, sim_node's record_video parameter records one)")
    log = (lambda s: print(s, file=sys.stderr)) if a.json else print
    try:
        cfg = config_from_args(a)
        if a.fast:
            from df_bringup.fast_loop import run_fast_trial
            from df_sim.render import RenderUnavailable
            try:
                result, trace = run_fast_trial(cfg, video=a.video)
            except RenderUnavailable as e:
                raise TrialError(str(e)) from e
            result.update(path="fast", gait=cfg.gait, duty_factor=cfg.duty_factor, speed=cfg.speed, seed=cfg.seed)
            if a.plot:
                from df_bringup.campaign import plot_trajectories

                terrain = cfg.terrain()
                outcome = "crossed" if result["success"] else result["reason"]
                plot_trajectories([(f"{cfg.gait} d={cfg.duty_factor} {cfg.speed} m/s: {outcome}", trace, "tab:blue")],
                                  terrain, Path(a.plot), f"{terrain.name}: base path and touchdowns (fast path)")
                result["plot"] = str(a.plot)
        else:
            result = run_ros_trial(cfg, a.bag, log=log, plot=a.plot)
    except (ValueError, TrialError, FileNotFoundError) as e:
        print(json.dumps({"error": str(e)}))
        print(f"df_trial: {e}", file=sys.stderr)
        return 2
    print(json.dumps(result, default=_json_default))
    return 0


def _json_default(o):
    import numpy as np

    if isinstance(o, np.generic):
        return o.item()
    raise TypeError(type(o).__name__)


if __name__ == "__main__":
    sys.exit(main())
