"""Footholds: on the beam with margin at any state and speed, never off an edge or in a gap, the
beam stance width, clipping counted, invalid footholds flagged."""

import numpy as np
import pytest

from df_common.rotations import rpy_to_quat
from df_common.terrain import beam_map_data, parse_map
from df_common.types import RobotState
from df_planner.parameters import PlannerParameters
from df_planner.planner import FootstepPlanner

R = 0.022
HALF_BEAM = 0.075


def _random_states(rng, n, x_range, make_state, standing_joints, t0=0.0):
    """n random robot states near the beam axis, and twists up to 0.6 m/s."""
    out = []
    for k in range(n):
        x = rng.uniform(*x_range)
        joints = standing_joints + rng.normal(0.0, 0.05, 12)
        state = make_state(t0 + 0.01 * k, x, y=rng.uniform(-0.04, 0.04), yaw=rng.uniform(-0.2, 0.2),
                           roll=rng.uniform(-0.08, 0.08), pitch=rng.uniform(-0.08, 0.08),
                           v=(rng.uniform(-0.2, 0.9), rng.uniform(-0.25, 0.25), rng.uniform(-0.1, 0.1)),
                           z=0.3 + 0.335 + rng.uniform(-0.04, 0.03), joints=joints)
        state.angular_velocity = rng.uniform(-0.5, 0.5, 3)
        twist = (rng.uniform(0.0, 0.6), rng.uniform(-0.1, 0.1), rng.uniform(-0.3, 0.3))
        out.append((state, twist))
    return out


def _planned_points(plan):
    """The plan's footholds and every planned (not measured) foot position over the horizon."""
    points = [tuple(p) for p in plan.foothold]
    measured = {tuple(p) for p in plan.liftoff_position}
    for k in range(plan.horizon):
        for p in plan.foot_positions[k]:
            if tuple(p) not in measured:
                points.append(tuple(p))
    return set(points)


@pytest.mark.parametrize("gait, d, seed", [("trot", 0.5, 1), ("trot", 0.75, 2), ("walk", 0.75, 3)])
def test_1000_random_states_on_the_beam_keep_every_foothold_on_its_top_within_the_margin(
        beam_map, go2_model, make_state, standing_joints, foot_fits, gait, d, seed):
    # 1,000 states in all over the three gaits (334 each).
    planner = FootstepPlanner(beam_map, PlannerParameters(gait=gait, duty_factor=d), go2_model)
    rng = np.random.default_rng(seed)
    on_beam = invalid = 0
    for state, twist in _random_states(rng, 334, (0.1, 2.9), make_state, standing_joints):
        plan = planner.plan(state, twist)
        assert plan.valid
        assert np.all(np.isfinite(plan.body_reference)) and np.all(np.isfinite(plan.foot_positions))
        invalid += int((~plan.foothold_valid).sum())
        for p in _planned_points(plan):
            assert p[2] == pytest.approx(0.3 + R, abs=1e-12), p        # on the top (foot centre r above)
            if 0.0 <= p[0] <= 3.0:
                on_beam += 1
                assert abs(p[1]) <= HALF_BEAM - R + 1e-9, p
            assert foot_fits(beam_map, p), p
    assert on_beam >= 3 * 334                 # most footholds are over the beam itself
    assert invalid <= 0.01 * 4 * 334          # out of reach now and then, never off the beam


def test_random_states_near_the_platform_edges_and_the_beam_ends_never_step_off(
        beam_map, go2_model, make_state, standing_joints, foot_fits):
    planner = FootstepPlanner(beam_map, PlannerParameters(gait="trot", duty_factor=0.75), go2_model)
    rng = np.random.default_rng(11)
    for k, (state, twist) in enumerate(_random_states(rng, 150, (-1.1, 4.1), make_state, standing_joints)):
        if k % 3 == 0:
            twist = (-abs(twist[0]), twist[1], twist[2])     # backing towards the start platform's edge
        plan = planner.plan(state, twist)
        for p in _planned_points(plan):
            assert foot_fits(beam_map, p), (p, state.position)


def test_no_foothold_ever_lands_in_a_gap(gap_map, go2_model, make_state, standing_joints, foot_fits):
    planner = FootstepPlanner(gap_map, PlannerParameters(gait="walk", duty_factor=0.75), go2_model)
    rng = np.random.default_rng(5)
    near_gap = 0
    for state, twist in _random_states(rng, 200, (0.7, 1.9), make_state, standing_joints):
        plan = planner.plan(state, twist)
        for p in _planned_points(plan):
            assert not (1.2 - R < p[0] < 1.4 + R), p
            assert foot_fits(gap_map, p), p
            near_gap += int(1.0 < p[0] < 1.6)
    assert near_gap > 100


