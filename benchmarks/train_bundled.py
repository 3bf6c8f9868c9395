"""Reproduce the bundled motion model in one run: the loss classifier, the evaluation
classifier, the CVAE and the CVAE without labels (issue 12 recipe, ``humotion/model/configs/
*_v2.yaml``), then ``humotion evaluate`` on the standard and the style-disjoint splits.

    python benchmarks/train_bundled.py --out /work/tmp/model [--device auto] [--minutes 40]
        [--steps-scale 1.0] [--bundle-into DIR]

CUDA with bfloat16 autocast when a GPU is there (``--device auto``), else the CPU with one
thread. ``--minutes`` is the wall-time budget of the whole run, split 10 / 10 / 55 / 25 % over
the four models (each also stops at its config's ``max_steps`` x ``--steps-scale``). Writes
OUT/<model>/model.pt, OUT/eval.json, OUT/eval.md and OUT/run.json (steps, minutes, device of
each model). ``--bundle-into`` then copies the exports and a model card there (never the
package's assets unless named).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import torch

from humotion.model.config import CONFIG_DIR, load_config, validate
from humotion.model.train import train

STAGES = (("classifier", "classifier_v2.yaml", 0.10), ("classifier_eval", "classifier_eval_v2.yaml", 0.10),
          ("cvae", "cvae_v2.yaml", 0.55), ("noaction", "cvae_noaction_v2.yaml", 0.25))


def stage_config(name: str, file: str, share: float, args, out: Path) -> dict:
    """The validated config of one stage with the run's out_dir, device, budget and cache."""
    cfg = load_config(CONFIG_DIR / file)
    cfg["device"] = args.device
    cfg["data"]["cache"] = str(out / "cache")
    cfg["train"]["out_dir"] = str(out / name)
    cfg["train"]["max_minutes"] = args.minutes * share
    cfg["train"]["max_steps"] = max(1, int(cfg["train"]["max_steps"] * args.steps_scale))
    if cfg["train"]["classifier"]:
        cfg["train"]["classifier"] = str(out / "classifier" / "model.pt")
    return validate(cfg, CONFIG_DIR / file)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True, help="run folder (models, eval.json, run.json)")
    ap.add_argument("--device", choices=("auto", "cpu", "cuda"), default="auto")
    ap.add_argument("--minutes", type=float, default=40.0, help="wall-time budget of the whole run")
    ap.add_argument("--steps-scale", type=float, default=1.0, help="scale every config's max_steps")
    ap.add_argument("--eval-windows", type=int, default=None, help="evaluate on at most this many windows")
    ap.add_argument("--skip-eval", action="store_true")
    ap.add_argument("--bundle-into", help="copy the exports and a model card into this folder")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(1)
    run = {"device_requested": args.device, "cuda": torch.cuda.is_available(),
           "gpu": torch.cuda.get_device_name(0) if torch.cuda.is_available() else None, "stages": {}}
    paths = {}
    for name, file, share in STAGES:
        cfg = stage_config(name, file, share, args, out)
        t0 = time.time()
        paths[name] = train(cfg)
        export = torch.load(paths[name], map_location="cpu", weights_only=True)
        run["stages"][name] = {"config": file, "steps": export["step"], "minutes": round(export["elapsed"] / 60, 2),
                               "device": export.get("device"), "wall_minutes": round((time.time() - t0) / 60, 2)}
        print(f"{name}: {run['stages'][name]}", flush=True)
        (out / "run.json").write_text(json.dumps(run, indent=1))
    if not args.skip_eval:
        from humotion.model.evaluate import evaluate, format_table

        res = evaluate(paths["cvae"], paths["noaction"], paths["classifier_eval"], max_windows=args.eval_windows)
        (out / "eval.json").write_text(json.dumps(res, indent=1, default=float))
        (out / "eval.md").write_text(format_table(res) + "\n")
        print(format_table(res))
    if args.bundle_into:
        from humotion.model.bundle import bundle

        bundle({k: str(v) for k, v in paths.items()}, None if args.skip_eval else out / "eval.json", Path(args.bundle_into))
        print(f"bundled into {args.bundle_into}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
