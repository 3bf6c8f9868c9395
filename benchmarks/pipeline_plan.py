"""Pipeline timings: a 4 s gesture planned with 8 candidates (target <= 20 s), against a
1-candidate plan run in the same process (the baseline), and the whole demo (target <= 60 s).

    python benchmarks/pipeline_plan.py [--samples 8] [--skip-demo]
"""

import argparse
import sys
import tempfile
import time
import warnings
from pathlib import Path

from humotion.pipeline.bundled import KEYFRAMES_DIR
from humotion.pipeline.demo import demo
from humotion.pipeline.planner import plan
from humotion.retarget.robots import load_robot


def timed(fn):
    t = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--samples", type=int, default=8)
    ap.add_argument("--keyframes", default=str(KEYFRAMES_DIR / "wave.yaml"))
    ap.add_argument("--skip-demo", action="store_true")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    robot = load_robot("humo20")
    with tempfile.TemporaryDirectory() as tmp:
        base, t1 = timed(lambda: plan(args.keyframes, robot, samples=1, out=None, render=False, progress=False))
        many, tn = timed(lambda: plan(args.keyframes, robot, samples=args.samples, out=None, render=False, progress=False))
        full, tf = timed(lambda: plan(args.keyframes, robot, samples=args.samples, out=Path(tmp) / "p", progress=False))
        print(f"keyframes: {Path(args.keyframes).name}, {base.human.duration:.2f} s of motion, synthesizer {many.meta['synthesizer']}")
        print(f"plan, 1 candidate, no render (baseline): {t1:6.2f} s  passed={base.passed}")
        print(f"plan, {args.samples} candidates, no render:        {tn:6.2f} s  passed={many.passed}  ({tn / t1:.2f}x baseline, "
              f"{tn / args.samples:.2f} s per candidate; target <= 20 s)")
        print(f"plan, {args.samples} candidates + report:           {tf:6.2f} s  passed={full.passed}")
        for k, v in many.meta["timings_s"].items():
            print(f"    {k:18s} {v:6.2f} s")
        if not args.skip_demo:
            _, td = timed(lambda: demo(Path(tmp) / "demo", keyframes=KEYFRAMES_DIR / "wave.yaml"))
            print(f"humotion demo: {td:.1f} s (target <= 60 s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
