"""Swing legs: IK targets that follow the plan's swing trajectory relative to the moving base,
gains equivalent to the Cartesian ones, landing within 1 cm under motor PD dynamics, and early /
late touchdown."""

import numpy as np
import pinocchio as pin
import pytest

from df_common.conventions import FOOT_FRAMES, NUM_LEGS
from df_common.gait import in_stance, make_gait
from df_common.go2_model import standing_configuration, urdf_path
from df_common.swing import swing_point
from df_common.types import MODE_WALK, MpcSolution, Plan
from df_driver.scenarios import foot_positions_world, robot_state, trot_plan, walking_controller, weight_forces

TICK = 0.002



def _zero_forces(t):
    return MpcSolution(t=t, dt=0.02, forces=np.zeros((15, NUM_LEGS, 3)), predicted_state=np.zeros((15, 12)))


def test_swing_foot_follows_the_trajectory_and_lands_on_the_foothold(model):
    """Kinematically: the joints follow the IK targets while the base translates and yaws; the
    foot is on swing_point at every tick and on the foothold at the scheduled touchdown."""
    ctrl, t0 = walking_controller(model)
    v = np.array([0.4, 0.05, 0.0])
    yaw_rate = 0.3
    base0 = robot_state(model, t0).position

    def base_state(t, joints):
        dt = t - t0
        return robot_state(model, t, position=base0 + v * dt, rpy=(0.0, 0.0, yaw_rate * dt), joints=joints,
                           linear_velocity=v, angular_velocity=(0.0, 0.0, yaw_rate),
                           contact=(False, True, True, False))

    joints = standing_configuration(model)[7:].copy()
    state = base_state(t0, joints)
    feet = foot_positions_world(model, state)
    plan = trot_plan(t0, feet, swing_legs=(0, 3), swing_time=0.15, step=(0.08, 0.01, 0.03), apex=0.07)
    forces = weight_forces(model, t0, stance_legs=(1, 2))
    td = plan.touchdown_time[0]
    times = list(np.arange(t0, td - 1e-9, TICK)) + [td - 1e-7]
    worst = 0.0
    for t in times:
        plan.t0 = forces.t = t
        state = base_state(t, joints)
        cmd = ctrl.step(state, plan, forces)
        assert cmd.mode == MODE_WALK and ctrl.status.swing_legs == (0, 3)
        joints = cmd.position.copy()
        feet_now = foot_positions_world(model, base_state(t, joints))
        for leg in (0, 3):
            target, _ = swing_point(plan.liftoff_position[leg], plan.foothold[leg], plan.swing_apex_height,
                                    plan.liftoff_time[leg], plan.touchdown_time[leg], t)
            worst = max(worst, np.linalg.norm(feet_now[leg] - target))
    assert worst < 1e-6
    for leg in (0, 3):
        assert np.linalg.norm(feet_now[leg] - plan.foothold[leg]) < 1e-6


def test_swing_velocity_targets_give_the_trajectory_velocity(model):
    ctrl, t0 = walking_controller(model)
    lin, ang = np.array([0.3, -0.1, 0.02]), np.array([0.1, -0.2, 0.4])
    state = robot_state(model, t0, rpy=(0.05, -0.03, 0.2), linear_velocity=lin, angular_velocity=ang,
                        contact=(False, True, True, False))
    plan = trot_plan(t0 - 0.06, foot_positions_world(model, state), swing_legs=(0, 3), liftoff_time=t0 - 0.06)
    plan.t0 = t0
    cmd = ctrl.step(state, plan, weight_forces(model, t0, (1, 2)))
    # foot velocity at the commanded joint positions and velocities, with the measured base twist
    state_des = robot_state(model, t0, rpy=(0.05, -0.03, 0.2), joints=cmd.position, linear_velocity=lin,
                            angular_velocity=ang, joint_velocities=cmd.velocity)
    data = model.createData()
    q = np.concatenate([state_des.position, state_des.quaternion, state_des.joint_positions])
    R = pin.Quaternion(state_des.quaternion[3], *state_des.quaternion[:3]).toRotationMatrix()
    vq = np.concatenate([R.T @ lin, R.T @ ang, cmd.velocity])
    pin.forwardKinematics(model, data, q, vq)
    pin.updateFramePlacements(model, data)
    for leg in (0, 3):
        _, v_target = swing_point(plan.liftoff_position[leg], plan.foothold[leg], plan.swing_apex_height,
                                  plan.liftoff_time[leg], plan.touchdown_time[leg], t0)
        v_foot = pin.getFrameVelocity(model, data, model.getFrameId(FOOT_FRAMES[leg]), pin.LOCAL_WORLD_ALIGNED).linear
        assert np.linalg.norm(v_foot - v_target) < 0.01 * np.linalg.norm(v_target) + 1e-4


