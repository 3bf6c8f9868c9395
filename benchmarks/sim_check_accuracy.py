"""Benchmark: is the check right? Constructed plans with a known answer on the bundled robot.

Must pass: still standing (several lengths), slow arm gestures (several amplitudes and
speeds). Must fail: the CoM led out of the support polygon (forward, backward, sideways,
several distances), a foot lifted while leaning away from the stance foot (either side).
Also reports whether the repair fixes the leaning plans (the foot-lift ones may stay
unrepairable, which must then be reported, never passed).

    python benchmarks/sim_check_accuracy.py [--robot humo20]
"""

from __future__ import annotations

import argparse
import sys
import time


def cases(sim):
    from humotion.sim import scenarios as s

    yield "stand 2s", True, s.standing(sim, seconds=2.0)
    yield "stand 6s", True, s.standing(sim, seconds=6.0)
    for amp, freq in ((0.3, 0.3), (0.5, 0.5), (0.8, 0.4)):
        yield f"gesture amp {amp} rad {freq} Hz", True, s.gesture(sim, seconds=4.0, amplitude=amp, frequency=freq)
    for direction, name in (((1, 0), "forward"), ((-1, 0), "backward"), ((0, 1), "left")):
        for dist in (0.12, 0.2):
            yield f"lean {name} {dist:.2f} m", False, s.lean(sim, distance=dist, direction=direction)
    for side in ("left", "right"):
        yield f"lift {side} foot, lean toward it", False, s.lift_foot_leaning(sim, side=side)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--robot", default="humo20")
    args = ap.parse_args(argv)

    from humotion.sim.check import check
    from humotion.sim.repair import repair
    from humotion.sim.scene import build_sim_robot

    sim = build_sim_robot(args.robot)
    right, total = 0, 0
    print(f"robot {sim.name}")
    print(f"{'case':34s} {'expect':6s} {'got':6s} {'CoM margin':>10s} {'fell at':>8s}  repair")
    t0 = time.perf_counter()
    for name, expect, plan in cases(sim):
        v = check(plan, sim)
        total += 1
        right += v.passed == expect
        rep = ""
        if not v.passed:
            r = repair(plan, sim, before=v)
            assert r.repaired == r.after.passed
            rep = ("repaired" if r.repaired else "unrepairable") + f" (margin {r.after.min_margin_m * 1000:.0f} mm)"
        fell = "-" if v.fell_at_s is None else f"{v.fell_at_s:.2f}s"
        margin = v.min_margin_m * 1000 if v.min_margin_m > -1 else float("-inf")
        print(f"{name:34s} {'pass' if expect else 'fail':6s} {'pass' if v.passed else 'fail':6s} "
              f"{margin:8.1f}mm {fell:>8s}  {rep}")
    print(f"\ncorrect verdicts: {right}/{total} ({time.perf_counter() - t0:.1f} s)")
    return 0 if right == total else 1


if __name__ == "__main__":
    sys.exit(main())
