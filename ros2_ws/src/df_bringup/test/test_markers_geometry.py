"""Plan marker geometry: footholds where the plan puts them and coloured by validity, swing paths
that are the driver's swing trajectory, feet coloured by planned contact, force arrows of the
MPC's first step from the stance feet, terrain boxes of the map; nothing non-finite. ROS-free."""

import dataclasses
import sys
from pathlib import Path

import numpy as np
import pytest

from df_bringup.plan_markers import ARROW, CUBE, LINE_STRIP, SPHERE, PlanMarkerParameters, PlanMarkers
from df_common.swing import swing_point
from df_common.terrain import beam_map_data, parse_map

sys.path.insert(0, str(Path(__file__).parent))
import bag_samples as samples  # noqa: E402


def by_ns(specs):
    out = {}
    for s in specs:
        out.setdefault(s.ns, {})[s.id] = s
    return out


def all_numbers(spec):
    return list(spec.position) + list(spec.scale) + list(spec.color) + [v for p in spec.points for v in p]


@pytest.mark.timeout(10)
def test_footholds_sit_at_the_planned_touchdowns_green_when_valid_red_when_not():
    params = PlanMarkerParameters()
    plan = samples.plan_at(0.3, invalid_leg=2)
    footholds = by_ns(PlanMarkers(params).plan(plan))["footholds"]
    assert sorted(footholds) == [0, 1, 2, 3]
    for leg, s in footholds.items():
        assert s.kind == SPHERE
        np.testing.assert_allclose(s.position, plan.foothold[leg], atol=1e-12)
        assert s.color == (params.valid_color if plan.foothold_valid[leg] else params.invalid_color)
    assert footholds[2].color == params.invalid_color and "invalid" in footholds[2].text


@pytest.mark.timeout(10)
def test_swing_paths_follow_the_drivers_swing_trajectory_to_the_apex():
    params = PlanMarkerParameters(swing_samples=21)   # odd: the middle sample is the apex
    plan = samples.plan_at(0.3)
    plan.foothold[1, 2] = 0.35                          # a foothold 5 cm higher than lift-off
    paths = by_ns(PlanMarkers(params).plan(plan))["swing_paths"]
    for leg, s in paths.items():
        pts = np.array(s.points)
        assert s.kind == LINE_STRIP and len(pts) == 21
        np.testing.assert_allclose(pts[0], plan.liftoff_position[leg], atol=1e-12)
        np.testing.assert_allclose(pts[-1], plan.foothold[leg], atol=1e-12)
        apex = max(plan.liftoff_position[leg, 2], plan.foothold[leg, 2]) + plan.swing_apex_height
        assert pts[:, 2].max() == pytest.approx(apex, abs=1e-12)
        t_mid = (plan.liftoff_time[leg] + plan.touchdown_time[leg]) / 2
        np.testing.assert_allclose(pts[10], swing_point(plan.liftoff_position[leg], plan.foothold[leg],
                                                        plan.swing_apex_height, plan.liftoff_time[leg],
                                                        plan.touchdown_time[leg], t_mid)[0], atol=1e-12)


@pytest.mark.timeout(10)
def test_feet_are_coloured_by_planned_contact_and_swing_feet_are_on_their_path():
    params = PlanMarkerParameters()
    plan = samples.plan_at(0.3)
    plan.contact[0] = [True, False, False, True]
    feet = by_ns(PlanMarkers(params).plan(plan))["feet"]
    for leg in (0, 3):
        assert feet[leg].color == params.stance_color
        np.testing.assert_allclose(feet[leg].position, plan.foot_positions[0, leg])
    for leg in (1, 2):
        assert feet[leg].color == params.swing_color
        want = swing_point(plan.liftoff_position[leg], plan.foothold[leg], plan.swing_apex_height,
                           plan.liftoff_time[leg], plan.touchdown_time[leg], plan.t0)[0]
        np.testing.assert_allclose(feet[leg].position, want, atol=1e-12)
        assert feet[leg].position[2] > plan.liftoff_position[leg, 2]    # 50 ms into a 150 ms swing: lifted


@pytest.mark.timeout(10)
def test_force_arrows_start_at_stance_feet_and_scale_with_the_first_step_force():
    params = PlanMarkerParameters(force_scale=0.005)
    plan = samples.plan_at(0.3)
    plan.contact[0] = [True, False, False, True]
    sol = samples.solution_at(0.3)
    specs = by_ns(PlanMarkers(params).plan(plan, sol))
    arrows = specs["forces"]
    assert sorted(arrows) == [0, 3]                     # none on swing legs
    for leg, s in arrows.items():
        start, end = np.array(s.points)
        np.testing.assert_allclose(start, specs["feet"][leg].position)
        np.testing.assert_allclose(end - start, 0.005 * sol.forces[0, leg], atol=1e-12)
        assert s.kind == ARROW
    assert "forces" not in by_ns(PlanMarkers(params).plan(plan))   # no solution: no arrows


@pytest.mark.timeout(10)
def test_terrain_boxes_span_floor_to_top_of_each_surface():
    params = PlanMarkerParameters()
    tm = parse_map(beam_map_data(0.15))
    cubes = by_ns(PlanMarkers(params).terrain(tm))
    boxes = {s.text: s for s in cubes["terrain"].values()}
    beam = boxes["beam"]
    assert beam.kind == CUBE and beam.color == params.beam_color
    np.testing.assert_allclose(beam.scale, (3.0, 0.15, 0.3))
    np.testing.assert_allclose(beam.position, (1.5, 0.0, 0.15))
    assert boxes["start_platform"].position[0] == pytest.approx(-0.6)
    floor = cubes["floor"][0]
    assert floor.color == params.floor_color           # not walkable on a beam map
    assert floor.position[2] < tm.floor_height and floor.scale[0] > 5.4


@pytest.mark.timeout(10)
def test_nan_in_the_plan_leaves_markers_out_instead_of_emitting_nan():
    plan = samples.plan_at(0.3)
    plan.foothold[0] = np.nan
    plan.liftoff_time[1] = np.nan
    sol = samples.solution_at(0.3)
    sol.forces[0, 3] = np.inf
    specs = PlanMarkers().plan(plan, sol)
    assert all(np.all(np.isfinite(all_numbers(s))) for s in specs)
    ns = by_ns(specs)
    assert 0 not in ns["footholds"] and 0 not in ns["swing_paths"] and 1 not in ns["swing_paths"]
    assert 3 not in ns.get("forces", {})


@pytest.mark.timeout(10)
@pytest.mark.parametrize("field,value", [("rate", 0.0), ("force_scale", -1.0), ("swing_samples", 1),
                                         ("valid_color", (1.0, 0.0, 0.0)), ("stance_color", (2.0, 0, 0, 1)),
                                         ("max_plan_age", float("nan")), ("frame_id", "")])
def test_out_of_range_marker_parameters_are_refused_naming_the_parameter(field, value):
    with pytest.raises(ValueError, match=field):
        dataclasses.replace(PlanMarkerParameters(), **{field: value})


@pytest.mark.timeout(10)
def test_yaml_config_mirrors_the_marker_parameter_defaults():
    import yaml
    config = Path(__file__).parents[1] / "config" / "df_bringup.yaml"
    section = yaml.safe_load(config.read_text())["plan_markers_node"]["ros__parameters"]
    defaults = PlanMarkerParameters()
    assert set(section) == {f.name for f in dataclasses.fields(defaults)}
    for name, value in section.items():
        want = getattr(defaults, name)
        assert (tuple(value) if isinstance(want, tuple) else value) == want, name
