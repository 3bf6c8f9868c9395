"""Dynamic check: play a plan in MuJoCo physics on the robot's position servos.

The simulation starts from the plan's first frame (root lowered or raised so the lowest foot
point touches the floor, velocities from finite differences), runs at the model's timestep,
and each step sets every servo's target to the plan's joint angle, linearly interpolated
between frames. At every frame time it records the state and looks for a fall:

- the root body (torso or pelvis) tilts more than ``fall_tilt_rad`` away from the plan's tilt,
- the root drops below ``fall_height_fraction`` of its planned height,
- a geom other than a foot touches the floor.

With ``progress``, a bar on stderr counts the plan frames played (:mod:`humotion.progress`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import mujoco
import numpy as np

from humotion.progress import bar
from humotion.sim.derivatives import velocities
from humotion.sim.scene import SimRobot
from humotion.sim.settings import Settings, default_settings
from humotion.sim.support import FootPoints


@dataclass
class PlanFrames:
    """Forward kinematics of the plan: (T, nbody, 3) body positions, (T, 3) root z axis."""

    body_pos: np.ndarray
    root_up: np.ndarray


def plan_frames(sim: SimRobot, qpos: np.ndarray) -> PlanFrames:
    m, d = sim.model, mujoco.MjData(sim.model)
    pos, up = np.zeros((len(qpos), m.nbody, 3)), np.zeros((len(qpos), 3))
    for t, q in enumerate(qpos):
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        pos[t] = d.xpos
        up[t] = d.xmat[sim.root_body].reshape(3, 3)[:, 2]
    return PlanFrames(pos, up)


@dataclass
class Playback:
    """What happened when the plan ran in physics (F recorded frames, F <= T).

    Attributes:
        times: (F,) seconds of each recorded frame (plan frame times).
        qpos: (F, nq) simulated configuration at those times.
        fell_at_s: time of the first fall, or None.
        fall_reason: why it counts as a fall (None when it did not fall).
        joint_error: (F, J) simulated minus planned joint angle, radians.
        keypoint_error: (F, nbody-1) distance of each body to its planned position, metres.
        actuator_force: (F, J) servo torque applied, N m (0 for joints without a servo).
        start_offset_m: how far the root was moved up at the start to put the feet on the floor.
        wall_s: seconds the simulation took; sim_s: simulated seconds.
    """

    times: np.ndarray
    qpos: np.ndarray
    fell_at_s: float | None
    fall_reason: str | None
    joint_error: np.ndarray
    keypoint_error: np.ndarray
    actuator_force: np.ndarray
    start_offset_m: float
    wall_s: float
    sim_s: float

    @property
    def realtime_factor(self) -> float:
        return self.sim_s / self.wall_s if self.wall_s > 0 else float("inf")

    def joint_rms(self) -> np.ndarray:
        """(J,) RMS tracking error of each joint, radians."""
        return np.sqrt(np.mean(self.joint_error ** 2, axis=0)) if len(self.joint_error) else np.zeros(self.joint_error.shape[1])

    def keypoint_rms(self) -> np.ndarray:
        """(nbody-1,) RMS position error of each body, metres."""
        return np.sqrt(np.mean(self.keypoint_error ** 2, axis=0)) if len(self.keypoint_error) else np.zeros(self.keypoint_error.shape[1])


def _fall(sim: SimRobot, d: mujoco.MjData, plan: PlanFrames, k: int, root_h: float, t: float,
          settings: Settings, feet: set[int]) -> str | None:
    up = d.xmat[sim.root_body].reshape(3, 3)[:, 2]
    tilt = float(np.arccos(np.clip(up @ plan.root_up[k], -1.0, 1.0)))
    if tilt > settings.fall_tilt_rad:
        return f"{sim.body_name(sim.root_body)} tilted {np.degrees(tilt):.0f} deg off the plan"
    h = float(d.xpos[sim.root_body, 2])
    if h < settings.fall_height_fraction * root_h:
        return f"{sim.body_name(sim.root_body)} dropped to {h:.3f} m (planned {root_h:.3f} m)"
    if t >= settings.floor_touch_settle_s:
        for c in d.contact[: d.ncon]:
            g1, g2 = int(c.geom1), int(c.geom2)
            if sim.floor_geom in (g1, g2):
                other = g2 if g1 == sim.floor_geom else g1
                if other not in feet and c.dist < 0:
                    return f"{sim.geom_name(other)} touched the floor"
    return None


def simulate(sim: SimRobot, qpos: np.ndarray, fps: float, settings: Settings | None = None,
             stop_on_fall: bool = True, progress: bool = False) -> Playback:
    """Play the plan ``qpos`` (T, nq) at ``fps`` on the servos of ``sim``; see the module doc.
    ``progress``: show a bar of the frames played on stderr."""
    settings = settings or default_settings()
    m = sim.model
    d = mujoco.MjData(m)
    qpos = np.asarray(qpos, float)
    T = len(qpos)
    plan = plan_frames(sim, qpos)
    qvel = velocities(m, qpos, fps)
    d.qpos[:] = qpos[0]
    offset = 0.0
    if sim.has_free_joint:
        mujoco.mj_kinematics(m, d)
        offset = float(m.geom_pos[sim.floor_geom, 2] - FootPoints(sim).world(d)[:, 2].min())
        d.qpos[2] += offset
    d.qvel[:] = qvel[0]
    driven = np.flatnonzero(sim.joint_actuator >= 0)
    acts = sim.joint_actuator[driven]
    targets = qpos[:, sim.qpos_adr[driven]]
    if len(acts):
        lo, hi = m.actuator_ctrlrange[acts, 0], m.actuator_ctrlrange[acts, 1]
        limited = m.actuator_ctrllimited[acts].astype(bool)
        lo, hi = np.where(limited, lo, -np.inf), np.where(limited, hi, np.inf)
        targets = np.clip(targets, lo, hi)
    d.ctrl[acts] = targets[0]
    mujoco.mj_forward(m, d)
    dt = m.opt.timestep
    substeps = max(1, int(round(1.0 / (settings.servo_rate_hz * dt))))
    feet = sim.foot_touch_geoms
    root_h = plan.body_pos[:, sim.root_body, 2] + offset
    rec_q, rec_force, fell_at, reason = [], [], None, None
    force_cols = np.zeros(len(sim.joint_names))
    step = 0
    t0 = time.perf_counter()
    with bar(T, "physics playback", enabled=progress) as played:
        for k in range(T):
            t_k = k / fps
            rec_q.append(d.qpos.copy())
            force_cols[:] = 0.0
            force_cols[driven] = d.actuator_force[acts]
            rec_force.append(force_cols.copy())
            played.update(1)
            if fell_at is None:
                why = _fall(sim, d, plan, k, root_h[k], t_k, settings, feet)
                if why is not None:
                    fell_at, reason = t_k, why
                    if stop_on_fall:
                        break
            if k == T - 1:
                break
            n_end = int(round((k + 1) / fps / dt))
            nxt = targets[k + 1]
            cur = targets[k]
            while step < n_end:
                n = min(substeps, n_end - step)
                u = (step * dt - t_k) * fps
                d.ctrl[acts] = cur + min(max(u, 0.0), 1.0) * (nxt - cur)
                mujoco.mj_step(m, d, nstep=n)
                step += n
    wall = time.perf_counter() - t0
    F = len(rec_q)
    sim_q = np.array(rec_q)
    joint_err = sim_q[:, sim.qpos_adr] - qpos[:F, sim.qpos_adr]
    # Body positions in physics, for per-keypoint tracking error.
    pos = np.zeros((F, m.nbody, 3))
    dk = mujoco.MjData(m)
    for i, q in enumerate(sim_q):
        dk.qpos[:] = q
        dk.qpos[2] -= offset if sim.has_free_joint else 0.0
        mujoco.mj_kinematics(m, dk)
        pos[i] = dk.xpos
    kp_err = np.linalg.norm(pos[:, 1:] - plan.body_pos[:F, 1:], axis=-1)
    return Playback(
        times=np.arange(F) / fps, qpos=sim_q, fell_at_s=fell_at, fall_reason=reason,
        joint_error=joint_err, keypoint_error=kp_err, actuator_force=np.array(rec_force),
        start_offset_m=offset, wall_s=wall, sim_s=step * dt,
    )
