"""Benchmark: retiming along the path (TOPP-RA, :mod:`humotion.sim.retime`) against the old
fixed-factor segment stretch, on gesture clips of ../shared/data retargeted onto humo20 at
the servo's speed (:func:`humotion.retarget.retarget`, default IkOptions).

For each clip: the check as retargeted; then three ways to make it pass, each checked in full
(:func:`humotion.sim.check.check_qpos`, physics included):

- ``retime``: :func:`humotion.sim.retime.retime` alone, with the check's limits;
- ``repair``: :func:`humotion.sim.repair.repair_qpos` (rebalance + retime, as shipped);
- ``old stretch``: the repair as it was before the retimer: rebalance, then each round the
  segments that still fail slowed by ``stretch_factor`` (cosine-ramped, up to ``max_stretch``),
  resampled by linear interpolation. Its code is copied below, as the baseline only.

Prints the pass rate and the median / max stretch (duration after / before) of each, and
their time.

    python benchmarks/sim_retime.py [--clips N] [--seed S] [--json OUT.json]

``--clips`` (default 60) takes N clips spread evenly over the gesture actions.
"""

from __future__ import annotations

import argparse
import collections
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from sim_gestures import _kind, gesture_clips  # noqa: E402  (the same clip selection)


# -- the baseline: the old segment stretch (humotion/sim/retime.py and repair.py before TOPP-RA) --

def old_segment_factors(T, fps, mask, factor, pad_s):
    f = np.ones(max(T - 1, 0))
    hit = np.flatnonzero(np.asarray(mask, bool))
    if len(hit) == 0 or T < 2:
        return f
    pad = max(int(round(pad_s * fps)), 1)
    idx = np.arange(T - 1)
    dist = np.min(np.abs(idx[:, None] - hit[None, :]), axis=1).astype(float)
    w = np.where(dist <= pad, 1.0, np.clip(1.0 - (dist - pad) / pad, 0.0, 1.0))
    w = np.where(w < 1.0, 0.5 - 0.5 * np.cos(np.pi * w), 1.0)
    return 1.0 + (factor - 1.0) * w


def old_stretch(model, qpos, fps, factors):
    import mujoco

    T = len(qpos)
    if T < 2:
        return qpos.copy()
    t_src = np.concatenate([[0.0], np.cumsum(factors)])
    n_new = int(np.floor(t_src[-1] + 1e-9)) + 1
    out = np.empty((n_new, model.nq))
    dq = np.zeros(model.nv)
    for k in range(n_new):
        i = int(np.clip(np.searchsorted(t_src, k, side="right") - 1, 0, T - 2))
        u = float(np.clip((k - t_src[i]) / factors[i], 0.0, 1.0))
        mujoco.mj_differentiatePos(model, dq, 1.0, qpos[i], qpos[i + 1])
        q = qpos[i].copy()
        mujoco.mj_integratePos(model, q, dq, u)
        out[k] = q
    return out


def old_stretch_repair(sim, qpos, fps, settings, before):
    """(qpos, validation) of the old repair loop: rebalance + fixed-factor segment stretch."""
    from humotion.sim.check import check_qpos
    from humotion.sim.ik import BalanceIK
    from humotion.sim.repair import _has, _offending_frames, _score, rebalance

    rs = settings.repair
    if before.passed:
        return qpos, before
    ik = BalanceIK(sim, rs)
    T = len(qpos)
    factors = np.ones(max(T - 1, 0))
    balance_issue = _has(before.reasons, "CoM", "ZMP", "fell", "no foot")
    best = (_score(before), qpos, before)
    for rnd in range(rs.max_rounds):
        base = qpos
        if balance_issue:
            base, _ = rebalance(sim, qpos, fps, before, rs.support_shrink_m * 1.25 ** rnd, ik)
        current = old_stretch(sim.model, base, fps, factors) if (factors > 1).any() else base
        v = check_qpos(sim, current, fps, settings)
        if _score(v) > best[0]:
            best = (_score(v), current, v)
        if v.passed:
            break
        balance_issue = balance_issue or _has(v.reasons, "CoM", "ZMP", "fell", "no foot")
        mask_new = _offending_frames(v, fps, settings)
        if not mask_new.any():
            continue
        t_src = np.concatenate([[0.0], np.cumsum(factors)])
        src = np.clip(np.searchsorted(t_src, np.flatnonzero(mask_new), side="right") - 1, 0, T - 1)
        mask = np.zeros(T, bool)
        mask[src] = True
        grow = old_segment_factors(T, fps, mask, rs.stretch_factor, rs.stretch_pad_s)
        factors = np.minimum(factors * grow, rs.max_stretch)
    return best[1], best[2]


