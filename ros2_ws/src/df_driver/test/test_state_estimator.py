"""The state estimator against motions with known answers (estimator_scenarios.SyntheticGo2):
standing still, a constant-velocity trot on flat ground, a slipping foot; its faults (NaN and
frozen input, divergence); its parameters."""

import math
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from df_common.rotations import quat_to_rpy, rpy_to_quat

from df_common.types import ERROR, OK
from df_common.validation import build_dataclass
from df_driver.state_estimator import StateEstimator, StateEstimatorParameters

sys.path.insert(0, str(Path(__file__).parent))
from estimator_scenarios import GO2_NOISE, SyntheticGo2  # noqa: E402

CONFIG = Path(__file__).resolve().parents[1] / "config" / "df_driver.yaml"
DT = 0.002


def _run(model, scenario, duration, params=None, t0=0.0, every=None):
    """Feed the scenario's readings for `duration`; returns (estimator, last estimate, truth, velocity errors)."""
    est = StateEstimator(params or StateEstimatorParameters(foot_radius=0.0), model)
    truth, _ = scenario.sample(t0)
    est.reset(t0, position=truth[0], quaternion=truth[2])
    v_err = []
    out = None
    for k in range(int(round(duration / DT)) + 1):
        t = t0 + k * DT
        truth, inputs = scenario.sample(t)
        out = est.update(*inputs)
        assert out.is_finite()
        v_err.append(out.linear_velocity - truth[1])
        if every is not None:
            every(est, t, truth, out)
    return est, out, truth, np.array(v_err)


def _yaw_deg(q):
    return math.degrees(quat_to_rpy(q)[2])


def _rms(v_err):
    return float(np.sqrt((v_err ** 2).sum(axis=1).mean()))


# ------------------------------------------------------------------------------- known answers
def test_standing_still_with_noisy_sensors_does_not_drift(model):
    """10 s standing, Go2-level noise and biases: the gyro bias is learnt (the yaw error is the
    bias times the 0.5 s learning time, about 0.15 deg), position stays within a centimetre."""
    scenario = SyntheticGo2(model, gait="stand", **GO2_NOISE)
    est, out, truth, v_err = _run(model, scenario, 10.0)
    drift = out.position - truth[0]
    assert np.abs(drift[0:2]).max() < 0.01          # [m]
    assert abs(drift[2]) < 0.003                     # [m] foot heights hold z
    assert abs(_yaw_deg(out.quaternion)) < 0.25      # [deg]
    assert np.abs(est.gyro_bias - np.array(GO2_NOISE["gyro_bias"])).max() < 3e-4   # [rad/s]: 0.02 deg/s
    assert _rms(v_err) < 0.02                        # [m/s]
    assert est.status.level == OK, est.status


def test_standing_still_holds_yaw_while_the_yaw_rate_bias_is_learnt(model):
    """A zero angular-rate update: standing still with a 0.005 rad/s yaw-rate bias (0.29 deg/s,
    2.9 deg over the 10 s if integrated) and the gyro's white noise, yaw is held, not integrated, and
    the bias is the still samples' Kalman estimate: within 1e-4 rad/s of the truth, its standard
    deviation the scalar filter's steady state sqrt(sqrt(q^2 dt * r)) (q = gyro_bias_noise,
    r = gyro_noise^2: 1.34e-4 rad/s) within 20 %."""
    noise = dict(GO2_NOISE, gyro_bias=(0.0, 0.0, 0.005), tilt_std=0.0)
    scenario = SyntheticGo2(model, gait="stand", **noise)
    est, out, truth, _ = _run(model, scenario, 10.0)
    p = est.params
    assert est.still
    assert abs(_yaw_deg(out.quaternion)) < 0.05
    assert abs(est.gyro_bias[2] - 0.005) < 1e-4
    steady = math.sqrt(math.sqrt(p.gyro_bias_noise ** 2 * DT * p.gyro_noise ** 2))
    assert abs(est.yaw_rate_bias_std - steady) < 0.2 * steady


def test_a_body_turning_on_its_planted_feet_while_still_does_not_bias_the_yaw_rate(model):
    """Settling after its stand-up the body turns slowly on its planted feet (-4 mrad/s for 1.5 s
    here; the bench's seed 0: -1.6 mrad/s on average, docs/benchmarks.md), too slowly for the still
    test to see. The zero angular-rate update alone would take that turn as bias (measured without
    the correction: 0.0043 rad/s after 4 s of standing, and the yaw 0.35 deg off, held through the
    turn); the feet's kinematics (df_driver.still_rotation) take it out of the bias (measured:
    within 1e-4 rad/s) and put it into the yaw (0.01 deg)."""
    noise = dict(GO2_NOISE, gyro_bias=(0.0, 0.0, 0.005), tilt_std=0.0)
    scenario = SyntheticGo2(model, gait="stand", stand_turn=(-0.004, 1.5), **noise)
    est, out, truth, _ = _run(model, scenario, 4.0)
    assert est.still
    assert abs(est.gyro_bias[2] - 0.005) < 3e-4                                    # [rad/s]
    assert abs(_yaw_deg(out.quaternion) - _yaw_deg(truth[2])) < 0.05               # [deg] of -0.34
    assert math.isfinite(est._planted.last_rate)


