"""End to end: a keyframe file -> plan -> report rendered in a real browser -> a stream over
the virtual servo bus, and the CLI's exit codes."""

import json
import shutil
import subprocess
import sys

import numpy as np
import pytest

from humotion.hardware.stream import stream_motion
from humotion.pipeline.bundled import KEYFRAMES_DIR
from humotion.pipeline.plan_file import Plan, load_robot_motion
from humotion.pipeline.planner import plan
from humotion.retarget.robots import load_robot


@pytest.fixture(scope="module")
def wave_plan(tmp_path_factory):
    out = tmp_path_factory.mktemp("wave")
    robot = load_robot("humo20")
    result = plan(KEYFRAMES_DIR / "wave.yaml", robot, samples=2, seed=3, out=out, progress=False)
    return result, out, robot


def test_plan_files_and_schema(wave_plan):
    result, out, _ = wave_plan
    for name in ("plan.npz", "plan.json", "report.html", "plan.mp4"):
        assert (out / name).stat().st_size > 0, name
    summary = json.loads((out / "plan.json").read_text())
    assert summary["schema_version"] == 2 and summary["robot"] == "humo20"
    assert summary["verdict"] in ("passed", "unsafe", "unfaithful") and summary["fidelity"]["keys"]
    assert len(summary["candidates"]) >= 1
    back = Plan.load(out / "plan.npz")
    np.testing.assert_array_equal(back.robot_motion.qpos, result.robot_motion.qpos)
    np.testing.assert_array_equal(back.human.positions, result.human.positions)
    assert back.passed == result.passed
    # the keyframes are kept exactly in the chosen human motion
    keys = back.key_mask
    assert keys.sum() == 6 * 21  # six whole-pose keys in wave.yaml
    np.testing.assert_array_equal(back.human.positions[keys], result.human.positions[keys])
    from humotion.pipeline.keyframes import load_keyframes

    partial = load_keyframes(KEYFRAMES_DIR / "wave.yaml").to_partial_motion()
    np.testing.assert_array_equal(result.human.positions[keys], partial.positions[partial.mask])


def test_bundled_wave_reaches_every_key_ends_at_stand_and_streams(wave_plan):
    result, out, robot = wave_plan
    assert result.safe, result.validation.get("reasons")
    f = result.fidelity
    # every key met, the last frame at the last key's pose (the robot comes back to stand)
    assert all(not k["failures"] for k in f["keys"]), [k["failures"] for k in f["keys"]]
    assert f["final_joint_error_rad"] <= 0.1
    # anything short of passed is the timing, and then it is said
    if result.verdict != "passed":
        assert result.verdict == "unfaithful" and all("duration" in r for r in f["reasons"]), f["reasons"]
    rm = load_robot_motion(out / "plan.npz")
    report = stream_motion(rm, "virtual", mjcf=robot.mjcf, accept_degraded=True)  # a loaded machine may lag
    assert report.ok and report.goals_clamped == 0
    assert report.goals_out_of_limits == 0
    # every motion cycle is either sent or, on an overrun of this busy machine, skipped on the clock
    assert report.motion_cycles + report.skipped_cycles >= int((rm.num_frames - 1) / rm.fps * report.rate_hz) - 2


@pytest.mark.skipif(shutil.which("chromium") is None, reason="Debian's chromium is not installed (apt-get install chromium)")
def test_report_renders_in_a_real_browser(wave_plan, tmp_path):
    _, out, _ = wave_plan
    flags = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
             "--disable-sync", "--no-first-run", f"--user-data-dir={tmp_path / 'profile'}"]
    url = (out / "report.html").resolve().as_uri()
    dom = subprocess.run(["chromium", *flags, "--dump-dom", url], capture_output=True, text=True, timeout=120).stdout
    assert 'id="verdict"' in dom and "Physics check" in dom and "<video" in dom
    shot = tmp_path / "report.png"
    subprocess.run(["chromium", *flags, f"--screenshot={shot}", "--window-size=1200,1600", url],
                   capture_output=True, timeout=120)
    import imageio.v3 as iio

    img = iio.imread(shot)
    assert img.shape[0] >= 1000 and img.std() > 5  # a real page, not a blank one
    for png in out.glob("*.png"):  # every plot the page links exists and is an image
        assert iio.imread(png).ndim == 3


def _cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "humotion.pipeline.cli", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=600)


def test_cli_bad_input_exit_2(tmp_path):
    r = _cli("plan", str(tmp_path / "missing.yaml"), "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and "missing.yaml" in r.stderr
    r = _cli("plan", str(KEYFRAMES_DIR / "wave.yaml"), "--robot", "no-such-robot", "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and "no-such-robot" in r.stderr
    r = _cli("plan", str(KEYFRAMES_DIR / "wave.yaml"), "--guidance", "-1", "--out", str(tmp_path / "g"))
    assert r.returncode == 2 and "--guidance" in r.stderr and not (tmp_path / "g").exists()


def test_guidance_reaches_the_models_draws_and_the_keys_stay_given():
    from humotion.pipeline.keyframes import load_keyframes
    from humotion.pipeline.planner import synthesize

    kf = load_keyframes(KEYFRAMES_DIR / "wave.yaml")
    plain, _ = synthesize(kf, 2, "wave-right-hand", seed=0)
    guided, made_by = synthesize(kf, 2, "wave-right-hand", seed=0, guidance=2.0)
    assert made_by == "model"
    assert np.abs(plain[0].positions - guided[0].positions).max() > 1e-3
    keys = kf.to_partial_motion().mask
    for m in (plain[0], guided[0]):
        assert np.allclose(m.positions[keys], kf.to_partial_motion().positions[keys], atol=1e-5)


def test_stream_refuses_a_failed_plan_on_a_real_port(wave_plan, tmp_path):
    result, _, _ = wave_plan
    failed = Plan(result.human, result.robot_motion, {**result.validation, "passed": False, "reasons": ["constructed"]},
                  key_mask=result.key_mask, meta=result.meta)
    path = failed.save(tmp_path / "failed.npz")
    r = _cli("stream", str(path), "--port", "/dev/ttyUSB-humotion-test")
    assert r.returncode == 2 and "failed its physics check" in r.stderr
    r = _cli("stream", str(path), "--dry-run")
    assert r.returncode == 0 and "warning" in r.stderr


def test_humotion_alone_prints_help_and_exits_2():
    r = _cli()
    assert r.returncode == 2 and "COMMAND" in r.stderr
