"""Feasibility of a plan frame by frame: joint torques, joint speeds, floor penetration and
self-collision.

Torques come from inverse dynamics (:func:`mujoco.mj_inverse`, constraints off) on
finite-difference velocities and accelerations (smoothed over ``torque_smoothing_s``, the
servo's response time). The floating base cannot push itself, so the
six root components are supplied by point forces at the foot points on the floor (the
least-norm forces whose Jacobian transpose balances the root wrench); what remains on each
joint is what its servo must deliver, compared with the actuator's force limit. A joint with
no servo, or a servo without a force limit, is compared with nothing: its ratio is NaN and
:func:`uncompared_joints` says why (never a ratio of 0 that reads as "well within").
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from humotion.sim.derivatives import accelerations, smooth, velocities
from humotion.sim.scene import SimRobot
from humotion.sim.settings import Settings, default_settings
from humotion.sim.support import FootPoints


@dataclass
class Feasibility:
    """Per-frame feasibility of a plan of T frames and J joints.

    Attributes:
        torque: (T, J) N m joint torques needed (inverse dynamics, feet carrying the base).
        torque_ratio: (T, J) |torque| / force limit; NaN on the joints in ``uncompared``.
        speed: (T, J) rad/s joint speeds.
        speed_ratio: (T, J) |speed| / servo speed limit.
        floor_penetration: (T,) deepest penetration of any robot geom into the floor, metres (>= 0).
        self_penetration: (T,) deepest penetration between two robot geoms, metres (>= 0).
        self_pairs: frame -> names of the deepest colliding pair, for frames with one.
        non_foot_floor: (T,) True where a geom other than a foot touches the floor.
        uncompared: joint -> why its torque was compared with nothing (:func:`uncompared_joints`).
    """

    torque: np.ndarray
    torque_ratio: np.ndarray
    speed: np.ndarray
    speed_ratio: np.ndarray
    floor_penetration: np.ndarray
    self_penetration: np.ndarray
    self_pairs: dict[int, tuple[str, str]]
    non_foot_floor: np.ndarray
    uncompared: dict[str, str] = field(default_factory=dict)


def uncompared_joints(sim: SimRobot) -> dict[str, str]:
    """Joints whose torque has no limit to be compared with: joint -> why (from
    :attr:`SimRobot.torque_limits`: no actuator drives it, or its actuator's force is not
    limited)."""
    return {j: lim["source"] or "not compared: no force limit" for j, lim in sim.torque_limits.items()
            if lim["limit_nm"] is None or lim["limit_nm"] <= 0}


def inverse_torques(sim: SimRobot, qpos: np.ndarray, qvel: np.ndarray, qacc: np.ndarray,
                    contact_height: float) -> np.ndarray:
    """(T, J) joint torques for the plan, with the floating base carried by the feet."""
    m = sim.model
    d = mujoco.MjData(m)
    saved = m.opt.disableflags
    m.opt.disableflags = saved | int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    feet = FootPoints(sim)
    floor_z = float(m.geom_pos[sim.floor_geom, 2])
    jac = np.zeros((3, m.nv))
    T, J = len(qpos), len(sim.joint_names)
    out = np.zeros((T, J))
    try:
        for t in range(T):
            d.qpos[:], d.qvel[:], d.qacc[:] = qpos[t], qvel[t], qacc[t]
            mujoco.mj_inverse(m, d)
            tau = d.qfrc_inverse.copy()
            if sim.has_free_joint:
                pts = feet.world(d)
                on = np.flatnonzero(pts[:, 2] - floor_z <= contact_height)
                if len(on) == 0:  # nothing to push on: the base wrench stays unbalanced
                    on = np.array([int(np.argmin(pts[:, 2]))])
                jacs = []
                for p in on:
                    body = int(m.geom_bodyid[feet.geoms[p]])
                    mujoco.mj_jac(m, d, jac, None, pts[p], body)
                    jacs.append(jac.copy())
                Jc = np.concatenate(jacs, 0)  # (3K, nv)
                f, *_ = np.linalg.lstsq(Jc[:, :6].T, tau[:6], rcond=None)
                tau = tau - Jc.T @ f
            out[t] = tau[sim.dof_adr]
    finally:
        m.opt.disableflags = saved
    return out


def collisions(sim: SimRobot, qpos: np.ndarray):
    """Per frame: deepest floor penetration, deepest self-penetration (+ pair), non-foot floor touch."""
    m = sim.model
    d = mujoco.MjData(m)
    feet = sim.foot_touch_geoms
    T = len(qpos)
    floor, selfp, touch, pairs = np.zeros(T), np.zeros(T), np.zeros(T, bool), {}
    for t in range(T):
        d.qpos[:] = qpos[t]
        mujoco.mj_kinematics(m, d)
        mujoco.mj_collision(m, d)
        for c in d.contact[: d.ncon]:
            depth = max(-c.dist, 0.0)
            g1, g2 = int(c.geom1), int(c.geom2)
            if sim.floor_geom in (g1, g2):
                other = g2 if g1 == sim.floor_geom else g1
                floor[t] = max(floor[t], depth)
                if other not in feet:
                    touch[t] = True
            elif depth > selfp[t]:
                selfp[t] = depth
                pairs[t] = (sim.geom_name(g1), sim.geom_name(g2))
    return floor, selfp, pairs, touch


def analyse_feasibility(sim: SimRobot, qpos: np.ndarray, fps: float, settings: Settings | None = None,
                        qvel: np.ndarray | None = None) -> Feasibility:
    """Torques, speeds and collisions of the plan ``qpos`` (T, nq) at ``fps``."""
    settings = settings or default_settings()
    qvel = velocities(sim.model, qpos, fps) if qvel is None else qvel
    # A servo cannot follow a velocity kink between two frames; inverse dynamics sees the plan
    # smoothed over the servo's response time.
    qvel_s = smooth(qvel, fps, settings.torque_smoothing_s)
    qacc = accelerations(qvel_s, fps)
    torque = inverse_torques(sim, qpos, qvel_s, qacc, settings.contact_height_m)
    speed = qvel[:, sim.dof_adr]
    floor, selfp, pairs, touch = collisions(sim, qpos)
    uncompared = uncompared_joints(sim)
    ratio = np.abs(torque) / sim.force_limits
    ratio[:, [sim.joint_names.index(j) for j in uncompared]] = np.nan
    return Feasibility(
        torque=torque, torque_ratio=ratio,
        speed=speed, speed_ratio=np.abs(speed) / sim.velocity_limits,
        floor_penetration=floor, self_penetration=selfp, self_pairs=pairs, non_foot_floor=touch,
        uncompared=uncompared,
    )
