"""``humotion train``, ``humotion sample`` and ``humotion evaluate``."""

from __future__ import annotations

from pathlib import Path

from humotion.model.config import SAMPLING_TEMPERATURE, SMOOTHING_S


def register(sub) -> None:
    p = sub.add_parser("train", help="train the CVAE or an action classifier from a YAML config",
                       description="Train what the config's `kind` names (cvae | classifier). Runs under "
                       "torchrun for multi-process DDP. A run resumes from OUT_DIR/last.pt unless --fresh.")
    p.add_argument("--config", required=True, help="YAML training config (see humotion/model/configs/)")
    p.add_argument("--fresh", action="store_true", help="ignore an existing checkpoint in out_dir")
    p.add_argument("--out-dir", help="override train.out_dir")
    p.add_argument("--max-steps", type=int, help="override train.max_steps")
    p.add_argument("--max-minutes", type=float, help="override train.max_minutes")
    p.add_argument("--device", choices=("cpu", "cuda", "auto"), help="override device")
    p.set_defaults(func=run_train)

    p = sub.add_parser("sample", help="synthesize full motions from a partial one",
                       description="Fill the frames/joints a partial motion leaves out (its mask) with the CVAE.")
    p.add_argument("input", nargs="?", help="partial motion (.npz with positions (T,21,3), mask (T,21), fps; "
                   "or any file humotion.motion.io reads)")
    p.add_argument("--out", "-o", "--output", dest="output",
                   help="output .npz: positions (n, T, 21, 3), mask, fps, joints, action")
    p.add_argument("--list-actions", action="store_true", help="print the model's action labels and exit")
    p.add_argument("-n", type=int, default=1, help="number of samples")
    p.add_argument("--action", help="action label (see `humotion sample --list-actions`)")
    p.add_argument("--seed", type=int)
    p.add_argument("--temperature", type=float, default=SAMPLING_TEMPERATURE,
                   help="scale of the prior's spread: above 1 gives more varied draws (as `plan`)")
    p.add_argument("--guidance", type=float, default=1.0,
                   help="classifier-free guidance scale for --action (default 1: the plain conditional model)")
    p.add_argument("--smoothing", type=float, default=SMOOTHING_S,
                   help=f"Gaussian sigma in seconds of the low-pass over the synthesized frames (default {SMOOTHING_S:g}; 0: off)")
    p.add_argument("--fps", type=float, help="frame rate of the output (default: the model's); an input at "
                   "another rate than the model's is resampled to it first")
    p.add_argument("--checkpoint", help="model checkpoint (default: the bundled one)")
    p.set_defaults(func=run_sample)

    p = sub.add_parser("evaluate", help="paper metrics of the CVAE against baselines on the test split",
                       description="Completion MPJPE (best of 50, centred 30-frame gap), FID_g, FID_a, IS, "
                       "Diversity and action accuracy for generation from 10 initial frames, with linear "
                       "interpolation, last-pose hold, the model without labels and real-vs-real FID.")
    p.add_argument("--checkpoint", help="CVAE checkpoint (default: bundled cvae.pt)")
    p.add_argument("--noaction", help="no-action CVAE checkpoint (default: bundled cvae_noaction.pt)")
    p.add_argument("--classifier", help="evaluation classifier (default: bundled classifier_eval.pt)")
    p.add_argument("--max-windows", type=int, help="evaluate on at most this many test windows")
    p.add_argument("--samples", type=int, default=50, help="samples per window for best-of-N MPJPE")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", help="write the numbers to this JSON file")
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    p.add_argument("--temperature", type=float, default=1.0, help="scale of the prior's spread for the draws")
    p.add_argument("--guidance", type=float, default=1.0, help="classifier-free guidance scale for the draws")
    p.add_argument("--smoothing", type=float, default=SMOOTHING_S,
                   help=f"seconds of the low-pass over the synthesized frames (default {SMOOTHING_S:g}; 0: the network's own frames)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.set_defaults(func=run_evaluate)


def run_train(args) -> int:
    import os

    from humotion.fileio import prepare_out_dir
    from humotion.model.config import load_config, validate
    from humotion.model.train import train

    cfg = load_config(args.config)
    if args.out_dir:
        cfg["train"]["out_dir"] = args.out_dir
    if args.max_steps:
        cfg["train"]["max_steps"] = args.max_steps
    if args.max_minutes:
        cfg["train"]["max_minutes"] = args.max_minutes
    if args.device:
        cfg["device"] = args.device
    cfg = validate(cfg, args.config)
    if os.environ.get("RANK", "0") == "0":  # under torchrun only rank 0 writes into out_dir
        prepare_out_dir(cfg["train"]["out_dir"], field="train.out_dir")
    out = train(cfg, fresh=args.fresh)
    print(f"wrote {out}")
    return 0


def run_sample(args) -> int:
    import numpy as np

    from humotion import limits
    from humotion.errors import InputError
    from humotion.fileio import atomic_write, check_writable_file
    from humotion.model.sampling import check_smoothing, load_model, read_partial
    from humotion.motion.preprocess import resample

    smoothing = check_smoothing(args.smoothing, field="--smoothing")
    model = load_model(args.checkpoint)
    model.smoothing = smoothing
    if args.list_actions:
        print("\n".join(model.actions) if model.uses_actions else "(this model takes no action labels)")
        return 0
    if not args.input or not args.output:
        raise InputError("sample needs an input motion and --out OUTPUT (or --list-actions)")
    if args.fps is not None:
        limits.check_fps(args.fps, field="--fps")
    if args.n < 1:
        raise InputError(f"must be at least 1, got {args.n}", field="-n")
    check_writable_file(args.output, field="--out")
    partial = read_partial(args.input)
    if abs(partial.fps - model.fps) > 1e-6:
        print(f"resampling the input from {partial.fps:g} to the model's {model.fps:g} fps")
        partial = resample(partial, model.fps)
    samples = _sample_in_batches(model, partial, args)
    fps = model.fps if args.fps is None else float(args.fps)
    samples = [resample(s, fps) for s in samples]
    given = resample(partial, fps).mask
    out = Path(args.output)
    arrays = {
        "positions": np.stack([s.positions for s in samples]),
        "mask": given,
        "fps": np.float32(fps),
        "joints": np.array(samples[0].skeleton.names),
        "action": np.array(args.action or ""),
    }
    atomic_write(out, lambda f: np.savez(f, **arrays))
    print(f"wrote {len(samples)} samples of {samples[0].num_frames} frames to {out}")
    return 0


SAMPLE_BATCH = 50  # draws per model call: a bar advances per batch


def _sample_in_batches(model, partial, args) -> list:
    """``args.n`` draws in batches of SAMPLE_BATCH, with a progress bar when there are several."""
    import numpy as np

    from humotion.progress import bar, wanted

    base = args.seed if args.seed is not None else int(np.random.SeedSequence().entropy % (2 ** 62))
    out, starts = [], range(0, args.n, SAMPLE_BATCH)
    with bar(len(starts), "sampling", "batch", enabled=len(starts) > 1 and wanted()) as shown:
        for k, s in enumerate(starts):
            out += model.sample(partial, n=min(SAMPLE_BATCH, args.n - s), action=args.action, seed=base + k,
                                temperature=args.temperature, guidance=args.guidance)
            shown.update(1)
    return out


def run_evaluate(args) -> int:
    import torch

    from humotion.fileio import check_writable_file
    from humotion.model.evaluate import evaluate, format_table
    from humotion.progress import wanted

    if args.json:
        check_writable_file(args.json, field="--json")  # before the 100 s it takes, not after
    torch.set_num_threads(max(1, args.threads))
    results = evaluate(checkpoint=args.checkpoint, noaction=args.noaction, classifier=args.classifier,
                       max_windows=args.max_windows, samples=args.samples, seed=args.seed,
                       temperature=args.temperature, guidance=args.guidance, smoothing=args.smoothing,
                       progress=wanted(args.quiet))
    print(format_table(results))
    if args.json:
        from humotion.fileio import write_json

        write_json(args.json, results)
        print(f"wrote {args.json}")
    return 0

