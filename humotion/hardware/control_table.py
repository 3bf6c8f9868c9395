"""Dynamixel control tables: where each register lives, its size and its default.

Only the models humotion streams to are listed; the addresses are those of the ROBOTIS
e-Manual for the XM430-W350 (Protocol 2.0). The link uses them to address the real servo,
the virtual bus to lay out its memory, so both sides agree by construction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Register:
    """One control-table entry: ``address`` (byte), ``size`` (1, 2 or 4 bytes),
    ``writable``, ``eeprom`` (writable only with torque off), ``default`` value, ``signed``."""

    name: str
    address: int
    size: int
    writable: bool = True
    eeprom: bool = False
    default: int = 0
    signed: bool = False


@dataclass(frozen=True)
class ServoModel:
    """A servo model: its model number, control table and physical ranges.

    Attributes:
        ticks_per_turn: encoder resolution (position ticks per 2 pi rad).
        center_tick: tick at 0 rad.
        max_speed_rad_s: no-load speed at the rated voltage (rad/s).
        velocity_unit_rad_s: one unit of Profile/Goal Velocity (0.229 rpm).
        time_constant_s: first-order position response time the virtual bus uses.
    """

    name: str
    model_number: int
    registers: tuple[Register, ...]
    ticks_per_turn: int = 4096
    center_tick: int = 2048
    max_speed_rad_s: float = 46.0 * 2 * math.pi / 60
    velocity_unit_rad_s: float = 0.229 * 2 * math.pi / 60
    time_constant_s: float = 0.015

    def __post_init__(self):
        object.__setattr__(self, "_by_name", {r.name: r for r in self.registers})

    def __getitem__(self, name: str) -> Register:
        return self._by_name[name]

    @property
    def memory_size(self) -> int:
        return max(r.address + r.size for r in self.registers)

    @property
    def rad_per_tick(self) -> float:
        return 2 * math.pi / self.ticks_per_turn


def _r(name, address, size, *, ro=False, eeprom=False, default=0, signed=False) -> Register:
    return Register(name, address, size, writable=not ro, eeprom=eeprom, default=default, signed=signed)


XM430_W350 = ServoModel(
    name="XM430-W350",
    model_number=1020,
    registers=(
        _r("model_number", 0, 2, ro=True, eeprom=True, default=1020),
        _r("model_information", 2, 4, ro=True, eeprom=True),
        _r("firmware_version", 6, 1, ro=True, eeprom=True, default=46),
        _r("id", 7, 1, eeprom=True, default=1),
        _r("baud_rate", 8, 1, eeprom=True, default=1),
        _r("return_delay_time", 9, 1, eeprom=True, default=250),  # unit 2 us
        _r("drive_mode", 10, 1, eeprom=True),
        _r("operating_mode", 11, 1, eeprom=True, default=3),
        _r("secondary_id", 12, 1, eeprom=True, default=255),
        _r("protocol_type", 13, 1, eeprom=True, default=2),
        _r("homing_offset", 20, 4, eeprom=True, signed=True),
        _r("moving_threshold", 24, 4, eeprom=True, default=10),
        _r("temperature_limit", 31, 1, eeprom=True, default=80),
        _r("max_voltage_limit", 32, 2, eeprom=True, default=160),
        _r("min_voltage_limit", 34, 2, eeprom=True, default=95),
        _r("pwm_limit", 36, 2, eeprom=True, default=885),
        _r("current_limit", 38, 2, eeprom=True, default=1193),
        _r("velocity_limit", 44, 4, eeprom=True, default=200),
        _r("max_position_limit", 48, 4, eeprom=True, default=4095),
        _r("min_position_limit", 52, 4, eeprom=True, default=0),
        _r("shutdown", 63, 1, eeprom=True, default=52),
        _r("torque_enable", 64, 1),
        _r("led", 65, 1),
        _r("status_return_level", 68, 1, default=2),
        _r("registered_instruction", 69, 1, ro=True),
        _r("hardware_error_status", 70, 1, ro=True),
        _r("velocity_i_gain", 76, 2, default=1920),
        _r("velocity_p_gain", 78, 2, default=100),
        _r("position_d_gain", 80, 2),
        _r("position_i_gain", 82, 2),
        _r("position_p_gain", 84, 2, default=800),
        _r("feedforward_2nd_gain", 88, 2),
        _r("feedforward_1st_gain", 90, 2),
        _r("bus_watchdog", 98, 1),
        _r("goal_pwm", 100, 2, signed=True),
        _r("goal_current", 102, 2, signed=True),
        _r("goal_velocity", 104, 4, signed=True),
        _r("profile_acceleration", 108, 4),
        _r("profile_velocity", 112, 4),
        _r("goal_position", 116, 4, signed=True, default=2048),
        _r("realtime_tick", 120, 2, ro=True),
        _r("moving", 122, 1, ro=True),
        _r("moving_status", 123, 1, ro=True),
        _r("present_pwm", 124, 2, ro=True, signed=True),
        _r("present_current", 126, 2, ro=True, signed=True),
        _r("present_velocity", 128, 4, ro=True, signed=True),
        _r("present_position", 132, 4, ro=True, signed=True, default=2048),
        _r("velocity_trajectory", 136, 4, ro=True, signed=True),
        _r("position_trajectory", 140, 4, ro=True, signed=True),
        _r("present_input_voltage", 144, 2, ro=True, default=120),
        _r("present_temperature", 146, 1, ro=True, default=32),
    ),
)

MODELS: dict[str, ServoModel] = {XM430_W350.name: XM430_W350}
MODELS_BY_NUMBER: dict[int, ServoModel] = {m.model_number: m for m in MODELS.values()}

# Operating Mode (address 11) values.
OPERATING_MODES = {"current": 0, "velocity": 1, "position": 3, "extended_position": 4, "pwm": 16}

# Baud Rate (address 8) register values -> bits per second.
BAUD_RATES = {0: 9600, 1: 57600, 2: 115200, 3: 1_000_000, 4: 2_000_000, 5: 3_000_000, 6: 4_000_000, 7: 4_500_000}
