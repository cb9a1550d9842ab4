"""Checks of parameter values with the error text every package uses, so that a bad parameter
always reads the same: "<name> = <value> is outside the allowed range [lo, hi]"; and the one
"is every entry finite" test for arrays of inputs."""

import math

import numpy as np


def check_number(name, value, lo, hi, lo_open=False, hi_open=False, integer=False):
    """Raise ValueError unless value is a finite number (an integer if asked) within [lo, hi]
    (open at an end where asked)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    if integer and int(value) != value:
        raise ValueError(f"{name} must be an integer, got {value!r}")
    below = value <= lo if lo_open else value < lo
    above = value >= hi if hi_open else value > hi
    if below or above:
        left = "(" if lo_open else "["
        right = ")" if hi_open else "]"
        raise ValueError(f"{name} = {value!r} is outside the allowed range {left}{lo}, {hi}{right}")


def all_finite(*arrays) -> bool:
    """True when every entry of every array (or number) given is finite: one pass over them all,
    for the checks that run at every tick."""
    if not arrays:
        return True
    return bool(np.isfinite(np.concatenate([np.ravel(np.asarray(a, dtype=float)) for a in arrays])).all())
