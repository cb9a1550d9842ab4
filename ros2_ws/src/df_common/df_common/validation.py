"""Checks of parameter values with the error text every package uses, so that a bad parameter
always reads the same: "<name> = <value> is outside the allowed range [lo, hi]" (check_number for
numbers, check_integer for counts and priorities, `ranged` to declare a dataclass field with its
allowed range beside its default and `check_field_ranges` to check them all); and the one
"is every entry finite" test for arrays of inputs; and the one builder of a parameters dataclass
from a parameter dict (ROS parameters, a config/*.yaml), `build_dataclass`; and the one reader of
a command line's NAME=VALUE parameter (`--set`), `parse_assignment`."""

import dataclasses
import math

import numpy as np
import yaml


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


def ranged(default, lo, hi, **options):
    """A dataclass field whose allowed range [lo, hi] is declared beside its default (check_number's
    options: lo_open, hi_open, integer); `check_field_ranges` checks it."""
    return dataclasses.field(default=default, metadata={"range": (lo, hi, options)})


def check_field_ranges(obj) -> tuple:
    """check_number on every field of the dataclass obj declared with `ranged`, in declaration order;
    returns their names."""
    names = []
    for f in dataclasses.fields(obj):
        declared = f.metadata.get("range")
        if declared is not None:
            lo, hi, options = declared
            check_number(f.name, getattr(obj, f.name), lo, hi, **options)
            names.append(f.name)
    return tuple(names)


def check_bool(name, value):
    """Raise ValueError unless value is a bool (a YAML true/false, not 1 or "yes")."""
    if not isinstance(value, bool):
        raise ValueError(f"{name} must be true or false, got {value!r}")


def check_integer(name, value, lo, hi):
    """Raise ValueError unless value is an int (not a bool, not a float such as 2.0) within [lo, hi]."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    if not lo <= value <= hi:
        raise ValueError(f"{name} = {value!r} is outside the allowed range [{lo}, {hi}]")


def all_finite(*arrays) -> bool:
    """True when every entry of every array (or number) given is finite: one pass over them all,
    for the checks that run at every tick."""
    if not arrays:
        return True
    return bool(np.isfinite(np.concatenate([np.ravel(np.asarray(a, dtype=float)) for a in arrays])).all())


def as_type_of(default, value):
    """A parameter value converted to the type of its field's default: a list to an array (float)
    or a tuple, an integer to a float (YAML and ROS write 1 for 1.0); anything else unchanged."""
    if isinstance(default, np.ndarray):
        return np.asarray(value, dtype=float)
    if isinstance(default, tuple):
        return tuple(value)
    if isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    return value


def parse_assignment(item: str, form: str = "NAME=VALUE") -> tuple:
    """A command line's NAME=VALUE (df_trial, df_push_tuning and df_mpc_bench --set) as (NAME, value),
    the value read as YAML, as a config file would hold it: 2 an integer, 0.9 and 1e-6 floats, true,
    [1, 2] a list, trunk_and_hips a string. `form` names the expected form in the error."""
    name, sep, text = str(item).partition("=")
    if not sep or not name.strip() or not text.strip():
        raise ValueError(f"--set takes {form}, got {item!r}")
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise ValueError(f"--set {item!r}: the value is not valid YAML ({e})") from None
    if isinstance(value, str):
        try:
            value = float(text)          # YAML 1.1 reads 1e-6 (no dot) as a string
        except ValueError:
            pass
    return name.strip(), value


def build_dataclass(cls, values: dict, strict: bool = False, **overrides):
    """An instance of the parameters dataclass `cls` from a parameter dict, each value converted
    by as_type_of, `overrides` taking precedence. Unknown keys are ignored, or with strict an
    error naming them and the known ones. A field holding a dataclass is built from its own dict
    (the YAML's nested block), and overrides named "field.name" (as ROS parameters are) go to it.
    The dataclass validates itself on construction."""
    names = [f.name for f in dataclasses.fields(cls)]
    unknown = sorted(set(values) - set(names))
    if strict and unknown:
        raise ValueError(f"unknown parameter(s) {unknown} for {cls.__name__}; known: {sorted(names)}")
    kwargs = {}
    for f in dataclasses.fields(cls):
        nested_default = f.default_factory() if f.default_factory is not dataclasses.MISSING else None
        if dataclasses.is_dataclass(nested_default) and not isinstance(values.get(f.name), type(nested_default)):
            nested = {k.split(".", 1)[1]: v for k, v in overrides.items() if k.startswith(f.name + ".")}
            kwargs[f.name] = overrides.get(f.name) or build_dataclass(type(nested_default), values.get(f.name) or {},
                                                                     strict, **nested)
        elif f.name in overrides:
            kwargs[f.name] = overrides[f.name]
        elif f.name in values:
            default = f.default if f.default is not dataclasses.MISSING else None
            kwargs[f.name] = as_type_of(default, values[f.name])
    return cls(**kwargs)
