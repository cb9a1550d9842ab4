"""df_driver.still_rotation against turns with known answers: the planar fit, and the block-wise
corrections of the yaw-rate bias and of the held yaw."""

import math

import numpy as np
import pytest

from df_driver.still_rotation import BLOCK_TICKS, PlantedTurn, planar_rotation

FEET = np.array([[0.19, 0.05], [0.19, -0.05], [-0.19, 0.05], [-0.19, -0.05]])   # a beam stance [m]
DT = 0.002


def _turned(angle, shift=(0.0, 0.0)):
    c, s = math.cos(angle), math.sin(angle)
    return FEET @ np.array([[c, s], [-s, c]]) + np.asarray(shift)


@pytest.mark.parametrize("angle", [0.0, 1e-4, -2e-3, 0.3])
def test_planar_rotation_finds_the_turn_whatever_the_shift(angle):
    assert planar_rotation(FEET, _turned(angle, (0.01, -0.02))) == pytest.approx(angle, abs=1e-12)


@pytest.mark.parametrize("yaw", [0.0, 0.5, -2.0])
def test_a_steady_turn_is_taken_out_of_the_share_the_still_ticks_hold(yaw):
    """The body turns at 3 mrad/s: the feet, in yaw-free axes, turn at -3 mrad/s; they come in world
    axes, in the estimate's (held) yaw. Every tick is still and keeps 0.99 of the bias: a block's
    share is 1 - 0.99^BLOCK_TICKS, and the first block's correction arrives with the second block,
    scaled by what the second kept."""
    rate, kept = 0.003, 0.99
    turn = PlantedTurn()
    out = [turn.add(k * DT, _turned(yaw - rate * k * DT), yaw, kept, DT) for k in range(3 * BLOCK_TICKS)]
    corrections = [(k, c) for k, c in enumerate(out) if c != (0.0, 0.0)]
    assert [k for k, _ in corrections] == [2 * BLOCK_TICKS - 1, 3 * BLOCK_TICKS - 1]
    share = 1.0 - kept ** BLOCK_TICKS
    first_bias, first_yaw = corrections[0][1]
    assert first_bias == pytest.approx(rate * share * kept ** BLOCK_TICKS, rel=1e-6)
    assert first_yaw == pytest.approx(rate * BLOCK_TICKS * DT, rel=1e-6)
    assert turn.last_rate == pytest.approx(rate, rel=1e-6)
    # the window ends: the last closed block's corrections, its rate from the block before
    bias, yaw = turn.end()
    assert bias == pytest.approx(rate * share, rel=1e-6) and yaw == pytest.approx(rate * BLOCK_TICKS * DT, rel=1e-6)
    assert not turn.active and turn.end() == (0.0, 0.0)


def test_an_estimated_yaw_wrapping_at_pi_within_a_block_gives_the_same_turn():
    """The estimate's yaw drifts across +-pi (2 mrad a block) while the body turns at 3 mrad/s: the
    block's mean yaw is taken about its first yaw, not as a plain mean of +3.14 and -3.14."""
    rate, kept = 0.003, 0.99
    turn = PlantedTurn()
    out = []
    for k in range(3 * BLOCK_TICKS):
        yaw = math.remainder(math.pi - 0.001 + 8e-5 * k, 2 * math.pi)     # crosses mid-block
        out.append(turn.add(k * DT, _turned(yaw - rate * k * DT), yaw, kept, DT))
    assert any(c != (0.0, 0.0) for c in out)
    assert turn.last_rate == pytest.approx(rate, rel=0.02)


def test_ticks_that_fused_nothing_ask_for_no_correction():
    turn = PlantedTurn()
    out = [turn.add(k * DT, _turned(-0.003 * k * DT)) for k in range(3 * BLOCK_TICKS)]
    assert all(c == (0.0, 0.0) for c in out)
    assert turn.end() == (0.0, 0.0)
