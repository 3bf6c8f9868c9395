"""Hostile input and faults (issue 13): no input file runs code, every bad input is a one-line
error naming the file and field (exit 2) with nothing half-written, output files respect the
umask, and an output folder is checked and locked before a run.

Tests that would grow without bound before their fix run in a subprocess with a memory limit
and a timeout, so a regression fails the test instead of taking the machine down.
"""

import os
import pickle
import resource
import stat
import subprocess
import sys
import tracemalloc
import zipfile
from pathlib import Path

import numpy as np
import pytest

from humotion import limits
from humotion.errors import ConfigError, InputError, ModelError
from humotion.fileio import (LOCK_NAME, atomic_write, check_writable_file, load_npz, prepare_out_dir, write_json,
                             write_text)
from humotion.model import checkpoint as ckpt
from humotion.motion.bvh import parse_bvh, read_bvh
from humotion.motion.canonical import CANONICAL
from humotion.motion.h36m import read_h36m
from humotion.motion.io import load_motion
from humotion.motion.motion import Motion
from humotion.motion.robot_motion import RobotMotion
from humotion.pipeline.keyframes import load_keyframes, parse_keyframes
from humotion.pipeline.plan_file import Plan, load_robot_motion
from humotion.yamlfile import load_yaml, parse_yaml

