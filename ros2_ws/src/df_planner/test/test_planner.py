"""FootstepPlanner across ticks: stand at start-up and when idle, gait changes at cycle boundaries,
lift-off positions from forward kinematics, foot positions and swings in the plan."""

import math

import numpy as np
import pytest

from df_common.gait import GaitError, leg_phases, make_gait
from df_common.swing import swing_point
from df_planner.parameters import PlannerParameters
from df_planner.planner import FootstepPlanner

RATE = 100.0


@pytest.fixture()
def planner(beam_map, go2_model):
    return FootstepPlanner(beam_map, PlannerParameters(gait="trot", duty_factor=0.5), go2_model)


def _run(planner, make_state, t0, ticks, speed=0.3, x0=-0.8, twist=None):
    plans = []
    for i in range(ticks):
        t = t0 + i / RATE
        plans.append(planner.plan(make_state(t, x0 + speed * (t - t0), v=(speed, 0, 0)),
                                  (speed, 0.0, 0.0) if twist is None else twist))
    return plans


def test_it_starts_in_stand_with_every_foot_down_and_the_body_held_over_the_feet(planner, make_state):
    plans = _run(planner, make_state, 0.0, 20, speed=0.0)
    for plan in plans:
        assert plan.gait.name == "stand" and plan.contact.all()
        assert np.all(np.isinf(plan.liftoff_time)) and np.all(np.isinf(plan.touchdown_time))
        np.testing.assert_allclose(plan.foothold, plan.liftoff_position)
        np.testing.assert_allclose(plan.body_reference[:, 9:12], 0.0)
    # The SRDF pose puts the base over its feet: the stand reference is the measured base.
    np.testing.assert_allclose(plans[-1].body_reference[:, 3:5], [[-0.8, 0.0]] * 16, atol=1e-12)


def test_a_twist_starts_the_gait_at_once_and_an_idle_one_stands_at_the_next_cycle_boundary(planner, make_state):
    walking = _run(planner, make_state, 0.0, 50)
    assert walking[0].gait.name == "trot" and walking[0].gait_phase == pytest.approx(0.0)
    T = walking[0].gait.period
    idle = _run(planner, make_state, 0.5, 60, twist=(0.0, 0.0, 0.0), speed=0.0, x0=-0.65)
    boundary = math.ceil(0.5 / T - 1e-9) * T
    for plan in idle:
        assert plan.gait.name == ("trot" if plan.t0 < boundary - 1e-9 else "stand"), plan.t0
    assert "stand from t=" in idle[0].status


def test_stand_when_idle_off_keeps_stepping_in_place(beam_map, go2_model, make_state):
    planner = FootstepPlanner(beam_map, PlannerParameters(stand_when_idle=False), go2_model)
    _run(planner, make_state, 0.0, 5)
    plans = _run(planner, make_state, 0.05, 100, twist=(0.0, 0.0, 0.0), speed=0.0)
    assert all(p.gait.name == "trot" for p in plans)
    assert not plans[-1].contact.all()


def test_a_duty_factor_change_waits_for_the_cycle_boundary_and_no_leg_phase_jumps(planner, make_state):
    plans = _run(planner, make_state, 0.0, 40)           # trot d=0.5, T=0.3 from t=0
    planner.set_gait("trot", 0.75, 0.15)                  # at t=0.39, mid-cycle
    plans += _run(planner, make_state, 0.40, 120, x0=-0.8 + 0.3 * 0.40)
    boundary = 0.6
    old, new = make_gait("trot", 0.5, 0.15), make_gait("trot", 0.75, 0.15)
    for plan in plans:
        expected = old if plan.t0 < boundary - 1e-9 else new
        assert plan.gait.duty_factor == expected.duty_factor, plan.t0
        origin = 0.0 if plan.t0 < boundary - 1e-9 else boundary
        # Once requested, the horizon shows the change: each step follows the gait in force then.
        for k in range(plan.horizon if plan.t0 >= 0.40 - 1e-9 else 0):
            mid = plan.t0 + (k + 0.5) * plan.dt
            if abs(mid - boundary) < 1e-6:
                continue                                      # a midpoint on the boundary itself
            g, o = (old, 0.0) if mid < boundary else (new, boundary)
            assert np.array_equal(plan.contact[k], leg_phases(g, mid, o) < g.duty_factor)
        assert plan.gait_phase == pytest.approx(((plan.t0 - origin) / expected.period) % 1.0, abs=1e-9)
    # A swing under way or scheduled never changes its times from one plan to the next.
    for a, b in zip(plans, plans[1:]):
        for leg in range(4):
            if a.liftoff_time[leg] <= a.t0 and b.liftoff_time[leg] <= b.t0 and b.touchdown_time[leg] > b.t0:
                assert a.liftoff_time[leg] == pytest.approx(b.liftoff_time[leg])
                assert a.touchdown_time[leg] == pytest.approx(b.touchdown_time[leg])


@pytest.mark.parametrize("name, d", [("trot", 0.45), ("trot", 0.8), ("walk", 0.7), ("walk", 0.91), ("pace", 0.5),
                                     ("walk", float("nan"))])
