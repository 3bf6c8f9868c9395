"""One emulated Dynamixel servo: an XM430-W350 control table in memory and a motor model.

The motor follows its Goal Position with a first-order response (time constant
``model.time_constant_s``), at most at its Profile Velocity (or Velocity Limit when that is
0), and only while torque is on; it is integrated lazily, up to "now", whenever the table is
read or written. Writes are checked as the real servo checks them: read-only and unknown
addresses and EEPROM with torque on give an access error, a goal outside Min/Max Position
Limit (or +-256 turns in extended position mode) a data limit error. A hardware error turns
torque off and keeps it off until a reboot. :class:`~humotion.hardware.virtual_bus.
VirtualServoBus` puts a chain of these behind a pty.
"""

from __future__ import annotations

import math
import time

from humotion.hardware import protocol as P
from humotion.hardware.control_table import XM430_W350, ServoModel


class VirtualServo:
    """One emulated servo: a control table in memory and a first-order, speed-limited motor.

    Positions are ticks. ``clock`` is ``time.monotonic`` unless given.
    """

    def __init__(self, servo_id: int, model: ServoModel = XM430_W350, *, position: int = 2048, clock=time.monotonic):
        self.model = model
        self.clock = clock
        self.memory = bytearray(model.memory_size)
        self._owner = [None] * model.memory_size
        for reg in model.registers:
            self._put(reg.name, reg.default)
            for a in range(reg.address, reg.address + reg.size):
                self._owner[a] = reg
        self._put("id", servo_id)
        self._pos = float(position)
        self._vel = 0.0  # ticks/s
        self._t = clock()
        self._sync_present()
        self._put("goal_position", position)
        self.rejected_goals = 0  # goals outside Min/Max Position Limit (Data Limit Error)

    # -- registers ---------------------------------------------------------------------
    @property
    def id(self) -> int:
        return self.get("id")

    def get(self, name: str) -> int:
        reg = self.model[name]
        return P.from_le(self.memory[reg.address: reg.address + reg.size], signed=reg.signed)

    def _put(self, name: str, value: int) -> None:
        reg = self.model[name]
        self.memory[reg.address: reg.address + reg.size] = P.le(int(value), reg.size)

    @property
    def torque_on(self) -> bool:
        return self.get("torque_enable") == 1

    @property
    def hardware_error(self) -> int:
        return self.get("hardware_error_status")

    def status_error(self, error: int = 0) -> int:
        """Status-packet error byte: ``error`` plus the alert bit while a hardware error is set."""
        return error | (P.ERR_ALERT if self.hardware_error else 0)

    def read(self, address: int, length: int) -> tuple[bytes, int]:
        """(data, error) for a READ; data is zero-padded where the table has nothing."""
        self.advance()
        if address < 0 or length < 0 or address + length > len(self.memory):
            return bytes(length), P.ERR_ACCESS
        return bytes(self.memory[address: address + length]), 0

    def write(self, address: int, data: bytes) -> int:
        """Apply a WRITE; returns the Protocol 2.0 error number (0 = done)."""
        self.advance()
        end = address + len(data)
        if address < 0 or end > len(self.memory) or not data:
            return P.ERR_ACCESS
        regs = []
        for a in range(address, end):
            reg = self._owner[a]
            if reg is None or not reg.writable:
                return P.ERR_ACCESS
            if reg.eeprom and self.torque_on:
                return P.ERR_ACCESS
            if not regs or regs[-1] is not reg:
                regs.append(reg)
        new = bytearray(self.memory)
        new[address:end] = data
        for reg in regs:
            value = P.from_le(new[reg.address: reg.address + reg.size], signed=reg.signed)
            if reg.name == "goal_position":
                if self.get("operating_mode") == 4:  # extended position: +-256 turns
                    lo, hi = -1_048_575, 1_048_575
                else:
                    lo, hi = self.get("min_position_limit"), self.get("max_position_limit")
                if not lo <= value <= hi:
                    self.rejected_goals += 1
                    return P.ERR_DATA_LIMIT
            elif reg.name == "torque_enable":
                if value not in (0, 1):
                    return P.ERR_DATA_RANGE
                if value == 1 and self.hardware_error:
                    return P.ERR_RESULT_FAIL
                if value == 1 and not self.torque_on:
                    # The goal starts where the horn is, so enabling torque never jumps.
                    goal = self.model["goal_position"]
                    new[goal.address: goal.address + 4] = P.le(round(self._pos), 4)
            elif reg.name == "operating_mode" and value not in (0, 1, 3, 4, 16):
                return P.ERR_DATA_RANGE
        self.memory[:] = new
        return 0

    # -- motion ------------------------------------------------------------------------
    def speed_limit_ticks(self) -> float:
        """Ticks/s: Profile Velocity if set, else Velocity Limit (0.229 rpm units)."""
        units = self.get("profile_velocity") or self.get("velocity_limit")
        return units * self.model.velocity_unit_rad_s / self.model.rad_per_tick

    def advance(self, now: float | None = None) -> None:
        """Integrate the motor up to ``now``: speed-limited first-order tracking of the goal."""
        now = self.clock() if now is None else now
        dt = now - self._t
        self._t = now
        if dt <= 0:
            return
        elapsed, start = dt, self._pos
        if self.torque_on:
            goal = float(self.get("goal_position"))
            tau = self.model.time_constant_s
            v = max(self.speed_limit_ticks(), 1e-9)
            err = goal - self._pos
            if abs(err) > v * tau:  # saturated: constant speed until the linear zone
                t_sat = (abs(err) - v * tau) / v
                step = min(dt, t_sat)
                self._pos += math.copysign(v * step, err)
                dt -= step
                err = goal - self._pos
            if dt > 0:
                self._pos = goal - err * math.exp(-dt / tau)
        self._vel = (self._pos - start) / elapsed
        self._sync_present()

    def _sync_present(self) -> None:
        self._put("present_position", round(self._pos))
        self._put("present_velocity", round(self._vel * self.model.rad_per_tick / self.model.velocity_unit_rad_s))
        self._put("moving", int(self.torque_on and abs(self.get("goal_position") - self._pos) > self.get("moving_threshold")))

    def set_present_position(self, ticks: int) -> None:
        """Move the horn to ``ticks`` as a hand would (with torque off it stays there)."""
        self.advance()
        self._pos = float(ticks)
        self._sync_present()

    def set_hardware_error(self, bits: int) -> None:
        """Set Hardware Error Status ``bits``; like the real servo, torque goes off."""
        self.advance()
        self._put("hardware_error_status", bits)
        if bits:
            self._put("torque_enable", 0)

    def reboot(self) -> None:
        self.advance()
        self._put("hardware_error_status", 0)
        self._put("torque_enable", 0)