REPO = Path(__file__).resolve().parents[1]
BVH = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Chest
  {
    OFFSET 0 50 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 20 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.04
0 100 0 0 0 0 0 0 0
10 100 0 90 0 0 0 0 0
"""
KEYS = """duration: 4.0
fps: 25
keys:
  - {time: 0.0, pose: stand}
  - {time: 2.0, pose: wave-up}
  - {time: 4.0, pose: stand}
"""


def _cli(*args, cwd=None, timeout=120, memory_gb=None):
    """Run ``humotion ARGS`` in a subprocess (optionally under a memory limit)."""
    def limit():
        if memory_gb:
            resource.setrlimit(resource.RLIMIT_AS, (memory_gb << 30, memory_gb << 30))

    return subprocess.run([sys.executable, "-m", "humotion.pipeline.cli", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=timeout, preexec_fn=limit,
                          env=dict(os.environ, MUJOCO_GL="egl"))


def _one_line_error(r, *words):
    assert r.returncode == 2, (r.returncode, r.stderr[-2000:])
    lines = [ln for ln in r.stderr.strip().splitlines() if ln.strip()]
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr[-2000:]
    for w in words:
        assert w in lines[0], lines[0]
    return lines[0]


class _RunsCode:
    """Pickles to a call of os.system that would create ``marker``."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return os.system, (f"touch {self.marker}",)


# -- item 2: no input file runs code ---------------------------------------------------------

def test_a_checkpoint_whose_pickle_calls_os_system_is_refused_and_nothing_runs(tmp_path):
    import torch

    marker = tmp_path / "ran"
    evil = tmp_path / "evil.pt"
    torch.save({"kind": "cvae", "config": _RunsCode(marker)}, evil)
    with pytest.raises(ModelError, match="would run code"):
        ckpt.load(evil)
    assert not marker.exists()
    r = _cli("sample", "--checkpoint", evil, "--list-actions")
    _one_line_error(r, "evil.pt")
    assert not marker.exists()


def test_an_h36m_npz_whose_pickle_calls_os_system_is_refused_and_nothing_runs(tmp_path):
    marker = tmp_path / "ran"
    evil = tmp_path / "data_3d_h36m.npz"
    np.savez(evil, positions_3d=np.array(_RunsCode(marker), dtype=object))
    with pytest.raises(InputError, match="refused to load posix.system") as e:
        read_h36m(evil, "S1", "Walking")
    assert e.value.path == str(evil)
    assert not marker.exists()


def test_the_h36m_reader_still_reads_arrays_dicts_lists_and_strings(tmp_path):
    arr = np.arange(5 * 32 * 3, dtype=np.float32).reshape(5, 32, 3)
    for protocol in (2, 3, 4, 5):  # older numpy wrote protocol 2 (bytes through _codecs.encode)
        path = tmp_path / f"p{protocol}.npz"
        payload = pickle.dumps(np.array({"S1": {"Walking 1": arr, "notes": ["a", "b"]}}, dtype=object), protocol=protocol)
        with zipfile.ZipFile(path, "w") as zf:
            header = np.lib.format.header_data_from_array_1_0(np.empty((), object))
            with zf.open("positions_3d.npy", "w") as f:
                np.lib.format.write_array_header_1_0(f, header)
                f.write(payload)
        np.testing.assert_array_equal(read_h36m(path, "S1", "Walking 1").positions, arr)


def test_npz_motion_files_never_unpickle(tmp_path):
    marker = tmp_path / "ran"
    path = tmp_path / "m.npz"
    np.savez(path, positions=np.array(_RunsCode(marker), dtype=object))
    with pytest.raises(InputError, match="pickled Python objects"):
        load_motion(path)
    assert not marker.exists()


# -- item 8: bounded input ---------------------------------------------------------------------

def test_from_file_on_dev_zero_or_a_link_to_it_is_one_line_error(tmp_path):
    (tmp_path / "zero.bvh").symlink_to("/dev/zero")
    for target in ("/dev/zero", "zero.bvh"):
        keys = tmp_path / "keys.yaml"
        keys.write_text(f"duration: 2\nkeys:\n  - {{time: 0, from_file: {{path: {target}, frame: 0}}}}\n")
        with pytest.raises(InputError) as e:
            load_keyframes(keys)
        assert e.value.path == str(keys) and e.value.line == 3 and "not a regular file" in str(e.value)
    r = _cli("inspect", tmp_path / "zero.bvh", timeout=60, memory_gb=3)
    _one_line_error(r, "zero.bvh", "not a regular file")


def test_a_fifo_as_keyframes_or_config_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "keys.yaml"
    os.mkfifo(fifo)
    r = subprocess.run([sys.executable, "-c", "from humotion.yamlfile import load_yaml; import sys\n"
                        "try: load_yaml(sys.argv[1])\nexcept Exception as e: print(type(e).__name__, e)", str(fifo)],
                       capture_output=True, text=True, timeout=60)
    assert "ConfigError" in r.stdout and "not a regular file" in r.stdout, r.stdout + r.stderr


@pytest.mark.parametrize("what", ["folder", "non-utf8"])
def test_yaml_that_is_a_folder_or_not_utf8_is_a_config_error(tmp_path, what):
    path = tmp_path / "robot.yaml"
    if what == "folder":
        path.mkdir()
    else:
        path.write_bytes(b"robot: humo20\nmjcf: \xff\xfe.xml\n")
    with pytest.raises(ConfigError) as e:
        load_yaml(path)
    assert e.value.path == str(path)
    assert ("folder" in str(e.value)) if what == "folder" else (e.value.line == 2 and "UTF-8" in str(e.value))


@pytest.mark.parametrize("what", ["folder", "non-utf8"])
def test_train_config_that_is_a_folder_or_not_utf8_exits_2(tmp_path, what):
    path = tmp_path / "cfg.yaml"
    path.mkdir() if what == "folder" else path.write_bytes(b"kind: cvae\nseed: \xff\n")
    _one_line_error(_cli("train", "--config", path, "--out-dir", tmp_path / "run"), "cfg.yaml")


def test_plan_robot_config_that_is_a_folder_or_not_utf8_exits_2(tmp_path):
    (tmp_path / "cfgdir").mkdir()
    (tmp_path / "bad.yaml").write_bytes(b"robot: x\n\xff\n")
    for cfg in ("cfgdir", "bad.yaml"):
        _one_line_error(_cli("plan", "wave", "--config", tmp_path / cfg, "--out", tmp_path / "o", "--no-render"), cfg)
    assert not (tmp_path / "o" / "plan.npz").exists()


def test_yaml_nested_900_levels_is_refused_before_it_recurses(tmp_path):
    for text in ("keys: " + "[" * 900 + "]" * 900 + "\n",
                 "".join("  " * i + f"k{i}:\n" for i in range(900)) + "  " * 900 + "x: 1\n"):
        path = tmp_path / "deep.yaml"
        path.write_text(text)
        with pytest.raises(ConfigError, match="nested deeper than") as e:
            load_keyframes(path)
        assert e.value.path == str(path) and e.value.line is not None


def test_yaml_billion_laughs_is_refused():
    text = "a: &a [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]\n" + "".join(
        f"{n}: &{n} [{', '.join(['*' + p] * 10)}]\n" for p, n in zip("abcdefg", "bcdefgh"))
    with pytest.raises(ConfigError, match="aliases expanded"):
        parse_yaml(text, path="laughs.yaml")


@pytest.mark.parametrize(
    "edit, field",
    [
        (("duration: 4.0", "duration: 1.0e+9"), "duration"),
        (("duration: 4.0", "duration: 100000"), "duration"),
        (("fps: 25", "fps: 1.0e+7"), "fps"),
        (("fps: 25", "fps: 0.001"), "fps"),
    ],
)
def test_keyframe_duration_and_fps_outside_the_limits(tmp_path, edit, field):
    path = tmp_path / "k.yaml"
    path.write_text(KEYS.replace(*edit))
    with pytest.raises(InputError, match=r"humotion.limits") as e:
        load_keyframes(path)
    assert e.value.field == field and e.value.line == (1 if field == "duration" else 2)


def test_a_tiny_duration_or_a_low_fps_that_would_drop_a_key_is_refused(tmp_path):
    path = tmp_path / "k.yaml"
    path.write_text("duration: 1.0e-9\nkeys:\n  - {time: 0, pose: stand}\n")
    with pytest.raises(InputError, match="humotion.limits"):
        load_keyframes(path)
    path.write_text("duration: 2\nfps: 1\nkeys:\n  - {time: 0, pose: stand}\n  - {time: 0.3, pose: wave-up}\n"
                    "  - {time: 2, pose: stand}\n")
    with pytest.raises(InputError, match="fall on the same frame at 1 fps") as e:
        load_keyframes(path)
    assert e.value.line == 5 and e.value.field == "keys[1].time"
    path.write_text("duration: 2\nfps: 100\nkeys:\n  - {time: 0, pose: stand}\n  - {time: 0.01, pose: wave-up}\n"
                    "  - {time: 2, pose: stand}\n")
    kf = load_keyframes(path)  # fine at its own 100 fps, but the model works at 25 fps
    with pytest.raises(InputError, match="same frame at 25 fps") as e:
        kf.to_partial_motion(25.0, "the model's")
    assert e.value.path == str(path) and e.value.line == 5


@pytest.mark.parametrize("frame_time, words", [("1e300", "outside the supported"), ("1e-300", "outside the supported")])
def test_bvh_frame_time_outside_the_rate_limits(frame_time, words):
    with pytest.raises(InputError, match=words) as e:
        parse_bvh(BVH.replace("Frame Time: 0.04", f"Frame Time: {frame_time}"), source="x.bvh")
    assert e.value.line == 18 and e.value.field == "Frame Time"


def test_bvh_frames_header_beyond_the_limit_is_refused_before_reading():
    with pytest.raises(InputError, match="frames") as e:
        parse_bvh(BVH.replace("Frames: 2", f"Frames: {limits.MAX_FRAMES + 1}"), source="x.bvh")
    assert e.value.line == 17


def _plan(robot_fps=50.0, frames=20) -> Plan:
    rng = np.random.default_rng(0)
    human = Motion(rng.normal(size=(frames, 21, 3)).astype(np.float32), 25.0, CANONICAL)
    rm = RobotMotion(np.zeros((frames, 7 + 2)) + [0, 0, 0.3, 1, 0, 0, 0, 0, 0], robot_fps, ("a", "b"), robot="toy")
    return Plan(human, rm, {"passed": True})


def test_a_plan_with_robot_fps_1e_6_is_refused_on_load(tmp_path):
    path = _plan(robot_fps=1e-6).save(tmp_path / "plan.npz")
    for load in (Plan.load, load_robot_motion):
        with pytest.raises(InputError, match="outside the supported") as e:
            load(path)
        assert e.value.path == str(path) and e.value.field == "robot_fps"
    r = _cli("stream", path, "--dry-run", memory_gb=4, timeout=120)
    _one_line_error(r, "plan.npz", "robot_fps")


def test_a_plan_longer_than_the_limit_is_refused(tmp_path):
    path = _plan(robot_fps=1.0, frames=int(limits.MAX_PLAN_DURATION_S) + 5).save(tmp_path / "plan.npz")
    with pytest.raises(InputError, match="longer than") as e:
        Plan.load(path)
    assert e.value.field == "robot_qpos"


@pytest.mark.parametrize("cut", [0, 100, -30])
def test_a_truncated_or_empty_plan_is_one_line_error(tmp_path, cut):
    good = _plan().save(tmp_path / "good.npz").read_bytes()
    path = tmp_path / "plan.npz"
    path.write_bytes(good[:cut] if cut else b"")
    for load in (Plan.load, load_robot_motion):
        with pytest.raises(InputError, match="not a readable .npz") as e:
            load(path)
        assert e.value.path == str(path)
    if cut == 0:
        _one_line_error(_cli("stream", path, "--dry-run"), "plan.npz")


def test_a_zip_bomb_plan_is_refused_from_its_zip_directory_without_reading_it(tmp_path, monkeypatch):
    path = _plan().save(tmp_path / "plan.npz")
    with zipfile.ZipFile(path, "a", compression=zipfile.ZIP_DEFLATED) as zf:
        with zf.open("padding.npy", "w", force_zip64=True) as f:
            np.lib.format.write_array_header_1_0(f, {"descr": "|u1", "fortran_order": False, "shape": (64 << 20,)})
            block = bytes(1 << 20)
            for _ in range(64):
                f.write(block)
    assert path.stat().st_size < 1 << 20  # 64 MB of zeros, well compressed
    monkeypatch.setattr(limits, "MAX_NPZ_BYTES", 16 << 20)
    tracemalloc.start()
    with pytest.raises(InputError, match="zip directory states") as e:
        Plan.load(path)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert e.value.path == str(path) and peak < 4 << 20, peak


def test_an_npy_header_that_states_more_than_its_member_holds_is_refused(tmp_path):
    path = tmp_path / "m.npz"
    with zipfile.ZipFile(path, "w") as zf:
        with zf.open("positions.npy", "w") as f:
            np.lib.format.write_array_header_1_0(f, {"descr": "<f8", "fortran_order": False, "shape": (1 << 40,)})
            f.write(bytes(64))
    with pytest.raises(InputError, match="states shape"):
        load_npz(path)


@pytest.fixture
def small_fs(tmp_path):
    """A 256 KiB tmpfs (root only; skipped where mounting is not permitted)."""
    mnt = tmp_path / "small"
    mnt.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=256k", "tmpfs", str(mnt)], capture_output=True).returncode:
        pytest.skip("cannot mount a small tmpfs here (needs root): no full disk to test against")
    yield mnt
    subprocess.run(["umount", str(mnt)], check=True)


@pytest.fixture
def read_only_dir(tmp_path):
    """A folder this process cannot write into: a read-only tmpfs as root, mode 0555 otherwise."""
    ro = tmp_path / "ro"
    ro.mkdir()
    if os.geteuid() != 0:
        ro.chmod(0o555)
        yield ro
        ro.chmod(0o755)
        return
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "ro,size=64k", "tmpfs", str(ro)], capture_output=True).returncode:
        pytest.skip("running as root without permission to mount: no read-only folder to test against")
    yield ro
    subprocess.run(["umount", str(ro)], check=True)


