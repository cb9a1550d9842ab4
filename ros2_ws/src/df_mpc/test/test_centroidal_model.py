import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest
from scipy.linalg import expm

from df_common.go2_model import load_pinocchio_model, standing_configuration, urdf_path
from df_common.rotations import rpy_to_matrix
from df_mpc.centroidal_model import (CentroidalModel, base_to_com, body_model_from_urdf, com_to_base,
                                     continuous_dynamics, discrete_dynamics, shift_to_point)
from df_mpc.rigid_body_sim import RigidBodySim


def test_body_mass_is_the_sum_of_the_urdf_link_masses(body):
    masses = [float(m.get("value")) for m in ET.parse(urdf_path()).getroot().iter("mass")]
    assert body.mass == pytest.approx(sum(masses), abs=1e-9)
    assert body.mass == pytest.approx(16.085, abs=1e-3)


def _links_at_the_standing_pose():
    """[(joint name, mass, centre of mass, rotational inertia about it)] of every link, placed by
    forward kinematics at the SRDF standing pose with the base at the origin (independent of ccrba)."""
    model = load_pinocchio_model()
    data = model.createData()
    q = standing_configuration(model)
    q[:3], q[3:7] = 0.0, (0.0, 0.0, 0.0, 1.0)
    pin.forwardKinematics(model, data, q)
    links = []
    for j in range(1, model.njoints):
        inertia, placement = model.inertias[j], data.oMi[j]
        c = placement.rotation @ inertia.lever + placement.translation
        links.append((model.names[j], inertia.mass, c, placement.rotation @ inertia.inertia @ placement.rotation.T))
    return links


def _about(links, point):
    """The links' rotational inertia about a point (parallel axes)."""
    return sum(inertia + m * (np.dot(c - point, c - point) * np.eye(3) - np.outer(c - point, c - point))
               for _, m, c, inertia in links)


def test_body_inertia_is_the_composite_of_the_links_at_the_standing_pose(body):
    links = _links_at_the_standing_pose()
    com = sum(m * c for _, m, c, _ in links) / sum(m for _, m, _, _ in links)
    np.testing.assert_allclose(body.com_offset, com, atol=1e-12)
    np.testing.assert_allclose(body.inertia, _about(links, com), atol=1e-12)
    np.testing.assert_allclose(np.diag(body.inertia), [0.19, 0.51, 0.56], atol=0.01)   # docs/conventions.md


def test_trunk_and_hips_inertia_is_those_links_about_the_whole_robots_com(body):
    # The MPC's default (MpcParameters.inertia_model): the links that turn with the trunk when the
    # feet stand, each moved to the whole robot's CoM; mass and CoM stay the whole robot's.
    turning = [link for link in _links_at_the_standing_pose()
               if link[0] in ("root_joint", "FL_hip_joint", "FR_hip_joint", "RL_hip_joint", "RR_hip_joint")]
    assert len(turning) == 5
    trunk = body_model_from_urdf(inertia="trunk_and_hips")
    np.testing.assert_allclose(trunk.inertia, _about(turning, np.array(body.com_offset)), atol=1e-12)
    np.testing.assert_allclose(np.diag(trunk.inertia), [0.037, 0.222, 0.235], atol=0.001)   # docs/mpc.md
    assert trunk.mass == body.mass
    np.testing.assert_array_equal(trunk.com_offset, body.com_offset)
    np.testing.assert_array_equal(trunk.nominal_feet, body.nominal_feet)
    # the whole robot's roll inertia is five times the trunk's and hips' (docs/mpc.md)
    assert body.inertia[0, 0] / trunk.inertia[0, 0] == pytest.approx(5.0, abs=0.1)


def test_an_unknown_inertia_model_is_refused():
    with pytest.raises(ValueError, match="inertia must be one of"):
        body_model_from_urdf(inertia="legs_welded")


