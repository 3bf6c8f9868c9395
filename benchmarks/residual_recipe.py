"""Short CPU runs of the issue-12 recipe and its variants, evaluated on completion against
linear interpolation at each step milestone (issue 12's "worse than interpolation" finding).

    python benchmarks/residual_recipe.py --name base --steps 0,150,300 --out runs/residual_recipe \
        --classifier runs/bundled/classifier/model.pt [--set loss.lambda_c=0 ...] [--config cvae_v2.yaml]

Each variant is ``configs/cvae_v2.yaml`` (or ``--config``) with the ``--set`` overrides, trained
with one thread in ``OUT/NAME`` and resumed to each milestone; after each, on ``--windows`` test
windows (centred 30-frame gap): MPJPE of the best of ``--samples`` prior draws and of one draw,
of the posterior mean z (what the reconstructive path trains: z from the missing ground truth),
of linear interpolation, bone-length deviation of one draw, and the APD of 50 prediction draws.
Rows are appended to ``OUT/results.jsonl`` and printed as a table.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch
import yaml

from humotion.model import checkpoint as ckpt
from humotion.model import kinematics as K
from humotion.model.config import CONFIG_DIR, load_config, validate, with_defaults
from humotion.model.data import from_tensor, load_windows, to_tensor
from humotion.model.evaluate import _apd, _codes, _subset, linear_interpolation, mpjpe_mm
from humotion.model.features import anchor, from_features, to_features
from humotion.model.sampling import MotionModel, blend_residuals
from humotion.model.train import train
from humotion.motion.masks import completion_mask

GAP = 30


def parse_value(s: str):
    return yaml.safe_load(s)


def variant_config(args) -> dict:
    cfg = load_config(CONFIG_DIR / args.config)
    cfg["device"] = "cpu"
    cfg["data"]["cache"] = args.cache or str(Path(args.out) / "cache")
    cfg["train"].update(out_dir=str(Path(args.out) / args.name), threads=1, progress=False,
                        checkpoint_every=10 ** 6, max_minutes=None)
    if cfg["train"]["classifier"]:
        cfg["train"]["classifier"] = args.classifier
    for item in args.set:
        key, value = item.split("=", 1)
        section, field = key.split(".")
        cfg[section][field] = parse_value(value)
    return cfg


@torch.no_grad()
def posterior_fill(model: MotionModel, full: np.ndarray, known: np.ndarray, mask: np.ndarray, code) -> np.ndarray:
    """One window completed with z = the posterior mean of its missing ground truth (the
    reconstructive path), post-processed exactly as ``complete_windows``."""
    net = model.net
    pos = np.where(mask[..., None], full, 0.0).astype(np.float32)
    fr = anchor(pos, mask)
    f, k = to_features(pos, mask, fr, root=model.root_mode)
    ff, fk = to_features(full, known, fr, root=model.root_mode)
    x, m = to_tensor(f[None], k[None], model.norm)
    xf, valid = to_tensor(ff[None], fk[None], model.norm)
    feats, _, _ = net.prior(x, m)
    mu_q, _ = net.posterior(xf, (1.0 - m) * valid)
    x_hat = net.decode(mu_q, feats, x, m, None if code is None else code[None])
    out = from_features(from_tensor(x_hat, model.norm), fr, model.root_mode)
    out = blend_residuals(out, pos, mask)
    return np.where(mask[..., None], pos, out[0])


def evaluate_checkpoint(path: Path, ws, idx, samples: int, seed: int = 0) -> dict:
    model = MotionModel(ckpt.load(path), path)
    T, J = ws.known.shape[1:]
    gap = completion_mask(T, J, GAP)
    gen = torch.Generator().manual_seed(seed)
    best, one, post, lin, bone = [], [], [], [], []
    for i in idx:
        m = gap & ws.known[i]
        w = (~gap & ws.known[i]).astype(np.float64)
        codes = _codes(model, [ws.actions[i]] * samples)
        out = model.complete_windows(np.repeat(ws.positions[i][None], samples, 0), np.repeat(m[None], samples, 0),
                                     codes, gen)
        e = mpjpe_mm(out, ws.positions[i], w)
        best.append(e.min()); one.append(e[0])
        bone.append(K.bone_deviation(out[0], ws.positions[i], ws.known[i], ~gap & ws.known[i]))
        p = posterior_fill(model, ws.positions[i], ws.known[i], m, None if codes is None else codes[0])
        post.append(mpjpe_mm(p, ws.positions[i], w))
        lin.append(mpjpe_mm(linear_interpolation(ws.positions[i], m), ws.positions[i], w))
    apd = _apd(model, ws, idx, ws.actions[idx], seed, 1.0, 1.0)["model"]
    return {"best": float(np.mean(best)), "one": float(np.mean(one)), "post": float(np.mean(post)),
            "linear": float(np.mean(lin)), "bone_pct": 100.0 * float(np.nanmean(bone)), "apd": apd}


def table(rows) -> str:
    head = "| variant | steps | best-of-N | one draw | posterior z | linear | best/linear | bone dev % | APD mm |"
    lines = [head, "|" + "---|" * 9]
    for r in rows:
        lines.append(f"| {r['name']} | {r['steps']} | {r['best']:.1f} | {r['one']:.1f} | {r['post']:.1f} | "
                     f"{r['linear']:.1f} | {r['best'] / r['linear']:.2f} | {r['bone_pct']:.1f} | {r['apd']:.1f} |")
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--name", required=True)
    ap.add_argument("--steps", default="0,300", help="comma-separated step milestones")
    ap.add_argument("--out", default="runs/residual_recipe")
    ap.add_argument("--config", default="cvae_v2.yaml")
    ap.add_argument("--classifier", default=None, help="loss classifier export (train.classifier)")
    ap.add_argument("--set", action="append", default=[], help="section.field=value override (YAML value)")
    ap.add_argument("--cache", default=None, help="window cache folder (default OUT/cache)")
    ap.add_argument("--windows", type=int, default=60)
    ap.add_argument("--samples", type=int, default=10)
    ap.add_argument("--table", action="store_true", help="only print the table of OUT/results.jsonl")
    args = ap.parse_args()
    torch.set_num_threads(1)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    results = out / "results.jsonl"
    if args.table:
        print(table([json.loads(l) for l in results.read_text().splitlines()]))
        return 0
    cfg = variant_config(args)
    data_cfg = dict(with_defaults(cfg)["data"], cache=cfg["data"]["cache"])
    ws = idx = None
    rows = []
    for s in (int(v) for v in args.steps.split(",")):
        cfg["train"]["max_steps"] = max(s, 1) if s else 1
        t0 = time.time()
        if s == 0:  # the fresh model: no step taken
            c = validate(dict(cfg, train=dict(cfg["train"], max_steps=1)))
            from humotion.model import train as T

            trainer = T._CVAETrainer(c, 0, 1, torch.device("cpu"), Path(c["train"]["out_dir"] + "_init"), True, True)
            Path(c["train"]["out_dir"] + "_init").mkdir(parents=True, exist_ok=True)
            path = Path(c["train"]["out_dir"] + "_init") / "model.pt"
            ckpt.save({**trainer._export_base(), "state": trainer.gen.state_dict()}, path)
            actions = trainer.actions
        else:
            path = train(validate(cfg), quiet=True)
            actions = ckpt.load(path)["actions"]
        train_s = time.time() - t0
        if ws is None:
            ws = load_windows(data_cfg, "test", actions, "position", stride=32)
            idx = _subset(len(ws), args.windows, 0)
        t1 = time.time()
        r = {"name": args.name, "steps": s, "set": args.set, **evaluate_checkpoint(path, ws, idx, args.samples),
             "train_s": round(train_s, 1), "eval_s": round(time.time() - t1, 1)}
        rows.append(r)
        with open(results, "a") as f:
            f.write(json.dumps(r) + "\n")
        print(table([r]).splitlines()[-1], f"(train {r['train_s']} s, eval {r['eval_s']} s)", flush=True)
    print(table(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
