"""df_bridge_bench: round trip LowCmd -> LowState over loopback CycloneDDS at 500 Hz.

The controller side (this process) sends LowCmd samples (struct codec + CRC) at --rate with a
sequence number in LowCmd.reserve; the simulated Go2 (df_sim.unitree_dds in a child process,
a trivial standing state) checks each command's header and CRC and answers each accepted one at
once with a LowState that echoes the number in LowState.reserve. Round-trip time = echo received - command
written, so it is transport + encode/decode/CRC on both sides, not the 2 ms control period.

    df_bridge_bench --json [--duration 5] [--rate 500] [--domain-id 181]
prints {"rtt_ms": {"p50": .., "p99": ..}, "sent": n, "received": m, ..., "codec_us": {...}}, the last
being median microseconds per message of this codec, the CRC and cyclonedds-python's serializer.
Loopback only: interface lo, multicast off, peer 127.0.0.1.
"""

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

from df_common.bench_output import add_json_flag, print_figures
from df_go2.codec import low_cmd_codec, low_state_codec
from df_go2.crc import low_cmd_crc
from df_go2.dds import DdsParameters, LowLevelChannel
from df_go2.protocol import LOWCMD_HEAD, LOWCMD_LEVEL_FLAG, MOTOR_MODE_SERVO


def _loopback(domain_id):
    return DdsParameters(interface="lo", domain_id=domain_id, peers=("127.0.0.1",), allow_multicast="false")


def run_robot_side(domain_id: int, max_seconds: float) -> int:
    """The simulated Go2: answer every accepted LowCmd with a LowState (until max_seconds)."""
    from df_common.types import RobotState
    from df_sim.unitree_dds import SimulatedGo2Dds

    state = RobotState(t=0.0, position=np.array([0.0, 0.0, 0.3]), quaternion=np.array([0.0, 0.0, 0.0, 1.0]),
                       linear_velocity=np.zeros(3), angular_velocity=np.zeros(3),
                       joint_positions=np.tile([0.0, 0.8, -1.5], 4), joint_velocities=np.zeros(12))
    accel = np.array([0.0, 0.0, 9.81])
    with SimulatedGo2Dds(_loopback(domain_id)) as go2:
        print("robot side ready", flush=True)
        deadline = time.monotonic() + max_seconds
        try:
            while time.monotonic() < deadline:       # answer every accepted command, not only the newest
                if not go2.channel.wait(0.05):
                    continue
                for sample in go2.channel.take():
                    cmd, echo, _ = go2.check_low_cmd(sample)
                    if cmd is not None:
                        go2.echo = echo
                        state.t = time.monotonic()
                        go2.publish_state(state, accel)
        except KeyboardInterrupt:
            pass
        print(json.dumps({"robot_counts": go2.counts.__dict__}), flush=True)
    return 0


