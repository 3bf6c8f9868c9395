"""Video of a robot motion: headless MP4 through :class:`mujoco.Renderer` (EGL), or the
interactive MuJoCo viewer where a display exists.

Panels sit side by side in each video frame (e.g. the plan and the physics playback); the
human skeleton (a :class:`~humotion.motion.motion.Motion`, canonical skeleton) can be drawn
beside the robot or overlaid on it, scaled to the robot's height, as extra capsule geoms added
to the scene. The MP4 has one video frame per motion frame at the motion's fps.
"""

from __future__ import annotations

import os

if not os.environ.get("DISPLAY"):
    os.environ.setdefault("MUJOCO_GL", "egl")  # must precede the first `import mujoco`

import time
from pathlib import Path

import mujoco
import numpy as np

from humotion.errors import InputError
from humotion.sim.scene import SimRobot, build_sim_robot

SKELETON_RGBA = np.array([0.95, 0.35, 0.2, 1.0], np.float32)
TITLES_RGBA = {"plan": (0.2, 0.5, 0.9), "physics": (0.9, 0.5, 0.1)}


def _ensure_headless_gl() -> None:
    """Use EGL when there is no display, even if mujoco was imported before MUJOCO_GL was set."""
    if os.environ.get("DISPLAY"):
        return
    from mujoco.rendering.classic import gl_context

    current = getattr(gl_context, "GLContext", None)
    if current is None or "egl" not in getattr(current, "__module__", ""):
        try:
            from mujoco.egl import GLContext
        except Exception as e:  # no EGL driver
            raise InputError(f"no display and no EGL for headless rendering ({e})", field="MUJOCO_GL") from None
        gl_context.GLContext = GLContext


def human_overlay(human, sim: SimRobot, robot_qpos0: np.ndarray, mode: str = "beside") -> np.ndarray:
    """(T, J, 3) human joint positions scaled to the robot's height and placed beside
    (``mode="beside"``: shifted to the robot's right) or on (``"overlay"``) the robot."""
    from humotion.motion.canonical import to_canonical

    canon = to_canonical(human)
    pos = canon.positions.astype(float).copy()
    known = canon.mask
    d = mujoco.MjData(sim.model)
    d.qpos[:] = robot_qpos0
    mujoco.mj_kinematics(sim.model, d)
    robot_h = float(d.xpos[1:, 2].max() - sim.model.geom_pos[sim.floor_geom, 2]) or 1.0
    zs = pos[0][known[0], 2]
    human_h = float(zs.max() - min(zs.min(), 0.0)) if len(zs) else 1.7
    scale = robot_h / max(human_h, 1e-6)
    pelvis0 = pos[0, 0].copy()
    pos[..., :2] -= pelvis0[:2]
    pos *= scale
    pos[..., :2] += robot_qpos0[:2]
    if mode == "beside":
        pos[..., 1] -= 1.2 * robot_h * 0.6
    pos[~known] = np.nan
    return pos


def _add_skeleton(scene: mujoco.MjvScene, joints: np.ndarray, parents, radius: float) -> None:
    for j, p in enumerate(parents):
        if p < 0 or scene.ngeom >= scene.maxgeom:
            continue
        a, b = joints[p], joints[j]
        if not (np.isfinite(a).all() and np.isfinite(b).all()) or np.linalg.norm(a - b) < 1e-6:
            continue
        g = scene.geoms[scene.ngeom]
        mujoco.mjv_initGeom(g, int(mujoco.mjtGeom.mjGEOM_CAPSULE), np.zeros(3), np.zeros(3), np.eye(3).ravel(), SKELETON_RGBA)
        mujoco.mjv_connector(g, int(mujoco.mjtGeom.mjGEOM_CAPSULE), radius, a.astype(float), b.astype(float))
        scene.ngeom += 1


class FrameRenderer:
    """Renders one panel (a robot configuration, optionally a skeleton) to an RGB image."""

    def __init__(self, sim: SimRobot, width: int, height: int):
        _ensure_headless_gl()
        self.sim = sim
        self.renderer = mujoco.Renderer(sim.model, height=height, width=width)
        self.options = mujoco.MjvOption()
        self.data = mujoco.MjData(sim.model)
        self.camera = mujoco.MjvCamera()
        self.camera.type = int(mujoco.mjtCamera.mjCAMERA_FREE)
        self.camera.azimuth, self.camera.elevation = 150.0, -15.0
        d = mujoco.MjData(sim.model)
        mujoco.mj_kinematics(sim.model, d)
        self.height = float(max(d.xpos[1:, 2].max() - d.xpos[1:, 2].min(), 0.2))

    def render(self, qpos: np.ndarray, skeleton: np.ndarray | None = None, parents=None,
               lookat: np.ndarray | None = None) -> np.ndarray:
        """(H, W, 3) uint8 image of configuration ``qpos`` (nq,)."""
        d = self.data
        d.qpos[:] = qpos
        mujoco.mj_forward(self.sim.model, d)
        cam = self.camera
        centre = d.xpos[self.sim.root_body].copy() if lookat is None else lookat
        cam.lookat[:] = [centre[0], centre[1], 0.45 * self.height]
        cam.distance = 2.6 * self.height * (1.5 if skeleton is not None else 1.0)
        self.renderer.update_scene(d, camera=cam, scene_option=self.options)
        # Shadows and reflections cost most of a frame in software GL (headless EGL on a CPU).
        self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
        self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
        if skeleton is not None:
            _add_skeleton(self.renderer.scene, skeleton, parents, radius=0.012 * self.height / 0.3)
        return self.renderer.render().copy()

    def close(self):
        self.renderer.close()


