"""Batches (`humotion.retarget.batch`): the mirrored tree, resuming, the manifest, and the local
and Ray engines writing the same files (real clips from ../shared/data, cut short; real worker
processes; a real local Ray instance)."""

import csv
import json
from pathlib import Path

import pytest

from humotion.motion.io import load_motion, save_motion
from humotion.retarget.batch import (
    METRICS_FILE, TIMING_COLUMNS, BatchSettings, ClipRunner, LocalEngine, RayEngine, claim_folder, find_clips,
    is_complete,
    run_batch, staging_dir,
)

from rt_helpers import motion_from, standing

FRAMES = 20  # each real clip cut to its first 20 frames: the tests compare files, not long motions


@pytest.fixture(scope="module")
def real_tree(shared_data, tmp_path_factory):
    """Three Bandai Namco clips, cut short, in a two-level tree: a/x.npz, a/y.npz, b/c/z.npz."""
    files = sorted((shared_data / "bandai-namco-1" / "data").glob("*.bvh"))[:3]
    if len(files) < 3:
        pytest.skip("fewer than 3 Bandai Namco clips in ../shared/data")
    src = tmp_path_factory.mktemp("tree")
    for f, rel in zip(files, ("a/x.npz", "a/y.npz", "b/c/z.npz")):
        save_motion(load_motion(f).slice(0, FRAMES), src / rel)
    return src


@pytest.fixture(scope="module")
def ray_local():
    ray = pytest.importorskip("ray", reason="ray is not installed (pip install 'humotion[ray]')")
    ray.init(address="local", num_cpus=2, include_dashboard=False, logging_level="WARNING")
    yield ray
    ray.shutdown()


def _files(root: Path) -> dict[str, Path]:
    return {p.relative_to(root).as_posix(): p for p in sorted(root.rglob("*")) if p.is_file()}


def _without_timing(obj):
    """A JSON document or manifest row without its wall-clock figures."""
    if isinstance(obj, dict):
        return {k: _without_timing(v) for k, v in obj.items() if k not in (*TIMING_COLUMNS, "realtime_factor")}
    return obj


