import imageio.v3 as iio
import numpy as np
import pytest

from humotion.errors import InputError
from humotion.sim import scenarios
from humotion.sim.render import HEIGHT, WIDTH, draw_label, render_motion, render_video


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


def _red(frame):
    return (frame[..., 0].astype(int) - frame[..., 2].astype(int)) > 80


def test_camera_frames_robot_and_skeleton_without_sky(sim, tmp_path):
    """The top fifth of the picture is floor, not black sky, and robot plus skeleton fill most of it."""
    plan = scenarios.gesture(sim, seconds=0.2, fps=20.0)
    human = _rest_human(frames=4, fps=20.0)
    frame = iio.imread(render_motion(plan, sim, tmp_path / "f.mp4", human=human, width=160, height=120))[0]
    top = frame[: 120 // 5].max(axis=2)
    assert (top < 20).mean() < 0.05  # almost no black pixel up there
    rows = np.flatnonzero(_red(frame).any(axis=1))
    assert rows[-1] - rows[0] > 0.6 * 120  # the skeleton spans most of the height
    dark = (frame.max(axis=2) < 60) & ~_red(frame)  # the robot's dark grey links
    cols = np.flatnonzero(_red(frame).any(axis=0) | dark[24:].any(axis=0))
    assert cols[-1] - cols[0] > 0.6 * 160  # and the two together most of the width


def test_panel_titles_and_human_tag_are_drawn(sim, tmp_path):
    plan = scenarios.standing(sim, seconds=0.1, fps=20.0)
    q = sim.model_qpos(plan)
    plain = iio.imread(render_video(sim, [q, q], 20.0, tmp_path / "a.mp4", width=160, height=120))[0]
    titled = iio.imread(render_video(sim, [q, q], 20.0, tmp_path / "b.mp4", width=160, height=120,
                                     labels=["plan", "physics playback"]))[0]
    changed = np.abs(titled.astype(int) - plain.astype(int)).max(axis=2) > 40
    rows, cols = np.flatnonzero(changed.any(axis=1)), np.flatnonzero(changed.any(axis=0))
    assert rows.max() < 120 // 6  # only the title strip at the top changed
    assert cols.min() < 10 and (cols >= 160).any()  # both panels carry their title
    with pytest.raises(InputError, match="labels"):
        render_video(sim, [q, q], 20.0, tmp_path / "c.mp4", width=64, height=48, labels=["plan"])


def test_draw_label_writes_bright_text_on_a_dark_box_in_place():
    img = np.full((120, 160, 3), 128, np.uint8)
    draw_label(img, "human", 80, 60, (1.0, 0.4, 0.2), anchor="bottom")
    changed = np.flatnonzero((img != 128).any(axis=2).any(axis=1))
    assert changed.max() < 60 and changed.min() > 40  # a box just above the anchor row
    text = img[..., 0] > 220
    assert text.any() and img[text][:, 2].max() < 128  # orange text
    assert img.min() < 128 * 0.5  # darkened background


def test_play_renders_at_the_reports_size():
    from humotion.pipeline.cli import build_parser

    args = build_parser().parse_args(["play", "x.npz"])
    assert (args.width, args.height) == (WIDTH, HEIGHT) == (640, 480)