def test_swing_joint_gains_are_the_cartesian_gains_through_the_jacobian(model):
    ctrl, t0 = walking_controller(model, swing_joint_kp_max=1000.0, swing_joint_kd_max=50.0)
    state = robot_state(model, t0, contact=(False, True, True, False))
    plan = trot_plan(t0, foot_positions_world(model, state), swing_legs=(0, 3))
    cmd = ctrl.step(state, plan, weight_forces(model, t0, (1, 2)))
    data = model.createData()
    q = standing_configuration(model)
    pin.computeJointJacobians(model, data, q)
    for leg in (0, 3):
        J = pin.getFrameJacobian(model, data, model.getFrameId(FOOT_FRAMES[leg]), pin.LOCAL_WORLD_ALIGNED)
        Jl = J[:3, 6 + 3 * leg:9 + 3 * leg]
        i = slice(3 * leg, 3 * leg + 3)
        np.testing.assert_allclose(cmd.kp[i], np.diag(Jl.T @ (1500.0 * np.eye(3)) @ Jl), rtol=1e-9)
        np.testing.assert_allclose(cmd.kd[i], np.diag(Jl.T @ (30.0 * np.eye(3)) @ Jl), rtol=1e-9)


def test_swing_lands_within_1cm_under_motor_pd_dynamics(model):
    """The Go2 hung by its base (fixed-base model, Pinocchio forward dynamics at 2 kHz), motors
    running the command's PD at 1 kHz, commands at 500 Hz: a 10 cm step with a 7 cm apex over
    0.15 s lands within 1 cm of the foothold."""
    fixed = pin.buildModelFromUrdf(str(urdf_path()))
    fdata = fixed.createData()
    assert tuple(fixed.names[1:]) == tuple(model.names[2:])
    ctrl, t = walking_controller(model)
    base = standing_configuration(model)[:3]
    q = standing_configuration(model)[7:].copy()
    dq = np.zeros(12)
    effort = fixed.effortLimit

    def state_at(t):
        return robot_state(model, t, position=base, joints=q, joint_velocities=dq,
                           contact=(False, True, True, True))

    plan = trot_plan(t, foot_positions_world(model, state_at(t)), swing_legs=(0,), swing_time=0.15,
                     step=(0.10, 0.0, 0.0), apex=0.07)
    td = plan.touchdown_time[0]
    errors = []
    substeps, motor_every = 4, 2          # 0.5 ms physics, 1 ms motor loop
    while t < td - 1e-9:
        plan.t0 = t
        cmd = ctrl.step(state_at(t), plan, _zero_forces(t))
        assert cmd.mode == MODE_WALK
        for k in range(substeps):
            if k % motor_every == 0:
                tau = np.clip(cmd.kp * (cmd.position - q) + cmd.kd * (cmd.velocity - dq) + cmd.torque, -effort, effort)
            ddq = pin.aba(fixed, fdata, q, dq, tau)
            dq = dq + ddq * (TICK / substeps)
            q = q + dq * (TICK / substeps)
        t += TICK
        foot = foot_positions_world(model, state_at(t))[0]
        target, _ = swing_point(plan.liftoff_position[0], plan.foothold[0], plan.swing_apex_height,
                                plan.liftoff_time[0], td, t)
        errors.append(np.linalg.norm(foot - target))
    foot = foot_positions_world(model, state_at(t))[0]
    assert np.linalg.norm(foot - plan.foothold[0]) < 0.01
    assert max(errors) < 0.01