def _manifest(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def both_engines(real_tree, ray_local, tmp_path_factory):
    settings = BatchSettings(robot="humo20", check=True)
    local = run_batch(real_tree, tmp_path_factory.mktemp("local"), settings, LocalEngine(2), recursive=True,
                      progress=False)
    ray = run_batch(real_tree, tmp_path_factory.mktemp("ray"), settings, RayEngine(), recursive=True, progress=False)
    return local, ray


def test_ray_and_local_engines_write_the_same_files(both_engines):
    local, ray = both_engines
    assert [r["status"] for r in local.rows] == ["ok"] * 3 and [r["status"] for r in ray.rows] == ["ok"] * 3
    a, b = _files(local.manifest.parent), _files(ray.manifest.parent)
    assert sorted(a) == sorted(b)
    for clip in ("a/x", "a/y", "b/c/z"):
        for name in ("robot_motion.npz", "robot_motion.csv", METRICS_FILE, "validation.json"):
            assert f"{clip}/{name}" in a
    for rel, path in a.items():
        if rel.endswith((".npz", ".csv")) and rel != "manifest.csv":
            assert path.read_bytes() == b[rel].read_bytes(), rel
        elif rel.endswith(".json") and rel != "batch.json":
            assert _without_timing(json.loads(path.read_text())) == _without_timing(json.loads(b[rel].read_text())), rel
    assert [_without_timing(r) for r in _manifest(local.manifest)] == [_without_timing(r) for r in _manifest(ray.manifest)]


def test_the_manifest_holds_each_clips_metrics_and_verdict(both_engines):
    local, _ = both_engines
    rows = _manifest(local.manifest)
    assert [r["clip"] for r in rows] == ["a/x.npz", "a/y.npz", "b/c/z.npz"]
    assert [r["out"] for r in rows] == ["a/x", "a/y", "b/c/z"]
    for row in rows:
        metrics = json.loads((local.manifest.parent / row["out"] / METRICS_FILE).read_text())
        assert int(row["frames"]) == metrics["frames"] == FRAMES
        assert float(row["hand_error_mean_mm"]) == metrics["hand_error_mean_mm"]
        verdict = json.loads((local.manifest.parent / row["out"] / "validation.json").read_text())
        assert row["check"] == ("passed" if verdict["passed"] else "failed")
        assert float(row["check_max_torque_ratio"]) == verdict["max_torque_ratio"]
        assert float(row["seconds"]) > 0


def test_a_rerun_skips_complete_clips_and_redoes_cut_off_ones(real_tree, tmp_path):
    out = tmp_path / "out"
    settings = BatchSettings(robot="humo20")
    first = run_batch(real_tree, out, settings, LocalEngine(2), recursive=True, progress=False)
    assert first.count("ok") == 3
    kept = (out / "a/x/robot_motion.npz").stat().st_mtime_ns
    # a clip cut off while its files were moved in (no metrics yet), one cut off while staged
    (out / "a/y" / METRICS_FILE).unlink()
    clips = {c.rel: c for c in find_clips(real_tree, out, recursive=True)}
    staged = staging_dir(clips["b/c/z.npz"])
    staged.mkdir()
    (staged / "robot_motion.npz").write_bytes(b"half")
    assert not is_complete(clips["a/y.npz"], settings) and is_complete(clips["b/c/z.npz"], settings)
    second = run_batch(real_tree, out, settings, LocalEngine(2), recursive=True, progress=False)
    assert [r["status"] for r in second.rows] == ["skipped", "ok", "skipped"]
    assert (out / "a/x/robot_motion.npz").stat().st_mtime_ns == kept
    assert is_complete(clips["a/y.npz"], settings) and not staged.exists()
    skipped = _manifest(second.manifest)[0]
    assert skipped["check"] == "not run" and skipped["check_max_torque_ratio"] == ""
    assert float(skipped["hand_error_mean_mm"]) == first.rows[0]["hand_error_mean_mm"]
    # asking for the check later makes every clip incomplete until its verdict is written
    assert not is_complete(clips["a/x.npz"], BatchSettings(robot="humo20", check=True))


def test_a_cut_off_clip_is_never_complete_and_a_failed_one_leaves_no_outputs(tmp_path):
    src = tmp_path / "src"
    save_motion(motion_from(standing(10)), src / "still.npz")
    (src / "broken.bvh").write_text("HIERARCHY\nROOT hips\n{\n")
    settings = BatchSettings(robot="humo20")
    clips = {c.rel: c for c in find_clips(src, tmp_path / "out")}
    runner = ClipRunner(settings)
    still = clips["still.npz"]
    motion = load_motion(still.path)
    runner.write(motion, staging_dir(still))  # staged, not moved in: as if the run stopped here
    assert not is_complete(still, settings)
    row = runner.run(clips["broken.bvh"])
    assert row["status"] == "failed" and "broken.bvh" in row["error"]
    assert not Path(clips["broken.bvh"].out).exists() and not staging_dir(clips["broken.bvh"]).exists()
    row = runner.run(still)
    assert row["status"] == "ok" and is_complete(still, settings) and not staging_dir(still).exists()
    assert row["frames"] == 10 and row["check"] == "not run"


def test_find_clips_mirrors_the_tree(tmp_path):
    src = tmp_path / "src"
    for rel in ("top.bvh", "a/walk.bvh", "a/walk.npz", "a/b/run.txt", ".hidden/x.bvh", "a/notes.md", "out/o.npz"):
        (src / rel).parent.mkdir(parents=True, exist_ok=True)
        (src / rel).write_text("")
    out = src / "out"
    flat = find_clips(src, out)
    assert [c.rel for c in flat] == ["top.bvh"]
    tree = find_clips(src, out, recursive=True)
    assert [(c.rel, c.dest) for c in tree] == [
        ("a/b/run.txt", "a/b/run"), ("a/walk.bvh", "a/walk_bvh"), ("a/walk.npz", "a/walk_npz"), ("top.bvh", "top")]
    assert all(Path(c.path).is_absolute() and Path(c.out) == out.resolve() / c.dest for c in tree)
    assert tree[0].source == str(src / "a/b/run.txt")


def test_a_folder_made_with_other_settings_is_refused(tmp_path):
    from humotion.errors import InputError

    claim_folder(tmp_path, BatchSettings(robot="humo20"), "src")
    claim_folder(tmp_path, BatchSettings(robot="humo20", check=True), "src")  # the check may be added later
    with pytest.raises(InputError, match="playback=False"):
        claim_folder(tmp_path, BatchSettings(robot="humo20", playback=True), "src")
    with pytest.raises(InputError, match="robot='humo20'"):
        claim_folder(tmp_path, BatchSettings(robot="op3"), "src")
