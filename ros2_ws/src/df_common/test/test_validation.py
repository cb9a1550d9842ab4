"""df_common.validation: the one range check every package's parameters go through (one wording
for every bad value) and the one all-entries-finite test of per-tick inputs."""

import dataclasses
import math

import numpy as np
import pytest

from df_common.validation import all_finite, check_field_ranges, check_number, parse_assignment, ranged


@pytest.mark.parametrize("value, kwargs, message", [
    (1.5, {}, r"x = 1.5 is outside the allowed range \[0.0, 1.0\]"),
    (0.0, {"lo_open": True}, r"x = 0.0 is outside the allowed range \(0.0, 1.0\]"),
    (1.0, {"hi_open": True}, r"x = 1.0 is outside the allowed range \[0.0, 1.0\)"),
    (0.5, {"integer": True}, "x must be an integer, got 0.5"),
    (math.nan, {}, "x must be a finite number, got nan"),
    (True, {}, "x must be a finite number, got True"),
    ("1", {}, "x must be a finite number, got '1'"),
])
def test_check_number_refuses_with_the_shared_wording(value, kwargs, message):
    with pytest.raises(ValueError, match=message):
        check_number("x", value, 0.0, 1.0, **kwargs)


def test_check_number_accepts_the_ends_of_a_closed_range_and_integers():
    for value in (0.0, 1.0, 0, 1):
        check_number("x", value, 0.0, 1.0)
    check_number("n", 3, 1, 40, integer=True)


def test_check_field_ranges_checks_each_ranged_field_in_order_with_its_keywords():
    @dataclasses.dataclass
    class Tunables:
        a: float = ranged(1.0, 0.0, 1.0)
        name: str = "not ranged"
        n: int = ranged(3, 1, 10, integer=True)
        r: float = ranged(0.5, 0.0, 1.0, lo_open=True)

    assert check_field_ranges(Tunables()) == ("a", "n", "r")
    with pytest.raises(ValueError, match=r"n must be an integer, got 2.5"):
        check_field_ranges(Tunables(n=2.5, r=0.0))                      # n is declared before r
    with pytest.raises(ValueError, match=r"r = 0.0 is outside the allowed range \(0.0, 1.0\]"):
        check_field_ranges(Tunables(r=0.0))
    assert dataclasses.fields(Tunables)[0].default == 1.0               # the default stays the field's own


def test_all_finite_looks_at_every_entry_of_every_array():
    assert all_finite()
    assert all_finite(1.0, np.zeros(3), [[1.0, 2.0]], np.ones(4, dtype=bool))
    for bad in (math.nan, math.inf, -math.inf):
        assert not all_finite(np.zeros(12), 2.0, np.array([0.0, bad]))
        assert not all_finite(bad)


@pytest.mark.parametrize("item, expected", [
    ("f_min=4", ("f_min", 4)),
    ("df_mpc.force_weight=1e-6", ("df_mpc.force_weight", 1e-6)),     # YAML 1.1 alone reads this as a string
    ("body_height_offset=-0.02", ("body_height_offset", -0.02)),
    ("disturbance_observer=false", ("disturbance_observer", False)),
    ("inertia_model=whole_robot", ("inertia_model", "whole_robot")),
    ("state_weights=[1, 2.5]", ("state_weights", [1, 2.5])),
])
def test_parse_assignment_reads_the_value_as_a_config_file_would(item, expected):
    assert parse_assignment(item) == expected


@pytest.mark.parametrize("item", ["f_min", "f_min=", "=4", "x=[1, 2"])
def test_parse_assignment_refuses_what_is_not_name_equals_value(item):
    with pytest.raises(ValueError, match=r"--set"):
        parse_assignment(item, "PACKAGE.PARAMETER=VALUE")
