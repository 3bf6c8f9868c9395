import csv

import numpy as np
import pytest
import torch

from humotion.errors import ConfigError
from humotion.model import checkpoint as ckpt
from humotion.model.train import _CVAETrainer, train

from model_helpers import tiny_config


def _losses(path, key):
    with open(path) as f:
        return [float(r[key]) for r in csv.DictReader(f)]


def test_every_loss_term_is_finite_on_real_data(tmp_path, tiny_models):
    cfg = tiny_config(tmp_path, train={"classifier": str(tiny_models["classifier"])})
    trainer = _CVAETrainer(cfg, 0, 1, torch.device("cpu"), tmp_path / "cvae", fresh=True, quiet=True)
    terms = trainer.train_step()
    assert set(terms) >= {"loss", "d", "kl_g", "kl_p", "m_r", "m_g", "ad_g", "ad_r", "c"}
    assert all(np.isfinite(v) for v in terms.values()), terms


def test_short_training_lowers_the_loss(tiny_models):
    log = tiny_models["noaction"].parent / "log.csv"  # 40 steps of the tiny no-action CVAE
    rec = _losses(log, "m_r")
    total = _losses(log, "loss")
    assert len(rec) == 40
    assert np.mean(rec[-10:]) < 0.8 * np.mean(rec[:10])
    assert np.mean(total[-10:]) < np.mean(total[:10])


def test_classifier_training_lowers_cross_entropy(tiny_models):
    ce = _losses(tiny_models["classifier"].parent / "log.csv", "ce")
    assert len(ce) == 30 and np.mean(ce[-10:]) < np.mean(ce[:10])


def test_checkpoints_resume_and_export(tmp_path, shared_data):
    cfg = tiny_config(tmp_path, model={"actions": False}, train={"max_steps": 4, "checkpoint_every": 2})
    export = train(cfg, quiet=True)
    state = ckpt.load(tmp_path / "cvae" / "last.pt")
    assert state["step"] == 4
    cfg["train"]["max_steps"] = 7
    train(cfg, quiet=True)  # resumes at step 4
    assert ckpt.load(tmp_path / "cvae" / "last.pt")["step"] == 7
    steps = _losses(tmp_path / "cvae" / "log.csv", "step")
    assert steps == [2, 4, 6]
    exp = ckpt.load(export)
    assert exp["kind"] == "cvae" and not any(k.startswith("encoder_b.") for k in exp["state"])
    assert not list(tmp_path.glob("cvae/.*.tmp"))  # atomic writes leave no temp files


def test_seeded_runs_repeat(tmp_path, shared_data):
    a = train(tiny_config(tmp_path / "a", model={"actions": False}, train={"max_steps": 3}), quiet=True)
    b = train(tiny_config(tmp_path / "b", model={"actions": False}, train={"max_steps": 3}), quiet=True)
    sa, sb = ckpt.load(a)["state"], ckpt.load(b)["state"]
    assert all(torch.equal(sa[k], sb[k]) for k in sa)


def test_action_model_needs_a_classifier(tmp_path, shared_data):
    with pytest.raises(ConfigError) as e:
        train(tiny_config(tmp_path), quiet=True)
    assert e.value.field == "train.classifier"


def test_resume_after_a_crash_does_not_repeat_logged_steps(tmp_path, shared_data):
    """A run that died after logging steps 5 and 6 but before its step-6 checkpoint resumes
    from step 4: the log keeps one row per step."""
    import shutil

    cfg = tiny_config(tmp_path, model={"actions": False},
                      train={"max_steps": 4, "checkpoint_every": 2, "log_every": 1})
    train(cfg, quiet=True)
    last = tmp_path / "cvae" / "last.pt"
    shutil.copy(last, tmp_path / "step4.pt")
    cfg["train"]["max_steps"] = 6
    train(cfg, quiet=True)
    shutil.copy(tmp_path / "step4.pt", last)  # the step-6 checkpoint never made it to disk
    cfg["train"]["max_steps"] = 8
    train(cfg, quiet=True)
    assert _losses(tmp_path / "cvae" / "log.csv", "step") == [1, 2, 3, 4, 5, 6, 7, 8]


def test_a_resume_checkpoint_whose_pickle_runs_code_is_refused(tmp_path, shared_data):
    import os

    from humotion.errors import ModelError

    marker = tmp_path / "ran"

    class RunsCode:
        def __reduce__(self):
            return os.system, (f"touch {marker}",)

    cfg = tiny_config(tmp_path, model={"actions": False})
    (tmp_path / "cvae").mkdir()
    torch.save({"kind": "cvae", "state": RunsCode()}, tmp_path / "cvae" / "last.pt")
    with pytest.raises(ModelError, match="would run code"):
        train(cfg, quiet=True)
    assert not marker.exists()
