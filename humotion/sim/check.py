"""The verdict: is a robot motion safe to play on the robot?

:func:`check` runs the per-frame kinematic and inverse-dynamics checks (balance margins of the
CoM and the ZMP, joint torques and speeds, floor penetration, self-collision) and the dynamic
check (physics playback on the servos), and returns a :class:`Validation` whose ``reasons``
say, with times and joint names, why a motion fails. A figure with nothing to measure (no
joint with a force limit to compare torques with, no physics playback, a single frame) is None
(``null`` in JSON), never 0 or "did not fall", and ``not_measured`` says why: ``{figure: reason}``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from humotion.fileio import write_json
from humotion.sim.balance import Balance, analyse_balance
from humotion.sim.derivatives import velocities
from humotion.sim.dynamics import Feasibility, analyse_feasibility
from humotion.sim.playback import Playback, simulate
from humotion.sim.scene import SimRobot, build_sim_robot
from humotion.sim.settings import Settings, default_settings


@dataclass
class Validation:
    """Outcome of :func:`check` on a plan of T frames.

    Attributes:
        passed: True only when every check passed (balance, feasibility, no fall in physics).
        reasons: why not, one line each (empty when passed).
        min_margin_m: smallest signed CoM margin to the support polygon over the plan, metres.
        min_zmp_margin_m: smallest signed ZMP margin, metres.
        max_torque_ratio: largest |inverse-dynamics torque| / force limit over the joints that
            have one, and frames; None when no joint has one.
        max_speed_ratio: largest |joint speed| / speed limit (None for a single frame).
        fell_at_s: time the robot fell in physics, or None (did not fall, or not simulated:
            see ``not_measured``).
        first_failure_s: earliest time any check failed, or None.
        tracking: physics-vs-plan error: per-joint RMS/max (rad), per-body RMS/max (m).
        margins: per-frame "com_m" and "zmp_m" margins (T,), and "times_s".
        torque_ratio_per_joint: joint -> largest torque ratio (None: compared with nothing).
        details: other figures (penetrations, real-time factor, fps, duration).
        torque_limit_per_joint: joint -> the force limit (N m) its torque was compared with, or None.
        not_measured: figure -> why it is None (``torque_ratio_per_joint.JOINT`` for a joint).
        balance, feasibility, playback: the full per-frame results (not written to JSON).
    """

    passed: bool
    reasons: list[str]
    min_margin_m: float
    min_zmp_margin_m: float
    max_torque_ratio: float
    max_speed_ratio: float
    fell_at_s: float | None
    first_failure_s: float | None
    tracking: dict
    margins: dict
    torque_ratio_per_joint: dict
    details: dict
    balance: Balance = field(repr=False, default=None)
    feasibility: Feasibility = field(repr=False, default=None)
    playback: Playback | None = field(repr=False, default=None)
    torque_limit_per_joint: dict = field(default_factory=dict)
    not_measured: dict = field(default_factory=dict)

    @property
    def dynamic_passed(self) -> bool:
        """True when the robot did not fall in physics."""
        return self.fell_at_s is None and self.playback is not None

    def to_dict(self) -> dict:
        keys = ("passed", "reasons", "min_margin_m", "min_zmp_margin_m", "max_torque_ratio",
                "max_speed_ratio", "fell_at_s", "first_failure_s", "tracking", "margins",
                "torque_ratio_per_joint", "torque_limit_per_joint", "details", "not_measured")
        return {k: _finite(getattr(self, k)) for k in keys}

    def save(self, path) -> Path:
        """Write the verdict as JSON (atomically)."""
        return write_json(path, self.to_dict())


def _finite(x):
    """JSON-safe copy: -inf margins (nothing under the feet) become None."""
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite(v) for v in x]
    if isinstance(x, (float, np.floating)):
        return float(x) if np.isfinite(x) else None
    if isinstance(x, np.ndarray):
        return _finite(x.tolist())
    return x


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """[start, stop) index ranges where ``mask`` is True."""
    m = np.concatenate([[False], np.asarray(mask, bool), [False]])
    edges = np.flatnonzero(m[1:] != m[:-1])
    return list(zip(edges[::2], edges[1::2]))


def judge(sim: SimRobot, fps: float, balance: Balance, feas: Feasibility, playback: Playback | None,
          settings: Settings) -> tuple[list[str], float | None]:
    """Reasons the plan fails, and the earliest failure time."""
    reasons, times = [], []
    t_of = lambda i: float(i) / fps  # noqa: E731
    no_support = np.array([len(s.polygon) == 0 for s in balance.supports])
    if no_support.any():
        i = int(np.argmax(no_support))
        reasons.append(f"no foot on the floor from t={t_of(i):.2f}s ({int(no_support.sum())} frames)")
        times.append(t_of(i))
    bad = (balance.com_margin < settings.com_margin_m) & ~no_support
    if bad.any():
        i = int(np.argmin(np.where(no_support, np.inf, balance.com_margin)))
        first = int(np.argmax(bad))
        reasons.append(f"CoM outside the support polygon from t={t_of(first):.2f}s, "
                       f"by up to {-balance.com_margin[i]:.3f} m at t={t_of(i):.2f}s")
        times.append(t_of(first))
    runs = [(a, b) for a, b in _runs((balance.zmp_margin < settings.zmp_margin_m) & ~no_support)
            if (b - a) / fps > settings.zmp_outside_max_s]
    if runs:
        a, b = max(runs, key=lambda r: r[1] - r[0])
        reasons.append(f"ZMP outside the support polygon for {(b - a) / fps:.2f}s from t={t_of(a):.2f}s "
                       f"(by up to {-balance.zmp_margin[a:b].min():.3f} m)")
        times.append(t_of(runs[0][0]))
    for what, ratio, value, unit, limit in (
        ("torque", feas.torque_ratio, feas.torque, "N m", settings.torque_ratio_max),
        ("speed", feas.speed_ratio, feas.speed, "rad/s", settings.speed_ratio_max),
    ):
        over = ratio > limit * (1.0 + 1e-3)  # NaN (compared with nothing) is never over
        if over.any():
            t, j = np.unravel_index(int(np.nanargmax(ratio)), ratio.shape)
            reasons.append(f"{sim.joint_names[j]} {what} {abs(value[t, j]):.2f} {unit} is "
                           f"{ratio[t, j]:.2f}x its limit at t={t_of(t):.2f}s "
                           f"({int(over.any(axis=1).sum())} frames over)")
            times.append(t_of(int(np.argmax(over.any(axis=1)))))
    over = feas.floor_penetration > settings.floor_penetration_m
    if over.any():
        i = int(np.argmax(feas.floor_penetration))
        reasons.append(f"floor penetration {feas.floor_penetration[i]:.3f} m at t={t_of(i):.2f}s")
        times.append(t_of(int(np.argmax(over))))
    over = feas.self_penetration > settings.self_penetration_m
    if over.any():
        i = int(np.argmax(feas.self_penetration))
        a, b = feas.self_pairs.get(i, ("?", "?"))
        reasons.append(f"self-collision {a} / {b} ({feas.self_penetration[i]:.3f} m deep) at t={t_of(i):.2f}s")
        times.append(t_of(int(np.argmax(over))))
    if feas.non_foot_floor.any():
        i = int(np.argmax(feas.non_foot_floor))
        reasons.append(f"the plan puts a non-foot body on the floor at t={t_of(i):.2f}s")
        times.append(t_of(i))
    if playback is not None and playback.fell_at_s is not None:
        reasons.append(f"fell in physics at t={playback.fell_at_s:.2f}s: {playback.fall_reason}")
        times.append(playback.fell_at_s)
    return reasons, (min(times) if times else None)


def _tracking(sim: SimRobot, pb: Playback | None) -> dict:
    if pb is None or len(pb.times) == 0:
        return {}
    bodies = [sim.body_name(b) for b in range(1, sim.model.nbody)]
    jr, kr = pb.joint_rms(), pb.keypoint_rms()
    return {
        "joint_rms_rad": dict(zip(sim.joint_names, jr.tolist())),
        "joint_max_rad": dict(zip(sim.joint_names, np.abs(pb.joint_error).max(0).tolist())),
        "keypoint_rms_m": dict(zip(bodies, kr.tolist())),
        "keypoint_max_m": dict(zip(bodies, pb.keypoint_error.max(0).tolist())),
        "mean_joint_rms_rad": float(jr.mean()),
        "mean_keypoint_rms_m": float(kr.mean()),
    }


RANGE_TOLERANCE_RAD = 1e-3  # under one servo tick (2 pi / 4096 = 1.5 mrad)


def range_violations(sim: SimRobot, qpos: np.ndarray):
    """(frame, joint, value, lower, upper, frames outside) of the worst joint-range violation by
    more than RANGE_TOLERANCE_RAD in ``qpos`` (T, nq), or None: what the servos would clamp."""
    m = sim.model
    joints = [m.joint(n).id for n in sim.joint_names]
    limited = np.array([bool(m.jnt_limited[j]) for j in joints])
    if not limited.any():
        return None
    lo, hi = m.jnt_range[joints, 0], m.jnt_range[joints, 1]
    q = qpos[:, sim.qpos_adr]
    excess = np.where(limited, np.maximum(lo - q, q - hi), -np.inf)
    bad = excess > RANGE_TOLERANCE_RAD
    if not bad.any():
        return None
    t, j = np.unravel_index(int(np.argmax(excess)), excess.shape)
    return int(t), sim.joint_names[j], float(q[t, j]), float(lo[j]), float(hi[j]), int(bad.any(axis=1).sum())


def check_qpos(sim: SimRobot, qpos: np.ndarray, fps: float, settings: Settings | None = None,
               dynamic: bool = True) -> Validation:
    """:func:`check` on model qpos (T, nq) at ``fps``."""
    settings = settings or default_settings()
    qvel = velocities(sim.model, qpos, fps)
    balance = analyse_balance(sim, qpos, fps, settings, qvel=qvel)
    feas = analyse_feasibility(sim, qpos, fps, settings, qvel=qvel)
    pb = simulate(sim, qpos, fps, settings) if dynamic else None
    reasons, first = judge(sim, fps, balance, feas, pb, settings)
    outside = range_violations(sim, qpos)
    if outside:
        t, name, value, lo, hi, frames = outside
        reasons.append(f"{name} {value:.4f} rad is outside its range [{lo:.3f}, {hi:.3f}] at t={t / fps:.2f}s "
                       f"({frames} frames; a servo would clamp it)")
        first = t / fps if first is None else min(first, t / fps)
    T = len(qpos)
    details = {
        "robot": sim.name, "frames": T, "fps": fps, "duration_s": T / fps,
        "max_floor_penetration_m": float(feas.floor_penetration.max(initial=0.0)),
        "max_self_penetration_m": float(feas.self_penetration.max(initial=0.0)),
        "dynamic_checked": dynamic,
        # the tolerances the balance verdict used, so a reader can tell a -8 mm ZMP margin that passes
        "com_margin_required_m": settings.com_margin_m,
        "zmp_margin_allowed_m": settings.zmp_margin_m,
        "zmp_outside_max_s": settings.zmp_outside_max_s,
    }
    if pb is not None:
        details.update(realtime_factor=pb.realtime_factor, simulated_s=pb.sim_s,
                       start_offset_m=pb.start_offset_m, fall_reason=pb.fall_reason)
    figures, not_measured = _figures(sim, balance, feas, pb, T)
    return Validation(
        passed=not reasons,
        reasons=reasons,
        fell_at_s=None if pb is None else pb.fell_at_s,
        first_failure_s=first,
        tracking=_tracking(sim, pb),
        margins={"times_s": np.arange(T) / fps, "com_m": balance.com_margin, "zmp_m": balance.zmp_margin},
        details=details,
        balance=balance, feasibility=feas, playback=pb,
        not_measured=not_measured,
        **figures,
    )


def _figures(sim: SimRobot, balance: Balance, feas: Feasibility, pb: Playback | None, T: int) -> tuple[dict, dict]:
    """The verdict's summary figures (margins, torque and speed ratios, per-joint torque use and
    limits) and, for each one without a value, why: ({field: value}, {figure: reason})."""
    why = {}
    no_support = int((~np.isfinite(balance.com_margin)).sum())
    if no_support:
        why["min_margin_m"] = why["min_zmp_margin_m"] = f"no foot on the floor in {no_support} frames: no support polygon"
    uncompared = feas.uncompared
    for joint, reason in uncompared.items():
        why[f"torque_ratio_per_joint.{joint}"] = reason
    compared = np.array([j not in uncompared for j in sim.joint_names], bool)
    if not compared.any():
        why["max_torque_ratio"] = "no joint's torque compared: " + "; ".join(
            sorted({r.removeprefix("not compared: ") for r in uncompared.values()}))
    if T < 2:
        why["max_speed_ratio"] = "one frame: no joint speed"
    if pb is None:
        why["fell_at_s"] = why["tracking"] = "physics playback not run (dynamic=False)"
    per_joint = feas.torque_ratio.max(0)  # NaN on the uncompared joints
    figures = {
        "min_margin_m": float(balance.com_margin.min()) if not no_support else -np.inf,
        "min_zmp_margin_m": float(balance.zmp_margin.min()) if not no_support else -np.inf,
        "max_torque_ratio": float(feas.torque_ratio[:, compared].max(initial=0.0)) if compared.any() else None,
        "max_speed_ratio": float(feas.speed_ratio.max(initial=0.0)) if T >= 2 else None,
        "torque_ratio_per_joint": {j: (None if j in uncompared else float(r)) for j, r in zip(sim.joint_names, per_joint)},
        "torque_limit_per_joint": {j: (None if j in uncompared else float(f))
                                   for j, f in zip(sim.joint_names, sim.force_limits)},
    }
    return figures, why


def check(robot_motion, robot, settings: Settings | None = None, dynamic: bool = True) -> Validation:
    """Validate ``robot_motion`` (a RobotMotion) on ``robot`` (Robot, name, MJCF path, MjModel
    or SimRobot): balance, torques, speeds, collisions, and a fall test in physics."""
    sim = build_sim_robot(robot, settings)
    return check_qpos(sim, sim.model_qpos(robot_motion), robot_motion.fps, settings, dynamic)
