"""Holding torque: what a joint that carries no foot needs to hold a still pose, and a mink task
that keeps it under a limit.

A hinge whose moving side touches no floor (spine, neck, arms) holds in a still pose the weight
of everything beyond it, plus its own spring:

    tau_j = -M g . (a x (c - p)) + k (q_j - q_spring)

with M and c the mass and CoM of the subtree beyond the joint, p and a the joint's anchor and
axis, k its stiffness. Unlike a leg joint's, this does not depend on how the feet share the
floor's force, so it is known from the pose alone. The repair uses it to ease a pose that a
joint's motor cannot hold (a bow too deep for the lower back) with
:class:`HoldingTorqueTask`, instead of letting physics sag and fall.
"""

from __future__ import annotations

import mink
import mujoco
import numpy as np

from humotion.sim.scene import SimRobot


def leg_joints(sim: SimRobot) -> list[int]:
    """Columns of ``sim.joint_names`` whose joint lies on the path from the root to a geom that
    may touch the floor (a foot's, a toe's): what holds the robot up."""
    m = sim.model
    bodies: set[int] = set()
    for g in sim.foot_touch_geoms:
        b = int(m.geom_bodyid[g])
        while b > 0 and b not in bodies:
            bodies.add(b)
            b = int(m.body_parentid[b])
    return [k for k, name in enumerate(sim.joint_names) if int(m.jnt_bodyid[m.joint(name).id]) in bodies]


def held_joints(sim: SimRobot) -> list[int]:
    """Columns of ``sim.joint_names`` of the hinges that touch no floor (:func:`leg_joints`' complement)."""
    legs = set(leg_joints(sim))
    m = sim.model
    return [k for k, name in enumerate(sim.joint_names)
            if k not in legs and int(m.jnt_type[m.joint(name).id]) == int(mujoco.mjtJoint.mjJNT_HINGE)]


class HoldingTorque:
    """Holding torque (N m) of some hinges of ``model`` at a configuration, and its Jacobian.

    Args:
        model: the MjModel.
        joints: (k,) joint ids (hinges whose subtree touches no floor).
    """

    def __init__(self, model: mujoco.MjModel, joints):
        self.model = model
        self.joints = np.asarray(joints, int)
        self.bodies = model.jnt_bodyid[self.joints]
        self.mass = model.body_subtreemass[self.bodies]
        self.stiffness = model.jnt_stiffness[self.joints]
        self.qadr = model.jnt_qposadr[self.joints]
        self.dadr = model.jnt_dofadr[self.joints]
        self.gravity = np.array(model.opt.gravity, float)

    def torque(self, data: mujoco.MjData) -> np.ndarray:
        """(k,) holding torques at ``data`` (kinematics and mj_comPos done)."""
        r = data.subtree_com[self.bodies] - data.xanchor[self.joints]
        gravity = self.mass * np.einsum("kj,j->k", np.cross(data.xaxis[self.joints], r), self.gravity)
        spring = self.stiffness * (data.qpos[self.qadr] - self.model.qpos_spring[self.qadr])
        return -gravity + spring

    def jacobian(self, data: mujoco.MjData) -> np.ndarray:
        """(k, nv) derivative of :meth:`torque` with respect to the configuration (tangent space)."""
        m, g = self.model, self.gravity
        out = np.zeros((len(self.joints), m.nv))
        jc, jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv)), np.zeros((3, m.nv))
        for i, (j, b) in enumerate(zip(self.joints, self.bodies)):
            a, p = data.xaxis[j], data.xanchor[j]
            r = data.subtree_com[b] - p
            mujoco.mj_jacSubtreeCom(m, data, jc, b)
            mujoco.mj_jac(m, data, jp, jr, p, b)
            # The body's later joints turn after this one: they move neither its anchor nor its axis.
            later = slice(self.dadr[i] + 1, m.body_dofadr[b] + m.body_dofnum[b])
            jp[:, later] = 0.0
            jr[:, later] = 0.0
            # d(a x r).g: r moves with the subtree's CoM against the anchor, a turns with the body.
            out[i] = -self.mass[i] * (np.cross(g, a) @ (jc - jp) + np.cross(a, np.cross(r, g)) @ jr)
            out[i, self.dadr[i]] += self.stiffness[i]
        return out


class HoldingTorqueTask(mink.Task):
    """Bring each active joint's holding torque to a target: the error is the difference, in
    units of the joint's limit. :meth:`aim` sets the targets for one frame from the torques the
    pose to ease needs: those torques :func:`soft_clipped` to the limits, so that a motion
    eased frame by frame stays smooth in time. An equality, not a one-sided bound: a bound that
    lets go once met lets the posture task pull the pose straight back, and the solve oscillates.

    Args:
        model: the MjModel; joints: (k,) joint ids; limits: (k,) N m; cost: the task's weight.
    """

    def __init__(self, model: mujoco.MjModel, joints, limits, cost: float):
        self.holding = HoldingTorque(model, joints)
        self.limits = np.asarray(limits, float)
        self.target = np.zeros(len(self.limits))
        self.active = np.zeros(len(self.limits), bool)
        super().__init__(cost=np.full(len(self.limits), float(cost)))

    def aim(self, needed: np.ndarray) -> bool:
        """Targets from the torques ``needed`` (k,) N m by the pose to ease; True when any row
        is active (the pose needs easing)."""
        self.target = soft_clipped(needed, self.limits)
        self.active = np.abs(needed - self.target) > SOFT_TOL * self.limits
        return bool(self.active.any())

    def compute_error(self, configuration: mink.Configuration) -> np.ndarray:
        tau = self.holding.torque(configuration.data)
        return self.active * (tau - self.target) / self.limits

    def compute_jacobian(self, configuration: mink.Configuration) -> np.ndarray:
        return self.holding.jacobian(configuration.data) * (self.active / self.limits)[:, None]


SOFT_WIDTH = 0.1  # of the limit: the knee over which soft_clipped bends from the torque to the limit
SOFT_TOL = 1e-3   # of the limit: a pose eased by less is left as it is


def soft_clipped(tau: np.ndarray, limits: np.ndarray) -> np.ndarray:
    """``tau`` with its magnitude smoothly kept under ``limits`` (same shapes): |tau| well under
    a limit is kept, well over it becomes the limit, with a knee SOFT_WIDTH of the limit wide
    (a smooth minimum, so a torque that crosses the limit in time gives a smooth target)."""
    w = SOFT_WIDTH * limits
    mag = np.abs(tau)
    return np.sign(tau) * (mag - w * np.logaddexp(0.0, (mag - limits) / w))


def holding_torques(sim: SimRobot, qpos: np.ndarray, joints: list[int]) -> np.ndarray:
    """(T, k) holding torques (N m) of the columns ``joints`` of ``sim.joint_names`` over the
    configurations ``qpos`` (T, nq)."""
    m = sim.model
    d = mujoco.MjData(m)
    hold = HoldingTorque(m, [m.joint(sim.joint_names[k]).id for k in joints])
    out = np.zeros((len(qpos), len(joints)))
    for t, q in enumerate(qpos):
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        out[t] = hold.torque(d)
    return out
