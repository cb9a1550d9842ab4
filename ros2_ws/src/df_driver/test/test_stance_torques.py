"""Stance legs: tau = -J^T f + h_leg, checked against virtual work and Pinocchio's dynamics."""

import numpy as np
import pinocchio as pin

from df_common.conventions import FOOT_FRAMES, NUM_LEGS
from df_common.go2_model import standing_configuration
from df_common.rotations import quat_to_matrix
from df_common.types import MODE_WALK, MpcSolution
from df_driver.scenarios import foot_positions_world, robot_state, trot_plan, walking_controller

TICK = 0.002



def _pin_q_v(state):
    q = np.concatenate([state.position, state.quaternion / np.linalg.norm(state.quaternion), state.joint_positions])
    Rt = quat_to_matrix(state.quaternion).T
    v = np.concatenate([Rt @ state.linear_velocity, Rt @ state.angular_velocity, state.joint_velocities])
    return q, v


def _virtual_work_torques(model, q, forces, eps=1e-6):
    """tau_j = -f . dp/dq_j by central differences of the foot positions: the work the joint
    torques do equals the work of the force -f the foot exerts on the ground."""
    data = model.createData()
    tau = np.zeros(12)
    for j in range(12):
        leg = j // 3
        fid = model.getFrameId(FOOT_FRAMES[leg])
        dq = np.zeros(model.nv)
        dq[6 + j] = eps
        pin.framesForwardKinematics(model, data, pin.integrate(model, q, dq))
        p_plus = data.oMf[fid].translation.copy()
        pin.framesForwardKinematics(model, data, pin.integrate(model, q, -dq))
        p_minus = data.oMf[fid].translation.copy()
        tau[j] = -forces[leg] @ (p_plus - p_minus) / (2 * eps)
    return tau


def test_stance_torque_is_virtual_work_of_the_force_plus_leg_dynamics(model):
    """At random base poses, twists and joint configurations, the stance torque equals
    -f . dp/dq (finite differences of the foot positions) plus the legs' h(q, v) rows."""
    ctrl, t = walking_controller(model)
    rng = np.random.default_rng(5)
    data = model.createData()
    q_stand = standing_configuration(model)[7:]
    for _ in range(30):
        state = robot_state(model, t, position=(rng.uniform(-1, 1), rng.uniform(-0.2, 0.2), rng.uniform(0.25, 0.4)),
                            rpy=rng.uniform(-0.3, 0.3, 3), joints=q_stand + rng.uniform(-0.4, 0.4, 12),
                            linear_velocity=rng.uniform(-0.5, 0.5, 3), angular_velocity=rng.uniform(-1, 1, 3),
                            joint_velocities=rng.uniform(-3, 3, 12))
        forces = np.zeros((15, NUM_LEGS, 3))
        forces[:] = rng.uniform(-15, 15, (NUM_LEGS, 3)) + np.array([0.0, 0.0, 35.0])
        plan = trot_plan(t, foot_positions_world(model, state), swing_legs=())   # all four in stance
        sol = MpcSolution(t=t, dt=0.02, forces=forces, predicted_state=np.zeros((15, 12)))
        cmd = ctrl.step(state, plan, sol)
        assert cmd.mode == MODE_WALK
        q, v = _pin_q_v(state)
        h = pin.nonLinearEffects(model, data, q, v)[6:]
        expected = _virtual_work_torques(model, q, forces[0]) + h
        assert np.all(np.abs(expected) < ctrl.effort_limit), "test case would be clamped"
        np.testing.assert_allclose(cmd.torque, expected, atol=1e-5)
        t += TICK


def test_sign_convention_weight_on_a_standing_leg(model):
    """Ground pushing the foot up (+z) needs the knee to extend against it: the calf torque of a
    standing Go2 leg carrying weight is positive (knee angles are negative, extension raises it)."""
    ctrl, t = walking_controller(model, stance_nonlinear_effects=False)
    state = robot_state(model, t)
    forces = np.zeros((15, NUM_LEGS, 3))
    forces[:, :, 2] = 40.0
    cmd = ctrl.step(state, trot_plan(t, foot_positions_world(model, state), swing_legs=()),
                    MpcSolution(t=t, dt=0.02, forces=forces, predicted_state=np.zeros((15, 12))))
    calf = cmd.torque[2::3]
    assert np.all(calf > 1.0)
    # and the joint torques alone would push the foot down onto the ground: J dtau-direction
    data = model.createData()
    q, _ = _pin_q_v(state)
    pin.computeJointJacobians(model, data, q)
    for leg in range(NUM_LEGS):
        J = pin.getFrameJacobian(model, data, model.getFrameId(FOOT_FRAMES[leg]), pin.LOCAL_WORLD_ALIGNED)
        Jl = J[:3, 6 + 3 * leg:9 + 3 * leg]
        foot_force_on_ground = np.linalg.solve(Jl.T, cmd.torque[3 * leg:3 * leg + 3])   # tau = J^T F
        np.testing.assert_allclose(foot_force_on_ground, [0.0, 0.0, -40.0], atol=1e-9)


def test_stance_pd_holds_the_configuration_and_keeps_the_foot_still(model):
    ctrl, t = walking_controller(model)
    state = robot_state(model, t, linear_velocity=(0.4, -0.1, 0.05), angular_velocity=(0.2, -0.3, 0.5),
                        joints=standing_configuration(model)[7:] + 0.05)
    plan = trot_plan(t, foot_positions_world(model, state), swing_legs=())
    forces = MpcSolution(t=t, dt=0.02, forces=np.zeros((15, 4, 3)), predicted_state=np.zeros((15, 12)))
    cmd = ctrl.step(state, plan, forces)
    np.testing.assert_allclose(cmd.position, state.joint_positions)
    np.testing.assert_allclose(cmd.kp, np.tile(ctrl.params.stance_kp, 4))
    np.testing.assert_allclose(cmd.kd, np.tile(ctrl.params.stance_kd, 4))
    # foot velocity with the commanded joint velocities: about zero (damped solve: within 1 %)
    data = model.createData()
    q, v = _pin_q_v(state)
    v[6:] = cmd.velocity
    pin.forwardKinematics(model, data, q, v)
    pin.updateFramePlacements(model, data)
    for leg in range(NUM_LEGS):
        vf = pin.getFrameVelocity(model, data, model.getFrameId(FOOT_FRAMES[leg]), pin.LOCAL_WORLD_ALIGNED).linear
        assert np.linalg.norm(vf) < 0.005      # [m/s], base moves the hip at ~0.4 m/s


def test_forces_are_taken_from_the_solution_step_at_the_current_time(model):
    ctrl, t = walking_controller(model, stance_nonlinear_effects=False)
    state = robot_state(model, t)
    plan = trot_plan(t, foot_positions_world(model, state), swing_legs=())
    forces = np.zeros((15, NUM_LEGS, 3))
    forces[0, :, 2] = 10.0
    forces[1, :, 2] = 30.0
    sol = MpcSolution(t=t - 0.025, dt=0.02, forces=forces, predicted_state=np.zeros((15, 12)))  # step 1 now
    cmd_late = ctrl.step(state, plan, sol)
    sol_now = MpcSolution(t=t, dt=0.02, forces=forces, predicted_state=np.zeros((15, 12)))
    cmd_now = ctrl.step(robot_state(model, t), plan, sol_now)
    np.testing.assert_allclose(cmd_late.torque, 3.0 * cmd_now.torque, rtol=1e-9)
