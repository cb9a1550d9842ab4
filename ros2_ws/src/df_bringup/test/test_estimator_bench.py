"""df_estimator_bench's measurement runs on trials with state latency (the true state of each
delayed reading is the one of its own time) and gives finite figures in the documented form."""

import math

from df_bringup.estimator_bench import run
from df_bringup.trial_config import TrialConfig


def test_the_bench_runs_on_a_trial_with_state_latency_and_measures_its_drift():
    r = run(TrialConfig(map="maps/beam_0.15.yaml", gait="trot", duty_factor=0.75, speed=0.4, seed=1, max_time=2.0))
    assert r["latency_ticks"] >= 1                       # seed 1 draws state latency
    assert r["ticks"] >= 0.95 * 2.0 / 0.002
    for value in (*r["drift_m"].values(), r["yaw_drift_deg"], r["velocity_rms_mps"], *r["tick_us"].values()):
        assert math.isfinite(value)
    assert abs(r["drift_m"]["y"]) < 0.05 and r["velocity_rms_mps"] < 0.2   # 2 s of standing up and trotting
    # the robot stands still for part of its stand-up (counted on the states' spacing, not on the
    # first two states, which state latency makes the same)
    assert 0.1 < r["still_s"] < 1.5
