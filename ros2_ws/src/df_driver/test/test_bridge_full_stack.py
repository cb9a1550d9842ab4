"""The whole stack drives df_sim through the Unitree DDS interface, as it would drive the real Go2:
sim_node (interface unitree_dds: LowState out, LowCmd in, /odom as the motion-capture stand-in),
go2_bridge_node, planner_node, mpc_node and driver_node as separate processes with the hardware
settings (match_stamps false: every node on its own rate, the newest inputs). The bridge arms on
the driver's stand-up, the robot stands, and on a forward twist it walks at least 1 m on flat
ground without falling, within a bounded wall time.

Two runs of it:
- in `make test`: the simulated Go2 runs at 0.4 of real time (realtime_factor) and publishes
  /clock, and every node runs on sim time (use_sim_time): on the 2-core test machine, which also
  runs the robot's physics, the stack then has the CPU it would have beside a real robot;
- marker `realtime` (python -m pytest -m realtime): everything on the wall clock at full speed,
  exactly the hardware configuration (no /clock). On 2 cores it falls in about 7 runs of 10: the
  machine is saturated (docs/hardware.md and docs/benchmarks.md have the figures).

Loopback only: ROS_AUTOMATIC_DISCOVERY_RANGE LOCALHOST and a ROS domain of the test's own;
CycloneDDS on lo, multicast off, peer 127.0.0.1, a DDS domain of its own (>= 100). Every process is
a ManagedProcess context, so each ends even when an assertion fails."""

import json
import os
import time
from contextlib import ExitStack
from pathlib import Path

import pytest

pytest.importorskip("cyclonedds", reason="cyclonedds not installed (scripts/setup_cyclonedds.sh)")
rclpy = pytest.importorskip("rclpy")
pytest.importorskip("df_msgs.msg", reason="df_msgs not built (scripts/setup.sh)")

from df_common.node_support import PolledSubscription  # noqa: E402
from df_common.process_testing import ManagedProcess, loopback_env, node_executable  # noqa: E402

FLAT = Path(__file__).resolve().parents[4] / "maps" / "flat.yaml"
SPEED = 0.5                    # forward twist [m/s]
DISTANCE = 1.0                 # to walk [m]
STAND_HEIGHT_MIN = 0.25        # base origin above flat ground once standing [m] (SRDF pose: about 0.32)
WALK_LIMIT = 6.0               # [s of sim time] for the metre: 2 s of walking at 0.5 m/s, with margin
PACED_RTF = 0.4                # sim seconds per wall second in the make-test run (0.5: 9 of 10 here)
# Bridge settings that differ from its defaults, and why:
GAIN_RAMP_TIME = 0.05          # [s] df_sim's Go2 starts standing (the real one lies): a 1 s ramp lets it sag
KP_MAX = 250.0                 # [N m/rad] the driver's swing gains go up to swing_joint_kp_max 250 (hardware.md step 8)
BRIDGE_WATCHDOG = 0.2          # [s] a shared 2-core test machine stalls processes for 0.1 s and more; robot: 0.05
STATE_TIMEOUT = 0.5            # [s] LowState: the robot here is a process on the same 2 cores, and stalls 0.1-0.35 s at times; robot: 0.1


def domains():
    k = (os.getpid() + 17) % 30
    return 100 + k, 200 + k    # ROS domain, CycloneDDS domain of rt/lowcmd, rt/lowstate


def argv(package, executable, **params):
    out = [str(node_executable(package, executable)), "--ros-args"]
    for name, value in params.items():
        out += ["-p", f"{name}:={value}"]
    return out


