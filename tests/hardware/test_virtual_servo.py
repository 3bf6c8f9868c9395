"""One emulated servo: control-table checks and the first-order, speed-limited motor."""

import pytest

from humotion.hardware import protocol as P
from humotion.hardware.control_table import XM430_W350 as T
from humotion.hardware.virtual_servo import VirtualServo


def servo():
    now = [0.0]
    return VirtualServo(1, clock=lambda: now[0]), now


def test_servo_motion_is_first_order_and_speed_limited():
    s, now = servo()
    s.write(T["torque_enable"].address, b"\x01")
    s.write(T["profile_velocity"].address, P.le(50, 4))  # 50 x 0.229 rpm
    s.write(T["goal_position"].address, P.le(3048, 4))
    v = s.speed_limit_ticks()
    now[0] = 0.5
    s.advance()
    assert s.get("present_position") == pytest.approx(2048 + v * 0.5, abs=1)  # saturated: constant speed
    now[0] = 10.0
    s.advance()
    assert s.get("present_position") == 3048
    s.write(T["torque_enable"].address, b"\x00")
    s.set_present_position(1000)  # moved by hand, torque off: it stays
    now[0] = 11.0
    assert s.read(T["present_position"].address, 4)[0] == P.le(1000, 4)


def test_first_order_settles_with_the_time_constant():
    s, now = servo()
    s.write(T["torque_enable"].address, b"\x01")
    s.write(T["goal_position"].address, P.le(2048 + 20, 4))  # small step: linear zone, no saturation
    now[0] = T.time_constant_s
    s.advance()
    assert s.get("present_position") == pytest.approx(2048 + 20 * (1 - 2.718281828 ** -1), abs=1)


def test_table_checks_like_the_real_servo():
    s, _ = servo()
    assert s.write(T["operating_mode"].address, b"\x04") == 0  # EEPROM, torque off: fine
    assert s.write(T["goal_position"].address, P.le(-100_000, 4)) == 0  # extended position mode
    assert s.write(T["operating_mode"].address, b"\x03") == 0
    assert s.write(T["goal_position"].address, P.le(-100_000, 4)) == P.ERR_DATA_LIMIT
    assert s.write(T["torque_enable"].address, b"\x01") == 0
    assert s.write(T["max_position_limit"].address, P.le(3000, 4)) == P.ERR_ACCESS  # EEPROM locked
    assert s.write(T["present_position"].address, P.le(0, 4)) == P.ERR_ACCESS  # read-only
    assert s.write(200, b"\x00") == P.ERR_ACCESS  # outside the table
    assert s.read(T["model_number"].address, 2) == (P.le(1020, 2), 0)


def test_hardware_error_turns_torque_off_until_reboot():
    s, _ = servo()
    s.write(T["torque_enable"].address, b"\x01")
    s.set_hardware_error(P.HW_OVERLOAD)
    assert not s.torque_on and s.status_error() == P.ERR_ALERT
    assert s.write(T["torque_enable"].address, b"\x01") == P.ERR_RESULT_FAIL
    s.reboot()
    assert s.hardware_error == 0 and s.write(T["torque_enable"].address, b"\x01") == 0
