"""Every exception humotion raises on purpose lives here.

All derive from :class:`HumotionError`, so a caller (and the CLI, which maps them to exit
codes) can catch one type. Input errors carry where the problem is: a file, a line, a field.
"""

from __future__ import annotations


class HumotionError(Exception):
    """Base class of all humotion errors."""


class InputError(HumotionError, ValueError):
    """Bad user input: a malformed file, an unknown joint, a NaN, a value out of range.

    Attributes:
        path: the file the problem is in, if any.
        line: 1-based line number in that file, if known.
        field: the key, joint or column at fault, if known.
    """

    def __init__(self, message: str, *, path=None, line: int | None = None, field: str | None = None):
        self.path = None if path is None else str(path)
        self.line = line
        self.field = field
        self.reason = message
        where = ""
        if self.path is not None:
            where = self.path
            if line is not None:
                where += f":{line}"
            where += ": "
        if field is not None:
            where += f"[{field}] "
        super().__init__(where + message)


class ConfigError(InputError):
    """A YAML configuration (robot config, servo map, training config) failed validation."""


class ModelError(HumotionError):
    """The motion model cannot do what was asked (missing checkpoint, incompatible mask)."""


class RetargetError(HumotionError):
    """Retargeting could not run (e.g. a config names a body the MJCF lacks)."""


class ValidationFailed(HumotionError):
    """A robot motion failed the physics check and could not be repaired."""


class HardwareError(HumotionError):
    """A servo-bus fault: timeout, CRC error, missing servo, hardware error status."""


class RobotConfigMismatch(ConfigError, RetargetError):
    """A robot config names a body, site, geom or joint its MJCF lacks (names the file and field)."""
