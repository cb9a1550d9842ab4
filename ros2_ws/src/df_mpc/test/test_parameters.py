import re
from dataclasses import fields
from pathlib import Path

import pytest
import yaml

from df_mpc.parameters import MpcNodeParameters, MpcParameters, check_node_and_mpc

CONFIG = Path(__file__).resolve().parents[1] / "config" / "df_mpc.yaml"


@pytest.mark.parametrize("name, value, words", [
    ("horizon", 1, "horizon"),
    ("horizon", 2.5, "horizon must be an integer"),
    ("dt", 0.0, "dt"),
    ("dt", float("nan"), "dt must be a finite number"),
    ("state_weights", (1.0,) * 11, "12 numbers"),
    ("state_weights", (1.0,) * 11 + (-1.0,), "state_weights[vz]"),
    ("state_weights", (0.0,) * 12, "at least one weight"),
    ("force_weight", 0.0, "force_weight"),
    ("mu", -0.1, "mu"),
    ("f_min", -1.0, "f_min"),
    ("f_max", 0.5, "f_max (0.5) must be greater than f_min"),
    ("max_solve_ms", 0.0, "max_solve_ms"),
    ("osqp_eps_abs", 1.0, "osqp_eps_abs"),
    ("osqp_max_iter", 0, "osqp_max_iter"),
    ("osqp_scaling", -1, "osqp_scaling"),
    ("accept_inaccurate", "yes", "accept_inaccurate"),
    ("inertia_model", "composite", "inertia_model must be one of trunk_and_hips, whole_robot"),
])
def test_invalid_mpc_parameters_are_refused_naming_the_parameter(name, value, words):
    with pytest.raises(ValueError, match=re.escape(words)):
        MpcParameters(**{name: value})


@pytest.mark.parametrize("name, value, words", [
    ("mpc_every", 10, "100 Hz or faster"),        # 50 Hz: docs/conventions.md's lateral oscillation
    ("mpc_every", 0, "mpc_every"),
    ("control_dt", 0.0, "control_dt"),
    ("match_stamps", 1, "match_stamps"),
    ("max_state_age", 0.0, "max_state_age"),
    ("max_plan_age", 5.0, "max_plan_age"),
])
def test_invalid_node_parameters_are_refused_naming_the_parameter(name, value, words):
    with pytest.raises(ValueError, match=words):
        MpcNodeParameters(**{name: value})


def test_a_plan_age_beyond_the_horizon_is_refused():
    check_node_and_mpc(MpcNodeParameters(), MpcParameters())
    with pytest.raises(ValueError, match="max_plan_age"):
        check_node_and_mpc(MpcNodeParameters(max_plan_age=0.2), MpcParameters(horizon=10))


def test_config_yaml_mirrors_the_dataclass_defaults():
    values = yaml.safe_load(CONFIG.read_text())["mpc_node"]["ros__parameters"]
    expected = {f.name: getattr(MpcParameters(), f.name) for f in fields(MpcParameters)}
    expected.update({f.name: getattr(MpcNodeParameters(), f.name) for f in fields(MpcNodeParameters)})
    got = {k: (tuple(v) if isinstance(v, list) else v) for k, v in values.items()}
    assert got == expected
    for name, value in values.items():      # ROS parameters are typed: a double must be written 1.0
        assert type(value) is type(_ros(expected[name])), name


def _ros(value):
    return list(value) if isinstance(value, tuple) else value
