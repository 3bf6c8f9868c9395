import os
import re
from collections import OrderedDict
from pathlib import Path

import numpy as np
import pytest
import torch

from humotion.errors import ModelError
from humotion.model import checkpoint as ckpt
from humotion.model.sampling import ASSETS
from humotion.yamlfile import parse_yaml

BUNDLED = ("cvae.pt", "cvae_noaction.pt", "classifier_loss.pt", "classifier_eval.pt")


@pytest.mark.parametrize("name", BUNDLED)
def test_bundled_checkpoints_are_plain_data_with_the_model_card_hashes(name):
    path = ASSETS / name
    torch.load(path, map_location="cpu", weights_only=True)  # raises for anything but plain data
    card = (ASSETS / "MODEL_CARD.md").read_text()
    row = re.search(rf"\| `{re.escape(name)}` \| (\d+) \| `([0-9a-f]{{64}})` \|", card)
    assert row, f"{name} is not in the model card's file table"
    assert int(row[1]) == path.stat().st_size and row[2] == ckpt.sha256(path)
    assert ckpt.load(path)["format"] == ckpt.FORMAT


def test_save_turns_a_yaml_config_paths_and_numpy_into_plain_data(tmp_path):
    cfg = parse_yaml("train: {lr: 1e-3, out_dir: runs/x}\n")  # LineDicts, not dicts
    obj = {"kind": "cvae", "config": cfg, "where": Path("a/b"), "n": np.int64(3), "x": np.ones(2, np.float32),
           "state": OrderedDict(w=torch.zeros(2)), "betas": (0.5, 0.9)}
    back = ckpt.load(ckpt.save(obj, tmp_path / "c.pt"))
    assert type(back["config"]) is dict and back["config"]["train"]["lr"] == 1e-3
    assert back["where"] == "a/b" and back["n"] == 3 and torch.equal(back["x"], torch.ones(2))
    assert isinstance(back["state"], OrderedDict) and back["betas"] == (0.5, 0.9)
    with pytest.raises(TypeError, match="plain data only"):
        ckpt.save({"kind": "cvae", "f": os.getcwd.__call__}, tmp_path / "d.pt")


def test_a_checkpoint_that_is_not_a_regular_file_is_refused(tmp_path):
    with pytest.raises(ModelError, match="checkpoint not found"):
        ckpt.load(tmp_path / "missing.pt")
    with pytest.raises(ModelError, match="not a regular file"):
        ckpt.load("/dev/zero")
