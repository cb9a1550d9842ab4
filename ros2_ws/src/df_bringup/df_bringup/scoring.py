"""Scoring a beam trial from what was recorded (a bag, or the fast path's in-memory trace): did the
body reach the far platform without a fall, how far it got, how close its feet came to the beam's
edges, and how the MPC's solve times looked. ROS-free."""

import math
from dataclasses import dataclass, field

import numpy as np

from df_common.terrain import TerrainMap


@dataclass
class TrialTrace:
    """The series a trial is scored from. Times in seconds of sim time."""
    t: np.ndarray                       # (n,) state times
    base_position: np.ndarray           # (n, 3) ground-truth base position (odom)
    base_quaternion: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))  # (n, 4) x, y, z, w, or empty
    push_force: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))       # (n, 3) push on the trunk [N], or empty
    fallen: bool = False
    fall_reason: str = ""
    fall_time: float = math.nan
    touchdowns: list = field(default_factory=list)   # (t, leg, (x, y, z)) measured foot position at touchdown
    solve_ms: np.ndarray = field(default_factory=lambda: np.zeros(0))   # OSQP solve time per MPC tick
    total_ms: np.ndarray = field(default_factory=lambda: np.zeros(0))   # update + solve per MPC tick
    fallbacks: int = 0
    mpc_times: np.ndarray = field(default_factory=lambda: np.zeros(0))  # state stamps the MPC solved from
    command_times: np.ndarray = field(default_factory=lambda: np.zeros(0))  # stamps of leg commands
    force_age_ms: np.ndarray = field(default_factory=lambda: np.zeros(0))   # per applied command


def _stats(a):
    a = np.asarray(a, dtype=float)
    if a.size == 0:
        return {"p50": None, "p99": None, "max": None}
    return {"p50": round(float(np.percentile(a, 50)), 4), "p99": round(float(np.percentile(a, 99)), 4),
            "max": round(float(a.max()), 4)}


def rate_hz(stamps) -> float:
    """Messages per second of sim time over the span of the stamps."""
    stamps = np.asarray(stamps, dtype=float)
    if stamps.size < 2 or stamps[-1] <= stamps[0]:
        return 0.0
    return (stamps.size - 1) / (stamps[-1] - stamps[0])


def foothold_margins(terrain: TerrainMap, touchdowns):
    """Distance of each touchdown on a beam to the nearer long edge of that beam, less nothing:
    positive inside, negative outside [m]. Touchdowns on platforms are not counted."""
    margins = []
    for _, _, (x, y, _) in touchdowns:
        for b in terrain.beams():
            if b.x_min <= x <= b.x_max:
                margins.append(min(y - b.y_min, b.y_max - y))
                break
    return np.array(margins)


def score_trial(trace: TrialTrace, terrain: TerrainMap, max_time: float = None) -> dict:
    """The trial's outcome. Success: the base passed the map's goal x and nothing fell before."""
    x = trace.base_position[:, 0] if len(trace.t) else np.zeros(1)
    start_x = float(x[0])
    reached = np.nonzero(x >= terrain.goal_x)[0]
    t_goal = float(trace.t[reached[0]]) if reached.size else math.inf
    fell_first = trace.fallen and trace.fall_time <= t_goal
    success = bool(reached.size) and not fell_first
    if success:
        reason = ""
        end = t_goal
    elif fell_first:
        reason = f"fall: {trace.fall_reason}"
        end = trace.fall_time
    else:
        reason = f"timeout: base at x = {float(x[-1]):.2f} m, goal x = {terrain.goal_x:.2f} m"
        end = float(trace.t[-1]) if len(trace.t) else 0.0
    upto = trace.t <= end + 1e-9 if len(trace.t) else np.zeros(0, dtype=bool)
    distance = float(np.max(x[upto]) - start_x) if upto.any() else 0.0
    margins = foothold_margins(terrain, [td for td in trace.touchdowns if td[0] <= end + 1e-9])
    return {
        "success": success,
        "distance_m": round(max(distance, 0.0), 4),
        "time_s": round(end, 4),
        "reason": reason,
        "foothold_margin_mean_m": round(float(margins.mean()), 4) if margins.size else None,
        "foothold_margin_min_m": round(float(margins.min()), 4) if margins.size else None,
        "beam_touchdowns": int(margins.size),
        "solve_ms": _stats(trace.solve_ms),
        "mpc_total_ms": _stats(trace.total_ms),
        "mpc_fallbacks": int(trace.fallbacks),
        "mpc_rate_hz": round(rate_hz(trace.mpc_times), 2),
        "driver_rate_hz": round(rate_hz(trace.command_times), 2),
        "force_age_ms": _stats(trace.force_age_ms),
    }
