"""The controller's margin for old forces (docs/mpc.md "Robot numbers", docs/benchmarks.md "Real
time"): in real time the driver applies MPC forces about 8 ms old (p50; p99 12 ms), against 2-8 ms
in lockstep (latency_ticks 1). A fast-path trial with latency_ticks 4 (forces 8-14 ms old) stands
for the real-time case: it crosses with the trunk-and-hips inertia, and the whole robot's composite
inertia, which over-states the roll inertia five times, falls within seconds."""

import pytest

from df_bringup.trial_config import TrialConfig, loop_timing

# trot 0.75 at 0.4 m/s, seed 1: the real-time benchmark's trial (df_trial --realtime ... --seed 1)
CFG = dict(map="maps/beam_0.15.yaml", gait="trot", duty_factor=0.75, speed=0.4, seed=1)
REAL_TIME_AGE = {"df_driver": {"latency_ticks": 4}}


def test_a_trials_overrides_set_its_loop_timing():
    assert loop_timing().latency_ticks == 1                    # config/df_driver.yaml
    assert loop_timing(REAL_TIME_AGE).latency_ticks == 4       # df_trial --fast --set df_driver.latency_ticks=4
    assert loop_timing(REAL_TIME_AGE).mpc_every == loop_timing().mpc_every


@pytest.mark.closed_loop
@pytest.mark.timeout(300)
def test_the_beam_is_crossed_with_forces_as_old_as_in_real_time():
    from df_bringup.fast_loop import run_fast_trial

    r, _ = run_fast_trial(TrialConfig(**CFG), overrides=REAL_TIME_AGE)
    assert r["force_age_ms"]["p50"] >= 10.0, r      # the override took effect (lockstep default: 5-6 ms)
    assert r["outcome"] == "crossed", r
    whole, _ = run_fast_trial(TrialConfig(**CFG, max_time=6.0),
                              overrides={**REAL_TIME_AGE, "df_mpc": {"inertia_model": "whole_robot"}})
    assert whole["outcome"] == "fell", whole        # the roll torques ring at about 23 Hz and grow