def test_discretization_is_the_exact_zero_order_hold(body, rng):
    dt = 0.02
    yaw = rng.uniform(-np.pi, np.pi, 6)
    levers = rng.uniform(-0.4, 0.4, (6, 4, 3))
    Ad, Bd = CentroidalModel(body, dt).discrete(yaw, levers)
    A, B = continuous_dynamics(body, yaw, levers)
    for k in range(6):
        Z = np.zeros((25, 25))
        Z[:13, :13], Z[:13, 13:] = A[k], B[k]
        E = expm(Z * dt)
        np.testing.assert_allclose(Ad[k], E[:13, :13], atol=1e-14)
        np.testing.assert_allclose(Bd[k], E[:13, 13:], atol=1e-14)
        assert np.abs(np.linalg.matrix_power(Z, 3)).max() == 0.0      # why the series stops
    Ad2, Bd2 = discrete_dynamics(body, yaw, levers, dt)
    np.testing.assert_allclose(Ad, Ad2, atol=1e-15)
    np.testing.assert_allclose(Bd, Bd2, atol=1e-15)


def test_continuous_model_is_newton_euler_of_the_body(body, rng):
    yaw = rng.uniform(-np.pi, np.pi)
    levers = rng.uniform(-0.4, 0.4, (4, 3))
    forces = rng.uniform(-50, 50, (4, 3))
    A, B = continuous_dynamics(body, [yaw], levers[None])
    xdot = A[0] @ np.r_[np.zeros(12), body.gravity] + B[0] @ forces.ravel()
    Rz = rpy_to_matrix([0.0, 0.0, yaw])
    inertia_world = Rz @ body.inertia @ Rz.T
    torque = np.cross(levers, forces).sum(axis=0)
    np.testing.assert_allclose(xdot[6:9], np.linalg.solve(inertia_world, torque), rtol=1e-12)
    np.testing.assert_allclose(xdot[9:12], forces.sum(axis=0) / body.mass - [0, 0, body.gravity], rtol=1e-12)


def test_one_model_step_matches_the_rigid_body_simulator(body):
    """From rest the linear model and the full nonlinear body agree to the motion's second order."""
    sim = RigidBodySim(body, substep=1e-5)
    sim.reset([0.0, 0.0, 0.31], rpy=[0.0, 0.0, 0.4])
    feet = sim.base_position + (sim.R @ body.nominal_feet.T).T
    forces = np.array([[5.0, 3.0, 45.0], [-4.0, 2.0, 35.0], [3.0, -2.0, 40.0], [0.0, 0.0, 38.0]])
    x0 = np.r_[sim.rpy, sim.com, sim.omega, sim.com_velocity, body.gravity]
    Ad, Bd = CentroidalModel(body, 0.02).discrete([sim.rpy[2]], (feet - sim.com)[None])
    x1 = Ad[0] @ x0 + Bd[0] @ forces.ravel()
    sim.step(0.02, forces, feet)
    np.testing.assert_allclose(x1[:12], np.r_[sim.rpy, sim.com, sim.omega, sim.com_velocity], atol=2e-4)


def test_com_and_base_origin_conversions_invert_each_other(body, rng):
    rpy = rng.uniform(-0.5, 0.5, (8, 3))
    states = np.c_[rpy, rng.normal(size=(8, 9))]
    R = rpy_to_matrix(rpy)
    com, com_vel = base_to_com(body, R, states[:, 3:6], states[:, 6:9], states[:, 9:12])
    moved = shift_to_point(states.copy(), rpy, body.com_offset, +1)
    np.testing.assert_allclose(moved[:, 3:6], com, atol=1e-15)
    np.testing.assert_allclose(moved[:, 9:12], com_vel, atol=1e-15)
    back = shift_to_point(moved.copy(), rpy, body.com_offset, -1)
    np.testing.assert_allclose(back, states, atol=1e-14)
    pos, vel = com_to_base(body, R, com, states[:, 6:9], com_vel)
    np.testing.assert_allclose(pos, states[:, 3:6], atol=1e-15)
    np.testing.assert_allclose(R @ body.com_offset, com - states[:, 3:6], atol=1e-15)