class Watcher:
    """The test's own node: /odom (height, x), /sim/status (falls, real-time factor), the bridge's
    /diagnostics, and the /cmd_vel it publishes."""

    def __init__(self, ctx):
        from diagnostic_msgs.msg import DiagnosticArray
        from df_msgs.msg import SimStatus
        from geometry_msgs.msg import Twist
        from nav_msgs.msg import Odometry
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        self.node = rclpy.create_node("bridge_full_stack_test", context=ctx)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=ctx)
        self.executor.add_node(self.node)
        self.odom = None
        self.status = None
        self.rtf = []
        self.bridge_messages = []
        self.driver_messages = []
        self.diagnostics = {}              # name -> values of its latest status
        # the newest pose, taken as the test spins: a callback per 500 Hz message would load the CPU
        self._odom = PolledSubscription(self.node, Odometry, "/odom",
                                        QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
        self.node.create_subscription(SimStatus, "/sim/status", self._on_status, 50)
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, 50)
        self.pub_twist = self.node.create_publisher(Twist, "/cmd_vel", 10)
        self._Twist = Twist
        self.speed = 0.0
        self._next_twist = 0.0

    def _on_status(self, msg):
        self.status = msg
        self.rtf.append((time.monotonic(), msg.realtime_factor))

    def _on_diagnostics(self, msg):
        for s in msg.status:
            self.diagnostics[s.name] = {kv.key: kv.value for kv in s.values}
            for name, log in (("go2_bridge", self.bridge_messages), ("df_driver: leg controller", self.driver_messages)):
                if s.name == name and (not log or log[-1] != s.message):
                    log.append(s.message)

    def graph_ready(self, expected):
        return all(self.node.count_publishers(t) >= p and self.node.count_subscribers(t) >= n
                   for t, (p, n) in expected.items())

    def spin(self, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)
            taken = self._odom.take_latest()
            if taken is not None:
                self.odom = taken[0].pose.pose.position
            if time.monotonic() >= self._next_twist:          # /cmd_vel at 20 Hz
                self._next_twist = time.monotonic() + 0.05
                twist = self._Twist()
                twist.linear.x = self.speed
                self.pub_twist.publish(twist)

    def spin_until(self, predicate, timeout, alive):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if predicate():
                return True
            self.spin(0.05)
            alive()
        return predicate()

    def bridge_armed(self):
        # its "armed" status can come before this node's /diagnostics reader has matched the bridge
        sent = self.diagnostics.get("go2_bridge", {}).get("low_cmds_sent", "0")
        return any("armed" in m for m in self.bridge_messages) or int(sent) > 0

    def fallen(self):
        return self.status is not None and self.status.fallen


@pytest.mark.dds
@pytest.mark.closed_loop
@pytest.mark.timeout(300)
def test_stack_stands_and_walks_a_metre_on_flat_ground_through_the_go2_bridge(monkeypatch, tmp_path):
    # One rerun, and only when the first run shows that this machine stalled (a watchdog of the
    # bridge tripped, or sim time fell behind its pace): a controller that fails in time fails.
    report = {}
    try:
        run_trial(monkeypatch, tmp_path / "run1", PACED_RTF, report)
    except AssertionError as first:
        if not machine_stalled(report, PACED_RTF):
            raise
        print(f"bridge full stack: the machine stalled, running again; first run: {str(first)[:3000]}")
        run_trial(monkeypatch, tmp_path / "run2", PACED_RTF, {})


def machine_stalled(report, rtf):
    stalls = ("no LowState for", "no leg command for")
    return any(s in m for m in report.get("bridge", []) for s in stalls) or report.get("rtf_min", 0.0) < 0.75 * rtf


@pytest.mark.dds
@pytest.mark.closed_loop
@pytest.mark.realtime
@pytest.mark.timeout(150)
def test_stack_walks_through_the_go2_bridge_in_full_real_time(monkeypatch, tmp_path):
    run_trial(monkeypatch, tmp_path, 1.0, {})