def test_roll_and_pitch_rate_biases_are_learnt_by_the_tilt_integral_while_trotting(model):
    """Roll and pitch rate biases of 0.01 rad/s (twice the trial variation's sigma): the tilt
    correction's integral learns them within 5e-4 rad/s over 1 s of standing and 9 s of trot, and
    roll and pitch end within 0.1 deg of the truth (level): without the integral the steady error
    would be the bias times tilt_correction_time, 0.57 deg."""
    noise = dict(GO2_NOISE, gyro_bias=(0.01, -0.01, 0.0))
    scenario = SyntheticGo2(model, velocity=(0.4, 0.0, 0.0), gait="trot", walk_start=1.0, seed=2, **noise)
    est, out, truth, _ = _run(model, scenario, 10.0)
    assert np.abs(est.gyro_bias[0:2] - (0.01, -0.01)).max() < 5e-4
    roll, pitch, _ = quat_to_rpy(out.quaternion)
    assert max(abs(math.degrees(roll)), abs(math.degrees(pitch))) < 0.1
    assert est.status.level == OK, est.status


def test_constant_velocity_trot_on_flat_ground_exact_sensors(model):
    """Exact sensors: leg kinematics and the IMU agree, so the estimate is the truth to the
    central-difference error of the joint velocities."""
    scenario = SyntheticGo2(model, velocity=(0.4, 0.0, 0.0), gait="trot", walk_start=1.0)
    est, out, truth, v_err = _run(model, scenario, 11.0, StateEstimatorParameters(foot_radius=0.0,
                                                                                   frozen_input_time=0.0))
    assert truth[0][0] - scenario.p0[0] > 3.9                      # it walked 4 m
    assert np.abs(out.position - truth[0]).max() < 0.002           # [m]
    assert _rms(v_err) < 0.002                                     # [m/s]
    assert est.status.level == OK, est.status


def test_constant_velocity_trot_with_noisy_sensors_meets_the_issue_targets(model):
    """Stand 2 s (bias learnt), then trot 4 m at 0.4 m/s with Go2-level noise: drift |x| <= 4 cm,
    |y| <= 2 cm, yaw <= 1.5 deg, velocity RMS <= 0.04 m/s (issue 15's targets)."""
    scenario = SyntheticGo2(model, velocity=(0.4, 0.0, 0.0), gait="trot", walk_start=2.0, seed=3, **GO2_NOISE)
    est, out, truth, v_err = _run(model, scenario, 12.5)
    drift = out.position - truth[0]
    assert truth[0][0] - scenario.p0[0] > 3.9
    assert abs(drift[0]) <= 0.04 and abs(drift[1]) <= 0.02, drift
    assert abs(_yaw_deg(out.quaternion)) <= 1.5
    assert _rms(v_err) <= 0.04
    assert est.status.level == OK, est.status


def test_trot_along_a_yawed_heading_keeps_the_heading(model):
    """The world frame is odom: walking at 30 deg the estimate walks at 30 deg, and the angular
    velocity is expressed in odom (zero here)."""
    yaw = math.radians(30.0)
    v = 0.3 * np.array([math.cos(yaw), math.sin(yaw), 0.0])
    scenario = SyntheticGo2(model, velocity=v, yaw=yaw, gait="trot", walk_start=0.5)
    est, out, truth, v_err = _run(model, scenario, 4.0, StateEstimatorParameters(foot_radius=0.0,
                                                                                  frozen_input_time=0.0))
    assert abs(_yaw_deg(out.quaternion) - 30.0) < 1e-6
    assert np.abs(out.position - truth[0]).max() < 0.002
    assert np.abs(out.linear_velocity - v).max() < 0.005
    assert np.abs(out.angular_velocity).max() < 1e-12


