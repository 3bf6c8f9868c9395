"""Video of a robot motion: headless MP4 through :class:`mujoco.Renderer` (EGL), or the
interactive MuJoCo viewer where a display exists.

Panels sit side by side in each video frame (e.g. the plan and the physics playback); the
human skeleton (a :class:`~humotion.motion.motion.Motion`, canonical skeleton) can be drawn
beside the robot or overlaid on it, scaled to the robot's height, as extra capsule geoms added
to the scene. The MP4 has one video frame per motion frame at the motion's fps.

The camera is fixed for the whole video and framed on the bounding box of the robot's geoms
(every panel, sampled over the motion) and of the skeleton, looking down steeply enough that the
top of the frame shows floor, not sky. Each panel carries its label (e.g. "plan", "physics
playback") and the skeleton a "human" tag, drawn with matplotlib's Agg text renderer once per
label and blended into the frames.

With ``progress``, a bar on stderr counts the frames rendered (and, side by side, the physics
playback before them) (:mod:`humotion.progress`).
"""

from __future__ import annotations

import os

if not os.environ.get("DISPLAY"):
    os.environ.setdefault("MUJOCO_GL", "egl")  # must precede the first `import mujoco`

import functools
import time
from pathlib import Path

import mujoco
import numpy as np

from humotion.errors import InputError
from humotion.progress import bar
from humotion.sim.scene import SimRobot, build_sim_robot

SKELETON_RGBA = np.array([0.95, 0.35, 0.2, 1.0], np.float32)
LABEL_RGB = np.array([1.0, 1.0, 1.0])
WIDTH, HEIGHT = 640, 480  # one panel, as in report.html and `humotion play`
AZIMUTH = 150.0  # degrees: the robot seen from its front left
# Degrees below the frustum's top edge the camera looks, so that edge meets the floor, not the sky.
BELOW_HORIZON = 5.0
FILL = 0.88  # the figures span this fraction of the panel's limiting dimension
FRAMING_SAMPLES = 60  # frames per panel whose geoms bound the camera's view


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
    """Renders one panel (a robot configuration, optionally a skeleton) to an RGB image, through
    a fixed camera set by :meth:`frame`."""

    def __init__(self, sim: SimRobot, width: int, height: int):
        _ensure_headless_gl()
        self.sim = sim
        self.width, self.height_px = width, height
        self.renderer = mujoco.Renderer(sim.model, height=height, width=width)
        self.options = mujoco.MjvOption()
        self.data = mujoco.MjData(sim.model)
        self.camera = mujoco.MjvCamera()
        self.camera.type = int(mujoco.mjtCamera.mjCAMERA_FREE)
        fovy = float(sim.model.vis.global_.fovy)
        self.tan_y = np.tan(np.radians(fovy / 2))
        self.camera.azimuth, self.camera.elevation = AZIMUTH, -(fovy / 2 + BELOW_HORIZON)
        d = mujoco.MjData(sim.model)
        mujoco.mj_kinematics(sim.model, d)
        self.height = float(max(d.xpos[1:, 2].max() - d.xpos[1:, 2].min(), 0.2))
        self._robot_geoms = np.flatnonzero((sim.model.geom_bodyid != 0) & (sim.model.geom_rbound > 0)
                                           & (sim.model.geom_group < 3))
        self.frame(self.geom_points(d.qpos))

    def _axes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The camera's forward, right and up unit vectors (world frame), each (3,)."""
        az, el = np.radians(self.camera.azimuth), np.radians(self.camera.elevation)
        fwd = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
        right = np.array([np.sin(az), -np.cos(az), 0.0])
        return fwd, right, np.cross(right, fwd)

    def geom_points(self, qpos: np.ndarray) -> np.ndarray:
        """(8 * n_geoms, 3) corners of the robot's visible geoms' bounding boxes at ``qpos`` (nq,)."""
        d, m, g = self.data, self.sim.model, self._robot_geoms
        d.qpos[:] = qpos
        mujoco.mj_kinematics(m, d)
        signs = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T  # (8, 3)
        local = m.geom_aabb[g, None, :3] + signs[None] * m.geom_aabb[g, None, 3:]  # (n, 8, 3)
        R = d.geom_xmat[g].reshape(-1, 3, 3)
        return (d.geom_xpos[g, None] + np.einsum("nij,nkj->nki", R, local)).reshape(-1, 3)

    def frame(self, points: np.ndarray) -> None:
        """Aim the camera at ``points`` ((N, 3), world) and set its distance so that all of them
        fill :data:`FILL` of the panel."""
        pts = points[np.isfinite(points).all(axis=1)]
        fwd, right, up = self._axes()
        ty = self.tan_y * FILL
        tx = ty * self.width / self.height_px
        centre = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
        for _ in range(3):  # distance for the box, then re-centre on its picture, twice
            rel = pts - centre
            x, y, f = rel @ right, rel @ up, rel @ fwd
            dist = float(max(np.max(np.abs(x) / tx - f), np.max(np.abs(y) / ty - f), 1e-3))
            depth = f + dist
            u, v = x / depth, y / depth
            centre = centre + dist * (0.5 * (u.min() + u.max()) * right + 0.5 * (v.min() + v.max()) * up)
        rel = pts - centre
        depth = rel @ fwd
        dist = float(max(np.max(np.abs(rel @ right) / tx - depth), np.max(np.abs(rel @ up) / ty - depth), 1e-3))
        self.camera.lookat[:] = centre
        self.camera.distance = dist

    def project(self, point: np.ndarray) -> tuple[float, float]:
        """Pixel (column, row) of a world point (3,) in this camera's picture."""
        fwd, right, up = self._axes()
        rel = np.asarray(point, float) - (self.camera.lookat - self.camera.distance * fwd)
        depth = max(float(rel @ fwd), 1e-6)
        f_px = 0.5 * self.height_px / self.tan_y
        return 0.5 * self.width + f_px * float(rel @ right) / depth, 0.5 * self.height_px - f_px * float(rel @ up) / depth

    def render(self, qpos: np.ndarray, skeleton: np.ndarray | None = None, parents=None) -> np.ndarray:
        """(H, W, 3) uint8 image of configuration ``qpos`` (nq,)."""
        d = self.data
        d.qpos[:] = qpos
        mujoco.mj_forward(self.sim.model, d)
        self.renderer.update_scene(d, camera=self.camera, scene_option=self.options)
        # Shadows and reflections cost most of a frame in software GL (headless EGL on a CPU).
        self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
        self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
        if skeleton is not None:
            _add_skeleton(self.renderer.scene, skeleton, parents, radius=self.skeleton_radius)
        return self.renderer.render().copy()

    @property
    def skeleton_radius(self) -> float:
        return 0.012 * self.height / 0.3

    def close(self):
        self.renderer.close()


