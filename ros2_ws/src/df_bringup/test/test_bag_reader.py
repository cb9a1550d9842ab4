"""read_trial turns a trial bag into the arrays the trial is scored from: the values that went in
come out, per topic, in time order, with the trial's metadata."""

import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rclpy")
pytest.importorskip("df_msgs.msg")

from rclpy.serialization import serialize_message  # noqa: E402

from df_bringup.bag_reader import BagReadError, read_topic, read_topics, read_trial  # noqa: E402
from df_bringup.bag_writer import BagWriter  # noqa: E402

sys.path.insert(0, str(Path(__file__).parent))
import bag_samples as samples  # noqa: E402

META = {"gait": "trot", "duty_factor": 0.5, "speed": samples.SPEED, "beam_width": 0.15, "seed": 7}


@pytest.fixture(scope="module")
def trial_bag(tmp_path_factory):
    bag_dir = tmp_path_factory.mktemp("bags") / "trial"
    msgs = samples.trial_messages(2.0)
    with BagWriter(bag_dir, trial_metadata=META) as w:
        for topic, type_name, msg, ns in msgs:
            w.add_topic(topic, type_name)
            w.write(topic, serialize_message(msg), ns)
    return bag_dir, msgs


@pytest.mark.timeout(30)
def test_trial_record_holds_the_odometry_that_was_recorded(trial_bag):
    bag_dir, msgs = trial_bag
    rec = read_trial(bag_dir)
    assert rec.metadata == META and rec.complete and rec.lost_messages == {}
    n = sum(1 for m in msgs if m[0] == "/odom")
    assert rec.message_counts["/odom"] == n == len(rec.odom.t)
    t = np.arange(n) * samples.DT
    np.testing.assert_allclose(rec.odom.t, t, atol=1e-9)
    np.testing.assert_allclose(rec.odom.position[:, 0], -0.6 + samples.SPEED * t, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(rec.odom.quaternion, axis=1), 1.0, atol=1e-12)
    yaw = 2 * np.arctan2(rec.odom.quaternion[:, 2], rec.odom.quaternion[:, 3])
    np.testing.assert_allclose(rec.odom.linear_velocity[:, 0], samples.SPEED * np.cos(yaw), atol=1e-9)  # base frame
    assert np.all(np.diff(rec.log_time_ns["/odom"]) > 0)


@pytest.mark.timeout(30)
def test_trial_record_holds_status_plan_mpc_commands(trial_bag):
    bag_dir, _ = trial_bag
    rec = read_trial(bag_dir)
    # the fall: from FALL_TIME on, with its reason
    fallen_t = rec.sim_status.t[rec.sim_status.fallen]
    assert fallen_t.min() == pytest.approx(samples.FALL_TIME, abs=1e-9)
    assert not rec.sim_status.fallen[rec.sim_status.t < samples.FALL_TIME].any()
    assert {r for r, f in zip(rec.sim_status.fall_reason, rec.sim_status.fallen) if f} == {"floor contact: FL_calf"}
    # the footholds of every plan, and the one leg marked invalid
    for k in (0, len(rec.plan.t) // 2, len(rec.plan.t) - 1):
        want = samples.plan_at(rec.plan.t[k])
        np.testing.assert_allclose(rec.plan.foothold[k], want.foothold, atol=1e-12)
        np.testing.assert_array_equal(rec.plan.foothold_valid[k], want.foothold_valid)
        np.testing.assert_allclose(rec.plan.touchdown_time[k], want.touchdown_time, atol=1e-12)
    # MPC timing and fallbacks, and the forces applied now
    np.testing.assert_allclose(rec.mpc.solve_time_ms, 1.0 + rec.mpc.t, atol=1e-12)
    np.testing.assert_array_equal(rec.mpc.fallback, rec.mpc.t > 1.0)
    np.testing.assert_allclose(rec.mpc.first_forces[:, :, 2], (40.0 + rec.mpc.t)[:, None] * np.ones(4), atol=1e-12)
    # leg commands and the (unstamped) velocity command, timed by log time
    assert set(rec.leg_command.mode) == {4}
    np.testing.assert_allclose(rec.leg_command.torque[:, 0], 0.5 * rec.leg_command.t, atol=1e-12)
    np.testing.assert_allclose(rec.cmd_vel.linear[:, 0], samples.SPEED)
    np.testing.assert_allclose(rec.cmd_vel.t, rec.log_time_ns["/cmd_vel"] * 1e-9)


@pytest.mark.timeout(30)
def test_read_topic_gives_any_topic_and_nothing_for_absent_ones(trial_bag):
    bag_dir, msgs = trial_bag
    [(t, terrain)] = read_topic(bag_dir, "/terrain/map")
    assert t == 0 and terrain.data.startswith("format: df_map/1")
    assert read_topic(bag_dir, "/not/recorded") == []
    both = read_topics(bag_dir, ["/joint_states", "/sim/status"])
    assert len(both["/joint_states"]) == sum(1 for m in msgs if m[0] == "/joint_states")
    assert list(both["/joint_states"][0][1].name)[0] == "FL_hip_joint"


@pytest.mark.timeout(30)
def test_reading_what_is_not_a_bag_says_so(tmp_path):
    with pytest.raises(BagReadError, match="no bag at"):
        read_trial(tmp_path / "missing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(BagReadError, match="no MCAP file"):
        read_trial(tmp_path / "empty")
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "metadata.yaml").write_text("just: [a, list")
    with pytest.raises(BagReadError, match="not valid YAML"):
        read_trial(tmp_path / "bad")