def test_slipping_foot_is_rejected_and_does_not_drag_the_base(model):
    """FL slides 6 cm forward at 0.6 m/s in the middle of its stance (trot, 0.3 m/s). The gate
    flags it, re-anchors it, and the base estimate moves < 5 mm; without the gate the slip drags
    the base by more than 1 cm and three times as much."""
    def scenario():
        s = SyntheticGo2(model, velocity=(0.3, 0.0, 0.0), gait="trot", walk_start=0.5)
        # FL's stance (phase offset 0) from 0.5 + k T; T = 0.6 s, stance 0.45 s: slide in 2.0-2.1 s
        s.slips.append((0, 2.00, 2.10, (0.6, 0.0, 0.0)))
        return s
    flagged = []

    def watch(est, t, truth, out):
        if est.slipping[0]:
            flagged.append(t)

    params = StateEstimatorParameters(foot_radius=0.0, frozen_input_time=0.0)
    _, out, truth, _ = _run(model, scenario(), 2.4, params, every=watch)
    assert flagged and 2.0 <= min(flagged) <= 2.01 and max(flagged) <= 2.11
    gated_error = float(np.linalg.norm(out.position - truth[0]))
    assert gated_error < 0.005
    ungated = StateEstimatorParameters(foot_radius=0.0, frozen_input_time=0.0, slip_gate=1e6)
    _, out, truth, _ = _run(model, scenario(), 2.4, ungated)
    ungated_error = float(np.linalg.norm(out.position - truth[0]))
    assert ungated_error > 0.01 and ungated_error > 3 * gated_error


@pytest.mark.parametrize("roll,pitch", [(5.0, 0.0), (0.0, -5.0)])
def test_roll_and_pitch_converge_to_the_imu_and_yaw_follows_the_gyro(model, roll, pitch):
    """Started 5 deg off in roll (or pitch), the estimate reaches the IMU's tilt with the time
    constant tilt_correction_time (1 s: within 0.05 deg after 8 s); yaw is never pulled by the
    IMU's quaternion (here 10 deg away). (Off in both at once, the shortest tilt correction turns
    the Z-Y-X yaw by about roll x pitch / 2: geometry, not drift.)"""
    scenario = SyntheticGo2(model, gait="stand")
    est = StateEstimator(StateEstimatorParameters(foot_radius=0.0, frozen_input_time=0.0), model)
    truth, _ = scenario.sample(0.0)
    est.reset(0.0, position=truth[0], quaternion=rpy_to_quat((math.radians(roll), math.radians(pitch), 0.0)))
    for k in range(4001):
        _, inputs = scenario.sample(k * DT)
        inputs = list(inputs)
        inputs[1] = rpy_to_quat((0.0, 0.0, math.radians(10.0)))
        out = est.update(*inputs)
    roll, pitch, yaw = np.degrees(quat_to_rpy(out.quaternion))
    assert abs(roll) < 0.05 and abs(pitch) < 0.05
    assert abs(yaw) < 1e-6


# -------------------------------------------------------------------------------------- faults
def _noisy_stand(model):
    return SyntheticGo2(model, gait="stand", **GO2_NOISE)


@pytest.mark.parametrize("field,index,name", [(2, 1, "IMU"), (3, 2, "IMU"), (1, 3, "IMU"), (4, 5, "joint encoder"),
                                              (5, 7, "joint encoder")])
def test_non_finite_input_is_an_error_and_the_estimate_is_held(model, field, index, name):
    scenario = _noisy_stand(model)
    est, last, _, _ = _run(model, scenario, 1.0)
    _, inputs = scenario.sample(1.002)
    inputs = list(inputs)
    bad = np.array(inputs[field], dtype=float)
    bad[index % bad.size] = math.nan
    inputs[field] = bad
    out = est.update(*inputs)
    assert out.is_finite()
    assert np.array_equal(out.position, last.position) and np.array_equal(out.linear_velocity, last.linear_velocity)
    assert est.status.level == ERROR
    assert est.status.message.startswith(f"{name} reading is not finite")
    assert "stand, then damp" in est.status.message
    # latched until reset, even when the input is good again
    _, inputs = scenario.sample(1.004)
    assert est.update(*inputs).is_finite() and est.status.level == ERROR
    est.reset(1.006)
    est.update(*scenario.sample(1.006)[1])
    assert est.status.level == OK


@pytest.mark.parametrize("frozen,name", [("imu", "IMU"), ("encoder", "joint encoder")])
def test_frozen_input_is_an_error_after_frozen_input_time(model, frozen, name):
    """A reading repeated bit for bit (a stalled driver or bus) for 50 ms: ERROR; 48 ms: not yet."""
    scenario = _noisy_stand(model)
    est, _, _, _ = _run(model, scenario, 1.0, StateEstimatorParameters(foot_radius=0.0))
    held = None
    levels = []
    for k in range(1, 31):
        t = 1.0 + k * DT
        _, inputs = scenario.sample(t)
        inputs = list(inputs)
        if held is None:
            held = inputs                 # the reading at 1.002 s, repeated from then on
        elif frozen == "imu":
            inputs[1:4] = held[1:4]
        else:
            inputs[4:6] = held[4:6]
        out = est.update(*inputs)
        assert out.is_finite()
        levels.append((round((k - 1) * DT, 3), est.status.level))     # how long it has been frozen
    assert all(level == OK for frozen_for, level in levels if frozen_for < 0.05)
    assert all(level == ERROR for frozen_for, level in levels if frozen_for >= 0.05)
    assert est.status.message.startswith(f"{name} reading frozen for 0.050 s")