# -- the run ---------------------------------------------------------------------------------

def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--clips", type=int, default=60, help="number of gesture clips (default 60; 383 is all)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", help="write per-clip results here")
    args = ap.parse_args(argv)

    from humotion.motion.datasets import load_clip, shared_data_root
    from humotion.retarget import load_robot, retarget
    from humotion.sim.check import check_qpos
    from humotion.sim.repair import repair_qpos
    from humotion.sim.retime import retime
    from humotion.sim.scene import build_sim_robot
    from humotion.sim.settings import default_settings

    if shared_data_root() is None:
        print("../shared/data absent: nothing to benchmark")
        return 0
    settings = default_settings()
    robot = load_robot("humo20")
    sim = build_sim_robot(robot)
    clips = gesture_clips(args.clips, args.seed)
    methods = ("retime", "repair", "old stretch")
    rows, seconds = [], collections.Counter()
    for i, clip in enumerate(clips):
        rm = retarget(load_clip(clip), robot).motion
        q, fps = sim.model_qpos(rm), rm.fps
        v = check_qpos(sim, q, fps, settings)
        row = {"clip": clip.path.name, "action": clip.action, "frames": len(q), "passed_before": v.passed,
               "reasons_before": v.reasons}
        for name in methods:
            t0 = time.perf_counter()
            if name == "retime":
                out = retime(sim, q, fps, settings=settings).qpos
                after = check_qpos(sim, out, fps, settings)
            elif name == "repair":
                out, _, after, _ = repair_qpos(sim, q, fps, settings, before=v)
            else:
                out, after = old_stretch_repair(sim, q, fps, settings, v)
            seconds[name] += time.perf_counter() - t0
            row[name] = {"passed": after.passed, "stretch": len(out) / len(q), "reasons": after.reasons}
        rows.append(row)
        print(f"[{i + 1}/{len(clips)}] {clip.action:18s} {clip.path.name:46s} before {'pass' if v.passed else 'FAIL'}  "
              + "  ".join(f"{m} {'pass' if row[m]['passed'] else 'FAIL'} x{row[m]['stretch']:.2f}" for m in methods),
              flush=True)
    n = len(rows)
    print()
    print(f"humo20, {n} gesture clips retargeted at servo speed; full check (physics included):")
    print(f"  as retargeted: {sum(r['passed_before'] for r in rows)}/{n} pass; failure kinds "
          f"{dict(collections.Counter(_kind(x) for r in rows for x in r['reasons_before']))}")
    for m in methods:
        passed = [r for r in rows if r[m]["passed"]]
        st = [r[m]["stretch"] for r in rows]
        st_pass = [r[m]["stretch"] for r in passed] or [float("nan")]
        kinds = collections.Counter(_kind(x) for r in rows for x in r[m]["reasons"])
        print(f"  {m:12s}: {len(passed)}/{n} = {100 * len(passed) / max(n, 1):5.1f}% pass; stretch median "
              f"{statistics.median(st):.2f}x max {max(st):.2f}x (passing clips: median "
              f"{statistics.median(st_pass):.2f}x, max {max(st_pass):.2f}x); {seconds[m]:.0f} s; "
              f"still failing on {dict(kinds)}")
    both = [r for r in rows if r["repair"]["passed"] and r["old stretch"]["passed"]]
    if both:
        ratio = [r["repair"]["stretch"] / r["old stretch"]["stretch"] for r in both]
        print(f"  clips both repairs pass ({len(both)}): repair's duration / old stretch's: median "
              f"{statistics.median(ratio):.2f}, max {max(ratio):.2f}")
    if args.json:
        from humotion.fileio import write_json

        write_json(args.json, {"rows": rows})
    return 0


if __name__ == "__main__":
    sys.exit(main())