def test_a_full_disk_is_an_input_error_naming_the_file_and_nothing_is_left(small_fs):
    target = small_fs / "plan.json"
    target.write_text("old\n")
    with pytest.raises(InputError, match="No space left on device") as e:
        write_text(target, "x" * (1 << 20))
    assert e.value.path == str(target)
    assert target.read_text() == "old\n"  # the old file is untouched
    assert sorted(p.name for p in small_fs.iterdir()) == ["plan.json"]  # no temp file left
    with pytest.raises(InputError, match="the disk is full") as e:
        prepare_out_dir(small_fs / "out")
    assert e.value.field == "--out"
    with pytest.raises(InputError, match="the disk is full"):
        check_writable_file(small_fs / "stream.json", field="--report")


def test_a_read_only_output_folder_is_refused_before_any_work(read_only_dir, tmp_path):
    with pytest.raises(InputError, match="cannot") as e:
        prepare_out_dir(read_only_dir / "plan")
    assert e.value.field == "--out"
    with pytest.raises(InputError, match="cannot write") as e:
        prepare_out_dir(read_only_dir)
    for field in ("--report", "--log"):
        with pytest.raises(InputError, match="cannot write here") as e:
            check_writable_file(read_only_dir / "r.json", field=field)
        assert e.value.field == field
    partial = tmp_path / "partial.npz"
    np.savez(partial, positions=np.zeros((20, 21, 3), np.float32), fps=np.float32(25))
    r = _cli("sample", partial, "-o", read_only_dir / "s.npz")
    _one_line_error(r, "s.npz", "[--out]")