def test_garbage_joint_velocities_are_detected_as_divergence(model):
    """Joint velocities of 3 rad/s noise (a broken velocity filter): the legs' velocities disagree
    with the IMU far beyond their covariance, the low-passed normalised innovation crosses
    divergence_nis within a few tenths of a second; the estimate stays finite."""
    noise = dict(GO2_NOISE, joint_velocity_std=3.0)
    scenario = SyntheticGo2(model, gait="stand", **noise)
    first = []

    def watch(est, t, truth, out):
        if est.status.level == ERROR and not first:
            first.append((t, est.status.message))

    _run(model, scenario, 1.0, every=watch)
    assert first and first[0][0] < 0.5
    assert first[0][1].startswith("leg kinematics disagree with the IMU")


def test_no_foot_in_stance_is_an_error_and_the_velocity_covariance_bound_follows(model):
    """Feet unloaded (robot lifted): ERROR after max_flight_time (0.5 s); the velocity variance
    then grows as acceleration_noise^2 t (0.25 t: 0.5 m/s at 1 s) plus the accelerometer-bias
    variance times t^2, so it passes max_velocity_std (0.5 m/s) a little before 1 s."""
    scenario = _noisy_stand(model)
    est, _, _, _ = _run(model, scenario, 1.0)
    messages = {}
    for k in range(1, 800):
        t = 1.0 + k * DT
        _, inputs = scenario.sample(t)
        inputs = list(inputs)
        inputs[6] = np.zeros(4)
        out = est.update(*inputs)
        assert out.is_finite()
        for m in est.status.faults:
            messages.setdefault(m.split(" ")[0], t - 1.0)
    assert 0.49 <= messages["no"] <= 0.52                # "no foot in stance for 0.50 s"
    assert 0.8 <= messages["velocity"] <= 1.0            # "velocity uncertainty 0.50 m/s > 0.50"
    assert est.status.level == ERROR


def test_contacts_against_the_plan_are_a_warning(model):
    """A foot the plan has in stance that stays unloaded for 0.2 s: WARN naming it."""
    scenario = SyntheticGo2(model, gait="stand", force_std=0.0)
    est, _, _, _ = _run(model, scenario, 0.5, StateEstimatorParameters(foot_radius=0.0, frozen_input_time=0.0))
    for k in range(1, 120):
        _, inputs = scenario.sample(0.5 + k * DT)
        inputs = list(inputs)
        forces = np.array(inputs[6])
        forces[2] = 0.0
        inputs[6] = forces
        est.update(*inputs)
    assert est.status.level == 1
    assert est.status.message == "foot contacts disagree with the plan for RL for more than 0.20 s"


# ---------------------------------------------------------------------------------- parameters
def test_config_yaml_mirrors_the_defaults():
    values = yaml.safe_load(CONFIG.read_text())["driver_node"]["ros__parameters"]["state_estimator"]
    assert values == StateEstimatorParameters().to_dict()
    build_dataclass(StateEstimatorParameters, values, strict=True)


@pytest.mark.parametrize("name,value,fragment", [
    ("tilt_correction_time", 0.0, "tilt_correction_time = 0.0 is outside the allowed range (0.01, 1000.0]"),
    ("kinematic_velocity_std", float("nan"), "kinematic_velocity_std must be a finite number"),
    ("foot_radius", 0.2, "foot_radius = 0.2 is outside the allowed range [0.0, 0.1]"),
    ("use_foot_height", "yes", "use_foot_height must be true or false"),
    ("contact_force_high", 5.0, "contact_force_high (5.0) must be above contact_force_low (10.0)"),
])
def test_bad_values_are_refused_naming_the_parameter(name, value, fragment):
    with pytest.raises(ValueError, match=fragment.replace("[", r"\[").replace("(", r"\(").replace(")", r"\)")):
        StateEstimatorParameters(**{name: value})


def test_unknown_parameters_and_bad_reset_are_refused(model):
    with pytest.raises(ValueError, match=r"unknown parameter\(s\) \['tilt_time'\] for StateEstimatorParameters"):
        build_dataclass(StateEstimatorParameters, {"tilt_time": 1.0}, strict=True)
    est = StateEstimator(StateEstimatorParameters(), model)
    with pytest.raises(ValueError, match="reset: position must be 3 finite numbers"):
        est.reset(0.0, position=[0.0, math.nan, 0.0])
