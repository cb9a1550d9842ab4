"""df_sim_bench: how fast the simulator runs.

- step_us: microseconds per mj_step of the Go2 standing on the beam scene (in-process, no ROS),
  and tick_us: one whole control tick of the core (2 physics steps, state, contacts, falls).
- realtime_factor: sim seconds per wall second of the sim node in real-time and synchronous mode,
  with a standing controller (df_sim.stand_node) in another process answering every state. Both
  processes are started here, on localhost only (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST) and on a
  ROS domain of their own; the factor is measured from /clock over `--duration` wall seconds.

    df_sim_bench --json                 # everything (needs df_msgs built and sourced)
    df_sim_bench --json --physics-only  # step_us and tick_us only
"""

import argparse
import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

from df_common.bench_output import add_json_flag, print_figures


def physics_benchmark(map_path: str, steps: int = 5000, repeats: int = 5) -> dict:
    import mujoco
    import numpy as np

    from df_common.terrain import load_map
    from df_sim.params import SimParameters
    from df_sim.simulation import Go2Simulation
    from df_sim.stand_controller import StandController

    sim = Go2Simulation(load_map(map_path), SimParameters())
    controller = StandController()
    for _ in range(250):                       # settle on the feet: 0.5 s
        sim.set_command(controller.command(sim.robot_state()))
        sim.step_control()
    m, d = sim.model, sim.data
    per_step = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        mujoco.mj_step(m, d, nstep=steps)
        per_step.append((time.perf_counter() - t0) / steps * 1e6)
    sim.reset()
    ticks = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(steps // 10):
            sim.set_command(controller.command(sim.robot_state()))
            sim.step_control()
        ticks.append((time.perf_counter() - t0) / (steps // 10) * 1e6)
    return {"step_us": float(np.median(per_step)), "tick_us": float(np.median(ticks)),
            "contacts": int(d.ncon), "fallen": bool(sim.fall_status().fallen)}


def _start(cmd, env, log_path):
    log = open(log_path, "w")
    return subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True), log


def _stop(proc, log):
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    log.close()


def node_benchmark(map_path: str, synchronous: bool, duration: float, startup_timeout: float,
                   log_dir: Path) -> dict:
    """Run sim node + stand node; measure d(sim time)/d(wall time) from /clock."""
    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["ROS_DOMAIN_ID"] = str(random.randint(150, 230))
    mode = "synchronous" if synchronous else "realtime"
    # the sim's ROS-topic interface, answered by df_sim's own joint-PD stand (no stack)
    sim_cmd = [sys.executable, "-m", "df_sim.sim_node", "--ros-args", "-p", f"map:={map_path}", "-p", "interface:=ros",
               "-p", f"synchronous:={'true' if synchronous else 'false'}"]
    stand_cmd = [sys.executable, "-m", "df_sim.stand_node"]
    procs = []
    result = {"mode": mode}
    try:
        procs.append(_start(stand_cmd, env, log_dir / f"stand_{mode}.log"))
        procs.append(_start(sim_cmd, env, log_dir / f"sim_{mode}.log"))
        result.update(_measure_clock(env["ROS_DOMAIN_ID"], duration, startup_timeout))
    finally:
        for proc, log in reversed(procs):
            _stop(proc, log)
    return result


def _measure_clock(domain_id: str, duration: float, startup_timeout: float) -> dict:
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ["ROS_DOMAIN_ID"] = domain_id
    import rclpy
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    from df_common.loop_timing import stamp_seconds
    from df_msgs.msg import SimStatus

    rclpy.init()
    node = Node("df_sim_bench")
    samples = []
    status = {}

    def on_clock(msg):
        samples.append((time.monotonic(), stamp_seconds(msg.clock)))

    def on_status(msg):
        status.update(fallen=msg.fallen, fall_reason=msg.fall_reason, watchdog=msg.watchdog_active,
                      reported_rtf=msg.realtime_factor, rejected=msg.rejected_commands)

    node.create_subscription(Clock, "/clock", on_clock, QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
    node.create_subscription(SimStatus, "/sim/status", on_status, 10)
    try:
        t_start = time.monotonic()
        # Started: the clock runs and the stand controller has answered (the watchdog is off).
        while time.monotonic() - t_start < startup_timeout:
            rclpy.spin_once(node, timeout_sec=0.1)
            if len(samples) > 50 and status and not status["watchdog"]:
                break
        else:
            return {"error": f"sim node did not start within {startup_timeout:.0f} s (see the logs)"}
        for _ in range(20):                 # one more second to settle
            rclpy.spin_once(node, timeout_sec=0.05)
        samples.clear()
        t_end = time.monotonic() + duration
        while time.monotonic() < t_end:
            rclpy.spin_once(node, timeout_sec=0.1)
        if len(samples) < 2:
            return {"error": "no /clock messages during the measurement"}
        (w0, s0), (w1, s1) = samples[0], samples[-1]
        return {"realtime_factor": (s1 - s0) / (w1 - w0), "sim_seconds": s1 - s0, "wall_seconds": w1 - w0,
                **status}
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_json_flag(parser)
    parser.add_argument("--physics-only", action="store_true", help="only step_us / tick_us (no ROS)")
    parser.add_argument("--map", default="maps/beam_0.15.yaml")
    parser.add_argument("--duration", type=float, default=10.0, help="wall seconds per node measurement")
    parser.add_argument("--startup-timeout", type=float, default=60.0)
    parser.add_argument("--log-dir", default="log/df_sim_bench")
    args = parser.parse_args(argv)

    out = physics_benchmark(args.map)
    if not args.physics_only:
        log_dir = Path(args.log_dir)
        log_dir.mkdir(parents=True, exist_ok=True)
        runs = {}
        for synchronous in (False, True):
            # Each measurement in a fresh process: rclpy is initialised once per process.
            proc = subprocess.run(
                [sys.executable, "-m", "df_sim.bench", "--node-run", "sync" if synchronous else "realtime",
                 "--map", args.map, "--duration", str(args.duration), "--startup-timeout",
                 str(args.startup_timeout), "--log-dir", str(log_dir)],
                capture_output=True, text=True)
            try:
                runs["synchronous" if synchronous else "realtime"] = json.loads(proc.stdout.strip().splitlines()[-1])
            except (ValueError, IndexError):
                runs["synchronous" if synchronous else "realtime"] = {"error": proc.stderr[-2000:]}
        out = {"realtime_factor": {k: v.get("realtime_factor") for k, v in runs.items()},
               "step_us": out["step_us"], "tick_us": out["tick_us"], "runs": runs}
    print_figures(out, args.json, lambda figures: "\n".join(f"{k}: {v}" for k, v in figures.items()))
    return 0


def _node_run(argv):
    parser = argparse.ArgumentParser()
    parser.add_argument("--node-run", choices=("realtime", "sync"))
    parser.add_argument("--map")
    parser.add_argument("--duration", type=float)
    parser.add_argument("--startup-timeout", type=float)
    parser.add_argument("--log-dir")
    a = parser.parse_args(argv)
    result = node_benchmark(a.map, a.node_run == "sync", a.duration, a.startup_timeout, Path(a.log_dir))
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    if "--node-run" in sys.argv:
        sys.exit(_node_run(sys.argv[1:]))
    sys.exit(main())