def test_out_naming_an_existing_file_is_refused(tmp_path):
    f = tmp_path / "taken"
    f.write_text("mine\n")
    with pytest.raises(InputError, match="names an existing file") as e:
        prepare_out_dir(f)
    assert e.value.field == "--out" and f.read_text() == "mine\n"
    _one_line_error(_cli("plan", "wave", "--out", f, "--no-render", "--samples", "1"), "taken", "--out")
    assert f.read_text() == "mine\n"


# -- item 10 ------------------------------------------------------------------------------

def test_yaml_1_1_exponent_without_a_dot_is_a_number():
    doc = parse_yaml("a: 1e-9\nb: 2E+3\nc: 1.0e+9\nd: 1e\n")
    assert doc == {"a": 1e-9, "b": 2000.0, "c": 1e9, "d": "1e"}
    kf = parse_keyframes(parse_yaml("duration: 4e0\nkeys:\n  - {time: 0, pose: stand}\n"))
    assert kf.duration == 4.0


def test_bvh_with_a_utf8_byte_order_mark_is_read(tmp_path):
    path = tmp_path / "bom.bvh"
    path.write_bytes(b"\xef\xbb\xbf" + BVH.encode())
    np.testing.assert_array_equal(read_bvh(path).positions, parse_bvh(BVH).positions)