def test_early_touchdown_ends_the_swing(model):
    ctrl, t0 = walking_controller(model)
    state = robot_state(model, t0, contact=(False, True, True, False))
    plan = trot_plan(t0, foot_positions_world(model, state), swing_legs=(0, 3))
    td = plan.touchdown_time[0]
    # contact in the first half (the foot scuffing at lift-off) does not end the swing
    t = t0 + 0.3 * (td - t0)
    plan.t0 = t
    ctrl.step(robot_state(model, t, contact=(True, True, True, False)), plan, weight_forces(model, t, (1, 2)))
    assert ctrl.status.swing_legs == (0, 3)
    # contact late in the swing, before the schedule, held touchdown_contact_ticks states: FL is in
    # stance from the last of them on
    t = t0 + 0.8 * (td - t0)
    n = ctrl.params.touchdown_contact_ticks
    assert n == 3
    plan.t0 = t - TICK
    ctrl.step(robot_state(model, t - TICK, contact=(False, True, True, False)), plan,
              weight_forces(model, t - TICK, (1, 2)))                  # the flag down just before
    for k in range(n):
        plan.t0 = t
        state = robot_state(model, t, contact=(True, True, True, False))
        cmd = ctrl.step(state, plan, weight_forces(model, t, (1, 2)))
        assert ctrl.status.swing_legs == ((3,) if k == n - 1 else (0, 3))
        if k < n - 1:
            t += TICK
    assert ctrl.status.swing_legs == (3,)
    np.testing.assert_allclose(cmd.position[0:3], state.joint_positions[0:3])
    np.testing.assert_allclose(cmd.kp[0:3], ctrl.params.stance_kp)
    t += TICK
    ctrl.step(robot_state(model, t, contact=(False, True, True, False)), plan, weight_forces(model, t, (1, 2)))
    assert ctrl.status.swing_legs == (3,), "a landed leg stays in stance until its next swing"


def test_a_flickering_contact_flag_does_not_end_a_swing(model):
    """A foot sensor's flag that flips for one or two states (df_sim flips each with probability
    0.01 per state) late in a swing is no touchdown: the foot keeps following its swing curve, and
    flips that far apart never add up to one."""
    ctrl, t0 = walking_controller(model)
    state = robot_state(model, t0, contact=(False, True, True, False))
    plan = trot_plan(t0, foot_positions_world(model, state), swing_legs=(0, 3))
    td = plan.touchdown_time[0]
    t = t0 + 0.6 * (td - t0)
    pattern = (True, False, True, True, False, False, True, False)     # FL's flag, state by state
    for flag in pattern:
        plan.t0 = t
        ctrl.step(robot_state(model, t, contact=(flag, True, True, False)), plan, weight_forces(model, t, (1, 2)))
        assert ctrl.status.swing_legs == (0, 3)
        t += TICK


def test_late_touchdown_keeps_reaching_down(model):
    ctrl, t0 = walking_controller(model)
    p = ctrl.params
    state = robot_state(model, t0, contact=(False, True, True, False))
    plan = trot_plan(t0, foot_positions_world(model, state), swing_legs=(0, 3))
    forces = weight_forces(model, t0, (1, 2))
    td = plan.touchdown_time[0]
    t = t0
    while t < td:
        plan.t0 = forces.t = t
        ctrl.step(robot_state(model, t, contact=(False, True, True, False)), plan, forces)
        t += TICK
    # past the scheduled touchdown, no contact: the target goes below the foothold
    for extra in (0.02, 0.1):
        t = td + extra
        plan.t0 = forces.t = t
        state = robot_state(model, t, contact=(False, True, True, False))
        cmd = ctrl.step(state, plan, forces)
        assert 0 in ctrl.status.swing_legs
        target = foot_positions_world(model, robot_state(model, t, joints=cmd.position))[0]
        depth = plan.foothold[0][2] - target[2]
        assert depth == pytest.approx(p.late_touchdown_rate * extra, abs=1e-6)
        np.testing.assert_allclose(target[:2], plan.foothold[0][:2], atol=1e-6)
        assert cmd.kp[1] > 10 * p.stance_kp[1]        # still tracked with swing gains
    # contact (held touchdown_contact_ticks states): stance
    for _ in range(p.touchdown_contact_ticks):
        t += TICK
        plan.t0 = forces.t = t
        ctrl.step(robot_state(model, t, contact=(True, True, True, True)), plan, forces)
    assert ctrl.status.swing_legs == ()
    # a foot that never finds ground stops reaching at the configured depth
    ctrl2, t0 = walking_controller(model)
    plan2 = trot_plan(t0, foot_positions_world(model, robot_state(model, t0)), swing_legs=(0,))
    t = t0
    t_end = plan2.touchdown_time[0] + p.late_touchdown_max_depth / p.late_touchdown_rate + 0.01
    while t < t_end:
        plan2.t0 = t
        ctrl2.step(robot_state(model, t, contact=(False, True, True, True)), plan2, _zero_forces(t))
        t += TICK
    assert ctrl2.status.swing_legs == ()


