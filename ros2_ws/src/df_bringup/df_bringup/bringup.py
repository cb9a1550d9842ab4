"""bringup: start the stack as separate processes with their parameter files (there is no
`ros2 launch` here): df_sim as a Go2 on its Unitree DDS interface (or nothing, with --robot: the
real Go2), planner, MPC, driver (owning the Go2 link), recorder and plan markers; optionally a
scripted teleop. All on the wall clock, as on the robot. --synchronous instead runs the sim in
lockstep with the stack over the same Go2 link, on sim time (as trials do). Watches the processes; on
SIGINT, or when any one dies, stops them all and exits (non-zero when a node died)."""

import argparse
import json
import signal
import sys
import time
from pathlib import Path

from df_bringup.process_group import NodeSpec, ProcessGroup
from df_bringup.recording import code_version
from df_bringup.trial_config import SIM_LINK_SETTINGS, share_config
from df_common.process_testing import loopback_env
from df_common.terrain import load_map, resolve_map_path


def specs(a):
    map_path = str(resolve_map_path(a.map).resolve())
    lockstep = a.synchronous and not a.robot
    sim_time = {"use_sim_time": lockstep}
    stamps = {"match_stamps": lockstep}
    link = {"link": "go2", "synchronous": lockstep}
    if not a.robot:
        link.update(SIM_LINK_SETTINGS)    # df_sim's Go2 starts standing (df_bringup.trial_config says why)
    driver_files = [share_config("df_driver", "df_driver.yaml")] + ([a.robot_params] if a.robot_params else [])
    out = [
        NodeSpec("df_planner", "planner_node", params_files=[share_config("df_planner", "df_planner.yaml")],
                 parameters=dict(sim_time, **stamps, map=map_path, gait=a.gait, duty_factor=a.duty_factor)),
        NodeSpec("df_mpc", "mpc_node", params_files=[share_config("df_mpc", "df_mpc.yaml")],
                 parameters=dict(sim_time, **stamps)),
        NodeSpec("df_driver", "driver_node", params_files=driver_files, parameters=dict(sim_time, **stamps, **link)),
    ]
    if a.record:
        meta = {"gait": a.gait, "duty_factor": a.duty_factor, "map": map_path, "speed": a.speed,
                "beam_width": load_map(map_path).beam_width, "code_version": code_version(),
                "source": "bringup", "robot": a.robot}
        out.append(NodeSpec("df_bringup", "recorder_node", params_files=[share_config("df_bringup", "df_bringup.yaml")],
                            parameters=dict(sim_time, bag_name=f"bringup_{a.gait}{a.duty_factor:.2f}",
                                            trial_metadata=json.dumps(meta))))
    out.append(NodeSpec("df_bringup", "plan_markers_node", params_files=[share_config("df_bringup", "df_bringup.yaml")],
                        parameters=sim_time))
    if a.speed is not None:
        out.append(NodeSpec("df_bringup", "scripted_teleop", parameters=dict(sim_time, linear_x=a.speed)))
    if not a.robot:
        sim = {"interface": "unitree_dds", "synchronous": lockstep}
        out.append(NodeSpec("df_sim", "sim_node", params_files=[share_config("df_sim", "df_sim.yaml")],
                            parameters=dict(map=map_path, **sim, viewer=a.viewer)))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(prog="bringup", description=__doc__.split("\n\n")[0])
    ap.add_argument("--map", default="maps/beam_0.15.yaml")
    ap.add_argument("--gait", choices=("trot", "walk"), default="trot")
    ap.add_argument("--duty-factor", type=float, default=0.75)
    ap.add_argument("--speed", type=float, default=None, help="start a scripted teleop at this forward speed")
    ap.add_argument("--synchronous", action="store_true",
                    help="lockstep: the sim steps only on leg commands, over ROS topics on sim time (as trials)")
    ap.add_argument("--no-record", dest="record", action="store_false", help="no bag")
    ap.add_argument("--viewer", action="store_true", help="MuJoCo viewer (needs a display)")
    ap.add_argument("--robot", action="store_true", help="the real Go2 instead of df_sim (docs/hardware.md)")
    ap.add_argument("--robot-params", default=None, metavar="YAML",
                    help="with --robot: the driver's parameter file for the robot's network (go2.dds.*)")
    ap.add_argument("--logs", default=None, help="folder for the node logs (default bags/bringup_logs_<time>)")
    a = ap.parse_args(argv)
    try:
        node_specs = specs(a)
    except (ValueError, FileNotFoundError) as e:
        print(f"bringup: {e}", file=sys.stderr)
        return 2
    logs = Path(a.logs) if a.logs else Path("bags") / time.strftime("bringup_logs_%Y%m%d_%H%M%S")
    stop = {"signal": None}

    def on_signal(signum, frame):
        stop["signal"] = signum

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    code = 0
    with ProcessGroup(logs, env=loopback_env(), echo=print) as group:
        for spec in node_specs:
            group.start(spec)
        print(f"bringup: {len(node_specs)} nodes running (logs in {logs}); Ctrl-C stops them all")
        while stop["signal"] is None:
            dead = group.dead()
            if dead:
                name, rc = dead
                print(f"bringup: {name} exited with code {rc}; stopping the others "
                      f"(log {logs / (name + '.log')})", file=sys.stderr)
                code = 1
                break
            time.sleep(0.1)
        codes = group.stop_all()
    # 0: stopped on SIGINT; -SIGINT: interrupted before its handlers were installed (still starting).
    bad = {n: c for n, c in codes.items() if c not in (0, None, -signal.SIGINT)}
    if bad and code == 0 and stop["signal"] is not None:
        print(f"bringup: nodes that did not stop cleanly: {bad}", file=sys.stderr)
    print(f"bringup: stopped ({', '.join(f'{n} {c}' for n, c in codes.items())})")
    return code or (1 if bad else 0)


if __name__ == "__main__":
    sys.exit(main())