def test_bvh_offset_that_would_overflow_float32_is_refused():
    with pytest.raises(InputError, match="OFFSET has a value beyond") as e:
        parse_bvh(BVH.replace("OFFSET 0 50 0", "OFFSET 0 1e305 0"), source="x.bvh")
    assert e.value.line == 8
    with pytest.raises(InputError, match="frame has a value beyond") as e:
        parse_bvh(BVH.replace("10 100 0 90", "10 1e305 0 90"), source="x.bvh")
    assert e.value.line == 20


def test_bvh_joints_named_j0_are_not_mapped_as_cmu(tmp_path):
    lines = ["HIERARCHY", "ROOT j0", "{", "OFFSET 0 0 0", "CHANNELS 3 Xposition Yposition Zposition"]
    for i in range(1, 40):
        lines += [f"JOINT j{i}", "{", "OFFSET 0 1 0", "CHANNELS 1 Zrotation"]
    lines += ["End Site", "{", "OFFSET 0 0 0", "}"] + ["}"] * 40
    lines += ["MOTION", "Frames: 1", "Frame Time: 0.04", " ".join(["0"] * 42)]
    path = tmp_path / "chain.bvh"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError, match="only with that source's joint tree") as e:
        load_motion(path)
    assert e.value.path == str(path)


def test_unknown_action_names_the_file_and_line(tmp_path):
    path = tmp_path / "k.yaml"
    path.write_text("duration: 4\naction: moonwalk\nkeys:\n  - {time: 0, pose: stand}\n")
    kf = load_keyframes(path)
    with pytest.raises(InputError, match="unknown action label 'moonwalk'") as e:
        kf.check_action(kf.action, ["wave-right-hand", "bow"])
    assert (e.value.path, e.value.line, e.value.field) == (str(path), 2, "action")
    with pytest.raises(InputError) as e:
        kf.check_action("tap-dance", ["bow"])
    assert e.value.field == "--action" and e.value.path is None
    kf.check_action("bow", ["bow"])
    kf.check_action("anything", None)  # a model without labels takes any


# -- item 11: the umask ---------------------------------------------------------------------

@pytest.mark.parametrize("umask, mode", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_atomic_writes_respect_the_umask(tmp_path, umask, mode):
    old = os.umask(umask)
    try:
        write_json(tmp_path / "report.json", {"ok": 1})
        atomic_write(tmp_path / "plan.npz", lambda f: np.savez(f, a=np.zeros(3)))
    finally:
        os.umask(old)
    for name in ("report.json", "plan.npz"):
        assert stat.S_IMODE((tmp_path / name).stat().st_mode) == mode, name


# -- item 12: one run per output folder ----------------------------------------------------

def test_a_second_run_into_a_locked_out_folder_is_refused(tmp_path):
    out = tmp_path / "plan"
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys, time; from humotion.fileio import prepare_out_dir\n"
         "prepare_out_dir(sys.argv[1]); print('locked', flush=True); time.sleep(60)", str(out)],
        stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        with pytest.raises(InputError, match=f"another humotion run \\(pid {holder.pid}\\)") as e:
            prepare_out_dir(out)
        assert e.value.field == "--out"
    finally:
        holder.kill()
        holder.wait()
    with prepare_out_dir(out) as lock:  # the lock died with its process
        assert (out / LOCK_NAME).read_text().strip() == str(os.getpid())
        assert prepare_out_dir(out) is lock  # asking again in the same run is fine
    assert not (out / LOCK_NAME).exists()
