import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from humotion.errors import InputError
from humotion.motion.bvh import parse_bvh, read_bvh, write_bvh
from humotion.motion.canonical import to_canonical

SMALL = """HIERARCHY
ROOT Hips
{
\tOFFSET 0 0 0
\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
\tJOINT Chest
\t{
\t\tOFFSET 0 50 0
\t\tCHANNELS 3 Yrotation Xrotation Zrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 0 20 0
\t\t}
\t}
}
MOTION
Frames: 2
Frame Time: 0.04
0 100 0 0 0 0 0 0 0
10 100 0 90 0 0 0 0 0
"""


def test_small_file_units_axes_and_end_site():
    m = parse_bvh(SMALL)
    assert m.skeleton.names == ("Hips", "Chest", "Chest_end")
    assert m.fps == 25.0
    assert m.meta["unit_scale"] == 0.01  # extent 170 units -> centimetres
    # y-up 100 cm -> z = 1.0 m; BVH X -> our y.
    np.testing.assert_allclose(m.positions[0, 0], [0, 0, 1.0], atol=1e-6)
    np.testing.assert_allclose(m.positions[0, 2], [0, 0, 1.7], atol=1e-6)
    np.testing.assert_allclose(m.positions[1, 0], [0, 0.1, 1.0], atol=1e-6)
    # Zrotation 90 on the root turns the chest (BVH +Y) onto BVH -X, our -y.
    np.testing.assert_allclose(m.positions[1, 1], [0, 0.1 - 0.5, 1.0], atol=1e-6)


def test_channel_order_is_respected():
    a = SMALL.replace("10 100 0 90 0 0 0 0 0", "0 100 0 0 0 0 0 30 40").replace("Frames: 2", "Frames: 2")
    b = a.replace("CHANNELS 3 Yrotation Xrotation Zrotation", "CHANNELS 3 Zrotation Xrotation Yrotation")
    ma, mb = parse_bvh(a), parse_bvh(b)
    assert not np.allclose(ma.positions[1, 2], mb.positions[1, 2])


@pytest.mark.parametrize(
    "broken, line",
    [
        (SMALL.replace("Frames: 2", "Frames: 3"), 17),
        (SMALL.replace("10 100 0 90 0 0 0 0 0", "10 100 0 90 0 0 0 0"), 20),
        (SMALL.replace("10 100 0 90", "10 nan 0 90"), 20),
        (SMALL.replace("OFFSET 0 50 0", "OFFSET 0 fifty 0"), 8),
        (SMALL.replace("CHANNELS 3 Yrotation", "CHANNELS 3 Wrotation"), 9),
    ],
)
def test_errors_name_the_line(broken, line):
    with pytest.raises(InputError) as e:
        parse_bvh(broken, source="x.bvh")
    assert e.value.path == "x.bvh" and e.value.line == line, str(e.value)


def test_missing_file_is_a_clean_error(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        read_bvh(tmp_path / "nope.bvh")


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    cut=st.integers(0, len(SMALL)),
    junk=st.text(alphabet=" \t\n{}0123456789.-eJOINTnaCHS", max_size=12),
    pos=st.integers(0, len(SMALL)),
)
def test_broken_files_always_give_a_clean_error(cut, junk, pos):
    """Truncate the file and splice junk in: it parses or fails with InputError, nothing else."""
    text = SMALL[:cut]
    text = text[:pos] + junk + text[pos:]
    try:
        m = parse_bvh(text, source="fuzz.bvh")
    except InputError as e:
        assert str(e).startswith("fuzz.bvh")
    else:
        assert np.isfinite(m.positions).all()


def test_round_trip(tmp_path):
    m = parse_bvh(SMALL)
    path = write_bvh(m, tmp_path / "out.bvh")
    back = read_bvh(path)
    assert back.skeleton.names[:2] == ("Hips", "Chest")
    np.testing.assert_allclose(back.positions[:, :3], m.positions, atol=1e-5)
    assert back.fps == pytest.approx(m.fps)


def test_bandai_plausibility_and_round_trip(shared_data, tmp_path):
    path = shared_data / "bandai-namco-1/data/dataset-1_walk_normal_001.bvh"
    m = read_bvh(path)
    assert m.fps == 30.0
    head = m.joint("Head")[:, 2]
    assert 1.2 < head.min() and head.max() < 1.9
    toes = np.minimum(m.joint("Toes_L")[:, 2], m.joint("Toes_R")[:, 2])
    assert np.percentile(toes, 10) < 0.06  # a toe is near the floor most of the time
    # bone lengths constant within 1 mm (the root-to-hips link carries the travel: skip it)
    bones = m.skeleton.bone_lengths(m.positions)[:, 2:]
    assert np.ptp(bones, axis=0).max() < 1e-3
    # walks travel along +x
    hips = m.joint("Hips")
    assert hips[-1, 0] - hips[0, 0] > 3.0
    # the walking stride lasts about a second: left-right foot fore-aft difference period
    d = m.joint("Foot_L")[:, 0] - m.joint("Foot_R")[:, 0]
    d = d - d.mean()
    ac = np.correlate(d, d, "full")[len(d) - 1:]
    period = (np.argmax(ac[10:60]) + 10) / m.fps
    assert 0.7 < period < 1.5
    back = read_bvh(write_bvh(m, tmp_path / "w.bvh"))
    np.testing.assert_allclose(back.positions, m.positions, atol=2e-5)


