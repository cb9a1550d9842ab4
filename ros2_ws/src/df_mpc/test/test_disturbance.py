"""The momentum observer (df_mpc.disturbance) on the rigid-body simulator: it finds a push held on
the body, and the MPC that plans against it holds the body closer to its reference than the one
that does not; its per-step offsets are the exact zero-order hold of the held wrench."""

import numpy as np
import pytest
import scipy.linalg

from df_mpc.centroidal_model import continuous_dynamics
from df_common.gait import stand_gait
from df_mpc.closed_loop import ClosedLoop, SimplePlanner
from df_mpc.disturbance import WrenchObserver
from df_mpc.mpc import CentroidalMpc
from df_mpc.parameters import MpcParameters
from df_mpc.rigid_body_sim import Push, RigidBodySim

PUSH = np.array([0.0, 20.0, 0.0])


def standing_loop(body, observer: bool):
    mpc = CentroidalMpc(MpcParameters(max_solve_ms=1000.0, disturbance_observer=observer), body)
    planner = SimplePlanner(body, stand_gait(), mpc.horizon, mpc.dt, speed=0.0)
    sim = RigidBodySim(body)
    sim.reset([0.0, 0.0, planner.height])
    return ClosedLoop(mpc, planner, sim, 125.0), mpc


def test_the_observer_finds_a_held_side_push_within_a_quarter_second(body):
    loop, mpc = standing_loop(body, observer=True)
    estimates = []
    loop.run(1.5, pushes=[Push(0.5, 1.0, PUSH)],
             on_solve=lambda state, plan, sol: estimates.append((state.t, mpc.observer.force.copy())))
    t = np.array([e[0] for e in estimates])
    f = np.array([e[1] for e in estimates])
    assert np.abs(f[t < 0.45]).max() < 1.0                           # nothing before the push
    held = f[(t > 0.75) & (t < 1.45)]
    assert np.abs(held[:, 1] - 20.0).max() < 2.0                     # 20 N found to 2 N
    assert np.abs(held[:, [0, 2]]).max() < 2.0


def test_planning_against_the_push_holds_the_body_closer_to_its_line(body):
    drift = {}
    for observer in (False, True):
        loop, _ = standing_loop(body, observer)
        t, pos, rpy, _ = loop.run(1.5, pushes=[Push(0.5, 1.0, PUSH)]).arrays()
        drift[observer] = np.abs(pos[(t > 0.5) & (t < 1.5), 1]).max()
    assert drift[True] < 0.5 * drift[False]


def test_offsets_are_the_zero_order_hold_of_the_held_wrench(body):
    obs = WrenchObserver(body, 0.05, 100.0, 100.0)
    obs.force = np.array([3.0, -20.0, 5.0])
    obs.torque = np.array([2.5, -1.0, 0.7])
    yaw, dt = np.array([0.0, 0.4, -1.2]), 0.02
    out = obs.offsets(yaw, dt)
    for k, psi in enumerate(yaw):
        A, _ = continuous_dynamics(body, np.array([psi]), np.zeros((1, 4, 3)))
        A = A[0, :12, :12]
        b = np.zeros(12)
        b[9:12] = obs.force / body.mass
        rz = np.array([[np.cos(psi), -np.sin(psi), 0], [np.sin(psi), np.cos(psi), 0], [0, 0, 1]])
        b[6:9] = np.linalg.solve(rz @ body.inertia @ rz.T, obs.torque)
        z = np.zeros((13, 13))
        z[:12, :12], z[:12, 12] = A * dt, b * dt
        assert out[k] == pytest.approx(scipy.linalg.expm(z)[:12, 12], abs=1e-12)


def test_the_estimate_is_clamped_and_restarts_after_a_gap(body):
    obs = WrenchObserver(body, 0.0, 30.0, 5.0)
    x = np.zeros(13)
    x[12] = body.gravity
    obs.record(0.0, x, np.tile([0.0, 0.0, body.weight / 4], (4, 1)), np.zeros((4, 3)))
    x1 = x.copy()
    x1[10] = 1.0                                   # 1 m/s in 8 ms: far more than 30 N
    assert np.linalg.norm(obs.update(0.008, x1)[:3]) == pytest.approx(30.0)
    obs.record(0.008, x1, np.zeros((4, 3)), np.zeros((4, 3)))
    assert not obs.update(1.0, x1).any()           # ticks 1 s apart: start again


