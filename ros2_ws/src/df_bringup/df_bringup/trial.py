"""df_trial: one beam trial through the ROS nodes (df_sim in synchronous mode, planner, MPC,
driver, scripted teleop, recorder as separate processes), scored from its bag alone.

Prints one JSON line: outcome (crossed, fell or fault, df_bringup.scoring), reason, faults,
distance_m, time_s, foothold margins, solve-time statistics, rates, the code's commit, the bag's
path. Exits 0 when the robot crossed or fell, 1 on a fault (a node died, stalled or reported an
error, the stack never started: our software, not the robot), 2 on bad arguments."""

import argparse
import json
import os
import sys
import time
from pathlib import Path

from df_bringup.process_group import NodeSpec, ProcessGroup
from df_bringup.recording import code_version, default_bag_dir
from df_bringup.trial_config import (SIM_LINK_SETTINGS, TrialConfig, add_push_arguments, driver_overrides,
                                     mpc_overrides, parse_overrides, planner_overrides, push_arguments, push_fields,
                                     share_config, sim_overrides, trial_variation)
from df_common.process_testing import loopback_env
from df_common.terrain import resolve_map_path


class TrialError(RuntimeError):
    """The trial could not run (as opposed to: the robot fell)."""


class TrialFault(TrialError):
    """The stack failed while the trial ran (a node died, did not start, the trial stalled): the
    trial ends and is scored as a `fault` naming what failed."""

    def __init__(self, fault):
        super().__init__(fault.describe())
        self.fault = fault


# After the trial's end is seen, the nodes run on for this much sim time before they are stopped,
# so that the recorder has the messages of the end (the fall's /sim/status, the odometry past the
# goal) whatever order the stop signals reach the processes in. Stopping at once lost the last
# /sim/status of 4 in 10 falls, which then scored as timeouts.
EPILOGUE_S = 0.1
EPILOGUE_WALL_S = 5.0    # at most this long in wall time (a stack that stops answering after the end)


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
    add_push_arguments(ap)
    ap.add_argument("--max-time", type=float, default=0.0, help="sim seconds; 0: from distance and speed")
    ap.add_argument("--state-source", choices=("mocap", "estimator", "fused"), default=d["state_source"].default,
                    help="the state the stack walks on: motion capture, the onboard estimator, or both fused")
    ap.add_argument("--no-variation", action="store_true",
                    help="no trial variation (start pose, sensor noise and biases, latency, friction, payload: "
                         "docs/sim.md): a deterministic trial, every seed the same")


def config_from_args(a) -> TrialConfig:
    return TrialConfig(map=a.map, gait=a.gait, duty_factor=a.duty_factor, speed=a.speed, seed=a.seed,
                       swing_time=a.swing_time, lateral_offset=a.lateral_offset, yaw_offset=a.yaw_offset,
                       max_time=a.max_time, state_source=a.state_source, variation=not a.no_variation,
                       **push_arguments(a))


def trial_bag_name(cfg: TrialConfig) -> str:
    """What a trial's bag is named after (df_bringup.recording.default_bag_dir adds the time)."""
    return f"{cfg.gait}{cfg.duty_factor:.2f}_v{cfg.speed:.2f}_{Path(cfg.map).stem}_s{cfg.seed}"


# Each node must have started (logged its parameters) this long after the trial started them.
NODE_START_TIMEOUT_S = 60.0
# The nodes that put the robot's TF and its plan into the bag for a viewer; nothing is scored from them.
VIEWER_NODES = ("robot_state_publisher_node", "plan_markers_node")