def test_dataset2_tabs_and_left_hand(shared_data):
    m = to_canonical(read_bvh(shared_data / "bandai-namco-2/data/dataset-2_wave-left-hand_normal_001.bvh"))
    assert m.joint("l_wrist")[:, 2].max() > m.joint("head")[:, 2].max()  # the left hand waves above the head
    assert m.joint("r_wrist")[:, 2].max() < 1.2
    assert not m.mask[:, m.skeleton.index("l_hand")].any()  # Bandai has no hand point: missing, not invented


PARTIAL = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Arm
  {
    OFFSET 10 7 0
    CHANNELS 3 Zposition Xrotation Xposition
    JOINT Hand
    {
      OFFSET 0 10 0
      CHANNELS 3 Zrotation Xrotation Yrotation
      End Site
      {
        OFFSET 0 0 0
      }
    }
  }
}
MOTION
Frames: 1
Frame Time: 0.04
0 100 0 0 0 0 5 90 20 30 40 50
"""


def test_position_channels_in_any_order_or_some_only_and_a_leafs_rotation_moves_nothing():
    # Arm: Z and X from its channels (5, 20), Y from its OFFSET (7), then turned 90 deg about X,
    # which carries Hand's (0, 10, 0) onto +Z; Hand's own rotation moves no joint.
    m = parse_bvh(PARTIAL, unit_scale=0.01)
    arm, hand = np.array([20, 107, 5]), np.array([20, 107, 15])  # file frame, cm
    np.testing.assert_allclose(m.positions[0, 1], arm[[2, 0, 1]] * 0.01, atol=1e-6)  # ours: (Z, X, Y)
    np.testing.assert_allclose(m.positions[0, 2], hand[[2, 0, 1]] * 0.01, atol=1e-6)
    still = parse_bvh(PARTIAL.replace("20 30 40 50", "20 0 0 0"), unit_scale=0.01)
    assert np.array_equal(m.positions, still.positions)



BIG_FRAMES = 70_000  # 20-byte frame lines: 1.4 MB, so the frames span two of the bulk reader's 1 MB blocks
BAD_FRAME = 60_000  # a frame in the second block
FIRST_FRAME_LINE = SMALL.splitlines().index("Frame Time: 0.04") + 2
FRAMES_LINE = FIRST_FRAME_LINE - 2


def _big_bvh(tmp_path, bad=None, lines=BIG_FRAMES):
    """SMALL's hierarchy stating BIG_FRAMES frames, with ``lines`` frame lines; frame
    ``BAD_FRAME`` replaced by ``bad``."""
    head = SMALL[:SMALL.index("Frames:")] + f"Frames: {BIG_FRAMES}\nFrame Time: 0.04\n"
    rows = ["0 100 0 0 0 0 0 0 0"] * lines
    if bad is not None:
        rows[BAD_FRAME] = bad
    path = tmp_path / "big.bvh"
    path.write_text(head + "\n".join(rows) + "\n")
    assert path.stat().st_size > 1 << 20
    return path


@pytest.mark.parametrize(
    "bad, message",
    [
        ("0 100 0 nan 0 0 0 0 0", "NaN or infinity"),
        ("0 100 0 abc 0 0 0 0 0", "non-number"),
        ("0 100 0 0 0 0 0 0", "expected 9 values"),
        ("0 100 0 0 0 0 0 0 0 0", "expected 9 values"),
        ("0 100 0 1e300 0 0 0 0 0", "beyond"),
    ],
)
def test_a_bad_frame_past_the_first_block_names_its_line(tmp_path, bad, message):
    path = _big_bvh(tmp_path, bad=bad)
    with pytest.raises(InputError, match=message) as e:
        read_bvh(path)
    assert e.value.path == str(path) and e.value.line == FIRST_FRAME_LINE + BAD_FRAME, str(e.value)


def test_frame_count_is_checked_past_the_first_block(tmp_path):
    m = read_bvh(_big_bvh(tmp_path))
    assert m.num_frames == BIG_FRAMES
    np.testing.assert_array_equal(m.positions[-1], m.positions[0])
    with pytest.raises(InputError, match="more frame lines") as e:
        read_bvh(_big_bvh(tmp_path, lines=BIG_FRAMES + 1))
    assert e.value.line == FIRST_FRAME_LINE + BIG_FRAMES
    with pytest.raises(InputError, match=f"has {BIG_FRAMES - 1} frame lines") as e:
        read_bvh(_big_bvh(tmp_path, lines=BIG_FRAMES - 1))
    assert e.value.line == FRAMES_LINE


def _random_bvh(tmp_path, bad_frame=None, bad="0 100 0 nan 0 0 0 0 0", extra=0, newline="\n"):
    """SMALL's hierarchy with BIG_FRAMES random frames (a blank line after every 997th, CRLF
    ends on every 5th, the frames' lines ended by ``newline``), frame ``bad_frame`` replaced by
    ``bad``, ``extra`` frame lines more than stated; returns (path, line of frame k)."""
    rng = np.random.default_rng(7)
    values = rng.uniform(-180, 180, (BIG_FRAMES + extra, 9))
    values[:, 1] += 100
    rows = [" ".join(f"{v:.6g}" for v in row) for row in values]
    if bad_frame is not None:
        rows[bad_frame] = bad
    head = SMALL[:SMALL.index("Frames:")] + f"Frames: {BIG_FRAMES}\nFrame Time: 0.04\n"
    body, line_of = [], {}
    for k, row in enumerate(rows):
        line_of[k] = FIRST_FRAME_LINE + len(body)
        body.append(row + ("\r" if k % 5 == 4 else ""))
        if k % 997 == 996:
            body.append("  ")
    path = tmp_path / "random.bvh"
    path.write_bytes((head + newline.join(body) + newline).encode())
    return path, line_of


@pytest.fixture
def small_tasks(monkeypatch):
    from humotion.motion import bvh

    monkeypatch.setattr(bvh, "TASK_BYTES", 200_000)  # 5.3 MB of frames: 27 tasks, all but the first 2 in 2 workers


@pytest.mark.parametrize("kw", [{}, {"unit_scale": 0.5, "up": "z"}])
def test_worker_processes_give_the_arrays_of_one_process_bit_for_bit(tmp_path, small_tasks, kw):
    path, _ = _random_bvh(tmp_path)
    one, two = read_bvh(path, workers=1, **kw), read_bvh(path, workers=2, **kw)
    assert one.num_frames == two.num_frames == BIG_FRAMES
    assert np.array_equal(one.positions.view(np.uint32), two.positions.view(np.uint32))
    assert one.meta == two.meta and one.fps == two.fps
    assert np.array_equal(one.skeleton.offsets, two.skeleton.offsets)


# frames ~75 bytes: this process's first task (64 kB) and its head start, a worker's first, the last task
@pytest.mark.parametrize("frame", [100, 2_000, 4_000, 69_999])
@pytest.mark.parametrize("bad, message", [("0 100 0 nan 0 0 0 0 0", "NaN or infinity"),
                                          ("0 100 0 abc 0 0 0 0 0", "non-number"),
                                          ("0 100 0 0 0 0 0 0", "expected 9 values"),
                                          ("0 100 0 1e300 0 0 0 0 0", "beyond")])
def test_a_bad_frame_in_any_workers_task_names_its_line(tmp_path, small_tasks, frame, bad, message):
    path, line_of = _random_bvh(tmp_path, bad_frame=frame, bad=bad)
    for workers in (2, 1):
        with pytest.raises(InputError, match=message) as e:
            read_bvh(path, workers=workers)
        assert e.value.path == str(path) and e.value.line == line_of[frame], (workers, str(e.value))


def test_worker_processes_check_the_frame_count(tmp_path, small_tasks):
    path, line_of = _random_bvh(tmp_path, extra=1)
    with pytest.raises(InputError, match="more frame lines") as e:
        read_bvh(path, workers=2)
    assert e.value.line == line_of[BIG_FRAMES]
    path.write_bytes(path.read_bytes().rsplit(b"\n", 3)[0] + b"\n")  # the extra frame, the blank line, one more
    with pytest.raises(InputError, match=f"has {BIG_FRAMES - 1} frame lines") as e:
        read_bvh(path, workers=2)
    assert e.value.line == FRAMES_LINE


def test_frames_with_old_mac_line_ends_go_to_one_process_with_the_same_result(tmp_path, small_tasks):
    path, _ = _random_bvh(tmp_path, newline="\r")
    one, two = read_bvh(path, workers=1), read_bvh(path, workers=2)
    assert two.num_frames == BIG_FRAMES and np.array_equal(one.positions, two.positions)


def test_workers_must_be_positive(tmp_path):
    with pytest.raises(InputError, match="workers must be at least 1"):
        read_bvh(_big_bvh(tmp_path), workers=0)
