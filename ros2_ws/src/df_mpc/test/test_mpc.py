import dataclasses

import numpy as np
import pytest

from df_common.gait import make_gait
from df_mpc.closed_loop import SimplePlanner
from df_mpc.mpc import CentroidalMpc, MpcInputError, MpcSolveError
from df_mpc.parameters import MpcParameters
from df_mpc.rigid_body_sim import RigidBodySim

# Closed loops and timing-independent checks run without OSQP's time limit: the shared test
# machine's load must not decide what a test sees (the fallback has its own tests).
NO_LIMIT = dict(max_solve_ms=1000.0)


def test_standing_on_four_feet_carries_the_weight_split_as_the_geometry_says(body, standing_problem):
    # The feet of the SRDF standing pose: their centre is 2 cm behind the CoM, so the front pair
    # carries 55 % of the weight.
    state, plan, feet, _ = standing_problem(srdf_feet=True)
    sol = CentroidalMpc(MpcParameters(**NO_LIMIT), body).solve(state, plan)
    f = sol.forces[0]
    assert f[:, 2].sum() == pytest.approx(body.weight, rel=0.01)
    np.testing.assert_allclose(f[:, :2], 0.0, atol=0.01 * body.weight)
    # Static balance about the CoM: the front pair carries weight * (x_com - x_rear) / (x_front - x_rear).
    x_com = state.position[0] + body.com_offset[0]
    x_front, x_rear = feet[0, 0], feet[2, 0]
    front_share = (x_com - x_rear) / (x_front - x_rear)
    assert front_share == pytest.approx(0.55, abs=0.01)
    assert f[:2, 2].sum() == pytest.approx(front_share * body.weight, abs=0.01 * body.weight)
    assert f[0, 2] == pytest.approx(f[1, 2], abs=0.005 * body.weight)     # left = right (CoM on y = 0)
    assert f[2, 2] == pytest.approx(f[3, 2], abs=0.005 * body.weight)


def test_standing_solution_predicts_the_body_staying_put(body, standing_problem):
    state, plan, _, _ = standing_problem(yaw=2.5)
    sol = CentroidalMpc(MpcParameters(**NO_LIMIT), body).solve(state, plan)
    # Within a millimetre; in the last steps the tiny effort weight lets the body sag by up to
    # one unsupported step's fall (g dt^2 / 2 = 2 mm): nothing after the horizon asks for more.
    np.testing.assert_allclose(sol.predicted_state[:12, 3:6], np.tile(state.position, (12, 1)), atol=1e-3)
    np.testing.assert_allclose(sol.predicted_state[:, 3:6], np.tile(state.position, (15, 1)), atol=3e-3)
    np.testing.assert_allclose(sol.predicted_state[:, 2], 2.5, atol=1e-3)


def test_plan_read_one_step_later_is_the_plan_shifted_by_one_step(body, standing_problem):
    mpc = CentroidalMpc(MpcParameters(**NO_LIMIT), body)
    state, plan, _, _ = standing_problem(gait=make_gait("trot", 0.5, 0.15), speed=0.4, t=1.0)
    later = dataclasses.replace(state, t=state.t + plan.dt)
    lin = mpc.linearize(later, plan)
    np.testing.assert_array_equal(lin.contact[:-1], plan.contact[1:])
    np.testing.assert_allclose(lin.foot_positions[:-1], plan.foot_positions[1:])
    ref_now = mpc.linearize(dataclasses.replace(state), plan).reference
    np.testing.assert_allclose(lin.reference[:-1], ref_now[1:], atol=1e-12)


def _trot_solutions(body, seconds=1.0):
    from df_mpc.closed_loop import ClosedLoop
    gait = make_gait("trot", 0.5, 0.15)
    mpc = CentroidalMpc(MpcParameters(**NO_LIMIT), body)
    planner = SimplePlanner(body, gait, 15, 0.02, speed=0.4)
    sim = RigidBodySim(body)
    sim.reset([0.0, 0.0, planner.height])
    out = []
    ClosedLoop(mpc, planner, sim, 100.0).run(seconds, on_solve=lambda s, p, sol: out.append((mpc.linearize(s, p), sol)))
    return out


def test_every_solution_keeps_friction_pyramid_and_force_bounds_and_swing_feet_get_zero_force(body):
    p = MpcParameters()
    solutions = _trot_solutions(body)
    assert len(solutions) == 100
    for lin, sol in solutions:
        f, c = sol.forces, lin.contact
        assert np.all(np.isfinite(f)) and np.all(np.isfinite(sol.predicted_state))
        assert np.all(f[~c] == 0.0), "a swing foot got a force"
        fz = f[..., 2][c]
        assert np.all(fz >= p.f_min) and np.all(fz <= p.f_max)
        assert np.all(np.abs(f[..., 0][c]) <= p.mu * fz) and np.all(np.abs(f[..., 1][c]) <= p.mu * fz)
        assert sol.status == "solved" and not sol.fallback