def run_bench(duration: float, rate: float, domain_id: int, match_timeout: float = 20.0) -> dict:
    from df_common.process_testing import ManagedProcess, wait_until

    env = dict(os.environ)
    env["PYTHONUNBUFFERED"] = "1"
    src = Path(__file__).resolve().parents[3]       # ros2_ws/src, for runs from the source tree
    extra = [str(src / "df_common"), str(src / "df_driver"), str(src / "df_sim")]
    env["PYTHONPATH"] = os.pathsep.join([p for p in extra if Path(p).is_dir()] +
                                        ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
    argv = [sys.executable, "-m", "df_bringup.bridge_bench", "--robot-side", "--domain-id", str(domain_id),
            "--max-seconds", str(duration + match_timeout + 10.0)]
    codec, crc, state_codec = low_cmd_codec(), low_cmd_crc(), low_state_codec()
    msg = codec.new_message()
    msg["head"][:] = LOWCMD_HEAD
    msg["level_flag"] = LOWCMD_LEVEL_FLAG
    msg["motor_cmd.mode"][:12] = MOTOR_MODE_SERVO
    msg["motor_cmd.q"][:12] = np.tile([0.0, 0.8, -1.5], 4)
    sent_at, rtts = {}, []
    encode_us = []
    with ManagedProcess(argv, env=env, name="go2_sim_side") as robot, LowLevelChannel(_loopback(domain_id),
                                                                                      "controller") as ch:
        if not robot.wait_for_output("robot side ready", 30.0):
            raise RuntimeError("simulated Go2 did not start:\n" + robot.output())
        if not wait_until(ch.matched, match_timeout):
            raise RuntimeError(f"no DDS match with the simulated Go2 within {match_timeout} s")
        period = 1.0 / rate
        seq = 0
        t_end = time.monotonic() + duration
        next_send = time.monotonic()
        while True:
            now = time.monotonic()
            if now >= t_end + 0.2:
                break
            if now >= next_send and now < t_end:
                seq += 1
                t0 = time.perf_counter()
                msg["reserve"] = seq
                crc.seal(msg)
                sample = codec.encode(msg)
                encode_us.append((time.perf_counter() - t0) * 1e6)
                sent_at[seq] = time.perf_counter()
                ch.write(sample)
                next_send += period
                if next_send < now:          # fell behind (loaded machine): do not burst
                    next_send = now + period
            ch.wait(max(0.0, min(next_send, t_end + 0.2) - time.monotonic()))
            for s in ch.take():
                t_rx = time.perf_counter()
                echo = int(state_codec.decode(s)["reserve"])
                t_tx = sent_at.pop(echo, None)
                if t_tx is not None:
                    rtts.append((t_rx - t_tx) * 1e3)
    robot_out = robot.log_path.read_text(errors="replace")     # after it stopped and printed its counts
    rtt = np.array(rtts) if rtts else np.array([np.nan])
    return {"rtt_ms": {"p50": round(float(np.percentile(rtt, 50)), 3), "p99": round(float(np.percentile(rtt, 99)), 3),
                       "max": round(float(np.max(rtt)), 3)},
            "sent": seq, "received": len(rtts), "rate_hz": rate, "duration_s": duration,
            "lowcmd_encode_crc_us_p50": round(float(np.median(encode_us)), 1) if encode_us else None,
            "robot_side": _last_json(robot_out)}


def codec_costs(n: int = 300) -> dict:
    """Median microseconds per message: this codec (and the CRC) vs cyclonedds-python's serializer."""
    from df_go2 import idl_types
    from df_go2.crc import low_state_crc
    from df_go2.layout import LOW_CMD, LOW_STATE

    def median_us(fn):
        times = []
        for _ in range(n):
            t0 = time.perf_counter()
            fn()
            times.append(time.perf_counter() - t0)
        return round(float(np.median(times)) * 1e6, 1)

    out = {}
    for name, codec, crc, struct, cls in (("LowCmd", low_cmd_codec(), low_cmd_crc(), LOW_CMD, idl_types.LowCmd_),
                                          ("LowState", low_state_codec(), low_state_crc(), LOW_STATE,
                                           idl_types.LowState_)):
        msg = codec.new_message()
        sample = codec.encode(msg)
        idl = idl_types.to_idl(struct, msg)
        out[name] = {"encode": median_us(lambda: codec.encode(msg)), "decode": median_us(lambda: codec.decode(sample)),
                     "crc": median_us(lambda: crc.compute(msg)),
                     "cyclonedds_serialize": median_us(idl.serialize),
                     "cyclonedds_deserialize": median_us(lambda: cls.deserialize(sample))}
    out["link_frames"] = link_frame_costs(median_us)
    return out


def link_frame_costs(median_us) -> dict:
    """What each tick of the robot link pays: a LowCmd built in place (df_go2.frames), a LowState read
    and checked (the driver's safety core), a LowState built and a LowCmd checked (the simulated Go2),
    and the sample CRC beside the dict-based reference CRC."""
    from df_driver.go2_bridge_core import LowStateReader
    from df_go2.crc import SampleCrc, low_state_crc
    from df_go2.frames import LowCmdWriter, LowStateWriter
    from df_go2.layout import LOW_STATE

    z, z3, q = np.zeros(12), np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0])
    cmd_writer, state_writer, reader = LowCmdWriter(), LowStateWriter(), LowStateReader()
    state = state_writer.encode(z, z, z, q, z3, z3, z3, np.full(4, 50.0), 5, 3)
    msg = low_state_codec().decode(state)
    sample_crc, message_crc = SampleCrc(LOW_STATE), low_state_crc()
    return {"lowcmd_build": median_us(lambda: cmd_writer.encode(z, z, z + 20.0, z + 1.0, z, 5)),
            "lowstate_build": median_us(lambda: state_writer.encode(z, z, z, q, z3, z3, z3, np.full(4, 50.0), 5, 3)),
            "lowstate_read": median_us(lambda: reader.read(0.0, state)),
            "lowstate_sample_crc": median_us(lambda: sample_crc.check(state)),
            "lowstate_message_crc": median_us(lambda: message_crc.check(msg))}


def _last_json(text):
    for line in reversed(text.splitlines()):
        if line.startswith("{"):
            try:
                return json.loads(line)
            except ValueError:
                return None
    return None


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_json_flag(ap)
    ap.add_argument("--duration", type=float, default=5.0, help="seconds of commands [s]")
    ap.add_argument("--rate", type=float, default=500.0, help="LowCmd rate [Hz]")
    ap.add_argument("--domain-id", type=int, default=181, help="CycloneDDS domain (loopback only)")
    ap.add_argument("--robot-side", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--max-seconds", type=float, default=60.0, help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.robot_side:
        return run_robot_side(a.domain_id, a.max_seconds)
    if not 0.5 <= a.duration <= 120 or not 10 <= a.rate <= 2000:
        ap.error("--duration must be in [0.5, 120] s and --rate in [10, 2000] Hz")
    result = run_bench(a.duration, a.rate, a.domain_id)
    result["codec_us"] = codec_costs()
    print_figures(result, a.json, lambda r: _summary(r, a.rate))
    return 0


def _summary(result, rate) -> str:
    r = result["rtt_ms"]
    return (f"LowCmd -> LowState round trip over loopback at {rate:g} Hz: p50 {r['p50']} ms, "
            f"p99 {r['p99']} ms, max {r['max']} ms; sent {result['sent']}, answered {result['received']}")


if __name__ == "__main__":
    sys.exit(main())
