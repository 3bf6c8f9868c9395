"""Copy trained exports into ``humotion/assets/model/`` with their config and a model card.

    python -m humotion.model.bundle --cvae runs/cvae/model.pt --noaction runs/cvae_noaction/model.pt \\
        --classifier runs/classifier/model.pt --classifier-eval runs/classifier_eval/model.pt \\
        [--metrics eval.json]

Writes ``cvae.pt``, ``cvae_noaction.pt``, ``classifier_loss.pt``, ``classifier_eval.pt``,
``config.yaml`` (the bundled CVAE's training config as validated) and ``MODEL_CARD.md``
(data, training, file sizes and SHA-256 hashes, licence, metrics).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import yaml

from humotion.fileio import write_text
from humotion.model import checkpoint as ckpt
from humotion.model.config import SMOOTHING_S
from humotion.model.sampling import ASSETS

FILES = {"cvae": "cvae.pt", "noaction": "cvae_noaction.pt", "classifier": "classifier_loss.pt",
         "classifier_eval": "classifier_eval.pt"}


def _data_summary(cfg: dict, actions: list[str]) -> list[str]:
    from humotion.model.data import load_windows
    from humotion.motion.datasets import index_clips

    clips = index_clips(cfg["data"]["root"], datasets=tuple(cfg["data"]["datasets"]))
    lines = ["| split | clips | 64-frame windows (stride 16 train / 32 test) |", "|---|---|---|"]
    for split, stride in (("train", cfg["data"]["stride"]), ("test", 32)):
        n = sum(c.split == split and c.action in actions for c in clips)
        ws = load_windows(dict(cfg["data"], cache=None), split, actions, "position", stride=stride)
        lines.append(f"| {split} | {n} | {len(ws)} |")
    per_set = {}
    for c in clips:
        per_set.setdefault(c.dataset, set()).add(c.action)
    lines.append("")
    for ds, acts in sorted(per_set.items()):
        lines.append(f"- `{ds}`: {', '.join(sorted(acts))}")
    return lines


def _data_bone_lengths(export: dict) -> list[float]:
    """The training windows' bone lengths (what :class:`~humotion.model.proportions.BodyFit`
    fits a partial to), from the data the export's config names."""
    from humotion.model.config import with_defaults
    from humotion.model.data import load_windows
    from humotion.model.proportions import reference_lengths

    ws = load_windows(dict(with_defaults(export["config"])["data"], cache=None), "train", list(export["actions"]),
                      "position", stride=64)
    return reference_lengths(ws.positions, ws.known)


