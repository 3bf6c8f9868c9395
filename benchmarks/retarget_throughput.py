"""Retarget quality and throughput on real clips, ours vs a GMR-style configuration.

For each robot (humo20, Menagerie OP3, Unitree G1) and a subset of the Bandai Namco and CMU
clips in ../shared/data, this runs

* ours: one warm-started mink solve per frame with ConfigurationLimit, VelocityLimit,
  CollisionAvoidanceLimit (self + floor), pinned feet, ground alignment;
* GMR-style: the same scaled targets, two IK stages of frame tasks (stage 1: root and feet,
  stage 2: all), up to 10 iterations per frame and stage, ConfigurationLimit only (no velocity,
  collision or floor limit, no foot pinning),

in the same process on one core, and prints the issue's target metrics and frames/s side by side
(each method's fastest of ``--repeat`` passes over all the clips: the machine is shared).

    python benchmarks/retarget_throughput.py                 # 4 Bandai + 2 CMU clips per robot
    python benchmarks/retarget_throughput.py --bandai 10 --cmu 4 --robots humo20 g1
    python benchmarks/retarget_throughput.py --playback      # the limits humotion plan uses

The GMR-style column's contact figures are over the human's contact frames (it pins nothing);
ours are over the frames where the robot's foot is held on the floor (contact_coverage: their
share of the human's contact frames).
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import mink  # noqa: E402
import numpy as np  # noqa: E402
from mink.lie import SE3  # noqa: E402

from humotion.motion.canonical import to_canonical  # noqa: E402
from humotion.motion.datasets import index_clips, load_clip, shared_root  # noqa: E402
from humotion.retarget.ik import SOLVER, IkOptions  # noqa: E402
from humotion.retarget.retarget import Retargeter  # noqa: E402
from humotion.retarget.targets import build_targets  # noqa: E402

TARGETS = {  # the targets: (metric, comparison, bound)
    "joint_limit_violations": ("==", 0),
    "velocity_limit_violations": ("==", 0),
    "self_collision_frames": ("==", 0),
    "contact_height_mean_mm": ("<=", 5.0),
    "contact_height_max_mm": ("<=", 5.0),
    "foot_sliding_mean_mm_per_frame": ("<=", 1.0),
    "floor_penetration_mm": ("<=", 2.0),
    "hand_error_mean_mm": ("<=", 30.0),
}
FPS_TARGETS = {"humo20": 2000.0, "g1": 1000.0}  # frames/s end to end on one core, all limits on
SHOWN = ("hand_error_mean_mm", "keypoint_error_mean_mm", "joint_limit_violations", "velocity_limit_violations",
         "max_velocity_ratio", "self_collision_frames", "contact_coverage", "contact_height_mean_mm", "contact_height_max_mm",
         "foot_sliding_mean_mm_per_frame", "floor_penetration_mm", "jitter_rad_s2")


def gmr_style_solve(retargeter: Retargeter, targets, fps: float, max_iter: int = 10, tol: float = 1e-3):
    """GMR's scheme on our targets: two IK stages of FrameTasks per frame, each iterated up to
    ``max_iter`` times until the error stops improving, ConfigurationLimit only."""
    solver = retargeter.solver
    model = solver.model
    conf = mink.Configuration(model)
    conf.update(solver.initial_q(targets))
    dt = 1.0 / fps
    tasks = solver.make_tasks(targets)
    n = len(tasks)
    stage1 = [tasks[0], tasks[n - 2], tasks[n - 1]]  # root and feet
    limits = [mink.ConfigurationLimit(model)]
    poses = [fr.pose for fr in targets.frames]
    qpos = np.empty((len(targets.contacts), model.nq))
    for t in range(len(qpos)):
        for task, pose in zip(tasks, poses):
            task.transform_target_to_world = SE3(pose[t])
        for stage in (stage1, tasks):
            last = np.inf
            for _ in range(max_iter):
                v = mink.solve_ik(conf, stage + [solver.posture_task], dt, SOLVER, damping=0.5, limits=limits)
                conf.integrate_inplace(v, dt)
                err = sum(float(np.linalg.norm(tk.compute_error(conf))) for tk in stage)
                if last - err < tol:
                    break
                last = err
        qpos[t] = conf.q
    return qpos


def pick_clips(n_bandai: int, n_cmu: int):
    clips = index_clips()
    bandai = [c for c in clips if c.dataset.startswith("bandai")]
    cmu = [c for c in clips if c.dataset == "cmu" and c.split == "test"]
    # Spread over actions: every k-th clip of the sorted list.
    bandai = sorted(bandai, key=lambda c: str(c.path))
    cmu = sorted(cmu, key=lambda c: str(c.path))
    step_b = max(1, len(bandai) // max(n_bandai, 1))
    step_c = max(1, len(cmu) // max(n_cmu, 1))
    return bandai[::step_b][:n_bandai] + cmu[::step_c][:n_cmu]


def aggregate(rows: list[dict]) -> dict:
    out = {}
    frames = np.array([r["frames"] for r in rows], float)
    for k in SHOWN:
        # A figure with nothing to measure on a clip (None) is left out of its aggregate.
        vals = np.array([np.nan if r[k] is None else r[k] for r in rows], float)
        ok = np.isfinite(vals)
        if not ok.any():
            out[k] = None
            continue
        vals, w = vals[ok], frames[ok]
        out[k] = float(vals.sum()) if k in ("joint_limit_violations", "velocity_limit_violations", "self_collision_frames") \
            else float(vals.max()) if k in ("max_velocity_ratio", "contact_height_max_mm", "floor_penetration_mm") \
            else float((vals * w).sum() / w.sum())
    return out


def check(agg: dict) -> str:
    bad = []
    for k, (op, bound) in TARGETS.items():
        if agg[k] is None:
            bad.append(f"{k}=not measured")
            continue
        ok = agg[k] == bound if op == "==" else agg[k] <= bound
        if not ok:
            bad.append(f"{k}={agg[k]:.3g}")
    return "all targets met" if not bad else "missed: " + ", ".join(bad)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--robots", nargs="+", default=["humo20", "op3", "g1"])
    ap.add_argument("--bandai", type=int, default=4, help="Bandai Namco clips per robot")
    ap.add_argument("--cmu", type=int, default=2, help="CMU test clips per robot")
    ap.add_argument("--max-frames", type=int, default=300, help="cut each clip to this many frames")
    ap.add_argument("--no-gmr", action="store_true", help="skip the GMR-style baseline")
    ap.add_argument("--repeat", type=int, default=3, help="timed passes over the clips per method; the fastest counts")
    ap.add_argument("--playback", action="store_true",
                    help="ours with the config's playback limits (lower speeds, acceleration limits), as humotion plan")
    args = ap.parse_args(argv)
    if shared_root() is None:
        print("../shared/data not found: nothing to benchmark")
        return 0
    clips = pick_clips(args.bandai, args.cmu)
    motions = []
    for c in clips:
        m = to_canonical(load_clip(c))
        motions.append((c.name if hasattr(c, "name") else c.path.stem, m.slice(0, min(m.num_frames, args.max_frames))))
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs (wall-clock figures shrink under load)")
    print(f"{len(motions)} clips: " + ", ".join(f"{n} ({m.num_frames} f @ {m.fps:.0f} fps)" for n, m in motions))
    for robot in args.robots:
        try:
            r = Retargeter(robot, IkOptions(playback=args.playback))
        except Exception as e:  # e.g. the shared robot is absent
            print(f"\n{robot}: skipped ({e})")
            continue
        frames = sum(m.num_frames for _, m in motions)
        # Each method runs over all the clips args.repeat times; the fastest pass counts (this
        # machine is shared: the slower passes measure the neighbours). Metrics: the first pass.
        ours, gmr, results = [], [], []
        t_ours = t_solve = t_gmr = c_ours = c_gmr = np.inf
        for rep in range(args.repeat):
            t, c = time.perf_counter(), time.process_time()
            out = [r(m) for _, m in motions]
            t_ours, c_ours = min(t_ours, time.perf_counter() - t), min(c_ours, time.process_time() - c)
            if rep == 0:
                results = out
                ours = [res.metrics.to_dict() for res in out]
            t = time.perf_counter()
            for (_, m), res in zip(motions, results):
                r.solver.solve(res.targets, m.fps)
            t_solve = min(t_solve, time.perf_counter() - t)
            if args.no_gmr:
                continue
            targets = [build_targets(m.positions, m.mask, m.fps, r.robot) for _, m in motions]
            t, c = time.perf_counter(), time.process_time()
            qs = [gmr_style_solve(r, tg, m.fps) for tg, (_, m) in zip(targets, motions)]
            t_gmr, c_gmr = min(t_gmr, time.perf_counter() - t), min(c_gmr, time.process_time() - c)
            if rep == 0:
                gmr = [r.evaluator.evaluate(q, m.fps, tg)[0].to_dict() for q, tg, (_, m) in zip(qs, targets, motions)]
        a = aggregate(ours)
        print(f"\n== {robot}: {frames} frames, {len(motions)} clips ==")
        label = "ours (playback)" if args.playback else "ours (all limits)"
        print(f"{'metric':34s} {label:>18s}" + ("" if args.no_gmr else f" {'GMR-style':>12s}"))
        g = aggregate(gmr) if gmr else {}
        for k in SHOWN:
            print(f"{k:34s} {a[k]:18.3f}" + ("" if not g else f" {g[k]:12.3f}"))
        fps_ours = frames / t_ours
        fps_solve = frames / t_solve
        line = f"{'frames/s end-to-end (one core)':34s} {fps_ours:18.0f}"
        if g:
            fps_gmr = frames / t_gmr
            line += f" {fps_gmr:12.0f}   (ours / GMR-style: {fps_ours / fps_gmr:.1f}x)"
        print(line)
        line = f"{'frames/s per CPU-second':34s} {frames / c_ours:18.0f}"
        if g:
            line += f" {frames / c_gmr:12.0f}   (ours / GMR-style: {c_gmr / c_ours:.1f}x)"
        print(line)
        print(f"{'frames/s IK loop only (wall)':34s} {fps_solve:18.0f}")
        verdict = check(a)
        if robot in FPS_TARGETS and not args.playback:
            need = FPS_TARGETS[robot]
            verdict += f"; throughput {fps_ours:.0f} frames/s {'>=' if fps_ours >= need else 'BELOW'} {need:.0f}"
        print(f"targets: {verdict}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
