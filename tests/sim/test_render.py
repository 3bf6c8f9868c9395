import imageio.v3 as iio

from humotion.sim import scenarios
from humotion.sim.render import render_motion, render_video


def _rest_human(frames, fps):
    """The canonical skeleton standing in its rest pose (offsets chained from the root)."""
    import numpy as np

    from humotion.motion.canonical import CANONICAL
    from humotion.motion.motion import Motion

    pos = np.zeros((CANONICAL.num_joints, 3), np.float32)
    for j, p in enumerate(CANONICAL.parents):
        pos[j] = CANONICAL.offsets[j] + (pos[p] if p >= 0 else 0)
    return Motion(np.tile(pos, (frames, 1, 1)), fps, CANONICAL, source="rest")


def test_mp4_has_one_frame_per_motion_frame(sim, tmp_path):
    plan = scenarios.gesture(sim, seconds=0.3, fps=20.0)  # 6 frames
    out = render_motion(plan, sim, tmp_path / "g.mp4", width=64, height=48)
    frames = iio.imread(out)
    assert frames.shape == (plan.num_frames, 48, 64, 3)
    assert frames.std() > 5  # not a blank image
    assert not list(tmp_path.glob(".*tmp*"))  # no temp file left behind


def test_side_by_side_with_skeleton(sim, tmp_path):
    plan = scenarios.standing(sim, seconds=0.2, fps=20.0)
    human = _rest_human(frames=4, fps=20.0)
    out = render_motion(plan, sim, tmp_path / "s.mp4", human=human, side_by_side=True, width=64, height=48)
    frames = iio.imread(out)
    assert frames.shape == (plan.num_frames, 48, 128, 3)
    # The skeleton is drawn in its own colour (orange-red) somewhere in the picture.
    red = (frames[0, ..., 0].astype(int) - frames[0, ..., 2].astype(int)) > 80
    assert red.any()


def test_shorter_panel_holds_its_last_frame(sim, tmp_path):
    q = sim.model_qpos(scenarios.standing(sim, seconds=0.2, fps=20.0))
    out = render_video(sim, [q, q[:2]], 20.0, tmp_path / "p.mp4", width=64, height=48)
    assert iio.imread(out).shape[0] == len(q)
