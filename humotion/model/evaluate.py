"""``humotion evaluate``: the seed paper's metrics on the test split, with baselines.

* Completion: a centred 30-frame gap in each 64-frame test window; MPJPE (mm, world frame,
  over the gap's frames and the joints the source has) of the best of ``samples`` draws.
  Baseline: per-joint linear interpolation across the gap.
* Generation from the first 10 frames, with the window's action label: FID_g (all windows),
  FID_a (mean per-class FID over classes with >= 5 test windows), IS, Diversity (mean
  per-feature standard deviation over the draws of one input) and action accuracy, all from
  an *independently* trained ST-GCN classifier's last-layer features / scores. Also the
  accuracy when asked for a different label than the window's (action control).
  Baselines: last-pose hold, the model without labels, real test windows, and real-vs-real
  FID (train vs test features) as the floor.
"""

from __future__ import annotations

import time
import warnings
from pathlib import Path

import numpy as np
import torch
from scipy import linalg

from humotion.errors import ModelError
from humotion.model import checkpoint as ckpt
from humotion.model.data import load_windows, to_tensor
from humotion.model.features import anchor, to_features
from humotion.model.networks import classifier_from_config
from humotion.model.sampling import ASSETS, MotionModel, load_model
from humotion.model.train import norm_from_dict
from humotion.motion.masks import completion_mask, prediction_mask

GAP = 30
PREFIX = 10
GEN_SAMPLES = 5
MIN_CLASS_WINDOWS = 5


class EvalClassifier:
    """The independent classifier: world windows -> (features (N, C), probabilities (N, A))."""

    def __init__(self, path):
        c = ckpt.load(path)
        if c["kind"] != "classifier":
            raise ModelError(f"{path}: not a classifier checkpoint")
        self.actions = list(c["actions"])
        self.norm = norm_from_dict(c["normalizer"])
        self.net = classifier_from_config(c["config"]["model"], len(self.actions))
        self.net.load_state_dict(c["state"])
        self.net.eval()

    @torch.no_grad()
    def __call__(self, positions: np.ndarray, known: np.ndarray, batch: int = 256):
        """positions (N, T, J, 3) world; known (N, T, J) joints the source has (others are
        hidden from the classifier, as in its training data)."""
        feats, probs = [], []
        for s in range(0, len(positions), batch):
            fs, ks = [], []
            for p, k in zip(positions[s:s + batch], known[s:s + batch]):
                f, kk = to_features(p, k, anchor(p, k), root="position")
                fs.append(f); ks.append(kk)
            x, m = to_tensor(np.stack(fs), np.stack(ks), self.norm)
            h = self.net.features(x)
            feats.append(h.numpy().astype(np.float64))
            probs.append(torch.softmax(self.net.fc(h), dim=1).numpy().astype(np.float64))
        return np.concatenate(feats), np.concatenate(probs)


def fid(a: np.ndarray, b: np.ndarray) -> float:
    """Frechet distance between Gaussians fitted to feature sets a (N, C) and b (M, C)."""
    mu1, mu2 = a.mean(0), b.mean(0)
    s1, s2 = np.cov(a, rowvar=False), np.cov(b, rowvar=False)
    with warnings.catch_warnings():  # few samples per class give singular covariances
        warnings.simplefilter("ignore")
        covmean = linalg.sqrtm(s1 @ s2)
        if not np.isfinite(covmean).all():  # regularise (as pytorch-fid does)
            eps = 1e-6 * np.eye(len(mu1))
            covmean = linalg.sqrtm((s1 + eps) @ (s2 + eps))
    covmean = np.real(covmean)
    return float(((mu1 - mu2) ** 2).sum() + np.trace(s1 + s2 - 2.0 * covmean))


def inception_score(probs: np.ndarray) -> float:
    py = probs.mean(0, keepdims=True)
    kl = (probs * (np.log(probs + 1e-12) - np.log(py + 1e-12))).sum(1)
    return float(np.exp(kl.mean()))


def fid_per_class(real_f, real_y, gen_f, gen_y) -> float:
    vals = [fid(real_f[real_y == c], gen_f[gen_y == c]) for c in np.unique(real_y)
            if (real_y == c).sum() >= MIN_CLASS_WINDOWS and (gen_y == c).sum() >= MIN_CLASS_WINDOWS]
    return float(np.mean(vals)) if vals else float("nan")


