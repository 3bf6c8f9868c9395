"""Benchmark: gesture clips from ../shared/data retargeted onto the bundled robot, checked in
physics before and after repair.

Gestures: bow, bye, byebye, guide, respond, call, wave-*, raise-up-*. Prints the share that
passes the dynamic check (no fall in physics) and the full check (balance, torques, speeds,
collisions, no fall), before and after :func:`humotion.sim.repair.repair`.

    python benchmarks/sim_gestures.py [--limit N] [--robot humo20|op3|g1] [--config YAML] [--playback]
                                      [--no-repair] [--json OUT.json]

``--limit`` takes N clips spread evenly over the actions (round robin) for a quicker run.
``--config`` checks with another robot config (e.g. other servo gains for the G1, whose MJCF has
no actuators: the config's ``actuators`` section is what the check adds). ``--no-repair`` runs
the check only (the "before repair" figures), which is much quicker.
"""

from __future__ import annotations

import argparse
import collections
import random
import sys
import time

GESTURES = ("bow", "bye", "byebye", "guide", "respond", "call")
GESTURE_PREFIXES = ("wave-", "raise-up-")


def gesture_clips(limit: int | None, seed: int):
    from humotion.motion.datasets import index_clips

    clips = [c for c in index_clips() if c.action in GESTURES or c.action.startswith(GESTURE_PREFIXES)]
    if limit is None or limit >= len(clips):
        return clips
    by_action = collections.defaultdict(list)
    for c in clips:
        by_action[c.action].append(c)
    rng = random.Random(seed)
    for v in by_action.values():
        rng.shuffle(v)
    out, actions = [], sorted(by_action)
    while len(out) < limit:
        for a in actions:
            if by_action[a] and len(out) < limit:
                out.append(by_action[a].pop())
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--limit", type=int, default=None, help="number of clips (default: all)")
    ap.add_argument("--robot", default="humo20", help="robot name (humo20, op3, g1) or MJCF path")
    ap.add_argument("--config", default=None, help="robot config YAML (default: the robot's bundled one)")
    ap.add_argument("--no-repair", action="store_true", help="check only; skip the repair step")
    ap.add_argument("--playback", action="store_true",
                    help="retarget with the config's playback limits (as humotion plan and retarget --playback)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", help="write per-clip results here")
    args = ap.parse_args(argv)

    from humotion.motion.datasets import load_clip, shared_data_root
    from humotion.retarget.ik import IkOptions
    from humotion.retarget.retarget import Retargeter
    from humotion.retarget.robots import load_robot
    from humotion.sim.check import check
    from humotion.sim.repair import repair
    from humotion.sim.scene import build_sim_robot

    if shared_data_root() is None:
        print("../shared/data absent: nothing to benchmark")
        return 0
    clips = gesture_clips(args.limit, args.seed)
    robot = load_robot(args.robot, config=args.config)
    retarget = Retargeter(robot, IkOptions(playback=args.playback))
    sim = build_sim_robot(robot)
    rows, t_ret, t_chk, t_rep = [], 0.0, 0.0, 0.0
    reasons_before, reasons_after = collections.Counter(), collections.Counter()
    for i, clip in enumerate(clips):
        t0 = time.perf_counter()
        rm = retarget(load_clip(clip)).motion
        t1 = time.perf_counter()
        v = check(rm, sim)
        t2 = time.perf_counter()
        r = None if args.no_repair else repair(rm, sim, before=v)
        t3 = time.perf_counter()
        t_ret, t_chk, t_rep = t_ret + t1 - t0, t_chk + t2 - t1, t_rep + t3 - t2
        for reason in v.reasons:
            reasons_before[_kind(reason)] += 1
        row = {
            "clip": clip.path.name, "action": clip.action, "frames": rm.num_frames,
            "passed_before": v.passed, "dynamic_before": v.dynamic_passed, "fell_at_before_s": v.fell_at_s,
            "duration_before_s": rm.duration, "min_margin_before_m": v.min_margin_m,
            "max_torque_before": v.max_torque_ratio, "reasons_before": v.reasons,
        }
        row.update(_playback_figures(sim, v))
        line = (f"[{i + 1}/{len(clips)}] {clip.action:22s} {clip.path.name:48s} "
                f"before {'pass' if v.passed else 'FAIL'}/{'up' if v.dynamic_passed else 'fell'}")
        if r is not None:
            for reason in r.after.reasons:
                reasons_after[_kind(reason)] += 1
            row.update({
                "passed_after": r.after.passed, "dynamic_after": r.after.dynamic_passed,
                "duration_after_s": r.changes.get("duration_after_s", rm.duration),
                "min_margin_after_m": r.after.min_margin_m, "max_torque_after": r.after.max_torque_ratio,
                "reasons_after": r.after.reasons, "summary": r.summary(),
            })
            line += (f" -> after {'pass' if r.after.passed else 'FAIL'}/{'up' if r.after.dynamic_passed else 'fell'}"
                     f"  ({row['duration_before_s']:.1f}s -> {row['duration_after_s']:.1f}s)")
        else:
            line += (f"  joint err max {row['joint_err_max_rad']:.3f} rad ({row['joint_err_max_joint']}), "
                     f"servo saturated {row['saturated_frames']} frames")
        rows.append(row)
        print(line, flush=True)
    n = len(rows)
    share = lambda k: 100.0 * sum(r[k] for r in rows) / max(n, 1)  # noqa: E731
    up = [r for r in rows if r["dynamic_before"]]
    print()
    print(f"robot {sim.name}: {n} gesture clips ({len(set(r['action'] for r in rows))} actions)")
    if args.no_repair:
        print(f"  dynamic check (no fall):  {sum(r['dynamic_before'] for r in rows)}/{n} = {share('dynamic_before'):5.1f}%   (no repair)")
        print(f"  full check (all limits):  {share('passed_before'):5.1f}%")
    else:
        stretch = [r["duration_after_s"] / r["duration_before_s"] for r in rows if r["passed_after"]]
        print(f"  dynamic check (no fall):  before repair {share('dynamic_before'):5.1f}%   after repair {share('dynamic_after'):5.1f}%   (target >= 95%)")
        print(f"  full check (all limits):  before repair {share('passed_before'):5.1f}%   after repair {share('passed_after'):5.1f}%")
        if stretch:
            print(f"  duration after/before for passing clips: median {sorted(stretch)[len(stretch) // 2]:.2f}x, max {max(stretch):.2f}x")
    if up:
        worst = max(up, key=lambda r: r["joint_err_max_rad"])
        print(f"  clips that stay up (before repair): worst joint error {worst['joint_err_max_rad']:.3f} rad "
              f"({worst['joint_err_max_joint']}, {worst['clip']}), worst body error "
              f"{max(r['keypoint_err_max_m'] for r in up):.3f} m, servo saturated in "
              f"{sum(r['saturated_frames'] > 0 for r in up)} of {len(up)}")
    print(f"  failure kinds before: {dict(reasons_before)}")
    if not args.no_repair:
        print(f"  failure kinds after:  {dict(reasons_after)}")
    print(f"  time: retarget {t_ret:.1f}s, check {t_chk:.1f}s, repair {t_rep:.1f}s "
          f"({(t_chk) / max(n, 1):.2f}s per check)")
    if args.json:
        from humotion.fileio import write_json

        write_json(args.json, {"rows": rows})
    return 0


def _playback_figures(sim, v) -> dict:
    """Tracking error and servo saturation of the physics playback (before repair)."""
    import numpy as np

    pb = v.playback
    if pb is None or len(pb.times) == 0:
        return {"joint_err_max_rad": 0.0, "joint_err_max_joint": "", "keypoint_err_max_m": 0.0, "saturated_frames": 0}
    err = np.abs(pb.joint_error).max(axis=0)
    j = int(np.argmax(err))
    saturated = np.abs(pb.actuator_force) >= 0.99 * sim.force_limits
    return {
        "joint_err_max_rad": float(err[j]), "joint_err_max_joint": sim.joint_names[j],
        "keypoint_err_max_m": float(pb.keypoint_error.max()), "saturated_frames": int(saturated.any(axis=1).sum()),
    }


def _kind(reason: str) -> str:
    for key in ("CoM", "ZMP", "torque", "speed", "floor penetration", "self-collision", "non-foot", "fell", "no foot"):
        if key in reason:
            return key
    return "other"


if __name__ == "__main__":
    sys.exit(main())