def test_forces_that_act_after_the_delay_are_not_read_as_a_push(body):
    """A solve's forces act force_delay after its state (the driver's tick plus the state's own
    latency): a force step that the feet apply that late is no external wrench, and the state
    predicted over the delay is the one the step's forces first act on."""
    delay, period = 0.004, 0.008
    hover = np.tile([0.0, 0.0, body.weight / 4], (4, 1))
    step = hover + np.array([0.0, 5.0, 0.0])         # 20 N more to the side from the second solve on
    x = np.zeros(13)
    x[12] = body.gravity
    estimates = {}
    for d in (0.0, delay):
        obs = WrenchObserver(body, 0.0, 100.0, 100.0, delay=d)
        obs.record(0.0, x, hover, np.zeros((4, 3)))
        obs.update(period, x)                          # hovering: nothing
        obs.record(period, x, step, np.zeros((4, 3)))
        x1 = x.copy()
        x1[10] = 20.0 * (period - delay) / body.mass  # the step acted for period - delay of the window
        estimates[d] = obs.update(2 * period, x1)[:3]
        if d == delay:
            ahead = obs.predict(2 * period, x1)
            assert ahead[10] == pytest.approx(x1[10] + 20.0 * delay / body.mass, rel=1e-9)
            assert ahead[4] == pytest.approx(x1[10] * delay + 10.0 * delay ** 2 / body.mass, rel=1e-9)
    assert np.abs(estimates[delay]).max() < 1e-9                     # on time: no push
    assert estimates[0.0][1] == pytest.approx(-20.0 * delay / period)  # a delay ignored: a 10 N phantom


def test_forces_the_driver_did_not_apply_wind_nothing_up(body):
    """While the driver stands up on its own PD and weight share, the MPC's forces are not what
    holds the body: its solves (here 60 N short of the weight, as when the reference is lower than
    the standing body) read as a 60 N upward push unless the observer is told, each tick, that
    they were not applied (the state's mpc_forces_applied: solve() does it). Once they are, it
    estimates from zero again."""
    lowering = np.tile([0.0, 0.0, (body.weight - 60.0) / 4], (4, 1))
    hover = np.tile([0.0, 0.0, body.weight / 4], (4, 1))
    x = np.zeros(13)
    x[12] = body.gravity                             # the body held still throughout
    estimates = {}
    for told in (False, True):
        mpc = CentroidalMpc(MpcParameters(disturbance_time_constant=0.05, force_delay=0.004), body)
        obs = mpc.observer
        for k in range(100):                          # 0.8 s of stand-up at 125 Hz
            t = 0.008 * k
            obs.update(t, x)
            obs.record(t, x, lowering, np.zeros((4, 3)))
            if told:
                mpc.forces_not_applied()             # the state of the next solve says so
        estimates[told] = obs.force.copy()
        for k in range(100, 103):                     # walking: the forces act
            obs.update(0.008 * k, x)
            obs.record(0.008 * k, x, hover, np.zeros((4, 3)))
        if told:
            assert np.abs(obs.update(0.008 * 103, x)).max() < 1e-6
    assert estimates[False][2] == pytest.approx(60.0, abs=0.5)      # the wind-up seen in the trials
    assert not estimates[True].any()


def test_a_state_whose_commands_applied_no_mpc_forces_restarts_the_observer_in_solve(body):
    """solve() reads the driver's word on the state (df_msgs/RobotState.mpc_forces_applied): with
    a held 20 N push estimated, the solve of a state that says the MPC's forces were not applied
    starts the observer from zero; the next states, which say they were, estimate the push again."""
    import dataclasses

    loop, mpc = standing_loop(body, observer=True)
    seen = {}
    loop.run(1.0, pushes=[Push(0.3, 1.0, PUSH)], on_solve=lambda s, p, sol: seen.update(last=(s, p)))
    state, plan = seen["last"]
    assert abs(mpc.observer.force[1] - 20.0) < 2.0                   # the push is estimated
    told = dataclasses.replace(state, t=state.t + mpc.dt, mpc_forces_applied=False)
    mpc.solve(told, dataclasses.replace(plan, t0=told.t))
    assert not mpc.observer.force.any()                              # started again from zero
