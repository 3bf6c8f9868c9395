"""Do plans do what their keys ask? Fidelity of ``humotion plan`` over many keyframe files and robots.

For the bundled keyframe files and the extra ones in ``benchmarks/keyframes/`` (claps, arms up
and down, pointing then arms sideways, hands on hips, a bow with a nod, a crouch, one-arm waves
with the other arm moving), on each robot, prints per plan: the verdict, the worst key limb
direction and hand error, how close a clap's wrists and hands (their geoms) come at its clap keys, the last frame
against the last key's pose, the time stretch, and whether the model or the interpolation
fallback made it; then pass counts against the targets, and the wave's planning time with 8
candidates beside a 1-candidate run in the same process (median of --repeat, no rendering).

    python benchmarks/plan_fidelity.py [--robots humo20 op3 g1] [--samples 8] [--repeat 3]
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import mujoco
import numpy as np

from humotion.pipeline.bundled import KEYFRAMES_DIR
from humotion.pipeline.keyframes import load_keyframes
from humotion.pipeline.planner import plan
from humotion.retarget.hands import hands_apart
from humotion.retarget.robots import frame_type_of, load_robot
from humotion.retarget.targets import frame_pose

EXTRA = Path(__file__).with_name("keyframes")
STRETCH_TARGET = {"humo20": 1.25, "op3": 1.25, "g1": 1.5}


def clap_gaps_mm(robot, p, kf) -> tuple[float | None, float | None]:
    """At the keys that put both wrists within 8 cm of each other: the smallest distance (mm)
    between the plan's wrist frames, and between its hands' collision geoms (how near they come
    to touching; the IK keeps them its collision margin apart). (None, None) when no key does."""
    from humotion.motion.canonical import CANONICAL_INDEX

    J = {j: CANONICAL_INDEX[j] for j in ("l_wrist", "r_wrist")}
    claps = [k for k in kf.keys if all(k.given[i] for i in J.values())
             and np.linalg.norm(k.positions[J["l_wrist"]] - k.positions[J["r_wrist"]]) < 0.08]
    if not claps:
        return None, None
    m, d = robot.model, mujoco.MjData(robot.model)
    frames = [robot.config.target(j) for j in J]
    src = p.robot_motion.meta.get("source_time_s")
    gaps, touch = [], []
    for k in claps:
        f = int(np.argmin(np.abs(np.asarray(src) - k.time))) if src else int(round(k.time * p.robot_motion.fps))
        q = p.robot_motion.qpos[min(f, p.robot_motion.num_frames - 1)]
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        a, b = (frame_pose(m, d, t.frame, frame_type_of(m, t.frame, t.frame_type))[0] for t in frames)
        gaps.append(float(np.linalg.norm(a - b)) * 1000)
        apart = hands_apart(robot, q)
        touch.append(None if apart is None else apart * 1000)
    return min(gaps), (None if None in touch else min(touch))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--robots", nargs="*", default=["humo20", "op3", "g1"])
    ap.add_argument("--samples", type=int, default=8)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--files", nargs="*", default=None, help="keyframe files (default: bundled + benchmarks/keyframes)")
    ap.add_argument("--no-timing", action="store_true", help="skip the wave planning-time comparison")
    args = ap.parse_args()
    files = [Path(f) for f in args.files] if args.files else sorted(KEYFRAMES_DIR.glob("*.yaml")) + sorted(EXTRA.glob("*.yaml"))
    for name in args.robots:
        robot = load_robot(name)
        passed = 0
        print(f"\n== {name} (stretch target <= {STRETCH_TARGET.get(name, 1.25)})")
        print(f"{'keys':24s} {'verdict':10s} {'dir deg':>7s} {'hand mm':>7s} {'clap mm':>7s} {'touch mm':>8s} {'last rad':>8s} "
              f"{'stretch':>7s} {'made by':12s} {'s':>5s}  reasons", flush=True)
        for f in files:
            kf = load_keyframes(f)
            t = time.perf_counter()
            # The allowance per robot (the user's --max-stretch): 1.5 on the G1.
            p = plan(kf, robot, samples=args.samples, out=None, render=False, progress=False,
                     max_stretch=STRETCH_TARGET.get(name, 1.25))
            fid = p.fidelity
            passed += p.passed
            hand = None if fid["worst_hand_error_m"] is None else fid["worst_hand_error_m"] * 1000
            reasons = "; ".join((p.validation.get("reasons") or []) + fid["reasons"])[:90]
            gap, touch = clap_gaps_mm(robot, p, kf)
            print(f"{f.stem:24s} {p.verdict:10s} {_f(fid['worst_direction_deg']):>7s} {_f(hand):>7s} "
                  f"{_f(gap):>7s} {_f(touch):>8s} {_f(fid['final_joint_error_rad'], 3):>8s} {_f(fid['stretch'], 2):>7s} "
                  f"{p.meta['synthesizer'][:12]:12s} {time.perf_counter() - t:5.1f}  {reasons}", flush=True)
        print(f"{name}: {passed}/{len(files)} plans passed", flush=True)
    if args.no_timing:
        return
    robot = load_robot("humo20")
    wave = load_keyframes(KEYFRAMES_DIR / "wave.yaml")
    times = {}
    for n in (1, args.samples):
        runs = []
        for _ in range(args.repeat):
            t = time.perf_counter()
            plan(wave, robot, samples=n, out=None, render=False, progress=False)
            runs.append(time.perf_counter() - t)
        times[n] = statistics.median(runs)
    print(f"\nwave on humo20, no rendering, median of {args.repeat}: {args.samples} candidates {times[args.samples]:.2f} s, "
          f"1 candidate {times[1]:.2f} s ({times[args.samples] / times[1]:.2f}x); target <= 3 s for 8")


def _f(v, n: int = 1) -> str:
    return "-" if v is None else f"{v:.{n}f}"


if __name__ == "__main__":
    main()
