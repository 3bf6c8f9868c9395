"""Tiny training configs for the model tests (a few steps on a tiny real subset)."""

import os
import tempfile
from pathlib import Path

from humotion.model.config import validate

# Preprocessed windows are keyed by a hash of the data settings, so tests share one cache.
CACHE = Path(tempfile.gettempdir()) / f"humotion-model-test-cache-{os.getuid()}"

TINY_DATA = {"datasets": ["cmu", "bandai2"], "max_clips_per_action": 1}
TINY_MODEL = {"channels": 16, "latent_channels": 4, "embed_dim": 8, "disc_channels": 8, "classifier_channels": 8}


def tiny_config(tmp, kind="cvae", **overrides):
    cfg = {
        "kind": kind,
        "seed": 0,
        "data": dict(TINY_DATA, cache=str(CACHE)),
        "model": dict(TINY_MODEL),
        "train": {"batch_size": 8, "lr": 1e-3, "max_steps": 6, "log_every": 2, "checkpoint_every": 3,
                  "out_dir": str(tmp / kind), "progress": False},
    }
    for section, values in overrides.items():
        if isinstance(values, dict):
            cfg[section].update(values)
        else:
            cfg[section] = values
    return validate(cfg)
