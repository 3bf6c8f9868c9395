"""Time the CVAE: checkpoint load, and 50 samples x 64 frames from one partial motion, against
per-joint linear interpolation of the same 50 windows in the same process.

    python benchmarks/model_sampling.py [--checkpoint PATH] [--reps 10] [--threads 1]

Target (issue 12): 50 x 64 frames in <= 0.1 s on one CPU thread; load < 1 s. Also times
classifier-free guidance (--guidance, a second decoder pass), reported beside it.
"""

import argparse
import statistics
import sys
import time

import numpy as np
import torch

from humotion.model.evaluate import linear_interpolation
from humotion.model.sampling import BUNDLED, load_model
from humotion.motion.canonical import CANONICAL
from humotion.motion.masks import completion_mask
from humotion.motion.motion import Motion


def _partial(T=64):
    """A real test window when ../shared is here, else the canonical rest pose."""
    from humotion.motion.datasets import index_clips, load_clip, shared_data_root
    from humotion.motion.preprocess import resample

    mask = completion_mask(T, 21, 30)
    if shared_data_root() is not None:
        clip = next(c for c in index_clips(datasets=("bandai2",)) if c.split == "test" and c.action == "walk")
        m = resample(load_clip(clip), 25.0).slice(0, T)
        mask &= m.mask
        pos = np.where(mask[..., None], m.positions, 0.0)
        return Motion(pos, 25.0, CANONICAL, action="walk", mask=mask), clip.name
    rest = np.zeros((21, 3), np.float32)
    for j, p in enumerate(CANONICAL.parents):
        rest[j] = CANONICAL.offsets[j] + (rest[p] if p >= 0 else 0)
    pos = np.where(mask[..., None], np.repeat(rest[None], T, 0), 0.0)
    return Motion(pos, 25.0, CANONICAL, mask=mask), "rest pose"


def _timed(model, partial, args, r, switch: str | None = None, **kw) -> float | None:
    """Seconds of one draw of ``args.n`` (seed r) with the model's ``switch`` turned off (None
    where it is off already)."""
    old = getattr(model, switch) if switch else None
    if switch and not old:
        return None
    if switch:
        setattr(model, switch, False)
    t0 = time.perf_counter()
    model.sample(partial, n=args.n, seed=r, **kw)
    out = time.perf_counter() - t0
    if switch:
        setattr(model, switch, old)
    return out


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--checkpoint", default=None)
    ap.add_argument("--reps", type=int, default=10)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("-n", type=int, default=50)
    ap.add_argument("--guidance", type=float, default=2.0, help="scale for the guided timing")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    path = args.checkpoint or BUNDLED
    if not __import__("pathlib").Path(path).is_file():
        print(f"skip: no checkpoint at {path}")
        return 0
    t0 = time.perf_counter()
    model = load_model(path)
    load_s = time.perf_counter() - t0
    partial, what = _partial()
    model.sample(partial, n=args.n, seed=0)  # warm-up
    guided = {"action": model.actions[0] if model.uses_actions else None, "guidance": args.guidance}
    # interleaved, one draw of each per round, so a machine's drift weighs on all alike
    variants = {"model": {}, "guided": guided, "fit_body": {}, "rigid": {}, "smoothing": {}}
    times: dict[str, list] = {k: [] for k in variants}
    for r in range(args.reps):
        for k, kw in variants.items():
            t = _timed(model, partial, args, r, None if k in ("model", "guided") else k, **kw)
            if t is not None:
                times[k].append(t)
    t_model, t_guided = times["model"], times["guided"]
    # without: carrying the keys onto the data's bones and back, laying the drawn bones at the
    # window's lengths, the low-pass over the synthesized frames
    t_nofit, t_free, t_rough = times["fit_body"], times["rigid"], times["smoothing"]
    t_lin = []
    for _ in range(args.reps):
        t0 = time.perf_counter()
        for _ in range(args.n):
            linear_interpolation(partial.positions, partial.mask)
        t_lin.append(time.perf_counter() - t0)
    m, lin = statistics.median(t_model), statistics.median(t_lin)
    params = sum(p.numel() for n, p in model.net.named_parameters() if not n.startswith("encoder_b."))  # inference part
    size_mb = __import__("os").path.getsize(path) / 1e6
    print(f"checkpoint {path} ({size_mb:.1f} MB, {params / 1e6:.2f} M parameters), input: {what}")
    print(f"load:                       {load_s:.3f} s   (target < 1 s)")
    print(f"CVAE {args.n} x 64 frames:       {m:.3f} s   median of {args.reps}, {args.threads} thread(s)  (target <= 0.1 s)")
    print(f"  with guidance {args.guidance:g}:         {statistics.median(t_guided):.3f} s   (two decoder passes)")
    if t_nofit:
        print(f"  without the body fit:     {statistics.median(t_nofit):.3f} s   (`model.fit_body = False`)")
    if t_free:
        print(f"  without fixed bones:      {statistics.median(t_free):.3f} s   (`model.rigid = False`)")
    if t_rough:
        print(f"  without smoothing:        {statistics.median(t_rough):.3f} s   (`model.smoothing = 0`)")
    print(f"linear interpolation x {args.n}:  {lin:.3f} s   same windows, same process")
    print(f"ratio CVAE / linear:        {m / lin:.1f}x")
    print(f"per sample:                 {1000 * m / args.n:.2f} ms")
    return 0 if m <= 0.1 and load_s < 1.0 else 1


if __name__ == "__main__":
    sys.exit(main())
