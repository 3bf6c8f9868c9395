"""Tiny models trained for a few steps on a tiny real subset, shared by the model tests."""

import pytest
import torch
from model_helpers import tiny_config

from humotion.model.train import train

torch.set_num_threads(1)  # the machine is shared; one thread is also the fastest for tiny nets


@pytest.fixture(scope="session")
def tiny_models(tmp_path_factory, shared_data):
    """Paths of a tiny loss classifier, eval classifier, CVAE and no-action CVAE."""
    tmp = tmp_path_factory.mktemp("tiny")
    cls = train(tiny_config(tmp, "classifier", train={"max_steps": 30, "log_every": 1}), quiet=True)
    cls_eval = train(tiny_config(tmp, "classifier", seed=3, train={"out_dir": str(tmp / "cls_eval")}), quiet=True)
    cvae = train(tiny_config(tmp, "cvae", train={"classifier": str(cls)}), quiet=True)
    na = train(tiny_config(tmp, "cvae", model={"actions": False},
                           train={"out_dir": str(tmp / "noaction"), "max_steps": 40, "log_every": 1}), quiet=True)
    return {"tmp": tmp, "classifier": cls, "classifier_eval": cls_eval, "cvae": cvae, "noaction": na}
