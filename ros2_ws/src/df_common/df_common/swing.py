"""Swing-foot trajectory from lift-off to foothold, shared by the planner (which times it) and the
driver (which follows it): horizontal motion on a quintic time scaling (zero velocity and
acceleration at both ends), height on a curve through the apex that also lands with zero velocity."""

import numpy as np


def _quintic(s):
    """Position and derivative of 10s^3 - 15s^4 + 6s^5 on s in [0, 1]."""
    return s ** 3 * (10 - 15 * s + 6 * s * s), 30 * s * s * (1 - s) ** 2


def swing_point(p0, p1, apex_height: float, t0: float, t1: float, t: float):
    """Position and velocity at time t of the swing from p0 (lift-off, time t0) to p1 (touchdown,
    time t1), rising apex_height above the higher of the two. Outside [t0, t1] it holds the ends."""
    p0 = np.asarray(p0, dtype=float)
    p1 = np.asarray(p1, dtype=float)
    duration = t1 - t0
    if not duration > 0:
        return (p1.copy() if t >= t1 else p0.copy()), np.zeros(3)
    s = min(max((t - t0) / duration, 0.0), 1.0)
    h, dh = _quintic(s)
    pos = p0 + (p1 - p0) * h
    vel = (p1 - p0) * dh / duration
    z_top = max(p0[2], p1[2]) + apex_height
    # Two quintic halves: up from p0 to the apex over s in [0, 0.5], down to p1 over [0.5, 1].
    if s < 0.5:
        a, da = _quintic(2 * s)
        pos[2] = p0[2] + (z_top - p0[2]) * a
        vel[2] = (z_top - p0[2]) * da * 2 / duration
    else:
        a, da = _quintic(2 * s - 1)
        pos[2] = z_top + (p1[2] - z_top) * a
        vel[2] = (p1[2] - z_top) * da * 2 / duration
    if s <= 0.0 or s >= 1.0:
        vel[:] = 0.0
    return pos, vel
