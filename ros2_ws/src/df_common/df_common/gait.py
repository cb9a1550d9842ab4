"""Gait phase arithmetic of design.md, the one place it is written down:
phi = t / T mod 1 and leg i is in stance while (phi - o_i) mod 1 < d."""

import math

import numpy as np

from df_common.types import GaitParameters

# design.md's presets: phase offsets (FL, FR, RL, RR) and allowed duty-factor range per gait.
GAIT_PRESETS = {
    "trot": {"phase_offsets": (0.0, 0.5, 0.5, 0.0), "duty_factor_range": (0.5, 0.75)},
    "walk": {"phase_offsets": (0.25, 0.75, 0.0, 0.5), "duty_factor_range": (0.75, 0.9)},
}


class GaitError(ValueError):
    pass


def make_gait(name: str, duty_factor: float, swing_time: float) -> GaitParameters:
    """A preset gait with the swing time held fixed and the period set by the duty factor,
    T = t_swing / (1 - d), as in the paper."""
    if name not in GAIT_PRESETS:
        raise GaitError(f"unknown gait {name!r}: choose one of {sorted(GAIT_PRESETS)}")
    lo, hi = GAIT_PRESETS[name]["duty_factor_range"]
    if not (isinstance(duty_factor, (int, float)) and math.isfinite(duty_factor)) or not lo <= duty_factor <= hi:
        raise GaitError(f"duty factor {duty_factor!r} is outside the {name} range [{lo}, {hi}]")
    if not (isinstance(swing_time, (int, float)) and math.isfinite(swing_time)) or not 0.05 <= swing_time <= 1.0:
        raise GaitError(f"swing time {swing_time!r} s must be within [0.05, 1.0] s")
    period = swing_time / (1.0 - duty_factor)
    return GaitParameters(name, period, float(duty_factor), float(swing_time),
                          np.array(GAIT_PRESETS[name]["phase_offsets"], dtype=float))


def gait_phase(gait: GaitParameters, t: float, t_start: float = 0.0) -> float:
    return ((t - t_start) / gait.period) % 1.0


def leg_phases(gait: GaitParameters, t: float, t_start: float = 0.0) -> np.ndarray:
    """Each leg's phase (phi - o_i) mod 1: stance while below d, swing after."""
    return (gait_phase(gait, t, t_start) - gait.phase_offsets) % 1.0


def in_stance(gait: GaitParameters, t: float, t_start: float = 0.0) -> np.ndarray:
    return leg_phases(gait, t, t_start) < gait.duty_factor
