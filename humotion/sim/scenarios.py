"""Constructed plans with a known answer, for tests and benchmarks of the check.

Standing still and slow arm gestures must pass; leading the CoM out of the support polygon,
or lifting a foot while leaning away from the stance foot, must fail. Each returns a
:class:`~humotion.motion.robot_motion.RobotMotion` in the robot's joint order.
"""

from __future__ import annotations

import re

import mujoco
import numpy as np

from humotion.sim.ik import BalanceIK
from humotion.sim.scene import SIDES, SimRobot, build_sim_robot
from humotion.sim.support import FootPoints

_ARM = re.compile(r"sho|shoulder|el$|elbow|_el_", re.IGNORECASE)


def place_on_floor(sim: SimRobot, qpos: np.ndarray, clearance: float = 0.0) -> np.ndarray:
    """(nq,) copy of ``qpos`` with the root shifted up/down so the lowest foot point sits
    ``clearance`` metres above the floor."""
    q = np.array(qpos, float)
    d = mujoco.MjData(sim.model)
    d.qpos[:] = q
    mujoco.mj_kinematics(sim.model, d)
    low = FootPoints(sim).world(d)[:, 2].min() - sim.model.geom_pos[sim.floor_geom, 2]
    q[2] += clearance - low
    return q


def standing_qpos(sim: SimRobot) -> np.ndarray:
    """(nq,) the robot's standing posture (keyframe, else qpos0) with its feet on the floor."""
    q = sim.posture
    q[:2] = 0.0
    return place_on_floor(sim, q)


def _arm_columns(sim: SimRobot) -> list[int]:
    return [int(sim.qpos_adr[i]) for i, n in enumerate(sim.joint_names) if _ARM.search(n)]


def standing(robot, seconds: float = 2.0, fps: float = 30.0):
    """Stand still in the zero posture."""
    sim = build_sim_robot(robot)
    T = int(round(seconds * fps))
    return sim.robot_motion(np.tile(standing_qpos(sim), (T, 1)), fps, meta={"scenario": "standing"})


def gesture(robot, seconds: float = 3.0, fps: float = 30.0, amplitude: float = 0.5, frequency: float = 0.5):
    """Stand and move the arm joints in slow sinusoids (``amplitude`` rad, ``frequency`` Hz),
    eased in and out so the plan starts and ends at rest."""
    sim = build_sim_robot(robot)
    T = int(round(seconds * fps))
    t = np.arange(T) / fps
    ease = np.sin(np.pi * t / max(t[-1], 1e-9)) ** 2
    q = np.tile(standing_qpos(sim), (T, 1))
    for k, col in enumerate(_arm_columns(sim)):
        j = sim.model.jnt_qposadr.tolist().index(col)
        lo, hi = sim.model.jnt_range[j]
        wave = amplitude * ease * np.sin(2 * np.pi * frequency * t + 0.7 * k)
        q[:, col] = np.clip(q[:, col] + wave, lo, hi) if sim.model.jnt_limited[j] else q[:, col] + wave
    return sim.robot_motion(q, fps, meta={"scenario": "gesture"})


def _com_path(sim, ik, q0, seconds, fps, shift, foot_lift=None):
    T = int(round(seconds * fps))
    ramp = np.clip(np.arange(T) / max(0.6 * T, 1), 0, 1)
    ramp = 0.5 - 0.5 * np.cos(np.pi * ramp)
    feet0 = {s: ik.foot_pose(q0, s) for s in SIDES}
    com0 = ik.com(q0)[:2]
    out, q = [], q0.copy()
    for t in range(T):
        feet = dict(feet0)
        if foot_lift is not None:
            side, height = foot_lift
            pose = feet0[side]
            lifted = np.array(pose.translation())
            lifted[2] += height * min(1.0, 3 * ramp[t])
            feet[side] = type(pose).from_rotation_and_translation(pose.rotation(), lifted)
        q = ik.solve(q, q0, com_xy=com0 + ramp[t] * np.asarray(shift), feet=feet)
        out.append(q)
    return np.array(out)


def lean(robot, distance: float = 0.15, direction=(1.0, 0.0), seconds: float = 3.0, fps: float = 30.0):
    """Feet planted, lead the CoM ``distance`` metres along ``direction`` (out of the polygon
    for a large enough distance), then hold."""
    sim = build_sim_robot(robot)
    ik = BalanceIK(sim)
    d = np.asarray(direction, float)
    d = d / np.linalg.norm(d)
    q = _com_path(sim, ik, standing_qpos(sim), seconds, fps, distance * d)
    return sim.robot_motion(q, fps, meta={"scenario": "lean", "distance": distance})


def lift_foot_leaning(robot, side: str = "left", lift: float = 0.04, lean_m: float = 0.05,
                      seconds: float = 3.0, fps: float = 30.0):
    """Lift the ``side`` foot ``lift`` metres while leading the CoM ``lean_m`` metres toward it
    (away from the stance foot): nothing holds the robot up on that side."""
    if side not in SIDES:
        raise ValueError(f"side must be one of {SIDES}")
    sim = build_sim_robot(robot)
    ik = BalanceIK(sim)
    q0 = standing_qpos(sim)
    feet = {s: ik.foot_pose(q0, s).translation() for s in SIDES}
    toward = feet[side][:2] - feet[SIDES[1 - SIDES.index(side)]][:2]
    toward /= np.linalg.norm(toward)
    q = _com_path(sim, ik, q0, seconds, fps, lean_m * toward, foot_lift=(side, lift))
    return sim.robot_motion(q, fps, meta={"scenario": "lift_foot_leaning", "side": side})


def weakened(sim: SimRobot, joints, force: float) -> SimRobot:
    """``sim`` with the servos of ``joints`` limited to ``force`` N m, in physics and in the
    check alike (a robot whose motors cannot do what the plan asks)."""
    import copy
    from dataclasses import replace

    model = copy.deepcopy(sim.model)
    limits = sim.force_limits.copy()
    for j in joints:
        k = sim.joint_names.index(j)
        a = sim.joint_actuator[k]
        model.actuator_forcelimited[a] = 1
        model.actuator_forcerange[a] = [-force, force]
        limits[k] = force
    return replace(sim, model=model, force_limits=limits)
