"""Issue 12, the residual recipe's short-run regressions (docs/model.md, 2026-12-24): a fresh
residual model must *be* the world-space linear interpolation, relabelling must spare the
windows whose motion is mostly given, and the prior-fit term must train the prior only."""

from types import SimpleNamespace

import numpy as np
import torch

from humotion.model.config import validate
from humotion.model.evaluate import linear_interpolation
from humotion.model.networks import interpolate_given
from humotion.model.sampling import MotionModel
from humotion.model.train import _CVAETrainer
from humotion.motion.masks import completion_mask

TINY = {"channels": 16, "latent_channels": 4, "embed_dim": 8, "disc_channels": 8, "concat_condition": False,
        "residual": True}


def test_interpolate_given_bridges_held_channels_by_a_constant():
    x = torch.zeros(1, 4, 7)
    m = torch.zeros(1, 4, 7)
    x[0, :, 2], x[0, :, 5], m[0, :, [2, 5]] = 4.0, 10.0, 1.0
    out = interpolate_given(x, m, hold_channels=3)
    assert torch.allclose(out[0, :3], torch.tensor([4.0, 4, 4, 7, 7, 10, 10]).expand(3, 7))
    assert torch.allclose(out[0, 3], torch.tensor([4.0, 4, 4, 6, 8, 10, 10]))  # other channels: the ramp


def _fresh_residual_model(residual_root: str) -> MotionModel:
    torch.manual_seed(0)
    cfg = validate({"model": dict(TINY, residual_root=residual_root)})
    from humotion.model.networks import cvae_from_config

    net = cvae_from_config(cfg["model"], 2)
    rng = np.random.default_rng(0)
    norm = {"mean": torch.from_numpy(rng.normal(0, 0.1, 63).astype(np.float32)),
            "std": torch.from_numpy(rng.uniform(0.05, 0.5, 63).astype(np.float32))}
    return MotionModel({"kind": "cvae", "config": cfg, "actions": ["a", "b"], "normalizer": norm,
                        "state": net.state_dict()})


def _walk(T=64, J=21, seed=1):
    """A figure walking along a curve with an accelerating pelvis and swinging limbs."""
    rng = np.random.default_rng(seed)
    t = np.arange(T)[:, None]
    pelvis = np.stack([0.02 * t[:, 0] + 0.0004 * t[:, 0] ** 2, 0.3 * np.sin(t[:, 0] / 9.0), 0.9 + 0.02 * np.sin(t[:, 0] / 3.0)], 1)
    offsets = rng.normal(0, 0.3, (J, 3))
    offsets[0] = 0
    offsets[1], offsets[4] = [0, 0.1, 0], [0, -0.1, 0]  # hips: a heading
    swing = 0.05 * np.sin(t[:, :, None] / 4.0 + rng.uniform(0, 6, (1, J, 1)))
    return (pelvis[:, None] + offsets[None] + swing).astype(np.float32)


def test_fresh_residual_model_with_constant_root_is_world_linear_interpolation():
    pos = _walk()
    mask = completion_mask(64, 21, 30)
    lin = linear_interpolation(pos, mask)
    err = {}
    for mode in ("linear", "constant"):
        model = _fresh_residual_model(mode)
        model.rigid = False  # the network's own output: interpolated joints do not keep their bones
        model.smoothing = 0.0  # and unfiltered: a low-pass mixes the given frames' curves into the gap's ends
        out = model.complete_windows(pos[None], mask[None], torch.eye(2)[:1])[0]
        err[mode] = float(np.abs(out - lin).max())
    assert err["constant"] < 1e-4, err
    assert err["linear"] > 1e-3, err  # a ramp of the edge velocities bends the pelvis path


def _labels_of(share, max_given, relabel=1.0, B=6):
    ns = SimpleNamespace(use_actions=True, cfg={"train": {"label_dropout": 0.0, "relabel": relabel,
                                                          "relabel_max_given": max_given}},
                         sampler=SimpleNamespace(rng=np.random.default_rng(0), last_idx=np.arange(B)),
                         train_ws=SimpleNamespace(datasets=np.zeros(B, int)), same_set=[np.arange(3)])
    a = torch.eye(3)[torch.tensor([0, 1, 2, 0, 1, 2])]
    return _CVAETrainer._labels(ns, a, torch.tensor(share))


def test_relabelling_spares_windows_whose_motion_is_mostly_given():
    share = [0.05, 0.9, 0.2, 0.6, 0.0, 0.95]
    act, gen_act, relabelled = _labels_of(share, 0.25)
    assert relabelled.tolist() == [1.0, 0.0, 1.0, 0.0, 1.0, 0.0]
    assert torch.equal(gen_act[relabelled == 0], act[relabelled == 0])
    assert (gen_act[relabelled == 1].argmax(1) != act[relabelled == 1].argmax(1)).all()
    _, _, every = _labels_of(share, 1.0)  # the default: any window
    assert every.tolist() == [1.0] * 6


def test_prior_fit_term_trains_the_prior_only(tmp_path, shared_data):
    from model_helpers import tiny_config

    cfg = tiny_config(tmp_path, model=dict(TINY, actions=False))
    cfg["loss"].update(reduction="sample", lambda_prior=5.0, beta_schedule="cyclical", beta_steps=100)
    trainer = _CVAETrainer(cfg, 0, 1, torch.device("cpu"), tmp_path / "cvae", fresh=True, quiet=True)
    x, valid, m, a, idx = trainer.sampler()
    trainer.sampler.last_idx = idx
    terms, *_ = trainer.compute_terms(x, valid, m, a)
    assert terms["prior"].item() > 0
    trainer.gen.zero_grad()
    terms["prior"].backward()
    grads = {n: p.grad for n, p in trainer.gen.named_parameters()}
    assert all(g is None or not g.any() for n, g in grads.items() if n.startswith(("encoder_b.", "decoder.")))
    assert grads["encoder_a.to_latent.weight"].abs().sum() > 0
    assert torch.allclose(terms["prior"], terms["kl_g"])  # the same KL(q || p), its gradient on p alone


def test_relabel_term_has_its_own_weight_defaulting_to_lambda_c():
    import pytest

    from humotion.errors import ConfigError
    from humotion.model.losses import generator_objective

    one = torch.tensor(1.0)
    terms = {"kl_g": one, "kl_p": one, "ad_r": one, "ad_g": one, "m_r": one, "m_g": one, "c": one,
             "relabel": torch.tensor(7.0)}
    lam = {"lambda_kl": 0.0, "lambda_ad": 0.0, "lambda_m": 0.0, "lambda_c": 2.0, "mu": 0.5, "lambda_relabel": None}
    assert generator_objective(terms, lam).item() == pytest.approx(2.0 + 14.0)  # as before: c and relabel, lambda_c
    assert generator_objective(terms, dict(lam, lambda_relabel=0.1)).item() == pytest.approx(2.0 + 0.7)
    with pytest.raises(ConfigError, match="lambda_relabel"):
        validate({"loss": {"lambda_relabel": -1}})
