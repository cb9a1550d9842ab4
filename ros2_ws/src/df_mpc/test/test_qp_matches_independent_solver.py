"""The sparse OSQP problem against a different formulation and solver of the same MPC: forces as
the only variables (states condensed out by prediction), dynamics from scipy's matrix exponential
of a Newton-Euler model written here, swing feet removed, solved by a dense primal-dual interior
point method written here."""

import numpy as np
import pytest
from scipy.linalg import expm

from df_common.gait import make_gait
from df_common.rotations import quat_to_matrix, quat_to_rpy, rpy_to_matrix, rpy_to_quat
from df_common.types import Plan, RobotState
from df_mpc.centroidal_model import shift_to_point
from df_mpc.mpc import CentroidalMpc
from df_mpc.parameters import MpcParameters

N = 8
DT = 0.02


def interior_point_qp(H, g, G, h, iterations=80, tol=1e-11):
    """min 1/2 x'Hx + g'x  s.t.  Gx <= h  (Mehrotra predictor-corrector)."""
    n, m = H.shape[0], G.shape[0]
    x, s, lam = np.zeros(n), np.ones(m), np.ones(m)
    s = np.maximum(h - G @ x, 1.0)
    for _ in range(iterations):
        r_d = H @ x + g + G.T @ lam
        r_p = G @ x + s - h
        mu = s @ lam / m
        if max(np.abs(r_d).max(), np.abs(r_p).max(), mu) < tol:
            break
        M = H + G.T @ ((lam / s)[:, None] * G)

        def step(r_c):
            rhs = -r_d - G.T @ ((lam * (-r_p) - r_c) / s)
            dx = np.linalg.solve(M, rhs)
            ds = -r_p - G @ dx
            dlam = (-r_c - lam * ds) / s
            return dx, ds, dlam

        def max_step(v, dv):
            neg = dv < 0
            return min(1.0, np.min(-v[neg] / dv[neg])) if np.any(neg) else 1.0

        dx, ds, dlam = step(s * lam)                     # affine scaling direction
        a = min(max_step(s, ds), max_step(lam, dlam))
        sigma = (((s + a * ds) @ (lam + a * dlam)) / m / mu) ** 3
        dx, ds, dlam = step(s * lam + ds * dlam - sigma * mu)
        a = 0.99 * min(max_step(s, ds), max_step(lam, dlam))
        x, s, lam = x + a * dx, s + a * ds, lam + a * dlam
    return x


def newton_euler_matrices(body, yaw, levers):
    """Continuous A (13x13), B (13x12) built column by column from the equations of motion."""
    A = np.zeros((13, 13))
    Rz = rpy_to_matrix([0.0, 0.0, yaw])
    A[0:3, 6:9] = Rz.T                # rpy rates of a level body
    A[3:6, 9:12] = np.eye(3)
    A[11, 12] = -1.0
    inertia_world = Rz @ body.inertia @ Rz.T
    B = np.zeros((13, 12))
    for col in range(12):
        f = np.zeros((4, 3))
        f.flat[col] = 1.0
        B[6:9, col] = np.linalg.solve(inertia_world, np.cross(levers, f).sum(axis=0))
        B[9:12, col] = f.sum(axis=0) / body.mass
    return A, B


def random_problem(body, rng):
    rpy = rng.uniform([-0.1, -0.1, -np.pi], [0.1, 0.1, np.pi])
    height = 0.31
    state = RobotState(t=1.0, position=np.r_[rng.uniform(-1, 1, 2), height + rng.uniform(-0.03, 0.03)],
                       quaternion=rpy_to_quat(rpy), linear_velocity=rng.uniform(-0.5, 0.5, 3),
                       angular_velocity=rng.uniform(-1, 1, 3), joint_positions=np.zeros(12),
                       joint_velocities=np.zeros(12))
    contact = rng.random((N, 4)) < 0.7
    contact[:, :2] |= ~contact[:, 2:]                     # at least two feet down, one per side pair
    Rz = rpy_to_matrix([0.0, 0.0, rpy[2]])
    feet = state.position + (Rz @ body.nominal_feet.T).T + rng.uniform(-0.05, 0.05, (N, 4, 3))
    feet[..., 2] = state.position[2] - height + rng.uniform(-0.02, 0.02, (N, 4))
    ref = np.zeros((N, 12))
    ref[:, 2] = rpy[2] + rng.uniform(-0.2, 0.2)
    ref[:, 3:5] = state.position[:2] + rng.uniform(-0.05, 0.05, 2)
    ref[:, 5] = height
    ref[:, 9:11] = rng.uniform(-0.5, 0.5, 2)
    plan = Plan(t0=state.t, dt=DT, gait=make_gait("trot", 0.5, 0.15), contact=contact, body_reference=ref,
                foot_positions=feet, liftoff_time=np.zeros(4), touchdown_time=np.zeros(4),
                liftoff_position=feet[0], foothold=feet[0], foothold_valid=np.ones(4, bool), swing_apex_height=0.07)
    return state, plan


