"""Centre of mass, zero-moment point and their stability margins along a plan.

The ZMP comes from centroidal dynamics on the floor plane z = 0 (Kajita et al.):

    x_zmp = x - z * x'' / (z'' + g) - L'_y / (m (z'' + g))
    y_zmp = y - z * y'' / (z'' + g) + L'_x / (m (z'' + g))

with c = (x, y, z) the whole-body CoM, L the angular momentum about it (``subtree_angmom``
of the world body) and finite-difference time derivatives of a lightly smoothed CoM.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from humotion.sim.derivatives import accelerations, smooth, velocities
from humotion.sim.scene import SimRobot
from humotion.sim.settings import Settings, default_settings
from humotion.sim.support import FootPoints, Support, signed_margin


@dataclass
class Balance:
    """Balance along a plan of T frames.

    Attributes:
        com: (T, 3) centre of mass, metres, world frame.
        zmp: (T, 2) zero-moment point on the floor, metres.
        com_margin: (T,) signed distance of the CoM projection to the support polygon's edge.
        zmp_margin: (T,) signed distance of the ZMP to it (positive inside).
        supports: the T per-frame supports (polygon, feet in contact).
    """

    com: np.ndarray
    zmp: np.ndarray
    com_margin: np.ndarray
    zmp_margin: np.ndarray
    supports: list[Support]


def zmp_from_com(com: np.ndarray, angmom: np.ndarray, mass: float, fps: float,
                 smoothing_s: float = 0.0, gravity: float = 9.81) -> np.ndarray:
    """(T, 2) ZMP from a CoM path ``com`` (T, 3) and angular momentum ``angmom`` (T, 3)."""
    c = smooth(com, fps, smoothing_s)
    L = smooth(angmom, fps, smoothing_s)
    acc = accelerations(np.gradient(c, 1.0 / fps, axis=0), fps) if len(c) > 2 else np.zeros_like(c)
    dL = np.gradient(L, 1.0 / fps, axis=0) if len(L) > 1 else np.zeros_like(L)
    # z'' + g near 0 is free fall, where the ZMP is undefined: keep it finite (far outside).
    denom = np.maximum(acc[:, 2] + gravity, 0.1 * gravity)
    x = c[:, 0] - c[:, 2] * acc[:, 0] / denom - dL[:, 1] / (mass * denom)
    y = c[:, 1] - c[:, 2] * acc[:, 1] / denom + dL[:, 0] / (mass * denom)
    return np.stack([x, y], 1)


def com_and_momentum(sim: SimRobot, qpos: np.ndarray, qvel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(T, 3) whole-body CoM and (T, 3) angular momentum about it, for each frame."""
    m = sim.model
    d = mujoco.MjData(m)
    T = len(qpos)
    com, L = np.zeros((T, 3)), np.zeros((T, 3))
    for t in range(T):
        d.qpos[:] = qpos[t]
        d.qvel[:] = qvel[t]
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_comVel(m, d)
        mujoco.mj_subtreeVel(m, d)
        com[t] = d.subtree_com[0]
        L[t] = d.subtree_angmom[0]
    return com, L


def supports_along(sim: SimRobot, qpos: np.ndarray, contact_height: float) -> list[Support]:
    """The support of every frame of ``qpos`` (T, nq)."""
    m = sim.model
    d = mujoco.MjData(m)
    feet = FootPoints(sim)
    floor_z = float(m.geom_pos[sim.floor_geom, 2])
    out = []
    for q in qpos:
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        out.append(feet.support(d, contact_height, floor_z))
    return out


def analyse_balance(sim: SimRobot, qpos: np.ndarray, fps: float, settings: Settings | None = None,
                    qvel: np.ndarray | None = None) -> Balance:
    """CoM, ZMP, supports and margins of the plan ``qpos`` (T, nq) at ``fps``."""
    settings = settings or default_settings()
    qvel = velocities(sim.model, qpos, fps) if qvel is None else qvel
    com, L = com_and_momentum(sim, qpos, qvel)
    g = float(np.linalg.norm(sim.model.opt.gravity)) or 9.81
    zmp = zmp_from_com(com, L, sim.total_mass, fps, settings.zmp_smoothing_s, g)
    supports = supports_along(sim, qpos, settings.contact_height_m)
    com_margin = np.array([signed_margin(c[:2], s.polygon) for c, s in zip(com, supports)])
    zmp_margin = np.array([signed_margin(z, s.polygon) for z, s in zip(zmp, supports)])
    return Balance(com=com, zmp=zmp, com_margin=com_margin, zmp_margin=zmp_margin, supports=supports)
