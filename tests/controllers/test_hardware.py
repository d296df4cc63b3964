"""Messages between the robot software and a backend: a malformed command never exists."""

import math

import pytest

from controllers.hardware import Command, CommandError, MagnetMode


@pytest.mark.parametrize(
    "fields",
    [
        {"wheel_speed_rad_s": (math.nan, 0, 0, 0)},
        {"wheel_speed_rad_s": (math.inf, 0, 0, 0)},
        {"wheel_speed_rad_s": (1, 2, 3)},
        {"wheel_speed_rad_s": ("fast", 0, 0, 0)},
        {"wheel_speed_rad_s": None},
        {"wheel_speed_rad_s": "1234"},  # text, not four speeds
        {"joint_target_rad": b"123456"},
        {"joint_target_rad": (0.0,) * 5},
        {"joint_target_rad": (0.0,) * 5 + (-math.inf,)},
        {"joint_target_rad": [0.0, 0.0, 0.0, 0.0, 0.0, [1.0]]},
        {"magnet_modes": ("touched", "touched")},
        {"magnet_modes": (MagnetMode.TOUCHED,)},
    ],
)
def test_a_malformed_command_is_a_command_error(fields):
    with pytest.raises(CommandError):
        Command(**fields)


def test_a_command_holds_plain_floats():
    cmd = Command(wheel_speed_rad_s=[1, 2, 3, 4], joint_target_rad=range(6))
    assert cmd.wheel_speed_rad_s == (1.0, 2.0, 3.0, 4.0)
    assert cmd.joint_target_rad == (0.0, 1.0, 2.0, 3.0, 4.0, 5.0)
    assert all(type(v) is float for v in cmd.wheel_speed_rad_s + cmd.joint_target_rad)