def linear_interpolation(positions: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Per-joint linear interpolation of one window (T, J, 3) across the frames its mask
    (T, J) leaves out (held before the first / after the last given frame)."""
    T, J, _ = positions.shape
    out = positions.astype(np.float32).copy()
    t = np.arange(T)
    for j in range(J):
        g = np.flatnonzero(mask[:, j])
        if g.size == 0:
            continue
        for k in range(3):
            out[:, j, k] = np.interp(t, g, positions[g, j, k])
    return np.where(mask[..., None], positions, out)


def last_pose_hold(positions: np.ndarray, k: int) -> np.ndarray:
    """(N, T, J, 3) windows with every frame from ``k`` on replaced by frame k - 1."""
    out = positions.copy()
    out[:, k:] = positions[:, k - 1:k]
    return out


def mpjpe_mm(pred: np.ndarray, gt: np.ndarray, weight: np.ndarray) -> np.ndarray:
    """pred (..., T, J, 3), gt (T, J, 3), weight (T, J) {0,1} -> (...) mean error in mm."""
    err = np.linalg.norm(pred - gt, axis=-1)
    return 1000.0 * (err * weight).sum(axis=(-1, -2)) / max(weight.sum(), 1)


def _completion(model: MotionModel, ws, idx, samples: int, seed: int, temperature: float = 1.0) -> dict:
    T, J = ws.known.shape[1:]
    gap = completion_mask(T, J, GAP)
    gen = torch.Generator().manual_seed(seed)
    best, single = [], []
    for i in idx:
        m = gap & ws.known[i]
        weight = (~gap & ws.known[i]).astype(np.float64)
        pos = np.repeat(ws.positions[i][None], samples, 0)
        code = model.action_code(model.actions[ws.actions[i]]) if model.uses_actions else None
        codes = None if code is None else code[None].expand(samples, -1)
        out = model.complete_windows(pos, np.repeat(m[None], samples, 0), codes, gen, temperature)
        e = mpjpe_mm(out, ws.positions[i], weight)
        best.append(e.min()); single.append(e[0])
    return {"mpjpe_best": float(np.mean(best)), "mpjpe_single": float(np.mean(single))}


def _generate(model: MotionModel, ws, idx, labels: np.ndarray, seed: int, batch: int = 40,
              temperature: float = 1.0) -> np.ndarray:
    """(len(idx), GEN_SAMPLES, T, J, 3) continuations of the first PREFIX frames."""
    T, J = ws.known.shape[1:]
    pm = prediction_mask(T, J, PREFIX)
    gen = torch.Generator().manual_seed(seed)
    out = []
    for s in range(0, len(idx), batch):
        chunk = idx[s:s + batch]
        pos = np.repeat(ws.positions[chunk], GEN_SAMPLES, 0)
        mask = np.repeat(pm[None] & ws.known[chunk], GEN_SAMPLES, 0)
        codes = None
        if model.uses_actions:
            codes = torch.stack([model.action_code(model.actions[a]) for a in np.repeat(labels[s:s + batch], GEN_SAMPLES)])
        out.append(model.complete_windows(pos, mask, codes, gen, temperature).reshape(len(chunk), GEN_SAMPLES, T, J, 3))
    return np.concatenate(out)


def _generation_metrics(cl: EvalClassifier, gen: np.ndarray, known: np.ndarray, labels: np.ndarray,
                        real_f: np.ndarray, real_y: np.ndarray) -> dict:
    N, S = gen.shape[:2]
    f, p = cl(gen.reshape(N * S, *gen.shape[2:]), np.repeat(known, S, 0))
    y = np.repeat(labels, S)
    div = f.reshape(N, S, -1).std(axis=1).mean() if S > 1 else 0.0
    return {"fid_g": fid(real_f, f), "fid_a": fid_per_class(real_f, real_y, f, y), "is": inception_score(p),
            "diversity": float(div), "accuracy": float((p.argmax(1) == y).mean())}


def _subset(n: int, max_windows: int | None, seed: int) -> np.ndarray:
    if max_windows is None or max_windows >= n:
        return np.arange(n)
    return np.sort(np.random.default_rng(seed).choice(n, max_windows, replace=False))


def _swap_labels(labels: np.ndarray, present: np.ndarray, seed: int) -> np.ndarray:
    """For each window another label among those with test windows (action control)."""
    rng = np.random.default_rng(seed + 1)
    out = labels.copy()
    for i, a in enumerate(labels):
        choices = present[present != a]
        out[i] = rng.choice(choices) if choices.size else a
    return out


def evaluate(checkpoint=None, noaction=None, classifier=None, max_windows: int | None = None,
             samples: int = 50, seed: int = 0, progress: bool = True, temperature: float = 1.0) -> dict:
    """All metrics as a nested dict (see the module docstring); ``temperature`` for the CVAEs' draws."""
    torch.manual_seed(seed)
    t0 = time.time()
    model = load_model(checkpoint)
    noaction_path = Path(noaction) if noaction else ASSETS / "cvae_noaction.pt"
    model_na = load_model(noaction_path) if noaction_path.is_file() else None
    cl = EvalClassifier(classifier or ASSETS / "classifier_eval.pt")
    if cl.actions != model.actions:
        raise ModelError("the evaluation classifier and the model know different action labels")
    data_cfg = dict(model.config["data"], cache=None)
    test = load_windows(data_cfg, "test", model.actions, "position", stride=32)
    idx = _subset(len(test), max_windows, seed)
    say = print if progress else (lambda *a, **k: None)
    say(f"evaluating on {len(idx)} of {len(test)} test windows ({samples} samples for completion)")
    real_f, real_p = cl(test.positions[idx], test.known[idx])
    real_y = test.actions[idx]
    train = load_windows(data_cfg, "train", model.actions, "position", stride=32)
    train_f, _ = cl(train.positions, train.known)
    res: dict = {
        "windows": int(len(idx)), "samples": samples, "gap": GAP, "prefix": PREFIX, "gen_samples": GEN_SAMPLES,
        "checkpoint": str(model.path),
        "real": {"fid_g_train_vs_test": fid(train_f, real_f), "fid_a_train_vs_test": fid_per_class(real_f, real_y, train_f, train.actions),
                 "is": inception_score(real_p), "accuracy": float((real_p.argmax(1) == real_y).mean())},
    }
    # completion
    T, J = test.known.shape[1:]
    gap = completion_mask(T, J, GAP)
    lin = [mpjpe_mm(linear_interpolation(test.positions[i], gap & test.known[i]), test.positions[i],
                    (~gap & test.known[i]).astype(np.float64)) for i in idx]
    res["completion"] = {"linear_interpolation": float(np.mean(lin))}
    res["completion"]["model"] = _completion(model, test, idx, samples, seed, temperature)
    say(f"  completion done ({time.time() - t0:.0f} s)")
    if model_na is not None:
        res["completion"]["noaction"] = _completion(model_na, test, idx, samples, seed, temperature)
    # generation from the first frames
    labels = test.actions[idx]
    hold = last_pose_hold(test.positions[idx], PREFIX)[:, None]
    res["generation"] = {
        "last_pose_hold": _generation_metrics(cl, hold, test.known[idx], labels, real_f, real_y),
        "model": _generation_metrics(cl, _generate(model, test, idx, labels, seed, temperature=temperature), test.known[idx],
                                     labels, real_f, real_y),
    }
    res["generation"]["last_pose_hold"]["diversity"] = 0.0
    swapped = _swap_labels(labels, np.unique(labels), seed)
    g_sw = _generate(model, test, idx, swapped, seed + 2, temperature=temperature)
    res["generation"]["model"]["accuracy_other_label"] = _generation_metrics(cl, g_sw, test.known[idx], swapped, real_f, real_y)["accuracy"]
    if model_na is not None:
        res["generation"]["noaction"] = _generation_metrics(cl, _generate(model_na, test, idx, labels, seed, temperature=temperature),
                                                            test.known[idx], labels, real_f, real_y)
    res["seconds"] = round(time.time() - t0, 1)
    say(f"  generation done ({res['seconds']:.0f} s)")
    return res


def format_table(r: dict) -> str:
    """Markdown tables of an ``evaluate`` result."""
    c, g = r["completion"], r["generation"]
    lines = [f"Test windows: {r['windows']}; completion gap {r['gap']} frames, best of {r['samples']}; "
             f"generation from {r['prefix']} frames, {r['gen_samples']} draws per window.", "",
             "| Completion | MPJPE best-of-N (mm) | MPJPE one draw (mm) |", "|---|---|---|",
             f"| linear interpolation | {c['linear_interpolation']:.1f} | {c['linear_interpolation']:.1f} |",
             f"| CVAE w/ action | {c['model']['mpjpe_best']:.1f} | {c['model']['mpjpe_single']:.1f} |"]
    if "noaction" in c:
        lines.append(f"| CVAE w/o action | {c['noaction']['mpjpe_best']:.1f} | {c['noaction']['mpjpe_single']:.1f} |")
    lines += ["", "| Generation | FID_g | FID_a | IS | Diversity | action acc. |", "|---|---|---|---|---|---|"]
    real = r["real"]
    lines.append(f"| real test windows (train vs test FID) | {real['fid_g_train_vs_test']:.2f} | {real['fid_a_train_vs_test']:.2f} | {real['is']:.2f} | - | {real['accuracy']:.3f} |")
    names = {"last_pose_hold": "last-pose hold", "noaction": "CVAE w/o action", "model": "CVAE w/ action"}
    for key in ("last_pose_hold", "noaction", "model"):
        if key in g:
            m = g[key]
            lines.append(f"| {names[key]} | {m['fid_g']:.2f} | {m['fid_a']:.2f} | {m['is']:.2f} | {m['diversity']:.3f} | {m['accuracy']:.3f} |")
    if "accuracy_other_label" in g["model"]:
        lines += ["", f"Action control: asked for a label other than the window's own, the classifier "
                  f"finds the requested label in {g['model']['accuracy_other_label']:.3f} of the draws."]
    return "\n".join(lines)