def test_the_qp_is_set_up_once_and_only_its_data_change(body, standing_problem):
    mpc = CentroidalMpc(MpcParameters(**NO_LIMIT), body)
    solver = mpc.qp._osqp
    P0, _, A0, _, _ = mpc.qp.matrices()
    state, plan, _, _ = standing_problem(gait=make_gait("walk", 0.75, 0.15), speed=0.4)
    for k in range(12):
        plan.contact = np.roll(plan.contact, 1, axis=0)
        mpc.solve(dataclasses.replace(state, t=state.t + 0.001 * k), plan)
        P, _, A, _, _ = mpc.qp.matrices()
        assert mpc.qp._osqp is solver
        np.testing.assert_array_equal(A.indices, A0.indices)
        np.testing.assert_array_equal(A.indptr, A0.indptr)
        np.testing.assert_array_equal(P.toarray(), P0.toarray())
    assert not np.array_equal(A.data, A0.data)


def _bad(state, plan, field, value, on="state"):
    return (dataclasses.replace(state, **{field: value}), plan) if on == "state" else \
        (state, dataclasses.replace(plan, **{field: value}))


@pytest.mark.parametrize("on, field, value, words", [
    ("state", "position", np.array([0.0, np.nan, 0.3]), "not finite"),
    ("state", "angular_velocity", np.array([np.inf, 0.0, 0.0]), "not finite"),
    ("state", "quaternion", np.zeros(4), "not a rotation"),
    ("state", "t", float("nan"), "not finite"),
    ("plan", "body_reference", np.full((15, 12), np.nan), "plan is not finite"),
    ("plan", "foot_positions", np.full((15, 4, 3), np.inf), "plan is not finite"),
    ("plan", "contact", np.ones((10, 4), dtype=bool), "expected"),
    ("plan", "dt", 0.01, "dt"),
    ("plan", "valid", False, "invalid"),
    ("plan", "t0", -1.0, "does not cover"),      # a stale plan: it ends before the state
    ("plan", "t0", 0.5, "does not cover"),       # a plan from the future
])
def test_nan_or_stale_inputs_are_refused_with_a_clear_error(body, on, field, value, words, standing_problem):
    state, plan, _, _ = standing_problem(t=0.0)
    mpc = CentroidalMpc(MpcParameters(**NO_LIMIT), body)
    mpc.solve(state, plan)
    bad_state, bad_plan = _bad(state, plan, field, value, on)
    with pytest.raises(MpcInputError, match=words):
        mpc.solve(bad_state, bad_plan)
    assert isinstance(MpcInputError("x"), ValueError)


def test_over_budget_solves_fall_back_to_the_previous_solution_shifted(body, standing_problem):
    params = MpcParameters(max_solve_ms=0.1, accept_inaccurate=False)   # far under one solve
    mpc = CentroidalMpc(params, body)
    state, plan, feet, planner = standing_problem(gait=make_gait("trot", 0.5, 0.15), speed=0.4)
    first = mpc.solve(state, plan)                       # the first solve has no time limit
    assert not first.fallback and first.status == "solved"
    pushed = dataclasses.replace(state, t=state.t + 0.02, linear_velocity=np.array([0.0, 0.5, 0.0]))
    sol = mpc.solve(pushed, plan)
    assert sol.fallback and sol.fallback_count == 1 and sol.status.startswith("fallback")
    contact = mpc.linearize(pushed, plan).contact
    expected = np.where(contact[:-1, :, None], first.forces[1:], 0.0)
    np.testing.assert_array_equal(sol.forces[:-1], expected)
    np.testing.assert_array_equal(sol.predicted_state[:-1], first.predicted_state[1:])
    # Past the end of the previous horizon there is nothing left to fall back to.
    late = dataclasses.replace(pushed, t=state.t + 15 * 0.02 + 1e-3)
    with pytest.raises(MpcSolveError, match="does not cover"):
        mpc.solve(late, planner.plan(late, feet))


def test_a_failed_first_solve_raises_rather_than_guessing_forces(body, standing_problem):
    mpc = CentroidalMpc(MpcParameters(osqp_max_iter=1, accept_inaccurate=False), body)
    state, plan, _, _ = standing_problem()
    with pytest.raises(MpcSolveError, match="no previous solution"):
        mpc.solve(state, plan)


def test_a_plan_longer_than_the_horizon_is_read_for_its_first_steps(body, standing_problem):
    """df_planner's plans cover 16 steps; an MPC of 15 uses the first 15, exactly."""
    state, long_plan, _, _ = standing_problem(gait=make_gait("walk", 0.75, 0.15), speed=0.4, horizon=16)
    short_plan = dataclasses.replace(long_plan, contact=long_plan.contact[:15],
                                     body_reference=long_plan.body_reference[:15],
                                     foot_positions=long_plan.foot_positions[:15])
    a = CentroidalMpc(MpcParameters(**NO_LIMIT), body).solve(state, long_plan)
    b = CentroidalMpc(MpcParameters(**NO_LIMIT), body).solve(state, short_plan)
    np.testing.assert_array_equal(a.forces, b.forces)
    with pytest.raises(MpcInputError, match="plan covers 15 steps, the MPC horizon is 16"):
        CentroidalMpc(MpcParameters(horizon=16), body).solve(state, short_plan)