def test_an_invalid_gait_request_is_refused_with_the_allowed_range_and_changes_nothing(planner, name, d):
    before = planner.requested_gait
    with pytest.raises(GaitError) as e:
        planner.set_gait(name, d, 0.15)
    assert "range" in str(e.value) or "unknown gait" in str(e.value)
    assert planner.requested_gait is before
    with pytest.raises(ValueError, match="duty_factor" if name in ("trot", "walk") else "gait must be one of"):
        PlannerParameters(gait=name, duty_factor=d)


def test_liftoff_position_is_the_measured_foot_at_liftoff_and_holds_during_the_swing(planner, make_state,
                                                                                  standing_joints):
    rng = np.random.default_rng(0)
    previous_feet, previous_plan = None, None
    seen = 0
    for i in range(80):
        t = i / RATE
        joints = standing_joints + rng.normal(0.0, 0.03, 12)      # the measured legs move every tick
        state = make_state(t, -0.8 + 0.3 * t, v=(0.3, 0, 0), joints=joints)
        feet = planner.kinematics.foot_positions(state.position, state.quaternion, state.joint_positions)
        plan = planner.plan(state, (0.3, 0.0, 0.0))
        for leg in range(4):
            swinging = plan.liftoff_time[leg] <= t < plan.touchdown_time[leg]
            if not swinging:
                np.testing.assert_allclose(plan.liftoff_position[leg], feet[leg], atol=1e-12)
            elif previous_plan is not None and previous_plan.liftoff_time[leg] > previous_plan.t0:
                # First tick of the swing: where the foot was at the last tick in stance.
                np.testing.assert_allclose(plan.liftoff_position[leg], previous_feet[leg], atol=1e-12)
                seen += 1
            elif previous_plan is not None:
                np.testing.assert_allclose(plan.liftoff_position[leg], previous_plan.liftoff_position[leg])
        previous_feet, previous_plan = feet, plan
    assert seen >= 8


def test_foot_positions_hold_the_measured_foot_until_liftoff_then_the_planned_foothold(planner, make_state):
    plans = _run(planner, make_state, 0.0, 30)
    for plan in plans[1:]:
        mids = plan.t0 + (np.arange(plan.horizon) + 0.5) * plan.dt
        for leg in range(4):
            before = mids < plan.liftoff_time[leg]
            for k in np.flatnonzero(before):
                np.testing.assert_allclose(plan.foot_positions[k, leg], plan.liftoff_position[leg])
            nxt = np.flatnonzero(~before & (mids < plan.touchdown_time[leg] + plan.gait.duty_factor * plan.gait.period))
            for k in nxt:
                np.testing.assert_allclose(plan.foot_positions[k, leg], plan.foothold[leg])
            # A stance step at the planned foothold, or at the standing foot: never in the air.
            assert np.all(plan.contact[before & (mids >= plan.t0), leg] | (plan.liftoff_time[leg] <= plan.t0))


def test_the_swing_curve_the_driver_follows_goes_from_liftoff_over_the_apex_to_the_foothold(planner, make_state):
    plan = _run(planner, make_state, 0.0, 12)[-1]
    for leg in range(4):
        t0, t1 = plan.liftoff_time[leg], plan.touchdown_time[leg]
        assert t1 - t0 == pytest.approx(0.15)
        p0, p1 = plan.liftoff_position[leg], plan.foothold[leg]
        np.testing.assert_allclose(swing_point(p0, p1, plan.swing_apex_height, t0, t1, t1)[0], p1, atol=1e-12)
        np.testing.assert_allclose(swing_point(p0, p1, plan.swing_apex_height, t0, t1, t0)[0], p0, atol=1e-12)
        mid, _ = swing_point(p0, p1, plan.swing_apex_height, t0, t1, 0.5 * (t0 + t1))
        assert mid[2] == pytest.approx(max(p0[2], p1[2]) + 0.07, abs=1e-9)


def test_time_going_back_resets_the_planner_to_stand(planner, make_state):
    _run(planner, make_state, 5.0, 30)
    plan = planner.plan(make_state(0.0, -0.6), (0.0, 0.0, 0.0))
    assert "time went back" in plan.status and plan.gait.name == "stand"


def test_plan_arrays_have_the_documented_shapes_and_types(planner, make_state):
    plan = _run(planner, make_state, 0.0, 3)[-1]
    n = planner.params.horizon
    assert plan.contact.shape == (n, 4) and plan.contact.dtype == bool
    assert plan.body_reference.shape == (n, 12) and plan.foot_positions.shape == (n, 4, 3)
    assert plan.liftoff_time.shape == (4,) and plan.touchdown_time.shape == (4,)
    assert plan.liftoff_position.shape == (4, 3) and plan.foothold.shape == (4, 3)
    assert plan.foothold_valid.shape == (4,) and plan.foothold_valid.dtype == bool
    assert plan.dt == planner.params.dt and plan.swing_apex_height == 0.07