def write_mp4(frames, path, fps: float) -> Path:
    """Encode RGB frames (each (H, W, 3) uint8) to ``path`` (written to a temp file, then renamed)."""
    import imageio.v2 as imageio

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.tmp{os.getpid()}.mp4")
    try:
        with imageio.get_writer(tmp, fps=fps, codec="libx264", quality=7, macro_block_size=8,
                                ffmpeg_log_level="error") as w:
            for f in frames:
                w.append_data(f)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def render_video(sim: SimRobot, panels: list[np.ndarray], fps: float, path, width: int = 320, height: int = 240,
                 human=None, human_mode: str = "beside", human_time: np.ndarray | None = None) -> Path:
    """MP4 with the panels (each (T_i, nq) qpos) side by side; shorter panels hold their last frame.

    Args:
        sim: the robot.
        panels: configurations to show, e.g. [plan] or [plan, physics].
        fps: frames per second of the panels (and of the video).
        path: output .mp4.
        width, height: size of one panel in pixels (multiples of 8).
        human: optional human Motion drawn in every panel, ``human_mode`` "beside" or "overlay".
        human_time: (T,) seconds into ``human`` to show at each video frame (default t / fps;
            a repaired, slowed plan carries its own in ``meta["source_time_s"]``).
    """
    if not panels:
        raise InputError("nothing to render", field="panels")
    if width % 8 or height % 8:
        raise InputError("width and height must be multiples of 8", field="size")
    sim = build_sim_robot(sim)
    T = max(len(p) for p in panels)
    skel, parents = None, None
    if human is not None:
        skel = human_overlay(human, sim, panels[0][0], human_mode)
        from humotion.motion.canonical import CANONICAL

        parents = CANONICAL.parents
    if human_time is None:
        human_time = np.arange(T) / fps
    fr = FrameRenderer(sim, width, height)
    lookat = None

    def frames():
        for t in range(T):
            row = []
            for p in panels:
                q = p[min(t, len(p) - 1)]
                s = None
                if skel is not None:
                    k = min(int(round(human_time[min(t, len(human_time) - 1)] * human.fps)), len(skel) - 1)
                    s = skel[k]
                row.append(fr.render(q, s, parents, lookat))
            yield np.concatenate(row, axis=1)

    try:
        return write_mp4(frames(), path, fps)
    finally:
        fr.close()


def render_motion(robot_motion, robot, path, human=None, side_by_side: bool = False, width: int = 320,
                  height: int = 240, human_mode: str = "beside", settings=None) -> Path:
    """MP4 of a RobotMotion; with ``side_by_side`` the plan beside its physics playback."""
    from humotion.sim.playback import simulate

    sim = build_sim_robot(robot, settings)
    q = sim.model_qpos(robot_motion)
    panels = [q]
    if side_by_side:
        pb = simulate(sim, q, robot_motion.fps, settings, stop_on_fall=False)
        panels.append(pb.qpos)
    src_t = robot_motion.meta.get("source_time_s")
    human_time = np.asarray(src_t, float) if src_t is not None and len(src_t) == len(q) else None
    return render_video(sim, panels, robot_motion.fps, path, width, height, human, human_mode, human_time)


def view(robot_motion, robot, loop: bool = False) -> None:
    """Play the plan in the interactive MuJoCo viewer (needs a display)."""
    if not os.environ.get("DISPLAY"):
        raise InputError("no display for the viewer; give --out FILE.mp4 to render a video", field="DISPLAY")
    import mujoco.viewer

    sim = build_sim_robot(robot)
    q = sim.model_qpos(robot_motion)
    d = mujoco.MjData(sim.model)
    with mujoco.viewer.launch_passive(sim.model, d) as v:
        while v.is_running():
            for frame in q:
                t0 = time.perf_counter()
                d.qpos[:] = frame
                mujoco.mj_forward(sim.model, d)
                v.sync()
                time.sleep(max(0.0, 1.0 / robot_motion.fps - (time.perf_counter() - t0)))
                if not v.is_running():
                    return
            if not loop:
                return
