import math

import pytest

from df_bringup.scripted_teleop import TwistSchedule
from df_bringup.teleop_keyboard import KeyTwist


def test_scripted_twist_is_zero_before_start_then_ramps_and_holds():
    s = TwistSchedule(0.4, start=1.0, ramp=0.5)
    assert s.at(0.99) == (0.0, 0.0, 0.0)
    assert s.at(1.25)[0] == pytest.approx(0.2)
    assert s.at(1.5)[0] == pytest.approx(0.4) and s.at(30.0)[0] == pytest.approx(0.4)


def test_scripted_teleop_refuses_non_finite_twists():
    with pytest.raises(ValueError, match="finite"):
        TwistSchedule(math.nan)


def test_keyboard_uses_teleop_twist_keyboard_bindings():
    k = KeyTwist(speed=0.3, turn=0.5)
    k.key("i")
    assert k.twist() == (0.3, 0, 0, 0)
    k.key("j")
    assert k.twist() == (0, 0, 0, 0.5)
    k.key("J")                       # shift: strafe left (holonomic)
    assert k.twist() == (0, 0.3, 0, 0)
    k.key("q")
    assert k.speed == pytest.approx(0.33) and k.turn == pytest.approx(0.55)
    k.key("k")
    assert k.twist() == (0, 0, 0, 0)


def test_keyboard_speed_is_capped():
    k = KeyTwist(speed=0.55, max_speed=0.6)
    for _ in range(5):
        k.key("w")
    assert k.speed == pytest.approx(0.6)