def independent_solution(body, params, state, plan):
    """Forces (N, 4, 3) and states (N, 12, CoM) of the condensed problem, solved by the IPM."""
    Rb = quat_to_matrix(state.quaternion)
    offset = Rb @ body.com_offset
    x0 = np.r_[quat_to_rpy(state.quaternion), state.position + offset, state.angular_velocity,
               state.linear_velocity + np.cross(state.angular_velocity, offset), body.gravity]
    ref = plan.body_reference.copy()
    for k in range(N):                                # the reference's base origin -> its CoM
        Rk = rpy_to_matrix(ref[k, 0:3])
        o = Rk @ body.com_offset
        ref[k, 3:6] += o
        ref[k, 9:12] += np.cross(ref[k, 6:9], o)
    com_start = np.vstack([x0[3:6], ref[:-1, 3:6]])
    yaw_start = np.r_[x0[2], ref[:-1, 2]]
    Ads, Bds = [], []
    for k in range(N):
        A, B = newton_euler_matrices(body, yaw_start[k], plan.foot_positions[k] - com_start[k])
        Z = np.zeros((25, 25))
        Z[:13, :13], Z[:13, 13:] = A * DT, B * DT
        E = expm(Z)
        Ads.append(E[:13, :13]), Bds.append(E[:13, 13:])
    stance = [(k, i) for k in range(N) for i in range(4) if plan.contact[k, i]]
    col = {ki: 3 * j for j, ki in enumerate(stance)}
    nf = 3 * len(stance)
    # x_{k+1} = Phi_k x0 + sum_j Gamma_kj f_j
    S = np.zeros((N, 13, 13))
    T = np.zeros((N, 13, nf))
    Phi, Gam = np.eye(13), np.zeros((13, nf))
    for k in range(N):
        Phi, Gam = Ads[k] @ Phi, Ads[k] @ Gam
        for i in range(4):
            if plan.contact[k, i]:
                Gam[:, col[(k, i)]:col[(k, i)] + 3] += Bds[k][:, 3 * i:3 * i + 3]
        S[k], T[k] = Phi, Gam
    Q = np.diag(params.state_weights)
    Sx = (S @ x0)[:, :12].reshape(-1)
    Tx = T[:, :12, :].reshape(N * 12, nf)
    Qb = np.kron(np.eye(N), Q)
    scale = body.mass * body.gravity                  # solve in f / (m g) for conditioning
    H = 2 * (Tx.T @ Qb @ Tx + params.force_weight * np.eye(nf)) * scale ** 2
    g = 2 * Tx.T @ Qb @ (Sx - ref.reshape(-1)) * scale
    rows, h = [], []
    for (k, i), c in col.items():
        for a, sign in ((0, 1), (0, -1), (1, 1), (1, -1)):     # +-f_a - mu fz <= 0
            r = np.zeros(nf)
            r[c + a], r[c + 2] = sign, -params.mu
            rows.append(r), h.append(0.0)
        r = np.zeros(nf)
        r[c + 2] = 1.0
        rows.append(r), h.append(params.f_max / scale)
        rows.append(-r), h.append(-params.f_min / scale)
    u = interior_point_qp(H, g, np.array(rows), np.array(h))
    forces = np.zeros((N, 4, 3))
    for (k, i), c in col.items():
        forces[k, i] = u[c:c + 3] * scale
    states = (Sx + Tx @ (u * scale)).reshape(N, 12)
    return forces, states


@pytest.mark.parametrize("seed", range(6))
def test_qp_solution_matches_an_independent_condensed_interior_point_solve(body, seed):
    rng = np.random.default_rng(seed)
    params = MpcParameters(horizon=N, dt=DT, osqp_eps_abs=1e-9, osqp_eps_rel=1e-9, osqp_max_iter=200000,
                           max_solve_ms=1000.0)
    state, plan = random_problem(body, rng)
    sol = CentroidalMpc(params, body).solve(state, plan)
    forces, com_states = independent_solution(body, params, state, plan)
    assert sol.status == "solved"
    fz = forces[..., 2]
    on_bound = (np.isclose(fz, params.f_min, atol=0.01) | np.isclose(np.abs(forces[..., 0]), params.mu * fz, atol=0.01)
                | np.isclose(np.abs(forces[..., 1]), params.mu * fz, atol=0.01)) & plan.contact
    assert on_bound.sum() >= 3, "the random problem should press some feet onto their constraints"
    error = np.linalg.norm(sol.forces - forces) / np.linalg.norm(forces)
    assert error < 1e-3, f"relative force difference {error:.2e}"
    # The predictions agree too (the MPC reports them at the base origin; compare at the CoM).
    pred_com = shift_to_point(sol.predicted_state.copy(), sol.predicted_state[:, 0:3], body.com_offset, +1)
    np.testing.assert_allclose(pred_com, com_states, atol=1e-4)


def test_default_tolerances_stay_close_to_the_exact_solution(body):
    """With the shipped OSQP tolerances the applied forces are within a newton of exact."""
    rng = np.random.default_rng(7)
    errors = []
    for _ in range(4):
        state, plan = random_problem(body, rng)
        params = MpcParameters(horizon=N, dt=DT)
        sol = CentroidalMpc(params, body).solve(state, plan)
        forces, _ = independent_solution(body, params, state, plan)
        errors.append(np.linalg.norm(sol.forces[0] - forces[0], axis=1).max())
    assert max(errors) < 1.0, errors