def test_stance_rule_agrees_with_the_gait_and_the_plan_contact_schedule(model):
    """The driver's rule (swing while liftoff_time <= t < touchdown_time) on a plan whose swings are
    timed by the gait gives the gait's stance set at every instant (df_common.gait.in_stance with
    phase gait_phase + (t - t0)/T), hence plan.contact[k] (df_planner: stance at the step's
    midpoint t0 + (k + 0.5) dt) at each step's midpoint."""
    ctrl, t0 = walking_controller(model, use_foot_contacts=False)
    gait = make_gait("walk", 0.75, 0.15)
    T = gait.period
    phase0 = 0.3
    feet = foot_positions_world(model, robot_state(model, t0))
    # each leg's current or next swing from the gait
    liftoff, touchdown = np.zeros(4), np.zeros(4)
    for leg in range(4):
        lp = (phase0 - gait.phase_offsets[leg]) % 1.0
        if lp >= gait.duty_factor:     # swinging: started (lp - d) T ago
            liftoff[leg] = t0 - (lp - gait.duty_factor) * T
        else:
            liftoff[leg] = t0 + (gait.duty_factor - lp) * T
        touchdown[leg] = liftoff[leg] + gait.swing_time
    N, dt = 15, 0.02
    contact = np.array([in_stance(gait, phase0 * T + (k + 0.5) * dt, 0.0) for k in range(N)])
    plan = Plan(t0=t0, dt=dt, gait=gait, contact=contact, body_reference=np.zeros((N, 12)),
                foot_positions=np.repeat(feet[None], N, axis=0), liftoff_time=liftoff, touchdown_time=touchdown,
                liftoff_position=feet, foothold=feet + [0.05, 0, 0], foothold_valid=np.ones(4, bool),
                swing_apex_height=0.07, gait_phase=phase0)
    forces = _zero_forces(t0)
    swinging = 0
    for j in range(50):                 # every tick within the plan's freshness
        t = t0 + j * TICK
        forces.t = t
        ctrl.step(robot_state(model, t, contact=(True,) * 4), plan, forces)
        driver_stance = np.array([leg not in ctrl.status.swing_legs for leg in range(4)])
        gait_stance = in_stance(gait, plan.gait_phase * T + (t - plan.t0), 0.0)
        assert np.array_equal(driver_stance, gait_stance), (t - t0, driver_stance, gait_stance)
        k = (t - t0) / dt - 0.5
        if abs(k - round(k)) < 1e-6:      # a step midpoint
            assert np.array_equal(driver_stance, plan.contact[int(round(k))])
        swinging += int(not driver_stance.all())
    assert swinging > 0, "the test window should contain swinging legs"


def test_a_standing_plan_without_swings_is_walked_on_all_four_feet(model):
    """df_planner's standing gait gives liftoff_time = touchdown_time = +inf: no swing, all legs
    in stance, the MPC's forces applied."""
    ctrl, t0 = walking_controller(model)
    state = robot_state(model, t0)
    plan = trot_plan(t0, foot_positions_world(model, state), swing_legs=())
    plan.liftoff_time[:] = np.inf
    plan.touchdown_time[:] = np.inf
    cmd = ctrl.step(state, plan, weight_forces(model, t0))
    assert cmd.mode == MODE_WALK and ctrl.status.swing_legs == () and ctrl.status.reason == ""
    assert np.all(cmd.torque[2::3] > 1.0)          # knees carry the weight


def test_base_attitude_is_accounted_in_swing_targets(model):
    """The same world target gives different joint targets when the base is rolled: targets are
    taken relative to the measured base pose."""
    ctrl, t0 = walking_controller(model)
    feet = foot_positions_world(model, robot_state(model, t0))
    plan = trot_plan(t0, feet, swing_legs=(0, 3))
    flat = ctrl.step(robot_state(model, t0, contact=(False, True, True, False)), plan, weight_forces(model, t0, (1, 2)))
    rolled_state = robot_state(model, t0 + TICK, rpy=(0.1, 0.0, 0.0), contact=(False, True, True, False))
    plan.t0 = t0 + TICK
    rolled = ctrl.step(rolled_state, plan, weight_forces(model, t0 + TICK, (1, 2)))
    foot = foot_positions_world(model, robot_state(model, t0 + TICK, rpy=(0.1, 0.0, 0.0), joints=rolled.position))[0]
    target, _ = swing_point(plan.liftoff_position[0], plan.foothold[0], plan.swing_apex_height,
                            plan.liftoff_time[0], plan.touchdown_time[0], t0 + TICK)
    assert np.linalg.norm(foot - target) < 1e-6
    assert abs(rolled.position[0] - flat.position[0]) > 0.05
