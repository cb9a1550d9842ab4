import numpy as np
import pytest

from df_common.gait import GaitError, in_stance, leg_phases, make_gait


@pytest.mark.parametrize("name, d", [("trot", 0.5), ("trot", 0.75), ("walk", 0.75), ("walk", 0.9)])
def test_period_follows_fixed_swing_time(name, d):
    g = make_gait(name, d, 0.15)
    assert g.period == pytest.approx(0.15 / (1 - d))
    t = np.linspace(0, 10 * g.period, 20001)[:-1]
    frac = np.mean([in_stance(g, ti) for ti in t], axis=0)
    np.testing.assert_allclose(frac, d, atol=1e-3)


@pytest.mark.parametrize("name, d, swing", [("trot", 0.4, 0.15), ("trot", 0.8, 0.15), ("walk", 0.6, 0.15),
                                            ("walk", float("nan"), 0.15), ("gallop", 0.5, 0.15),
                                            ("trot", 0.5, 0.0)])
def test_impossible_gaits_are_refused(name, d, swing):
    with pytest.raises(GaitError):
        make_gait(name, d, swing)


def test_trot_moves_diagonal_pairs_together():
    g = make_gait("trot", 0.5, 0.15)
    ph = leg_phases(g, 0.123)
    assert ph[0] == pytest.approx(ph[3]) and ph[1] == pytest.approx(ph[2])
