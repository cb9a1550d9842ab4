"""What a real-time trial (`df_trial --realtime`) runs and measures: the hardware configuration on
the wall clock. df_sim is a Go2 on its Unitree DDS interface at real-time factor 1 (LowState out,
LowCmd in, /mocap/odom as motion capture), driver_node owns the Go2 link (link go2), planner and MPC run
on the newest states (match_stamps false), and nothing runs on sim time: the robot does not wait.

The trial process itself is the teleop (a twist scheduled on the sim's clock as /sim/status gives
it: the same schedule as a lockstep trial's scripted teleop), and it measures what the real-time
targets of docs/benchmarks.md name: the share of LowStates answered by a LowCmd within 2 ms (as the
simulated Go2 counts them), the MPC's rate and fallbacks, the sim's real-time factor, and each
process's share of a core."""

from pathlib import Path

from df_bringup.process_group import NodeSpec
from df_bringup.trial_config import SIM_LINK_SETTINGS, TrialConfig, driver_overrides, mpc_overrides, \
    planner_overrides, share_config, sim_overrides

# The driver's LowState-to-LowCmd deadline, as the simulated Go2 judges it (df_sim.unitree_dds).
SIM_DIAGNOSTICS = "df_sim: simulation"
LINK_DIAGNOSTICS = "df_driver: go2 link"
MPC_DIAGNOSTICS = "df_mpc: mpc_node"


# SCHED_FIFO priorities, as a robot computer runs its control stack (docs/hardware.md): the simulated
# robot above everything (a real Go2 has its own computer), then the 2 ms link, the MPC, the
# planner, and below them the trial's own teleop (the operator's /cmd_vel: a teleop starved by
# other work on the machine makes the planner stop the robot); recorder and viewers on the default
# scheduler take what is left.
REALTIME_PRIORITIES = {"sim_node": 80, "driver_node": 70, "mpc_node": 60, "planner_node": 50, "teleop": 40}


def go2_dds_domain(ros_domain: int) -> int:
    """The CycloneDDS domain of rt/lowcmd and rt/lowstate for a trial on ROS domain `ros_domain`:
    one of its own, so that trials side by side (campaigns, tests) never hear each other's robot."""
    return 1 + int(ros_domain) % 200


def realtime_node_specs(cfg: TrialConfig, bag_dir: Path, metadata: dict, dds_domain: int, tap: bool = False) -> dict:
    """tap: the recorder also listens to the Go2 link and records every LowState and LowCmd
    (go2_tap.py); without it the bag has the driver's /joint_states, /foot_contacts and
    /leg_command at go2.state_rate_hz (50 Hz). Off by default here: on these 2 cores, which also run
    the robot, the third participant on the link costs the sim and the driver a copy of every sample."""
    import json

    from df_common.terrain import resolve_map_path

    map_path = str(resolve_map_path(cfg.map).resolve())
    wall = {"use_sim_time": False, "match_stamps": False}
    prio = REALTIME_PRIORITIES
    dds = {"dds.domain_id": dds_domain}
    return {
        "recorder_node": NodeSpec("df_bringup", "recorder_node",
                                  params_files=[share_config("df_bringup", "df_bringup.yaml")],
                                  parameters={"use_sim_time": False, "bag_dir": str(bag_dir),
                                              "trial_metadata": json.dumps(metadata), "go2_tap.enabled": bool(tap),
                                              "go2_tap.dds.domain_id": dds_domain}),
        "planner_node": NodeSpec("df_planner", "planner_node",
                                 params_files=[share_config("df_planner", "df_planner.yaml")],
                                 parameters=dict(wall, map=map_path, realtime_priority=prio["planner_node"],
                                                 **planner_overrides(cfg))),
        "mpc_node": NodeSpec("df_mpc", "mpc_node", params_files=[share_config("df_mpc", "df_mpc.yaml")],
                             parameters=dict(wall, realtime_priority=prio["mpc_node"], **mpc_overrides(cfg))),
        "driver_node": NodeSpec("df_driver", "driver_node", params_files=[share_config("df_driver", "df_driver.yaml")],
                                parameters=dict(wall, link="go2", realtime_priority=prio["driver_node"],
                                                **{"go2.dds.domain_id": dds_domain}, **SIM_LINK_SETTINGS,
                                                **driver_overrides(cfg))),
        "sim_node": NodeSpec("df_sim", "sim_node", params_files=[share_config("df_sim", "df_sim.yaml")],
                             # switched on once the recorder and the driver (/mocap/odom), the recorder and
                             # the trial (/sim/status) listen
                             parameters=dict(map=map_path, interface="unitree_dds", synchronous=False,
                                             start_subscribers=2,
                                             realtime_factor=1.0, realtime_priority=prio["sim_node"], **dds,
                                             **sim_overrides(cfg))),
    }