def model_card(exports: dict[str, dict], hashes: dict[str, tuple[int, str]], metrics: dict | None) -> str:
    cv = exports["cvae"]
    cfg = cv["config"]
    m = cfg["model"]
    out = [
        "# Bundled motion model: unified CVAE (Cai et al., ICCV 2021)",
        "",
        "Unified conditional VAE for motion prediction, completion, interpolation and spatial-temporal",
        "recovery on the 21-joint canonical skeleton of `humotion.motion.canonical`, with Action-Adaptive",
        "Modulation, per-scale self- and cross-attention (4 heads), D_A / D_B discriminators and an",
        "ST-GCN classification loss. The root (pelvis) trajectory is synthesized as per-frame pelvis",
        f"velocity ({m.get('root_representation', 'position')}), so steps and weight shifts reach retargeting.",
        "",
        "## Data",
        "",
        "Bandai Namco Research Motion Datasets 1 and 2 (BVH, 30 fps) and the CMU-Mocap benchmark split",
        "(exp-map, 120 fps), read from `../shared/data` by `humotion.motion.datasets`, mapped to the",
        f"canonical skeleton, resampled to {cfg['data']['fps']:g} fps, cut into {cfg['data']['window']}-frame windows;",
        "clips shorter than a window (>= 24 frames) are padded by holding the last pose. Split: the data",
        "layer's (`humotion.motion.datasets`: CMU's own train/test folders with held-out tails where a",
        "class lacks one; Bandai every 5th file per content label). The Bandai sets have no hand joints:",
        "those entries are left out of every loss and metric.",
        "",
        *_data_summary(cfg, cv["actions"]),
        "",
        f"Action labels ({len(cv['actions'])}): {', '.join(cv['actions'])}.",
        "",
        "## Training",
        "",
        "| model | steps | minutes (CPU, 1 thread, shared machine) |",
        "|---|---|---|",
    ]
    for key in ("classifier", "classifier_eval", "cvae", "noaction"):
        if key in exports:
            e = exports[key]
            out.append(f"| `{FILES[key]}` | {e['step']} | {e['elapsed'] / 60:.1f} |")
    lt, lo = cfg["train"], cfg["loss"]
    out += [
        "",
        f"CVAE: Adam lr {lt['lr']:g} (the paper's 1e-4 raised for the short CPU schedule), betas {tuple(lt['betas'])},",
        f"batch {lt['batch_size']}, {cv['step']} of {lt['max_steps']} steps; lambda_KL {lo['lambda_kl']:g},",
        f"lambda_ad {lo['lambda_ad']:g}, lambda_m {lo['lambda_m']:g}, lambda_c {lo['lambda_c']:g},",
        f"mu {lo['mu']:g}, sigma(m) = {lo['sigma_min']:g} + (1 - {lo['sigma_min']:g}) * missing ratio.",
        f"Width {m['channels']}, latent {m['latent_channels']} x T/{2 ** m['levels']}, seed {cfg['seed']}.",
    ]
    if lo.get("reduction") == "sample":
        out += [
            f"Issue 12's recipe: per-sample summed KL with free bits {lo['free_bits']:g} nats per latent channel and a "
            f"{lo['beta_schedule']} beta schedule (period {lo['beta_steps']} steps), bone-length and floor terms "
            f"(lambda {lo['lambda_bone']:g}, {lo['lambda_floor']:g}), the synthesized part a correction to the "
            f"interpolation of the given frames (residual: {m.get('residual')}), label dropout {lt['label_dropout']:g} "
            f"(classifier-free guidance), relabelling {lt['relabel']:g}, short prefixes {lt['short_prefix']:g}, "
            f"mirroring {lt['mirror']:g}, bone scaling +-{lt['bone_scale']:g}, speeds {cfg['data'].get('speeds')}, "
            f"merged synonyms: {cfg['data'].get('merge_synonyms')} (walking -> walk, running -> run; either "
            "spelling is taken), style-disjoint holdout: " + ", ".join(cfg["data"].get("holdout_styles") or []) + ".",
        ]
    if "bone_lengths" in cv:
        out += ["Keys on another body are sampled on the training data's bone lengths and carried back "
                "(`humotion.model.proportions`)."]
    out += ["Synthesized bones are laid at the lengths the window's given frames give, the legs bent at the "
            "knee so the feet stay where drawn (`humotion.model.kinematics.set_bone_lengths`); the figures "
            "below are of those draws (`MotionModel.rigid = False` samples the network's own bones).",
            f"Before that, the synthesized frames are low-passed over time (a Gaussian of sigma {SMOOTHING_S:g} s, chosen "
            "on train windows; `MotionModel.smoothing = 0` turns it off)."]
    out += [
        "Config: `config.yaml` (as validated at training time). Reproduce: `python benchmarks/train_bundled.py --out DIR`",
        "(the configs in `humotion/model/configs/`: classifier, classifier_eval, cvae and cvae_noaction, v2 recipe).",
        "",
        "## Files",
        "",
        "| file | bytes | sha256 |",
        "|---|---|---|",
    ]
    for name, (size, digest) in hashes.items():
        out.append(f"| `{name}` | {size} | `{digest}` |")
    out += [
        "",
        "## Licence",
        "",
        "The Bandai Namco Research Motion Datasets are licensed CC BY-NC 4.0 (Bandai Namco Research Inc.);",
        "these checkpoints are trained on them and are therefore for **non-commercial use only**, with",
        "credit to Bandai Namco Research. The CMU Graphics Lab Motion Capture Database is free for all uses.",
    ]
    if metrics:
        from humotion.model.evaluate import format_table

        out += ["", "## Evaluation (`humotion evaluate`)", "", format_table(metrics)]
    return "\n".join(out) + "\n"


def export_from_training(state: dict) -> dict:
    """The inference export of a training checkpoint (``last.pt``): for a CVAE, encoder A and
    the decoder only."""
    net = state["state"]["gen"] if state["kind"] == "cvae" else state["state"]["net"]
    if state["kind"] == "cvae":
        net = {k: v for k, v in net.items() if not k.startswith("encoder_b.")}
    keep = ("kind", "config", "actions", "normalizer", "step", "elapsed")
    return {"format": ckpt.FORMAT, **{k: state[k] for k in keep}, "state": net}


def bundle(paths: dict[str, str], metrics_path=None, dest: Path = ASSETS) -> Path:
    dest.mkdir(parents=True, exist_ok=True)
    exports = {k: ckpt.load(p) for k, p in paths.items() if p}
    for key, obj in list(exports.items()):  # a training checkpoint is exported on the fly
        if "gen" in obj["state"] or "net" in obj["state"]:
            exports[key] = export_from_training(obj)
    for key in ("cvae", "noaction"):  # exported before checkpoints carried the data's bone lengths
        if key in exports and "bone_lengths" not in exports[key]:
            exports[key]["bone_lengths"] = _data_bone_lengths(exports[key])
    hashes = {}
    for key, obj in exports.items():
        target = dest / FILES[key]
        ckpt.save(obj, target)
        hashes[FILES[key]] = (target.stat().st_size, ckpt.sha256(target))
    write_text(dest / "config.yaml", "# Training config of cvae.pt, as validated when it was trained.\n"
               + yaml.safe_dump(exports["cvae"]["config"], sort_keys=False))
    metrics = json.loads(Path(metrics_path).read_text()) if metrics_path else None
    write_text(dest / "MODEL_CARD.md", model_card(exports, hashes, metrics))
    return dest


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cvae", required=True)
    ap.add_argument("--noaction")
    ap.add_argument("--classifier")
    ap.add_argument("--classifier-eval")
    ap.add_argument("--metrics")
    ap.add_argument("--dest", default=str(ASSETS))
    a = ap.parse_args(argv)
    dest = bundle({"cvae": a.cvae, "noaction": a.noaction, "classifier": a.classifier,
                   "classifier_eval": a.classifier_eval}, a.metrics, Path(a.dest))
    print(f"bundled into {dest}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

