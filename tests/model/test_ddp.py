"""Multi-process training under torchrun: 2 CPU processes, gloo backend, DistributedDataParallel."""

import os
import subprocess
import sys

import numpy as np
import yaml
from model_helpers import tiny_config

from humotion.model import checkpoint as ckpt
from humotion.model import load_model


def test_ddp_two_cpu_processes_on_gloo(tmp_path, shared_data):
    cfg = tiny_config(tmp_path, model={"actions": False}, train={"max_steps": 3, "batch_size": 4, "log_every": 1})
    path = tmp_path / "ddp.yaml"
    path.write_text(yaml.safe_dump(cfg))
    env = dict(os.environ, OMP_NUM_THREADS="1")
    cmd = [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node=2", "-m",
           "humotion.pipeline.cli", "train", "--config", str(path)]
    run = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=240)
    assert run.returncode == 0, run.stderr[-3000:]
    state = ckpt.load(tmp_path / "cvae" / "last.pt")
    assert state["world_size"] == 2 and state["step"] == 3
    model = load_model(tmp_path / "cvae" / "model.pt")
    assert not model.uses_actions
    rows = (tmp_path / "cvae" / "log.csv").read_text().strip().splitlines()
    assert len(rows) == 4  # header + 3 steps, written by rank 0 only
    assert np.isfinite([float(v) for v in rows[-1].split(",")]).all()
