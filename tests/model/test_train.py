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
