import numpy as np
import yaml
from model_helpers import tiny_config

from humotion.pipeline.cli import EXIT_BAD_INPUT, main


def _walk_partial(path, shared_data, frames: int, given: int):
    """A Bandai 2 walk's first ``frames`` frames at 25 fps with its first and last ``given``
    frames given, written to ``path``; returns (motion, mask)."""
    from humotion.motion.datasets import index_clips, load_clip
    from humotion.motion.preprocess import resample

    clip = next(c for c in index_clips(shared_data, datasets=("bandai2",)) if c.action == "walk")
    m = resample(load_clip(clip), 25.0).slice(0, frames)
    mask = np.zeros((frames, 21), bool)
    mask[:given] = mask[frames - given:] = True
    mask &= m.mask
    np.savez(path, positions=np.where(mask[..., None], m.positions, 0), mask=mask, fps=25.0)
    return m, mask


def test_sample_cli_writes_samples_keeping_the_keys(tiny_models, tmp_path, shared_data):
    src = tmp_path / "partial.npz"
    m, mask = _walk_partial(src, shared_data, 50, 10)
    out = tmp_path / "out.npz"
    assert main(["sample", str(src), "-o", str(out), "-n", "3", "--action", "walk", "--seed", "1",
                 "--checkpoint", str(tiny_models["cvae"])]) == 0
    z = np.load(out)
    assert z["positions"].shape == (3, 50, 21, 3)
    assert np.array_equal(z["positions"][:, mask], np.repeat(m.positions[mask][None], 3, 0))
    assert main(["sample", str(src), "-o", str(out), "--action", "moonwalk",
                 "--checkpoint", str(tiny_models["cvae"])]) == EXIT_BAD_INPUT


def test_sample_cli_smoothing_is_checked_and_zero_gives_the_networks_frames(tiny_models, tmp_path, shared_data, capsys):
    src = tmp_path / "partial.npz"
    _, mask = _walk_partial(src, shared_data, 64, 19)
    runs = {}
    for s in ("0", "0.06", "0.2"):
        out = tmp_path / f"s{s}.npz"
        assert main(["sample", str(src), "-o", str(out), "-n", "2", "--seed", "3", "--smoothing", s,
                     "--checkpoint", str(tiny_models["cvae"])]) == 0
        runs[s] = np.load(out)["positions"]
    jerk = {s: np.abs(np.diff(p[:, 19:45], 2, axis=1)).mean() for s, p in runs.items()}
    assert jerk["0.2"] < jerk["0.06"] < jerk["0"]
    assert all(np.array_equal(p[:, mask], runs["0"][:, mask]) for p in runs.values())
    for bad in ("-0.1", "nan", "2"):
        out = tmp_path / "bad.npz"
        assert main(["sample", str(src), "-o", str(out), "--smoothing", bad,
                     "--checkpoint", str(tiny_models["cvae"])]) == EXIT_BAD_INPUT
        assert "--smoothing" in capsys.readouterr().err and not out.exists()


def test_train_cli_rejects_a_bad_config(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({"model": {"chanels": 3}}))
    assert main(["train", "--config", str(bad)]) == EXIT_BAD_INPUT
    assert "model.chanels" in capsys.readouterr().err


def test_train_cli_overrides(tmp_path, shared_data):
    cfg = tiny_config(tmp_path, model={"actions": False})
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(cfg))
    assert main(["train", "--config", str(path), "--max-steps", "2", "--out-dir", str(tmp_path / "o")]) == 0
    assert (tmp_path / "o" / "model.pt").is_file()


def test_sample_cli_lists_actions(tiny_models, capsys):
    assert main(["sample", "--list-actions", "--checkpoint", str(tiny_models["cvae"])]) == 0
    assert "walk" in capsys.readouterr().out.split()
    assert main(["sample", "--checkpoint", str(tiny_models["cvae"])]) == EXIT_BAD_INPUT


def test_sample_cli_out_and_fps_resample_a_30_fps_input(tiny_models, tmp_path, shared_data):
    from humotion.motion.datasets import index_clips, load_clip

    clip = next(c for c in index_clips(shared_data, datasets=("bandai2",)) if c.action == "walk")
    m = load_clip(clip).slice(0, 60)  # 30 fps
    mask = np.zeros((60, 21), bool)
    mask[:12] = mask[48:] = True
    mask &= m.mask
    src = tmp_path / "p30.npz"
    np.savez(src, positions=np.where(mask[..., None], m.positions, 0), mask=mask, fps=30.0)
    out = tmp_path / "o.npz"
    assert main(["sample", str(src), "--out", str(out), "-n", "2", "--fps", "30", "--guidance", "2",
                 "--action", "walk", "--checkpoint", str(tiny_models["cvae"])]) == 0
    z = np.load(out)
    assert float(z["fps"]) == 30.0 and z["positions"].shape[:2] == (2, 59)
    assert main(["sample", str(src), "--out", str(out), "--fps", "0",
                 "--checkpoint", str(tiny_models["cvae"])]) == EXIT_BAD_INPUT