def _walk_straight(planner, make_state, x0=1.0, speed=0.4, ticks=120, rate=100.0, y=0.0):
    """A kinematic robot that follows the commanded speed exactly; returns the plans."""
    plans = []
    for i in range(ticks):
        t = i / rate
        state = make_state(t, x0 + speed * t, y=y, v=(speed, 0.0, 0.0))
        plans.append(planner.plan(state, (speed, 0.0, 0.0)))
    return plans


def test_on_the_beam_feet_land_at_the_stance_width_from_its_axis(beam_map, go2_model, make_state):
    planner = FootstepPlanner(beam_map, PlannerParameters(gait="trot", duty_factor=0.5), go2_model)
    plans = _walk_straight(planner, make_state)
    ys = np.array([p.foothold[:, 1] for p in plans[10:]])
    np.testing.assert_allclose(ys[:, [0, 2]], 0.05, atol=1e-9)      # left feet
    np.testing.assert_allclose(ys[:, [1, 3]], -0.05, atol=1e-9)     # right feet
    assert planner.clipped_footholds == 0


def test_on_the_platform_feet_land_under_the_hips_at_mid_stance(beam_map, go2_model, make_state):
    planner = FootstepPlanner(beam_map, PlannerParameters(gait="trot", duty_factor=0.5), go2_model)
    speed = 0.4
    plans = _walk_straight(planner, make_state, x0=-1.0, speed=speed, ticks=40)
    g = planner.geometry
    for plan in plans[5:]:
        for leg in range(4):
            t_mid = plan.touchdown_time[leg] + 0.5 * plan.gait.duty_factor * plan.gait.period
            x_base = -1.0 + speed * t_mid
            assert plan.foothold[leg, 0] == pytest.approx(x_base + g.nominal_foot_offsets[leg, 0], abs=1e-9)
            assert plan.foothold[leg, 1] == pytest.approx(g.nominal_foot_offsets[leg, 1], abs=1e-9)


def test_velocity_error_moves_the_foothold_by_the_feedback_gain(beam_map, go2_model, make_state):
    k = PlannerParameters().velocity_feedback_gain
    planner_a = FootstepPlanner(beam_map, PlannerParameters(), go2_model)
    planner_b = FootstepPlanner(beam_map, PlannerParameters(), go2_model)
    a = planner_a.plan(make_state(0.0, -0.8, v=(0.3, 0.0, 0.0)), (0.3, 0.0, 0.0))
    b = planner_b.plan(make_state(0.0, -0.8, v=(0.4, 0.0, 0.0)), (0.3, 0.0, 0.0))
    np.testing.assert_allclose(b.foothold[:, 0] - a.foothold[:, 0], k * 0.1, atol=1e-9)


def test_a_body_off_the_beam_axis_moves_the_footholds_after_it_clipped_to_the_beam(beam_map, go2_model,
                                                                                    make_state):
    """lateral_position_gain k_y: a body 2 cm left of the axis puts every foot k_y * 2 cm further
    left (the support follows the body, as a capture point does), and a foot the shift would put
    past the edge stays within the foot radius of it (|y| <= 0.075 - r) and counts as clipped."""
    k_y, offset = 0.5, 0.02
    params = PlannerParameters(gait="trot", duty_factor=0.5, lateral_position_gain=k_y)
    centred = np.array([p.foothold[:, 1] for p in _walk_straight(
        FootstepPlanner(beam_map, params, go2_model), make_state)[10:]])
    planner = FootstepPlanner(beam_map, params, go2_model)
    ys = np.array([p.foothold[:, 1] for p in _walk_straight(planner, make_state, y=offset)[10:]])
    np.testing.assert_allclose(ys[:, [1, 3]] - centred[:, [1, 3]], k_y * offset, atol=1e-9)   # right feet: inward
    assert ys[:, [0, 2]] == pytest.approx(0.075 - R, abs=1e-9)                                # left: at the edge
    assert planner.clipped_footholds > 0
    # the default gain leaves the stance on the axis whatever the body's offset
    default = FootstepPlanner(beam_map, PlannerParameters(gait="trot", duty_factor=0.5), go2_model)
    ys0 = np.array([p.foothold[:, 1] for p in _walk_straight(default, make_state, y=offset)[10:]])
    np.testing.assert_allclose(ys0, centred, atol=1e-9)


