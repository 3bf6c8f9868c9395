import numpy as np
import yaml
from model_helpers import tiny_config

from humotion.pipeline.cli import EXIT_BAD_INPUT, main


def test_sample_cli_writes_samples_keeping_the_keys(tiny_models, tmp_path, shared_data):
    from humotion.motion.datasets import index_clips, load_clip
    from humotion.motion.preprocess import resample

    clip = next(c for c in index_clips(shared_data, datasets=("bandai2",)) if c.action == "walk")
    m = resample(load_clip(clip), 25.0).slice(0, 50)
    mask = np.zeros((50, 21), bool)
    mask[:10] = mask[40:] = True
    mask &= m.mask
    src = tmp_path / "partial.npz"
    np.savez(src, positions=np.where(mask[..., None], m.positions, 0), mask=mask, fps=25.0)
    out = tmp_path / "out.npz"
    assert main(["sample", str(src), "-o", str(out), "-n", "3", "--action", "walk", "--seed", "1",
                 "--checkpoint", str(tiny_models["cvae"])]) == 0
    z = np.load(out)
    assert z["positions"].shape == (3, 50, 21, 3)
    assert np.array_equal(z["positions"][:, mask], np.repeat(m.positions[mask][None], 3, 0))
    assert main(["sample", str(src), "-o", str(out), "--action", "moonwalk",
                 "--checkpoint", str(tiny_models["cvae"])]) == EXIT_BAD_INPUT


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
