"""``humotion evaluate``: the seed paper's metrics on the test split, with baselines.

* Completion: a centred 30-frame gap in each 64-frame test window; MPJPE (mm, world frame,
  over the gap's frames and the joints the source has) of the best of ``samples`` draws and
  of one draw, overall and per class, beside per-joint linear interpolation across the gap;
  bone-length deviation, feet > 2 cm below the floor and acceleration of the filled frames
  (one draw) beside the same figures of the real frames (:mod:`humotion.model.kinematics`).
  Run on the standard test split and, for a model trained with ``data.holdout_styles``, on
  the style-disjoint split (the held-out Bandai 1 styles), with the style / standard ratio both
  plain and over the same classes of the same dataset (:func:`matched_style_ratio`).
* Generation from the first 10 frames, with the window's action label: FID_g against the
  *train* windows (the test windows' own first frames are given, so they are no fair
  reference), FID_a (mean per-class FID over classes with >= 30 windows in both sets), IS,
  Diversity (the paper's: mean per-feature standard deviation over the draws of one input)
  and the same divided by the real windows' spread, and action accuracy, all from an
  *independently* trained ST-GCN classifier's last-layer features / scores. Action control:
  asked for another label *of the window's own dataset*, the share of draws the classifier
  finds the requested label in, and the FID of those draws. APD: mean pairwise distance of 50
  draws over the predicted frames (mm), beside the same among real windows of one class.
  Pelvis travel: how far the pelvis gets horizontally in draws from *one* given frame (a
  keyframe file's first key, the planner's case) beside the real windows, per class, and over
  the classes that stay in place.
  Baselines: last-pose hold, the model without labels, real test windows, and real-vs-real
  FID (train vs test features) as the floor; the classifier's accuracy on real windows of
  each split.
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
from humotion.model import kinematics as K
from humotion.model.config import with_defaults
from humotion.model.data import DATASETS, load_windows, to_tensor
from humotion.model.features import PELVIS, Frame, anchor, from_features, to_features
from humotion.model.networks import classifier_from_config
from humotion.model.sampling import ASSETS, MotionModel, check_smoothing, load_model
from humotion.model.train import norm_from_dict
from humotion.motion.masks import completion_mask, prediction_mask

GAP = 30
PREFIX = 10
GEN_SAMPLES = 5
MIN_CLASS_WINDOWS = 30  # a 64-d covariance from fewer windows is mostly noise
APD_DRAWS = 50
APD_WINDOWS = 20
TRAVEL_PREFIX = 1  # a keyframe file's first key: the planner's case
TRAVEL_DRAWS = 5
IN_PLACE_M = 0.25  # a class whose real windows travel less than this on average stays in place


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


def fid_per_class(real_f, real_y, gen_f, gen_y, min_windows: int = MIN_CLASS_WINDOWS) -> float:
    """Mean FID over the classes with >= ``min_windows`` windows in both sets; NaN if none."""
    vals = [fid(real_f[real_y == c], gen_f[gen_y == c]) for c in np.unique(real_y)
            if (real_y == c).sum() >= min_windows and (gen_y == c).sum() >= min_windows]
    return float(np.mean(vals)) if vals else float("nan")


def pairwise_distance_mm(draws: np.ndarray, weight: np.ndarray) -> float:
    """APD: mean over pairs i != j of the mean joint distance (mm) between draws i and j over
    the entries where ``weight`` (T, J) is 1. draws: (S, T, J, 3)."""
    S = draws.shape[0]
    if S < 2 or weight.sum() == 0:
        return float("nan")
    d = np.linalg.norm(draws[:, None] - draws[None], axis=-1)  # (S, S, T, J)
    per_pair = (d * weight).sum(axis=(-1, -2)) / weight.sum()
    return float(1000.0 * per_pair[~np.eye(S, dtype=bool)].mean())


def canonical_pose(positions: np.ndarray, known: np.ndarray) -> np.ndarray:
    """A window (T, J, 3) moved so its anchor pelvis is at the origin facing +x: real windows
    of one class become comparable for the APD reference."""
    fr = anchor(positions, known)
    f, _ = to_features(positions, known, fr, root="position")
    return from_features(f, Frame(np.zeros(3), 0.0, fr.t0), root="position")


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


def _bar(items, desc: str, progress: bool):
    if not progress:
        return items
    from tqdm import tqdm

    return tqdm(items, desc=desc, dynamic_ncols=True, leave=False)


def _codes(model: MotionModel, labels) -> torch.Tensor | None:
    if not model.uses_actions:
        return None
    return torch.stack([model.action_code(model.actions[a]) for a in labels])


def _completion(model: MotionModel, ws, idx, samples: int, seed: int, temperature: float = 1.0,
                guidance: float = 1.0, progress: bool = False) -> dict:
    """Best-of-``samples`` and one-draw MPJPE of the centred gap, per window; the kinematic
    figures of the first draw."""
    T, J = ws.known.shape[1:]
    gap = completion_mask(T, J, GAP)
    gen = torch.Generator().manual_seed(seed)
    best, single, bone, floor, acc = [], [], [], [], []
    for i in _bar(idx, f"completion ({model.path.name if model.path else 'model'})", progress):
        m = gap & ws.known[i]
        filled = ~gap & ws.known[i]
        pos = np.repeat(ws.positions[i][None], samples, 0)
        codes = _codes(model, [ws.actions[i]] * samples)
        out = model.complete_windows(pos, np.repeat(m[None], samples, 0), codes, gen, temperature, guidance)
        e = mpjpe_mm(out, ws.positions[i], filled.astype(np.float64))
        best.append(e.min()); single.append(e[0])
        bone.append(K.bone_deviation(out[0], ws.positions[i], ws.known[i], filled))
        floor.append(K.floor_penetration(out[0], filled))
        acc.append(K.acceleration_mm(out[0], filled))
    return {"best": np.array(best), "single": np.array(single), "bone": np.array(bone),
            "floor": np.array(floor), "accel": np.array(acc)}


def _real_kinematics(ws, idx) -> dict:
    T, J = ws.known.shape[1:]
    gap = completion_mask(T, J, GAP)
    rows = [(K.bone_deviation(ws.positions[i], ws.positions[i], ws.known[i], ~gap & ws.known[i]),
             K.floor_penetration(ws.positions[i], ~gap & ws.known[i]),
             K.acceleration_mm(ws.positions[i], ~gap & ws.known[i])) for i in idx]
    b, f, a = (np.array(c) for c in zip(*rows))
    return {"bone_deviation": float(np.nanmean(b)), "floor_penetration": float(np.nanmean(f)), "accel_mm": float(np.nanmean(a))}


def _summary(per: dict, labels: np.ndarray, actions: list[str], linear: np.ndarray) -> dict:
    """Overall and per-class figures of :func:`_completion`'s per-window arrays."""
    out = {"mpjpe_best": float(per["best"].mean()), "mpjpe_single": float(per["single"].mean()),
           "bone_deviation": float(np.nanmean(per["bone"])), "floor_penetration": float(np.nanmean(per["floor"])),
           "accel_mm": float(np.nanmean(per["accel"])), "per_class": {}}
    for c in np.unique(labels):
        sel = labels == c
        out["per_class"][actions[c]] = {"windows": int(sel.sum()), "linear": float(linear[sel].mean()),
                                        "best": float(per["best"][sel].mean()), "single": float(per["single"][sel].mean())}
    out["classes_above_linear"] = sorted(k for k, v in out["per_class"].items() if v["best"] > v["linear"])
    out["ratio_to_linear"] = out["mpjpe_best"] / float(linear.mean())
    return out