@functools.lru_cache(maxsize=32)
def _text_alpha(text: str, px: int) -> np.ndarray:
    """(h, w) float coverage in [0, 1] of ``text`` set ``px`` pixels high (matplotlib Agg)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(max(1, len(text)) * px / 100.0 + 0.2, 2 * px / 100.0 + 0.1), dpi=100)
    fig.patch.set_alpha(0.0)
    canvas = FigureCanvasAgg(fig)
    fig.text(0.02, 0.5, text, fontsize=px * 72.0 / 100.0, color="white", va="center", ha="left",
             fontweight="bold")
    canvas.draw()
    a = np.asarray(canvas.buffer_rgba())[..., 3].astype(np.float32) / 255.0
    rows, cols = np.flatnonzero(a.max(axis=1) > 0), np.flatnonzero(a.max(axis=0) > 0)
    if not len(rows):
        return np.zeros((1, 1), np.float32)
    return a[rows[0]:rows[-1] + 1, cols[0]:cols[-1] + 1]


def draw_label(img: np.ndarray, text: str, col: float, row: float, rgb=LABEL_RGB, anchor: str = "topleft") -> None:
    """Write ``text`` into ``img`` ((H, W, 3) uint8, in place) on a darkened box, its top-left
    (``anchor="topleft"``) or bottom-centre (``"bottom"``) at pixel (col, row); clipped to the image."""
    H, W = img.shape[:2]
    px = max(7, round(H / 18))
    a = _text_alpha(text, px)
    pad = max(1, px // 4)
    h, w = a.shape[0] + 2 * pad, a.shape[1] + 2 * pad
    x0, y0 = (int(col), int(row)) if anchor == "topleft" else (int(col - w / 2), int(row - h))
    x0, y0 = min(max(x0, 0), max(W - w, 0)), min(max(y0, 0), max(H - h, 0))
    box = np.zeros((h, w), np.float32)
    box[pad:pad + a.shape[0], pad:pad + a.shape[1]] = a
    x1, y1 = min(x0 + w, W), min(y0 + h, H)
    region = img[y0:y1, x0:x1].astype(np.float32) * 0.45  # the darkened box
    cover = box[:y1 - y0, :x1 - x0, None]
    img[y0:y1, x0:x1] = (region * (1 - cover) + 255.0 * np.asarray(rgb, np.float32) * cover).astype(np.uint8)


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


def render_video(sim: SimRobot, panels: list[np.ndarray], fps: float, path, width: int = WIDTH, height: int = HEIGHT,
                 human=None, human_mode: str = "beside", human_time: np.ndarray | None = None,
                 labels: list[str] | None = None, progress: bool = False) -> Path:
    """MP4 with the panels (each (T_i, nq) qpos) side by side; shorter panels hold their last frame.

    Args:
        sim: the robot.
        panels: configurations to show, e.g. [plan] or [plan, physics].
        fps: frames per second of the panels (and of the video).
        path: output .mp4.
        width, height: size of one panel in pixels (multiples of 8).
        human: optional human Motion drawn in every panel, ``human_mode`` "beside" or "overlay",
            tagged "human".
        human_time: (T,) seconds into ``human`` to show at each video frame (default t / fps;
            a repaired, slowed plan carries its own in ``meta["source_time_s"]``).
        labels: one title per panel, written in its top-left corner (default: none).
        progress: show a bar of the video frames on stderr.
    """
    if not panels:
        raise InputError("nothing to render", field="panels")
    if width % 8 or height % 8:
        raise InputError("width and height must be multiples of 8", field="size")
    if labels is not None and len(labels) != len(panels):
        raise InputError(f"{len(labels)} labels for {len(panels)} panels", field="labels")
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
    fr.frame(_framing_points(fr, panels, skel))

    def skeleton_at(t):
        k = min(int(round(human_time[min(t, len(human_time) - 1)] * human.fps)), len(skel) - 1)
        return skel[k]

    def frames(done):
        for t in range(T):
            s = None if skel is None else skeleton_at(t)
            row = []
            for i, p in enumerate(panels):
                img = fr.render(p[min(t, len(p) - 1)], s, parents)
                if s is not None and np.isfinite(s).any():
                    top = s[np.nanargmax(np.where(np.isfinite(s[:, 2]), s[:, 2], -np.inf))]
                    col, row_px = fr.project(top + [0.0, 0.0, 2 * fr.skeleton_radius])
                    draw_label(img, "human", col, row_px, SKELETON_RGBA[:3], anchor="bottom")
                if labels is not None:
                    draw_label(img, labels[i], 2, 2)
                row.append(img)
            yield np.concatenate(row, axis=1)
            done.update(1)

    try:
        with bar(T, "render", enabled=progress) as done:
            return write_mp4(frames(done), path, fps)
    finally:
        fr.close()


def _framing_points(fr: FrameRenderer, panels: list[np.ndarray], skel: np.ndarray | None) -> np.ndarray:
    """(N, 3) points the camera must see: the robot's geom boxes on up to
    :data:`FRAMING_SAMPLES` frames of every panel, and every skeleton joint (padded by its radius)."""
    pts = []
    for p in panels:
        for t in np.unique(np.linspace(0, len(p) - 1, min(len(p), FRAMING_SAMPLES)).round().astype(int)):
            pts.append(fr.geom_points(p[t]))
    if skel is not None:
        joints = skel.reshape(-1, 3)
        joints = joints[np.isfinite(joints).all(axis=1)]
        r = fr.skeleton_radius
        pts += [joints + [0, 0, r], joints - [0, 0, r], joints + [r, r, 0], joints - [r, r, 0]]
    return np.concatenate(pts)


def render_motion(robot_motion, robot, path, human=None, side_by_side: bool = False, width: int = WIDTH,
                  height: int = HEIGHT, human_mode: str = "beside", settings=None, progress: bool = False) -> Path:
    """MP4 of a RobotMotion, labelled "plan"; with ``side_by_side`` the plan beside its physics
    playback (labelled "physics playback"). ``progress``: bars of the playback and the frames."""
    from humotion.sim.playback import simulate

    sim = build_sim_robot(robot, settings)
    q = sim.model_qpos(robot_motion)
    panels, labels = [q], ["plan"]
    if side_by_side:
        pb = simulate(sim, q, robot_motion.fps, settings, stop_on_fall=False, progress=progress)
        panels.append(pb.qpos)
        labels.append("physics playback")
    src_t = robot_motion.meta.get("source_time_s")
    human_time = np.asarray(src_t, float) if src_t is not None and len(src_t) == len(q) else None
    return render_video(sim, panels, robot_motion.fps, path, width, height, human, human_mode, human_time, labels,
                        progress=progress)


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
