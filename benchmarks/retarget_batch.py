"""Batch retargeting throughput: the local engine (worker processes) and the Ray engine (a local
Ray instance, one actor per worker) on the same clips, in the same process.

    python benchmarks/retarget_batch.py [--clips 100] [--workers 2] [--robot humo20] [--check] [--repeat N]

The clips are Bandai Namco BVH files from ../shared/data (evenly spread over both sets, read in
place through symlinks in a temporary two-folder tree). Prints, per engine (its fastest of
``--repeat`` runs, the engines alternated), the wall time from the call to the last clip (worker
start-up and the robot build included), clips/s and frames/s, frames per CPU-second spent in
the jobs (the fairer figure on a shared machine), and how many npz/csv outputs are
byte-identical between the engines; then a resumed run of the local engine over the finished
tree (every clip skipped).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path


def pick_clips(n: int) -> list[Path]:
    from humotion.motion.datasets import shared_root

    root = shared_root()
    if root is None:
        sys.exit("../shared is absent: no clips to benchmark on")
    files = sorted((root / "data").glob("bandai-namco-*/data/*.bvh"))
    if len(files) < n:
        sys.exit(f"only {len(files)} Bandai Namco clips in {root / 'data'}")
    step = len(files) / n
    return [files[int(i * step)] for i in range(n)]


def make_tree(files: list[Path], root: Path) -> Path:
    src = root / "src"
    for f in files:
        link = src / f.parts[-3] / f.name  # bandai-namco-N/<clip>.bvh
        link.parent.mkdir(parents=True, exist_ok=True)
        link.symlink_to(f)
    return src


def timed(src: Path, out: Path, settings, engine) -> dict:
    """Run one batch; its wall time and totals."""
    from humotion.retarget.batch import run_batch

    start = time.perf_counter()
    report = run_batch(src, out, settings, engine, recursive=True, progress=False)
    wall = time.perf_counter() - start
    frames = sum(int(r["frames"]) for r in report.rows if r["frames"] != "")
    cpu = sum(r.get("cpu_seconds") or 0.0 for r in report.rows if r["status"] == "ok")
    return {"engine": engine.name, "wall": wall, "cpu": cpu, "clips": len(report.rows), "frames": frames,
            **{s: report.count(s) for s in ("ok", "failed", "skipped")}}


def identical(a: Path, b: Path) -> tuple[int, int]:
    files = [p for p in a.rglob("*") if p.suffix in (".npz", ".csv") and p.name != "manifest.csv"]
    same = sum(p.read_bytes() == (b / p.relative_to(a)).read_bytes() for p in files
               if (b / p.relative_to(a)).is_file())
    return same, len(files)


def line(r: dict, base: dict | None) -> str:
    rate = (f"{r['clips'] / r['wall']:6.2f} clips/s  {r['frames'] / r['wall']:8.0f} frames/s, "
            f"{r['frames'] / max(r['cpu'], 1e-9):.0f} frames per CPU-second of the jobs")
    ratio = "" if base is None else f"  ({base['wall'] / r['wall']:.2f}x the local engine's speed)"
    return (f"{r['engine']:>6}: {r['clips']} clips ({r['ok']} ok, {r['failed']} failed, {r['skipped']} skipped), "
            f"{r['frames']} frames in {r['wall']:.1f} s: {rate}{ratio}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--clips", type=int, default=100)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--robot", default="humo20")
    ap.add_argument("--check", action="store_true", help="also run the physics check per clip")
    ap.add_argument("--repeat", type=int, default=1, help="runs of each engine, alternated; the fastest is shown")
    args = ap.parse_args()

    import ray

    from humotion.retarget.batch import BatchSettings, LocalEngine, RayEngine

    settings = BatchSettings(robot=args.robot, check=args.check)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        src = make_tree(pick_clips(args.clips), tmp)
        print(f"{args.clips} clips onto {args.robot}, {args.workers} workers, check={args.check}, "
              f"fastest of {args.repeat} alternated runs per engine")
        runs = {"local": [], "ray": []}
        ray.init(address="local", num_cpus=args.workers, include_dashboard=False, logging_level="WARNING")
        try:
            for i in range(args.repeat):  # alternated, so a change in the machine's load hits both
                runs["local"].append(timed(src, tmp / f"local{i}", settings, LocalEngine(args.workers)))
                runs["ray"].append(timed(src, tmp / f"ray{i}", settings, RayEngine(args.workers)))
        finally:
            ray.shutdown()
        local, on_ray = (min(r, key=lambda x: x["wall"]) for r in runs.values())
        print(line(local, None))
        print(line(on_ray, local))
        same, total = identical(tmp / "local0", tmp / "ray0")
        print(f"byte-identical npz/csv outputs, local vs ray: {same} of {total}")
        resumed = timed(src, tmp / "local0", settings, LocalEngine(args.workers))
        print(f"resumed local run over the finished tree: {resumed['skipped']} of {resumed['clips']} skipped "
              f"in {resumed['wall']:.2f} s")


if __name__ == "__main__":
    main()