def matched_style_ratio(style_best: np.ndarray, style_labels: np.ndarray, std_best: np.ndarray,
                        std_labels: np.ndarray, std_sets: np.ndarray, style_set: int) -> dict:
    """Style-disjoint best-of-N against the standard split's windows *of the same dataset and
    classes*, each class weighted by its style-split window count.

    The two splits' plain means compare different class mixes (the standard split's near-still
    waves and raises, 8-15 mm, are not in the held-out Bandai 1 styles); matched, the ratio
    is what the unseen styles cost on the same tasks. Arrays are per window: ``*_best`` (N,)
    mm, ``*_labels`` (N,) class indices, ``std_sets`` (N,) dataset indices. Returns ratio (None
    with a reason when no class is shared) and the classes left out.
    """
    num = den = 0.0
    left_out = []
    for c in np.unique(style_labels):
        ref = (std_labels == c) & (std_sets == style_set)
        if not ref.any():
            left_out.append(int(c))
            continue
        w = float((style_labels == c).sum())
        num += w * float(style_best[style_labels == c].mean())
        den += w * float(std_best[ref].mean())
    if den == 0.0:
        return {"ratio": None, "why": "no class of the style split has standard test windows of its dataset", "left_out": left_out}
    return {"ratio": num / den, "left_out": left_out}


