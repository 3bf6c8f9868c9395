"""Load every clip in ../shared/data; print clips, frames and seconds per class, and throughput.

    python benchmarks/data_load.py [--limit N]
"""

import argparse
import sys
import time
from collections import defaultdict

from humotion.motion.datasets import index_clips, load_clip, shared_data_root
from humotion.motion.preprocess import resample


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--limit", type=int, default=None)
    args = ap.parse_args()
    if shared_data_root() is None:
        print("skip: ../shared/data is absent")
        return 0
    clips = index_clips()[: args.limit]
    stats = defaultdict(lambda: [0, 0, 0.0])
    frames = 0
    t0 = time.perf_counter()
    for clip in clips:
        m = load_clip(clip)
        s = stats[(clip.dataset, clip.action)]
        s[0] += 1
        s[1] += m.num_frames
        s[2] += m.duration
        frames += m.num_frames
    load_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    for clip in clips[:50]:
        resample(load_clip(clip), 25.0)
    both_s = time.perf_counter() - t0
    print(f"{'dataset':8s} {'action':22s} {'clips':>5s} {'frames':>8s} {'seconds':>8s}")
    for (ds, action), (n, f, sec) in sorted(stats.items()):
        print(f"{ds:8s} {action:22s} {n:5d} {f:8d} {sec:8.1f}")
    total_sec = sum(s[2] for s in stats.values())
    print(f"total: {len(clips)} clips, {frames} frames, {total_sec / 60:.1f} min of motion")
    print(f"load: {load_s:.2f} s, {frames / load_s:,.0f} frames/s, {len(clips) / load_s:.1f} clips/s")
    print(f"load+resample to 25 fps (first 50 clips): {both_s:.2f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
