"""Wall time of starting the CLI: ``humotion --help`` and ``humotion inspect`` on each format.

    python benchmarks/cli_startup.py               # this checkout, 7 runs each
    python benchmarks/cli_startup.py --tree DIR    # another checkout's humotion/ (e.g. `git archive`)

Each command runs in a fresh interpreter (the installed ``humotion`` console script, as a user
types it) from a scratch folder; the figure is the median wall time of ``--runs`` runs, printed
beside ``python -c pass`` run the same way (the interpreter's own start, the floor) and as a
ratio to it. Targets (issue 15): ``--help`` <= 0.5 s, ``inspect`` <= 1.5 s. The files inspected
are written first, in this process: a humo20 stand retargeted (20 frames) as plan.npz,
robot_motion.npz, a GMR .pkl, a tracking .csv, and the human motion as a rig .bvh.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TARGETS_S = {"help": 0.5, "inspect": 1.5}


def write_files(folder: Path) -> dict[str, Path]:
    """One file of each format ``inspect`` reads, in ``folder``."""
    from humotion.motion.bvh_rig import write_rig_bvh
    from humotion.pipeline.plan_file import Plan
    from humotion.retarget.export import write_gmr_pkl, write_tracking_csv
    from humotion.retarget.retarget import retarget, stand_motion
    from humotion.retarget.robots import load_robot

    human = stand_motion(20, 25.0)
    rm = retarget(human, "humo20").motion
    files = {"plan.npz": folder / "plan.npz", "robot_motion.npz": folder / "robot_motion.npz",
             "gmr .pkl": folder / "motion.pkl", "tracking .csv": folder / "tracking.csv",
             "rig .bvh": folder / "human.bvh"}
    Plan(human, rm, {"passed": True, "reasons": []}).save(files["plan.npz"])
    rm.save(files["robot_motion.npz"])
    write_gmr_pkl(rm, load_robot("humo20"), files["gmr .pkl"])
    write_tracking_csv(rm, files["tracking .csv"])
    write_rig_bvh(human, files["rig .bvh"])
    return files


def humotion_script() -> str:
    """The console script beside this interpreter (not a version manager's shim)."""
    beside = Path(sys.executable).parent / "humotion"
    return str(beside) if beside.exists() else shutil.which("humotion") or "humotion"


def median_wall(argv: list[str], runs: int, cwd: Path, env: dict) -> float:
    """Median seconds of ``runs`` runs of ``argv`` (each must exit 0)."""
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        subprocess.run(argv, cwd=cwd, env=env, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=7, help="runs per command (the median is printed)")
    ap.add_argument("--tree", default=None, help="time the humotion package of this checkout instead (PYTHONPATH)")
    args = ap.parse_args(argv)
    env = dict(os.environ)
    if args.tree:
        env["PYTHONPATH"] = str(Path(args.tree).resolve())
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        files = write_files(folder)
        script = humotion_script()
        base = median_wall([sys.executable, "-c", "pass"], args.runs, folder, env)
        rows = [("python -c pass (baseline)", base, None)]
        rows.append(("humotion --help", median_wall([script, "--help"], args.runs, folder, env), TARGETS_S["help"]))
        for name, path in files.items():
            rows.append((f"humotion inspect {name}", median_wall([script, "inspect", str(path)], args.runs, folder, env),
                         TARGETS_S["inspect"]))
    print(f"{args.runs} runs each, median wall time; {os.cpu_count()} CPUs, load average "
          f"{os.getloadavg()[0]:.2f}; humotion from {args.tree or 'this checkout'}")
    print(f"{'command':34s} {'seconds':>8s} {'x baseline':>11s} {'target':>8s}")
    for name, seconds, target in rows:
        verdict = "" if target is None else ("<= target" if seconds <= target else "OVER target")
        print(f"{name:34s} {seconds:8.3f} {seconds / base:11.2f} {'' if target is None else f'{target:g} s':>8s} {verdict}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