def _generate(model: MotionModel, ws, idx, labels: np.ndarray, seed: int, batch: int = 40,
              temperature: float = 1.0, guidance: float = 1.0, draws: int = GEN_SAMPLES,
              prefix: int = PREFIX) -> np.ndarray:
    """(len(idx), draws, T, J, 3) continuations of the first ``prefix`` frames."""
    T, J = ws.known.shape[1:]
    pm = prediction_mask(T, J, prefix)
    gen = torch.Generator().manual_seed(seed)
    out = []
    step = max(1, batch // max(1, draws // GEN_SAMPLES))
    for s in range(0, len(idx), step):
        chunk = idx[s:s + step]
        pos = np.repeat(ws.positions[chunk], draws, 0)
        mask = np.repeat(pm[None] & ws.known[chunk], draws, 0)
        codes = _codes(model, np.repeat(labels[s:s + step], draws))
        out.append(model.complete_windows(pos, mask, codes, gen, temperature, guidance).reshape(len(chunk), draws, T, J, 3))
    return np.concatenate(out)


def _generation_metrics(cl: EvalClassifier, gen: np.ndarray, known: np.ndarray, labels: np.ndarray,
                        ref_f: np.ndarray, ref_y: np.ndarray, spread: float, sets: np.ndarray | None = None,
                        ref_sets: np.ndarray | None = None) -> dict:
    """Generation figures of ``gen`` (N, S, T, J, 3); with ``sets`` (N,) and ``ref_sets`` the
    dataset of each window and reference window, also FID_g per dataset against that
    dataset's reference windows (``per_dataset``; datasets with >= MIN_CLASS_WINDOWS windows
    on both sides)."""
    N, S = gen.shape[:2]
    f, p = cl(gen.reshape(N * S, *gen.shape[2:]), np.repeat(known, S, 0))
    y = np.repeat(labels, S)
    div = float(f.reshape(N, S, -1).std(axis=1).mean()) if S > 1 else 0.0
    out = {"fid_g": fid(ref_f, f), "fid_a": fid_per_class(ref_f, ref_y, f, y), "is": inception_score(p),
           "diversity": div, "diversity_norm": div / spread, "accuracy": float((p.argmax(1) == y).mean())}
    if sets is not None and ref_sets is not None:
        d = np.repeat(sets, S)
        out["per_dataset"] = {DATASETS[k]: {"windows": int((sets == k).sum()), "fid_g": fid(ref_f[ref_sets == k], f[d == k]),
                                            "accuracy": float((p.argmax(1) == y)[d == k].mean())}
                              for k in np.unique(sets)
                              if min((ref_sets == k).sum(), (sets == k).sum()) >= MIN_CLASS_WINDOWS}
    return out


def _subset(n: int, max_windows: int | None, seed: int) -> np.ndarray:
    if max_windows is None or max_windows >= n:
        return np.arange(n)
    return np.sort(np.random.default_rng(seed).choice(n, max_windows, replace=False))


def _swap_labels(labels: np.ndarray, sets: np.ndarray, seed: int) -> np.ndarray:
    """For each window another label among those with test windows *of the same dataset*
    (a label of another dataset would be told apart by the dataset's look, not the action)."""
    rng = np.random.default_rng(seed + 1)
    out = labels.copy()
    for i, (a, d) in enumerate(zip(labels, sets)):
        choices = np.unique(labels[sets == d])
        choices = choices[choices != a]
        out[i] = rng.choice(choices) if choices.size else a
    return out


def _label_mix(labels: np.ndarray, sets: np.ndarray, wanted: np.ndarray, seed: int) -> np.ndarray:
    """For each window, the index of a random window with the label it is asked for (``wanted``)
    in the same dataset, so real windows stand in for a perfect generator's swapped draws."""
    rng = np.random.default_rng(seed + 3)
    return np.array([rng.choice(np.flatnonzero((labels == w) & (sets == d))) for w, d in zip(wanted, sets)])


def _apd(model: MotionModel, ws, idx, labels, seed, temperature, guidance) -> dict:
    """APD of APD_DRAWS prediction draws (mm) on the first APD_WINDOWS windows, and the real
    reference: the same distance among canonicalised real windows of one class."""
    T, J = ws.known.shape[1:]
    sub = idx[:APD_WINDOWS]
    draws = _generate(model, ws, sub, labels[:len(sub)], seed + 5, temperature=temperature, guidance=guidance, draws=APD_DRAWS)
    pred = ~prediction_mask(T, J, PREFIX)
    model_apd = [pairwise_distance_mm(d, (pred & ws.known[i]).astype(np.float64)) for d, i in zip(draws, sub)]
    real = []
    canon = np.stack([canonical_pose(ws.positions[i], ws.known[i]) for i in idx])
    for c in np.unique(labels):
        rows = np.flatnonzero(labels == c)[:APD_DRAWS]
        if rows.size >= 2:
            w = (pred & ws.known[idx[rows]].all(axis=0)).astype(np.float64)
            real.append(pairwise_distance_mm(canon[rows], w))
    return {"model": float(np.nanmean(model_apd)), "real_same_class": float(np.nanmean(real)) if real else float("nan"),
            "windows": int(len(sub)), "draws": APD_DRAWS}


def pelvis_travel(positions: np.ndarray) -> np.ndarray:
    """positions (..., T, J, 3) -> (...) the farthest the pelvis gets from where it starts,
    horizontally (m)."""
    p = positions[..., PELVIS, :2]
    return np.linalg.norm(p - p[..., :1, :], axis=-1).max(axis=-1)


def _travel(model: MotionModel, ws, idx, labels, seed, temperature, guidance) -> dict:
    """How far the pelvis travels in draws from one given frame (a keyframe file's first key)
    beside the real windows, per class; the headline over the classes that stay in place
    (real windows travel < IN_PLACE_M on average), where a drifting pelvis tips a robot over."""
    draws = _generate(model, ws, idx, labels, seed + 7, temperature=temperature, guidance=guidance,
                      draws=TRAVEL_DRAWS, prefix=TRAVEL_PREFIX)
    travel = pelvis_travel(draws)  # (windows, draws)
    model_t = travel.mean(axis=1)
    real_t = pelvis_travel(ws.positions[idx])
    per_class, in_place = {}, np.zeros(len(idx), bool)
    for c in np.unique(labels):
        sel = labels == c
        per_class[model.actions[c]] = {"windows": int(sel.sum()), "real_m": float(real_t[sel].mean()),
                                       "model_m": float(model_t[sel].mean())}
        in_place |= sel & (real_t[sel].mean() < IN_PLACE_M)
    out = {"prefix": TRAVEL_PREFIX, "draws": TRAVEL_DRAWS, "in_place_m": IN_PLACE_M, "per_class": per_class,
           "in_place_classes": sorted(model.actions[c] for c in np.unique(labels[in_place]))}
    if in_place.any():
        far = travel[in_place] > IN_PLACE_M
        out.update(in_place_windows=int(in_place.sum()), real_m=float(real_t[in_place].mean()),
                   model_m=float(model_t[in_place].mean()), share_beyond=float(far.mean()))
    else:
        out.update(in_place_windows=0, real_m=None, model_m=None, share_beyond=None,
                   why="no class of these windows stays in place")
    return out


def evaluate(checkpoint=None, noaction=None, classifier=None, max_windows: int | None = None,
             samples: int = 50, seed: int = 0, progress: bool = True, temperature: float = 1.0,
             guidance: float = 1.0, smoothing: float | None = None) -> dict:
    """All metrics as a nested dict (see the module docstring); ``temperature``, ``guidance``
    and ``smoothing`` (seconds, :attr:`MotionModel.smoothing`; None: the models' default) for
    the CVAEs' draws."""
    torch.manual_seed(seed)
    t0 = time.time()
    smoothing = None if smoothing is None else check_smoothing(smoothing, field="--smoothing")
    model = load_model(checkpoint)
    noaction_path = Path(noaction) if noaction else ASSETS / "cvae_noaction.pt"
    model_na = load_model(noaction_path) if noaction_path.is_file() else None
    for m in (model, model_na):
        if m is not None and smoothing is not None:
            m.smoothing = smoothing
    cl = EvalClassifier(classifier or ASSETS / "classifier_eval.pt")
    if cl.actions != model.actions:
        raise ModelError("the evaluation classifier and the model know different action labels")
    data_cfg = dict(with_defaults(model.config)["data"], cache=None)
    say = print if progress else (lambda *a, **k: None)
    splits = {"test": load_windows(data_cfg, "test", model.actions, "position", stride=32)}
    if data_cfg["holdout_styles"]:
        splits["style"] = load_windows(data_cfg, "style", model.actions, "position", stride=32)
    test = splits["test"]
    idx = _subset(len(test), max_windows, seed)
    say(f"evaluating on {len(idx)} of {len(test)} test windows ({samples} samples for completion)")
    train = load_windows(data_cfg, "train", model.actions, "position", stride=32)
    train_f, _ = cl(train.positions, train.known)
    real_f, real_p = cl(test.positions[idx], test.known[idx])
    real_y = test.actions[idx]
    spread = float(real_f.std(axis=0).mean())
    res: dict = {
        "windows": int(len(idx)), "samples": samples, "gap": GAP, "prefix": PREFIX, "gen_samples": GEN_SAMPLES,
        "checkpoint": str(model.path), "temperature": temperature, "guidance": guidance, "smoothing_s": model.smoothing,
        "min_class_windows": MIN_CLASS_WINDOWS,
        "real": {"fid_g_train_vs_test": fid(train_f, real_f),
                 "fid_a_train_vs_test": fid_per_class(train_f, train.actions, real_f, real_y),
                 "is": inception_score(real_p), "accuracy": float((real_p.argmax(1) == real_y).mean()),
                 "feature_spread": spread},
        "splits": {},
    }
    best: dict = {}  # split -> per-window best-of-N, labels, datasets
    for name, ws in splits.items():
        sidx = idx if name == "test" else _subset(len(ws), max_windows, seed)
        _, p = cl(ws.positions[sidx], ws.known[sidx])
        T, J = ws.known.shape[1:]
        gap = completion_mask(T, J, GAP)
        lin = np.array([mpjpe_mm(linear_interpolation(ws.positions[i], gap & ws.known[i]), ws.positions[i],
                                 (~gap & ws.known[i]).astype(np.float64)) for i in sidx])
        labels = ws.actions[sidx]
        per = _completion(model, ws, sidx, samples, seed, temperature, guidance, progress)
        best[name] = (per["best"], labels, ws.dataset_ids(sidx))
        entry = {"windows": int(len(sidx)), "classifier_accuracy": float((p.argmax(1) == labels).mean()),
                 "linear_interpolation": float(lin.mean()), "real_kinematics": _real_kinematics(ws, sidx),
                 "model": _summary(per, labels, model.actions, lin)}
        if model_na is not None:
            entry["noaction"] = _summary(_completion(model_na, ws, sidx, samples, seed, temperature, 1.0, progress),
                                         labels, model.actions, lin)
        res["splits"][name] = entry
        say(f"  completion on the {name} split done ({time.time() - t0:.0f} s)")
    st = res["splits"]["test"]
    res["completion"] = {"linear_interpolation": st["linear_interpolation"], "model": st["model"]}
    if "noaction" in st:
        res["completion"]["noaction"] = st["noaction"]
    if "style" in res["splits"]:
        res["style_vs_standard"] = res["splits"]["style"]["model"]["mpjpe_best"] / st["model"]["mpjpe_best"]
        (sb, sl, ss), (tb, tl, ts) = best["style"], best["test"]
        matched = matched_style_ratio(sb, sl, tb, tl, ts, int(ss[0]))
        matched["left_out"] = [model.actions[c] for c in matched["left_out"]]
        res["style_vs_standard_matched"] = matched
    # generation from the first frames
    stages = _bar(range(4), "generation", progress)
    labels = test.actions[idx]
    sets = test.dataset_ids(idx)
    hold = last_pose_hold(test.positions[idx], PREFIX)[:, None]
    gm = {"last_pose_hold": _generation_metrics(cl, hold, test.known[idx], labels, train_f, train.actions, spread)}
    gm["last_pose_hold"]["diversity"] = gm["last_pose_hold"]["diversity_norm"] = 0.0
    train_sets = train.dataset_ids()
    gm["model"] = _generation_metrics(cl, _generate(model, test, idx, labels, seed, temperature=temperature, guidance=guidance),
                                      test.known[idx], labels, train_f, train.actions, spread, sets, train_sets)
    _advance(stages)
    swapped = _swap_labels(labels, sets, seed)
    sw = _generation_metrics(cl, _generate(model, test, idx, swapped, seed + 2, temperature=temperature, guidance=guidance),
                             test.known[idx], swapped, train_f, train.actions, spread, sets, train_sets)
    moved = swapped != labels
    gm["model"]["swapped"] = {"accuracy_within_dataset": sw["accuracy"], "fid_g": sw["fid_g"],
                              "windows": int(moved.sum()), "chance": 1.0 / len(model.actions),
                              "per_dataset": sw.get("per_dataset", {})}
    # the FID a generator of real windows would get in the requested labels' mix (no prefix)
    mix = _label_mix(labels, sets, swapped, seed)
    gm["model"]["swapped"]["real_label_mix_fid_g"] = fid(train_f, np.repeat(real_f[mix], GEN_SAMPLES, 0))
    res["real"]["fid_g_per_dataset"] = {name: fid(train_f[train_sets == DATASETS.index(name)], real_f[sets == DATASETS.index(name)])
                                        for name in gm["model"].get("per_dataset", {})}
    gm["model"]["accuracy_other_label"] = sw["accuracy"]
    _advance(stages)
    gm["model"]["apd"] = _apd(model, test, idx, labels, seed, temperature, guidance)
    gm["model"]["pelvis_travel"] = _travel(model, test, idx, labels, seed, temperature, guidance)
    _advance(stages)
    if model_na is not None:
        gm["noaction"] = _generation_metrics(cl, _generate(model_na, test, idx, labels, seed, temperature=temperature),
                                             test.known[idx], labels, train_f, train.actions, spread)
    _advance(stages)
    res["generation"] = gm
    res["seconds"] = round(time.time() - t0, 1)
    say(f"  generation done ({res['seconds']:.0f} s)")
    return res


def _advance(stages) -> None:
    if hasattr(stages, "update"):
        stages.update(1)


def _f(v, fmt=".1f") -> str:
    return "-" if v is None or (isinstance(v, float) and not np.isfinite(v)) else format(v, fmt)


def format_table(r: dict) -> str:
    """Markdown tables of an ``evaluate`` result."""
    g = r["generation"]
    lines = [f"Completion: centred {r['gap']}-frame gap, best of {r['samples']} and one draw; generation from "
             f"{r['prefix']} frames, {r['gen_samples']} draws per window; temperature {r.get('temperature', 1.0):g}, "
             f"guidance {r.get('guidance', 1.0):g}, smoothing {_f(r.get('smoothing_s'), 'g')} s. FID against the train windows; FID_a over classes with >= "
             f"{r.get('min_class_windows', MIN_CLASS_WINDOWS)} windows.", ""]
    for name, s in r["splits"].items():
        title = {"test": "standard test split", "style": "style-disjoint split (held-out Bandai 1 styles)"}.get(name, name)
        rk = s["real_kinematics"]
        lines += [f"**{title}**: {s['windows']} windows; evaluation classifier accuracy on its real windows "
                  f"{s['classifier_accuracy']:.3f}.", "",
                  "| Completion | MPJPE best-of-N (mm) | MPJPE one draw (mm) | bone-length dev. | feet > 2 cm below floor | accel. (mm/frame^2) |",
                  "|---|---|---|---|---|---|",
                  f"| real frames | - | - | {_f(100 * rk['bone_deviation'], '.2f')} % | {_f(100 * rk['floor_penetration'], '.2f')} % | {_f(rk['accel_mm'])} |",
                  f"| linear interpolation | {s['linear_interpolation']:.1f} | {s['linear_interpolation']:.1f} | - | - | - |"]
        for key, label in (("model", "CVAE w/ action"), ("noaction", "CVAE w/o action")):
            if key in s:
                m = s[key]
                lines.append(f"| {label} | {m['mpjpe_best']:.1f} | {m['mpjpe_single']:.1f} | {_f(100 * m['bone_deviation'], '.2f')} % | "
                             f"{_f(100 * m['floor_penetration'], '.2f')} % | {_f(m['accel_mm'])} |")
        m = s["model"]
        lines += ["", f"Best-of-N / linear interpolation: {m['ratio_to_linear']:.2f}; classes above linear interpolation: "
                  f"{', '.join(m['classes_above_linear']) or 'none'}.", "",
                  "| class | windows | linear (mm) | best-of-N (mm) | one draw (mm) |", "|---|---|---|---|---|"]
        lines += [f"| {k} | {v['windows']} | {v['linear']:.1f} | {v['best']:.1f} | {v['single']:.1f} |" for k, v in m["per_class"].items()]
        lines.append("")
    if "style_vs_standard" in r:
        line = f"Style-disjoint / standard best-of-N MPJPE: {r['style_vs_standard']:.2f}"
        m = r.get("style_vs_standard_matched")
        if m is not None:
            line += (f"; on the same classes of the same dataset (the standard split's Bandai 1 windows, each class "
                     f"weighted as in the style split): {_f(m['ratio'], '.2f')}" + (f" ({m['why']})" if m["ratio"] is None else "")
                     + (f", leaving out {', '.join(m['left_out'])}" if m["left_out"] else ""))
        lines += [line + ".", ""]
    real = r["real"]
    lines += ["| Generation | FID_g | FID_a | IS | Diversity | Diversity / real spread | action acc. |", "|---|---|---|---|---|---|---|",
              f"| real test windows (train vs test FID) | {real['fid_g_train_vs_test']:.2f} | {_f(real['fid_a_train_vs_test'], '.2f')} | "
              f"{real['is']:.2f} | - | - | {real['accuracy']:.3f} |"]
    names = {"last_pose_hold": "last-pose hold", "noaction": "CVAE w/o action", "model": "CVAE w/ action"}
    for key in ("last_pose_hold", "noaction", "model"):
        if key in g:
            m = g[key]
            lines.append(f"| {names[key]} | {m['fid_g']:.2f} | {_f(m['fid_a'], '.2f')} | {m['is']:.2f} | {m['diversity']:.3f} | "
                         f"{m.get('diversity_norm', float('nan')):.3f} | {m['accuracy']:.3f} |")
    m = g["model"]
    if "swapped" in m:
        sw = m["swapped"]
        lines += ["", f"Action control: asked for another label of the window's own dataset ({sw['windows']} windows), the "
                  f"classifier finds the requested label in {sw['accuracy_within_dataset']:.3f} of the draws (chance about "
                  f"{sw['chance']:.3f}); FID_g of those draws {sw['fid_g']:.2f} (own label {m['fid_g']:.2f}; real test "
                  f"windows in the requested labels' mix {_f(sw.get('real_label_mix_fid_g'), '.2f')})."]
        per, own = sw.get("per_dataset") or {}, m.get("per_dataset") or {}
        real = r["real"].get("fid_g_per_dataset") or {}
        if per:
            lines += ["", "Per dataset, FID_g against that dataset's train windows (real test windows / own label / swapped "
                      "label; swapped-label accuracy): " + "; ".join(
                          f"{k} {_f(real.get(k), '.2f')} / {_f(own.get(k, {}).get('fid_g'), '.2f')} / {v['fid_g']:.2f} "
                          f"({v['accuracy']:.3f}, {v['windows']} windows)" for k, v in per.items()) + "."]
    if "apd" in m:
        a = m["apd"]
        lines += ["", f"APD of {a['draws']} prediction draws ({a['windows']} windows): {_f(a['model'])} mm; real windows of "
                  f"one class: {_f(a['real_same_class'])} mm."]
    if m.get("pelvis_travel"):
        t = m["pelvis_travel"]
        if t["in_place_windows"]:
            lines += ["", f"Pelvis travel from {t['prefix']} given frame ({t['draws']} draws per window), over the "
                      f"{t['in_place_windows']} windows of classes that stay in place (real < {t['in_place_m']:g} m): "
                      f"{t['model_m']:.3f} m (real {t['real_m']:.3f} m); {100 * t['share_beyond']:.1f} % of the draws "
                      f"travel more than {t['in_place_m']:g} m."]
        else:
            lines += ["", f"Pelvis travel from {t['prefix']} given frame: not measured ({t['why']})."]
        lines += ["", "| class | windows | real pelvis travel (m) | model from 1 frame (m) |", "|---|---|---|---|"]
        lines += [f"| {k} | {v['windows']} | {v['real_m']:.3f} | {v['model_m']:.3f} |" for k, v in t["per_class"].items()]
    return "\n".join(lines)
