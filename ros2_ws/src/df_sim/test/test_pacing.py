"""Wall-clock bookkeeping of the node: real-time factor, pacing, command matching."""

import pytest

from df_sim.pacing import CommandMatcher, RealtimeFactor, RealtimePacer


def test_realtime_factor_is_sim_seconds_per_wall_second_over_the_window():
    rtf = RealtimeFactor(window=1.0)
    for k in range(300):                  # sim runs at half speed: 1 ms sim per 2 ms wall
        rtf.update(wall=k * 0.002, sim=k * 0.001)
    assert rtf.value == pytest.approx(0.5)
    for k in range(300, 1000):            # then at full speed; the window forgets the slow part
        rtf.update(wall=0.6 + (k - 300) * 0.002, sim=0.3 + (k - 300) * 0.002)
    assert rtf.value == pytest.approx(1.0)


def test_pacer_spaces_ticks_by_sim_time_and_restarts_after_a_long_lag():
    pacer = RealtimePacer(max_lag=0.1)
    assert pacer.deadline(10.0, 0.002) == pytest.approx(10.0)
    assert pacer.deadline(10.0005, 0.004) == pytest.approx(10.002)
    # 0.5 s late: no burst to catch up, the schedule restarts now
    assert pacer.deadline(10.502, 0.006) == pytest.approx(10.502)
    assert pacer.rebases == 1
    assert pacer.deadline(10.503, 0.008) == pytest.approx(10.504)


def test_pacer_at_half_real_time_spaces_ticks_twice_as_far_in_wall_time():
    pacer = RealtimePacer(max_lag=0.1, factor=0.5)
    assert pacer.deadline(10.0, 0.002) == pytest.approx(10.0)
    assert pacer.deadline(10.001, 0.004) == pytest.approx(10.004)
    assert pacer.deadline(10.0045, 0.006) == pytest.approx(10.008)


def test_matcher_matches_exact_stamps_of_published_states():
    m = CommandMatcher(history=3)
    for k in range(5):
        m.published((0, k * 2_000_000))
    assert m.answers_latest((0, 8_000_000)) and not m.answers_latest((0, 6_000_000))
    assert m.answers_recent((0, 4_000_000)) and not m.answers_recent((0, 2_000_000))
    m.published((0, 8_000_000))          # republished (same stamp) counts once
    assert m.answers_recent((0, 4_000_000))
