"""Feet held on locomotion: contact coverage and foot sliding on held-out walks and runs.

For each robot, retargets walk and run clips of the test split (performers and styles the
model never trained on: Bandai Namco and CMU, ``humotion.motion.datasets``) and prints, per
clip and per robot, the share of the human's contact frames in which the robot's foot is held
on the floor (``contact_coverage``) and the foot sliding while held (mm/frame). Targets:
coverage >= 0.8 and sliding <= 1 mm/frame on every robot.

    python benchmarks/locomotion_contacts.py                      # humo20, op3, g1; 8 clips each
    python benchmarks/locomotion_contacts.py --robots g1 --frames 300
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import sys  # noqa: E402


from humotion.motion.datasets import index_clips, load_clip  # noqa: E402
from humotion.retarget.retarget import Retargeter  # noqa: E402

CLIPS = (  # held-out (test split) walks and runs: 4 walks, 4 runs, 3 sources
    "bandai1/dataset-1_walk_childish_001", "bandai1/dataset-1_walk_proud_001",
    "bandai2/dataset-2_walk_normal_005", "cmu/walking_6",
    "bandai1/dataset-1_run_feminine_001", "bandai1/dataset-1_run_tired_001",
    "bandai2/dataset-2_run_normal_005", "cmu/running_1",
)
COVERAGE_MIN, SLIDING_MAX = 0.8, 1.0


def _clips(max_seconds: float):
    index = {c.name: c for c in index_clips()}
    missing = [n for n in CLIPS if n not in index]
    if missing:
        sys.exit(f"clips not found under ../shared/data: {missing}")
    for name in CLIPS:
        clip = index[name]
        assert clip.split == "test", name
        m = load_clip(clip)
        yield name, m.slice(0, min(m.num_frames, int(round(max_seconds * m.fps))))


def _fmt(x, spec: str) -> str:
    return "null" if x is None else format(x, spec)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", nargs="+", default=["humo20", "op3", "g1"])
    ap.add_argument("--seconds", type=float, default=6.0, help="cut each clip to this long (s)")
    a = ap.parse_args(argv)
    clips = list(_clips(a.seconds))
    ok = True
    summary = []
    for robot in a.robots:
        rt = Retargeter(robot)
        held = human = 0
        slide, worst = [], []
        print(f"\n{robot}: clip, frames, human contact frames, coverage, sliding mean / max (mm/frame)")
        for name, motion in clips:
            r = rt(motion)
            m = r.metrics
            h = int(r.targets.contacts.sum())
            human += h
            held += round(m.contact_coverage * h) if m.contact_coverage is not None else 0
            s = m.foot_sliding_mean_mm_per_frame
            if s is not None:
                slide.append((s, m.contact_frames))
            worst.append(m.contact_coverage if m.contact_coverage is not None else 0.0)
            print(f"  {name:40s} {m.frames:5d} {h:5d}  {_fmt(m.contact_coverage, '.3f')}  "
                  f"{_fmt(s, '.2f')} / {_fmt(m.foot_sliding_max_mm_per_frame, '.2f')}")
        cov = held / human if human else None
        sl = (sum(s * n for s, n in slide) / max(sum(n for _, n in slide), 1)) if slide else None
        good = cov is not None and min(worst) >= COVERAGE_MIN and sl is not None and sl <= SLIDING_MAX
        ok &= good
        summary.append((robot, cov, min(worst), sl))
        print(f"  {robot}: coverage {_fmt(cov, '.3f')} (worst clip {min(worst):.3f}), sliding {_fmt(sl, '.2f')} mm/frame "
              f"-> {'meets' if good else 'MISSES'} coverage >= {COVERAGE_MIN} and sliding <= {SLIDING_MAX}")
    print("\nrobot   coverage  worst clip  sliding (mm/frame)")
    for robot, cov, w, sl in summary:
        print(f"{robot:7s} {_fmt(cov, '.3f'):>8s}  {w:10.3f}  {_fmt(sl, '.2f'):>8s}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