def run_trial(monkeypatch, log_dir, rtf, report):
    """One run; `report` (filled as it goes) holds its figures when an assertion fails."""
    log_dir.mkdir(parents=True, exist_ok=True)
    ros_domain, dds_domain = domains()
    env = loopback_env(ros_domain)
    monkeypatch.setenv("ROS_DOMAIN_ID", str(ros_domain))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    paced = rtf != 1.0
    clock = "true" if paced else "false"            # hardware: no /clock, the wall clock
    hardware = dict(use_sim_time=clock, match_stamps="false")
    sim = dict(publish_clock=clock, realtime_factor=rtf) if paced else {}
    specs = {
        "sim_node": argv("df_sim", "sim_node", map=FLAT, interface="unitree_dds", **sim,
                         **{"dds.domain_id": dds_domain}),
        # LowCmd at 500 Hz of the robot's time; the bridge's own timeouts stay in wall time
        "go2_bridge_node": argv("df_driver", "go2_bridge_node", use_sim_time=clock, rate_hz=500.0 * rtf,
                                gain_ramp_time=GAIN_RAMP_TIME, kp_max=KP_MAX, watchdog_timeout=BRIDGE_WATCHDOG,
                                state_timeout=STATE_TIMEOUT,
                                **{"dds.domain_id": dds_domain}),
        "planner_node": argv("df_planner", "planner_node", map=FLAT, **hardware),
        "mpc_node": argv("df_mpc", "mpc_node", **hardware),
        "driver_node": argv("df_driver", "driver_node", **hardware),
    }
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    wall0 = time.monotonic()
    try:
        with ExitStack() as stack:
            watcher = Watcher(ctx)
            procs = {}

            def start(*names):
                for name in names:
                    procs[name] = stack.enter_context(ManagedProcess(specs[name], env=env, name=name, log_dir=log_dir))

            def summary():
                # sim seconds per wall second over 1 s windows, from the second one on (the first covers the start)
                rtf = [v for _, v in watcher.rtf[50:]]
                walk = [v for t, v in watcher.rtf if t >= report.get("_t_walk", float("inf"))]
                d = watcher.diagnostics
                report.update(rtf_min=round(min(rtf, default=0.0), 3), rtf_mean=round(sum(rtf) / max(len(rtf), 1), 3),
                              rtf_walk_mean=round(sum(walk) / max(len(walk), 1), 3),
                              driver_values=d.get("df_driver: leg controller"), mpc_values=d.get("df_mpc: mpc_node"),
                              bridge_values=d.get("go2_bridge"),
                              bridge=watcher.bridge_messages[-4:], driver=watcher.driver_messages[-4:],
                              fall=watcher.status.fall_reason if watcher.fallen() else "",
                              total_wall_s=round(time.monotonic() - wall0, 1))
                logs = "\n".join(f"--- {n} ---\n{p.output()[-2500:]}" for n, p in procs.items())
                shown = {k: v for k, v in report.items() if not k.startswith("_")}
                return f"{json.dumps(shown)}\n{logs}"

            def alive():
                dead = [n for n, p in procs.items() if not p.alive()]
                assert not dead, f"{dead} exited: {summary()}"

            # The stack first (its start-up takes the CPU for seconds), then the robot: the bridge and the
            # simulated Go2, as a robot is switched on with its controller already listening.
            start("planner_node", "mpc_node", "driver_node")
            assert watcher.spin_until(lambda: watcher.graph_ready(
                {"/plan": (1, 2), "/mpc/forces": (1, 1), "/leg_command": (1, 0), "/joint_states": (0, 3)}), 60.0, alive), \
                f"the stack did not come up: {summary()}"
            start("go2_bridge_node", "sim_node")

            # Stand: the driver's stand-up arms the bridge, which ramps its gains in; the sim holds the
            # robot at the start pose until the first LowCmd.
            assert watcher.spin_until(watcher.bridge_armed, 60.0, alive), f"the bridge never armed: {summary()}"
            t_armed = time.monotonic()
            report.update(start_up_wall_s=round(t_armed - wall0, 1))
            assert watcher.spin_until(lambda: any(m.startswith("walk") for m in watcher.driver_messages) or
                                      watcher.fallen(), 15.0, alive), f"the driver never walked: {summary()}"
            watcher.spin(0.5)
            assert watcher.spin_until(lambda: watcher.odom is not None, 10.0, alive), f"no /odom from the sim: {summary()}"
            origin = watcher.odom
            report.update(stand_wall_s=round(time.monotonic() - t_armed, 1), stand_height_m=round(origin.z, 3))
            assert not watcher.fallen(), f"fell while standing up: {summary()}"
            assert origin.z >= STAND_HEIGHT_MIN, f"not standing: {summary()}"

            # Walk.
            watcher.speed = SPEED
            t_walk = report["_t_walk"] = time.monotonic()
            walked = watcher.spin_until(lambda: watcher.odom.x - origin.x >= DISTANCE or watcher.fallen(),
                                        WALK_LIMIT / rtf, alive)
            pos = watcher.odom
            report.update(walk_wall_s=round(time.monotonic() - t_walk, 1), distance_m=round(pos.x - origin.x, 3),
                          lateral_drift_m=round(pos.y - origin.y, 3), height_m=round(pos.z, 3))
            text = summary()
            print("bridge full stack:", text.split("\n")[0])
            assert not watcher.fallen(), f"fell: {text}"
            assert walked, f"did not walk {DISTANCE} m within {WALK_WALL_LIMIT} s: {text}"
            assert pos.z >= STAND_HEIGHT_MIN, text
            assert not any("damping" in m for m in watcher.bridge_messages), f"the bridge damped: {text}"
            watcher.node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