@pytest.mark.parametrize("width, half_stance", [(0.20, 0.075), (0.30, 0.125)])
def test_a_wider_beam_gets_a_wider_stance_up_to_the_nominal_one(width, half_stance, go2_model, make_state):
    """As wide as the beam allows less beam_stance_margin (3 mm beyond the foot radius), never
    wider than the nominal stance: the beam's width is what the feet can use."""
    terrain = parse_map(beam_map_data(width), f"beam_{width}")
    params = PlannerParameters(gait="trot", duty_factor=0.5)
    planner = FootstepPlanner(terrain, params, go2_model)
    plans = _walk_straight(planner, make_state)
    ys = np.array([p.foothold[:, 1] for p in plans[10:]])
    nominal = np.abs(planner.geometry.nominal_foot_offsets[:, 1]).min()
    expected = min(nominal, width / 2 - R - params.beam_stance_margin)
    assert expected == pytest.approx(half_stance, abs=1e-9) or expected == pytest.approx(nominal)
    np.testing.assert_allclose(np.abs(ys), expected, atol=1e-9)
    assert planner.clipped_footholds == 0


def test_a_narrow_beam_clips_the_stance_width_and_counts_each_clipped_foothold(go2_model, make_state):
    terrain = parse_map(beam_map_data(0.10), "beam_0.10")
    planner = FootstepPlanner(terrain, PlannerParameters(gait="trot", duty_factor=0.5), go2_model)
    plans = _walk_straight(planner, make_state, ticks=100)
    ys = np.array([p.foothold[:, 1] for p in plans[10:]])
    np.testing.assert_allclose(np.abs(ys), 0.05 - R, atol=1e-9)
    swings = {(leg, round(t, 6)) for p in plans for leg, t in enumerate(p.touchdown_time)}
    # Every swing's foothold was clipped, and each is counted once however many plans carried it.
    assert planner.clipped_footholds == len(swings)
    assert plans[-1].clipped_footholds == planner.clipped_footholds


def test_when_no_cell_fits_the_foothold_is_flagged_and_the_status_says_so(go2_model, make_state, foot_fits):
    terrain = parse_map(beam_map_data(0.04), "beam_0.04")             # narrower than the foot
    planner = FootstepPlanner(terrain, PlannerParameters(gait="trot", duty_factor=0.5), go2_model)
    plans = _walk_straight(planner, make_state, x0=1.5, ticks=30)
    last = plans[-1]
    assert not last.foothold_valid.any()
    assert last.valid and "no valid foothold for FL, FR, RL, RR" in last.status
    # Not on the beam and not on the floor beside it: there is no safe point near, so the foot
    # goes back where it lifted off.
    np.testing.assert_allclose(last.foothold[:, :2], last.liftoff_position[:, :2], atol=1e-12)


def test_footholds_of_one_swing_move_smoothly_from_plan_to_plan(beam_map, go2_model, make_state):
    planner = FootstepPlanner(beam_map, PlannerParameters(gait="walk", duty_factor=0.75), go2_model)
    plans = _walk_straight(planner, make_state, speed=0.3, ticks=200)
    for a, b in zip(plans, plans[1:]):
        for leg in range(4):
            if a.touchdown_time[leg] == b.touchdown_time[leg]:
                assert np.linalg.norm(b.foothold[leg] - a.foothold[leg]) < 1e-3


def test_yawed_body_keeps_feet_on_the_beam_axis_band(beam_map, go2_model, make_state, foot_fits):
    planner = FootstepPlanner(beam_map, PlannerParameters(gait="trot", duty_factor=0.75), go2_model)
    for i in range(100):
        t = i / 100.0
        state = RobotState(t, np.array([1.0 + 0.3 * t, 0.02, 0.635]), rpy_to_quat((0.0, 0.0, 0.25)),
                           np.array([0.3, 0.0, 0.0]), np.zeros(3), make_state(0, 0).joint_positions,
                           np.zeros(12))
        plan = planner.plan(state, (0.3, 0.0, 0.0))
        for p in plan.foothold:
            assert abs(p[1]) <= HALF_BEAM - R + 1e-9 and foot_fits(beam_map, p)