class TwistOnSimTime:
    """The trial's teleop: /cmd_vel at rate_hz, the twist of df_bringup.scripted_teleop's schedule
    at the sim time of the newest /sim/status (zero before the first)."""

    def __init__(self, node, cfg: TrialConfig):
        from geometry_msgs.msg import Twist

        from df_bringup.scripted_teleop import TwistSchedule

        self._Twist = Twist
        self.schedule = TwistSchedule(cfg.speed, start=cfg.twist_start, ramp=cfg.twist_ramp)
        self.pub = node.create_publisher(Twist, "/cmd_vel", 10)
        self.period = 1.0 / cfg.teleop_rate_hz
        self._next = 0.0

    def update(self, wall_now: float, sim_time: float):
        if wall_now < self._next:
            return
        self._next = wall_now + self.period
        msg = self._Twist()
        msg.linear.x, msg.linear.y, msg.angular.z = self.schedule.at(sim_time) if sim_time >= 0 else (0.0, 0.0, 0.0)
        self.pub.publish(msg)


class CpuMeter:
    """Each process's share of one core between `start()` and `stop()`, from /proc/<pid>/stat
    (user + system time of the process and its threads)."""

    def __init__(self):
        self._start = {}
        self.share = {}

    @staticmethod
    def _cpu_s(pid):
        from df_common.process_testing import cpu_seconds

        try:
            return cpu_seconds(pid)
        except OSError:            # the process has gone
            return None

    def start(self, pids: dict, wall: float):
        self._start = {name: (self._cpu_s(pid), wall) for name, pid in pids.items()}

    def stop(self, pids: dict, wall: float):
        for name, pid in pids.items():
            cpu = self._cpu_s(pid)
            begin = self._start.get(name)
            if cpu is None or begin is None or begin[0] is None or wall <= begin[1]:
                continue
            self.share[name] = round((cpu - begin[0]) / (wall - begin[1]), 3)
        return dict(self.share)


def clock_offset(bag_dir) -> float:
    """Stamp minus sim time of the bag's /sim/status (df_sim's referee on this machine's clock): what
    moves the bag's times onto sim time. 0 without /sim/status."""
    from df_bringup.bag_reader import Bag
    from df_common.loop_timing import stamp_seconds

    offset = 0.0
    for _, _, msg in Bag(bag_dir).messages(["/sim/status"]):
        offset = stamp_seconds(msg.header.stamp) - msg.sim_time   # the last: set at switch-on, before it 0
    return offset


def realtime_figures(bag_dir) -> dict:
    """The real-time figures of a trial bag: from the last /diagnostics of the simulated Go2 (LowStates
    answered within 2 ms), the driver's link and the MPC, and the sim's real-time factor over the
    trial (/sim/status)."""
    import numpy as np

    from df_bringup.bag_reader import Bag

    last = {}
    rtf = []
    bag = Bag(bag_dir)
    for topic, _, msg in bag.messages(["/diagnostics", "/sim/status"]):
        if topic == "/sim/status":
            if msg.realtime_factor > 0:
                rtf.append(float(msg.realtime_factor))
            continue
        for s in msg.status:
            last[s.name] = {kv.key: kv.value for kv in s.values}
    sim, link, mpc = last.get(SIM_DIAGNOSTICS, {}), last.get(LINK_DIAGNOSTICS, {}), last.get(MPC_DIAGNOSTICS, {})
    published = int(sim.get("lowcmd_states_published", 0))
    answered = int(sim.get("lowcmd_states_answered", 0))
    out = {
        "lowstate_answered": round(answered / published, 4) if published else None,
        "lowstates": published,
        "driver_answered_share": _number(link.get("answered_share")),
        "answer_ms_p99": _number(link.get("answer_ms_p99")),
        "link_tick_us_p99": _number(link.get("tick_us_p99")),
        "link_watchdog_trips": _number(link.get("watchdog_trips")),
        # the sim's factor over 1 s windows, leaving out the first (it holds the robot until the first LowCmd)
        "sim_realtime_factor": round(float(np.mean(rtf[50:])), 3) if len(rtf) > 50 else None,
        "sim_realtime_factor_min": round(float(np.min(rtf[50:])), 3) if len(rtf) > 50 else None,
        "mpc_fallbacks_reported": _number(mpc.get("fallbacks")),
    }
    return out


def _number(text):
    try:
        v = float(text)
    except (TypeError, ValueError):
        return None
    return int(v) if v.is_integer() else v
