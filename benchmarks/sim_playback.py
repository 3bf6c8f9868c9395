"""Benchmark: physics playback speed (simulated seconds per wall-clock second) on the bundled
robot, against a bare baseline in the same process.

The baseline steps the same model with constant servo targets (``mj_step`` alone); the
measured run is :func:`humotion.sim.playback.simulate` (per-step target interpolation,
per-frame fall detection, recording, tracking errors). Target: >= 20x real time.

    python benchmarks/sim_playback.py [--robot humo20] [--seconds 10]
"""

from __future__ import annotations

import argparse
import sys
import time


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--robot", default="humo20")
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args(argv)

    import mujoco

    from humotion.sim import scenarios
    from humotion.sim.check import check
    from humotion.sim.playback import simulate
    from humotion.sim.scene import build_sim_robot

    sim = build_sim_robot(args.robot)
    plan = scenarios.gesture(sim, seconds=args.seconds)
    q = sim.model_qpos(plan)

    # Baseline: bare mj_step for the same simulated time.
    d = mujoco.MjData(sim.model)
    d.qpos[:] = q[0]
    d.ctrl[sim.joint_actuator[sim.joint_actuator >= 0]] = q[0, sim.qpos_adr[sim.joint_actuator >= 0]]
    n = int(round(args.seconds / sim.model.opt.timestep))
    base = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        mujoco.mj_step(sim.model, d, nstep=n)
        base.append(time.perf_counter() - t0)
    bare_rtf = args.seconds / min(base)

    runs = [simulate(sim, q, plan.fps) for _ in range(args.repeats)]
    best = max(runs, key=lambda p: p.realtime_factor)
    assert best.fell_at_s is None, best.fall_reason

    t0 = time.perf_counter()
    v = check(plan, sim)
    t_check = time.perf_counter() - t0

    print(f"robot {sim.name}: {sim.model.nv} dofs, {sim.model.nu} servos, timestep {sim.model.opt.timestep * 1000:.1f} ms, "
          f"{args.seconds:.0f} s slow-gesture plan at {plan.fps:.0f} fps")
    print(f"  baseline bare mj_step:      {bare_rtf:7.1f}x real time")
    print(f"  humotion.sim.simulate:      {best.realtime_factor:7.1f}x real time "
          f"({best.realtime_factor / bare_rtf:.2f} of bare; target >= 20x)")
    print(f"  full check (kinematics + inverse dynamics + playback): {t_check:.2f} s wall "
          f"= {args.seconds / t_check:.1f}x real time, passed={v.passed}")
    return 0 if best.realtime_factor >= 20 else 1


if __name__ == "__main__":
    sys.exit(main())
