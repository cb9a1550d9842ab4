"""config/df_planner.yaml mirrors the parameter dataclasses; bad values are refused by name."""

from dataclasses import fields
from pathlib import Path

import pytest
import yaml

from df_planner.parameters import (RUNTIME_PARAMETERS, NodeParameters, PlannerParameters,
                                   parameter_defaults)

CONFIG = Path(__file__).resolve().parents[1] / "config" / "df_planner.yaml"


def test_config_file_mirrors_every_default_of_the_dataclasses():
    data = yaml.safe_load(CONFIG.read_text())
    params = data["planner_node"]["ros__parameters"]
    defaults = parameter_defaults()
    assert set(params) == set(defaults)
    for name, value in defaults.items():
        assert params[name] == value and type(params[name]) is type(value), name


def test_defaults_are_valid_and_plan_at_125_hz_of_sim_time():
    assert NodeParameters().plan_rate == pytest.approx(125.0)
    p = PlannerParameters()
    assert (p.gait, p.duty_factor, p.swing_time, p.foot_radius, p.swing_apex_height) == ("trot", 0.5, 0.15, 0.022, 0.07)
    assert set(RUNTIME_PARAMETERS) <= {f.name for f in fields(PlannerParameters)}


@pytest.mark.parametrize("cls, field, value", [
    (PlannerParameters, "horizon", 0), (PlannerParameters, "horizon", 2.5), (PlannerParameters, "dt", 0.5),
    (PlannerParameters, "swing_time", 0.01), (PlannerParameters, "stance_width_on_beam", -0.01),
    (PlannerParameters, "continuity_weight", 1.0), (PlannerParameters, "velocity_feedback_gain", float("nan")),
    (PlannerParameters, "stand_when_idle", "yes"), (PlannerParameters, "max_forward_speed", -1.0),
    (NodeParameters, "mpc_every", 20), (NodeParameters, "control_dt", 0.0), (NodeParameters, "map", ""),
    (NodeParameters, "cmd_vel_timeout", 0.0), (NodeParameters, "match_stamps", 1),
])
def test_out_of_range_parameters_are_refused_naming_the_parameter(cls, field, value):
    name = "control_dt" if field == "mpc_every" else field
    with pytest.raises(ValueError, match=name):
        cls(**{field: value})
