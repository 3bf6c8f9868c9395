"""Thresholds of the physics check, read from ``defaults.yaml`` beside this module.

Every key is validated on load: an unknown key, a missing key or a value of the wrong type
raises :class:`~humotion.errors.ConfigError` naming the file and the field.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace
from pathlib import Path


from humotion.errors import ConfigError
from humotion.yamlfile import load_yaml

DEFAULTS_PATH = Path(__file__).with_name("defaults.yaml")


@dataclass(frozen=True)
class RepairSettings:
    """How :mod:`humotion.sim.repair` re-solves a plan (see defaults.yaml for meanings)."""

    support_shrink_m: float
    ik_iterations: int
    ik_dt: float
    com_cost: float
    foot_cost: float
    posture_cost: float
    max_rounds: int
    stretch_factor: float
    max_stretch: float
    stretch_pad_s: float
    hold_fraction: float
    hold_cost: float


@dataclass(frozen=True)
class FidelitySettings:
    """When a plan does what its keys ask (:mod:`humotion.sim.fidelity`; see defaults.yaml)."""

    limb_direction_deg: float
    hand_error_m: float
    final_joint_rad: float
    max_stretch: float
    tracking_direction_deg_mean: float
    reachable_error_m: float
    reachable_direction_deg: float
    reachable_max_error_m: float
    reachable_max_direction_deg: float


@dataclass(frozen=True)
class Settings:
    """Thresholds of the check (metres, radians, seconds; see defaults.yaml)."""

    contact_height_m: float
    com_margin_m: float
    zmp_margin_m: float
    zmp_outside_max_s: float
    zmp_smoothing_s: float
    torque_ratio_max: float
    torque_smoothing_s: float
    speed_ratio_max: float
    default_velocity_limit: float
    floor_penetration_m: float
    self_penetration_m: float
    servo_rate_hz: float
    fall_tilt_rad: float
    fall_height_fraction: float
    floor_touch_settle_s: float
    kp_per_kg: float
    force_per_kg: float
    kv_ratio: float
    armature: float
    repair: RepairSettings = field(repr=False)
    fidelity: FidelitySettings = field(repr=False)

    def with_(self, **changes) -> "Settings":
        """A copy with some fields replaced."""
        return replace(self, **changes)


def _parse(cls, raw, path, prefix=""):
    if not isinstance(raw, dict):
        raise ConfigError("expected a mapping", path=path, field=prefix.rstrip(".") or None)
    known = {f.name: f for f in fields(cls)}
    for key in raw:
        if key not in known:
            raise ConfigError(f"unknown key; known: {', '.join(known)}", path=path, field=prefix + str(key))
    values = {}
    for name, f in known.items():
        if name not in raw:
            raise ConfigError("missing key", path=path, field=prefix + name)
        value = raw[name]
        if f.type in _SECTIONS:
            values[name] = _parse(_SECTIONS[f.type], value, path, prefix + name + ".")
            continue
        want = int if f.type == "int" else float
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"expected a number, got {value!r}", path=path, field=prefix + name)
        if want is int and int(value) != value:
            raise ConfigError(f"expected an integer, got {value!r}", path=path, field=prefix + name)
        values[name] = want(value)
    return cls(**values)


_SECTIONS = {"RepairSettings": RepairSettings, "FidelitySettings": FidelitySettings}


def load_settings(path=None) -> Settings:
    """Read and validate a settings YAML (the bundled defaults when ``path`` is None)."""
    path = Path(path) if path is not None else DEFAULTS_PATH
    raw = load_yaml(path)
    settings = _parse(Settings, raw, path)
    if not 0 < settings.fall_height_fraction < 1:
        raise ConfigError("must be between 0 and 1", path=path, field="fall_height_fraction")
    if not 0 < settings.repair.hold_fraction <= 1:
        raise ConfigError("must be in (0, 1]", path=path, field="repair.hold_fraction")
    if settings.repair.stretch_factor <= 1:
        raise ConfigError("must be above 1", path=path, field="repair.stretch_factor")
    return settings


_DEFAULT: Settings | None = None


def default_settings() -> Settings:
    """The bundled defaults, read once."""
    global _DEFAULT
    if _DEFAULT is None:
        _DEFAULT = load_settings()
    return _DEFAULT