def node_specs(cfg: TrialConfig, bag_dir: Path, metadata: dict, dds_domain: int = 1):
    """A lockstep trial's nodes: df_sim as a Go2 on the Unitree DDS domain `dds_domain`, synchronous,
    answered by the driver's robot link in lockstep (docs/interfaces.md, "Lockstep over the Go2 link"),
    the link's settings for df_sim's Go2 (SIM_LINK_SETTINGS) as in every trial."""
    map_path = str(resolve_map_path(cfg.map).resolve())
    common = {"use_sim_time": True}
    # The sim holds t = 0 until the driver and the recorder listen to its motion capture and the
    # recorder and the trial to its status; the driver answers the first state once the recorder
    # listens to its bag topics (planner and MPC take /robot_state from the driver, and are waited
    # for before the sim starts).
    sim_params = dict(common, map=map_path, synchronous=True, start_subscribers=2, interface="unitree_dds",
                      **{"dds.domain_id": dds_domain}, **sim_overrides(cfg))
    driver_params = dict(common, link="go2", synchronous=True, start_subscribers=1,
                         **{"go2.dds.domain_id": dds_domain}, **SIM_LINK_SETTINGS, **driver_overrides(cfg))
    return {
        "recorder_node": NodeSpec("df_bringup", "recorder_node",
                                  params_files=[share_config("df_bringup", "df_bringup.yaml")],
                                  parameters=dict(common, bag_dir=str(bag_dir), trial_metadata=json.dumps(metadata))),
        "planner_node": NodeSpec("df_planner", "planner_node",
                                 params_files=[share_config("df_planner", "df_planner.yaml")],
                                 parameters=dict(common, map=map_path, **planner_overrides(cfg))),
        "mpc_node": NodeSpec("df_mpc", "mpc_node", params_files=[share_config("df_mpc", "df_mpc.yaml")],
                             parameters=dict(common, **mpc_overrides(cfg))),
        "driver_node": NodeSpec("df_driver", "driver_node", params_files=[share_config("df_driver", "df_driver.yaml")],
                                parameters=driver_params),
        "scripted_teleop": NodeSpec("df_bringup", "scripted_teleop",
                                    parameters=dict(common, linear_x=cfg.speed, start_time=cfg.twist_start,
                                                    ramp_time=cfg.twist_ramp, rate_hz=cfg.teleop_rate_hz)),
        "sim_node": NodeSpec("df_sim", "sim_node", params_files=[share_config("df_sim", "df_sim.yaml")],
                             parameters=sim_params),
        # TF, robot model and plan markers, so that the bag shows the robot and its plan in a viewer.
        "robot_state_publisher_node": NodeSpec("df_bringup", "robot_state_publisher_node",
                                               params_files=[share_config("df_bringup", "df_bringup.yaml")],
                                               parameters=dict(common)),
        "plan_markers_node": NodeSpec("df_bringup", "plan_markers_node",
                                      params_files=[share_config("df_bringup", "df_bringup.yaml")],
                                      parameters=dict(common)),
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
        return self.last.sim_time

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


def trial_node_specs(cfg: TrialConfig, bag_dir: Path, metadata: dict, realtime: bool, ros_domain: int,
                     tap: bool = False, viewers: bool = True) -> dict:
    """The nodes of a lockstep trial (node_specs; viewers false: without robot_state_publisher_node
    and plan_markers_node), or of a real-time one: df_bringup.realtime_trial's hardware
    configuration, without the viewer nodes and the scripted teleop (the trial process publishes
    the twist)."""

    from df_bringup.realtime_trial import go2_dds_domain, realtime_node_specs

    if not realtime:
        specs = node_specs(cfg, bag_dir, metadata, go2_dds_domain(ros_domain))
        if not viewers:
            for name in VIEWER_NODES:
                del specs[name]
        return specs
    # No viewer nodes: they are not part of a robot's computer, and the 2 cores here run the robot
    # too. The bag has /robot_state and /plan, from which a viewer draws the robot and its plan.
    return realtime_node_specs(cfg, bag_dir, metadata, go2_dds_domain(ros_domain), tap=tap)


def run_ros_trial(cfg: TrialConfig, bag_dir: Path = None, log=print, wall_timeout: float = None,
                  domain_id: int = None, plot=None, on_progress=None, realtime: bool = False,
                  go2_tap: bool = False, viewers: bool = True) -> dict:
    """Runs one trial through the nodes and returns its score (from the bag, plus the faults the
    trial process saw: a node that died or did not start, a trial that stalled). on_progress(sim
    time, ProcessGroup), if given, is called every 50 ms while the sim runs (progress display, or
    a test that stops a node). realtime: the hardware configuration on the wall clock instead of
    lockstep (df_bringup.realtime_trial), with its real-time figures in the result. viewers false:
    no TF and plan markers in the bag (campaigns: what is scored is the same, at a sixth less CPU)."""
    import math

    import rclpy

    from df_bringup.bag_reader import BagReadError
    from df_bringup.bag_scoring import trace_from_bag
    from df_bringup.scoring import Fault, TrialTrace, score_trial
    import numpy as np

    terrain = cfg.terrain()
    limit = cfg.time_limit()
    bag_dir = Path(bag_dir) if bag_dir else default_bag_dir(bag_name=trial_bag_name(cfg))
    bag_dir.parent.mkdir(parents=True, exist_ok=True)
    path = "realtime" if realtime else "ros_nodes"
    metadata = dict(cfg.metadata(), code_version=code_version(), path=path, time_limit=limit)
    env = loopback_env(domain_id)
    os.environ["ROS_DOMAIN_ID"] = env["ROS_DOMAIN_ID"]
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    specs = trial_node_specs(cfg, bag_dir, metadata, realtime, int(env["ROS_DOMAIN_ID"]), tap=go2_tap,
                             viewers=viewers)
    logs = bag_dir.parent / (bag_dir.name + "_logs")
    wall_timeout = wall_timeout or 120.0 + limit * 20.0
    rclpy.init(args=[])
    watcher = StatusWatcher(terrain.goal_x)
    group = ProcessGroup(logs, env=env, echo=lambda s: log(s))
    teleop, cpu = None, None
    if realtime:
        from df_bringup.realtime_trial import REALTIME_PRIORITIES, CpuMeter, TwistOnSimTime
        from df_common.node_support import set_realtime_priority

        teleop, cpu = TwistOnSimTime(watcher.node, cfg), CpuMeter()
    wall0 = time.monotonic()
    trial_faults = []
    wall, sim_t = 0.0, -1.0
    try:
        # All but the sim at once (each spends 1-2 s of CPU importing its libraries: started one
        # after the other they would leave a core idle), then each waited for.
        started = [(name, group.start(specs[name])) for name in
                   ("recorder_node", "planner_node", "mpc_node", "driver_node", "scripted_teleop",
                    "robot_state_publisher_node", "plan_markers_node") if name in specs]
        start_deadline = time.monotonic() + NODE_START_TIMEOUT_S
        for name, proc in started:
            if not proc.wait_for_output("parameters:", timeout=max(0.0, start_deadline - time.monotonic())):
                raise TrialFault(Fault(-math.inf, name, "node_died",
                                       f"did not start within {NODE_START_TIMEOUT_S:.0f} s; "
                                       f"log {logs / (name + '.log')}:\n"
                                       f"{proc.output()[-2000:]}"))
        # Plans and forces must reach their consumers from the first tick on.
        twist_topic = "/cmd_vel" if realtime else "/cmd_vel_scheduled"
        expected = {"/robot_state": (1, 3), "/plan": (1, 3), "/mpc/forces": (1, 2), twist_topic: (1, 2)}
        if "plan_markers_node" in specs:
            expected.update({"/tf": (1, 1), "/plan_markers": (1, 1)})
        deadline = time.monotonic() + 30
        while not watcher.graph_ready(expected):
            watcher.spin(0.05)
            if time.monotonic() > deadline:
                raise TrialFault(Fault(-math.inf, "trial", "missing_topic",
                                       "the nodes did not discover each other within 30 s (DDS on loopback?): "
                                       + ", ".join(f"{t} has {watcher.node.count_publishers(t)} publishers, "
                                                   f"{watcher.node.count_subscribers(t)} subscribers"
                                                   for t in expected)))
        watcher.spin(0.5)
        group.start(specs["sim_node"])
        if cpu is not None:
            cpu.start({name: p.proc.pid for name, p in group.procs}, time.monotonic())
        if teleop is not None:
            # after the last node started (children inherit it): this process is the teleop now
            refused = set_realtime_priority(REALTIME_PRIORITIES["teleop"])
            if refused:
                log(f"df_trial: teleop priority: {refused}")
        ended = None             # (sim time, wall time) the end was seen
        while ended is None or (watcher.sim_time() < ended[0] + EPILOGUE_S
                                and time.monotonic() < ended[1] + EPILOGUE_WALL_S):
            watcher.spin(0.02 if teleop is not None else 0.05)
            if teleop is not None:
                teleop.update(time.monotonic(), watcher.sim_time())
            if on_progress is not None:
                on_progress(watcher.sim_time(), group)
            dead = group.dead()
            if dead:
                name, rc = dead
                raise TrialFault(Fault(watcher.sim_time(), name, "node_died",
                                       f"exited with code {rc} while the trial ran; log {logs / (name + '.log')}"))
            if ended is None and watcher.done(limit):
                ended = (watcher.sim_time(), time.monotonic())
            if time.monotonic() - wall0 > wall_timeout:
                raise TrialFault(Fault(watcher.sim_time(), "trial", "stalled",
                                       f"did not finish within {wall_timeout:.0f} s wall (sim time "
                                       f"{watcher.sim_time():.2f} s of {limit:.2f} s): the stack stopped "
                                       "answering the sim"))
    except TrialFault as e:
        trial_faults.append(e.fault)
        log(f"df_trial: fault: {e}")
    finally:
        if teleop is not None:
            set_realtime_priority(0)      # scoring, and the next trial's nodes, on the default scheduler
        wall = time.monotonic() - wall0
        sim_t = watcher.sim_time()
        cpu_share = cpu.stop({name: p.proc.pid for name, p in group.procs}, time.monotonic()) if cpu else None
        codes = group.stop_all()
        watcher.node.destroy_node()
        rclpy.try_shutdown()
    reported = {f.source for f in trial_faults}
    for name, code in codes.items():
        if code not in (0, None) and name not in reported:
            # The recorder's bag may then be incomplete: nothing in it can be trusted.
            t = -math.inf if name == "recorder_node" else math.inf
            trial_faults.append(Fault(t, name, "node_died", f"exited with code {code} when stopped; "
                                                            f"log {logs / (name + '.log')}"))
    try:
        trace = trace_from_bag(bag_dir, terrain)
    except (BagReadError, FileNotFoundError) as e:
        trace = TrialTrace(t=np.zeros(0), base_position=np.zeros((0, 3)))
        trial_faults.append(Fault(-math.inf, "recorder_node", "missing_topic", f"no readable bag: {e}"))
    if realtime:
        from df_bringup.realtime_trial import clock_offset
        from df_bringup.scoring import on_sim_time

        try:
            trace = on_sim_time(trace, clock_offset(bag_dir))
        except (BagReadError, FileNotFoundError):
            pass                       # no bag: the fault above says so
    trace.faults = trace.faults + trial_faults
    trace.time_limit = limit
    result = score_trial(trace, terrain)
    if plot:
        from df_bringup.campaign import plot_trajectories

        outcome = result["outcome"] if result["outcome"] == "crossed" else f"{result['outcome']}: {result['reason']}"
        plot_trajectories([(f"{cfg.gait} d={cfg.duty_factor} {cfg.speed} m/s: {outcome}", trace, "tab:blue")],
                          terrain, Path(plot), f"{terrain.name}: base path and measured touchdowns ({bag_dir.name})")
        result["plot"] = str(plot)
    result.update(bag=str(bag_dir), wall_s=round(wall, 2),
                  realtime_factor=round(sim_t / wall, 3) if wall > 0 and sim_t > 0 else None,
                  gait=cfg.gait, duty_factor=cfg.duty_factor, speed=cfg.speed, seed=cfg.seed,
                  beam_width=terrain.beam_width, path=path, code_version=metadata["code_version"],
                  variation=trial_variation(cfg), **push_fields(cfg))
    if realtime:
        from df_bringup.realtime_trial import realtime_figures

        try:
            result.update(realtime_figures(bag_dir))
        except (BagReadError, FileNotFoundError) as e:
            log(f"df_trial: no real-time figures: {e}")
        result.update(cpu_share=cpu_share, realtime_factor=None)   # the wall clock: sim_realtime_factor says it
    return result


def main(argv=None):
    ap = argparse.ArgumentParser(prog="df_trial", description=__doc__.split("\n\n")[0])
    add_trial_arguments(ap)
    ap.add_argument("--bag", default=None, help="bag directory (default bags/<time>_<trial>)")
    ap.add_argument("--fast", action="store_true", help="run the cores in one process (no DDS, no bag)")
    ap.add_argument("--realtime", action="store_true",
                    help="the hardware configuration on the wall clock: df_sim as a Go2 on Unitree DDS at real "
                         "time, the driver owning the link; adds the real-time figures to the JSON")
    ap.add_argument("--go2-tap", action="store_true",
                    help="with --realtime: the recorder records every LowState and LowCmd from the Go2 link")
    ap.add_argument("--json", action="store_true", help="print only the JSON line")
    ap.add_argument("--plot", default=None, help="write a top-view PNG of the base path and touchdowns here")
    ap.add_argument("--video", default=None, metavar="PATH",
                    help="with --fast: render the trial off screen to this .gif (480x270, 20 fps)")
    ap.add_argument("--set", nargs="+", default=[], metavar="PKG.PARAM=VALUE",
                    help="with --fast: config values of df_sim, df_planner, df_mpc or df_driver for this trial "
                         "(e.g. one variation component: df_sim.variation.latency_min_ticks=2); the JSON "
                         "records them as overrides")
    a = ap.parse_args(argv)
    if a.realtime and a.fast:
        ap.error("--realtime and --fast exclude each other (--fast runs the cores in one process, no clock to keep)")
    if a.video and not a.fast:
        ap.error("--video needs --fast (through the ROS nodes, sim_node's record_video parameter records one)")
    if a.set and not a.fast:
        ap.error("--set needs --fast")
    log = (lambda s: print(s, file=sys.stderr)) if a.json else print
    try:
        cfg = config_from_args(a)
        if a.fast:
            from df_bringup.fast_loop import run_fast_trial
            from df_sim.render import RenderUnavailable
            try:
                overrides = parse_overrides(a.set)
                result, trace = run_fast_trial(cfg, video=a.video, overrides=overrides)
            except RenderUnavailable as e:
                raise TrialError(str(e)) from e
            result.update(path="fast", gait=cfg.gait, duty_factor=cfg.duty_factor, speed=cfg.speed, seed=cfg.seed,
                          code_version=code_version(), **push_fields(cfg))
            if overrides:
                result["overrides"] = overrides
            if a.plot:
                from df_bringup.campaign import plot_trajectories

                terrain = cfg.terrain()
                outcome = result["outcome"] if result["outcome"] == "crossed" else \
                    f"{result['outcome']}: {result['reason']}"
                plot_trajectories([(f"{cfg.gait} d={cfg.duty_factor} {cfg.speed} m/s: {outcome}", trace, "tab:blue")],
                                  terrain, Path(a.plot), f"{terrain.name}: base path and touchdowns (fast path)")
                result["plot"] = str(a.plot)
        else:
            result = run_ros_trial(cfg, a.bag, log=log, plot=a.plot, realtime=a.realtime, go2_tap=a.go2_tap)
    except (ValueError, TrialError, FileNotFoundError) as e:
        print(json.dumps({"error": str(e)}))
        print(f"df_trial: {e}", file=sys.stderr)
        return 2
    print(json.dumps(result, default=_json_default))
    if result["outcome"] == "fault":
        print(f"df_trial: fault: {result['reason']}", file=sys.stderr)
        return 1
    return 0


def _json_default(o):
    import numpy as np

    if isinstance(o, np.generic):
        return o.item()
    raise TypeError(type(o).__name__)


if __name__ == "__main__":
    sys.exit(main())
