"""Dataset-scale retargeting: a folder (tree) of clips in, a mirrored tree of outputs out.

Every clip is one job: :meth:`ClipRunner.run` on a :class:`Clip`. A runner is built once per
worker (robot model, IK solver, metrics and, with ``check``, the physics scene) and reused for
every clip that worker gets. Engines only decide where the jobs run: :class:`LocalEngine`
(worker processes on this machine) and :class:`RayEngine` (one Ray actor per worker, on a local
Ray instance or a cluster). Both run the same job, so their outputs are the same bytes.

Resumable: a clip's files are staged in a hidden folder beside its output folder and moved in
with ``retarget_metrics.json`` last, so a clip cut off halfway is never taken as complete, and
a re-run skips the complete clips. ``manifest.csv`` has one row per clip: ``status`` ``ok``,
``failed`` (with the error) or ``skipped`` (complete from an earlier run), and its metrics.
"""

from __future__ import annotations

import csv
import io
import json
import os
import shutil
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from dataclasses import dataclass, fields
from multiprocessing import get_context
from pathlib import Path
from typing import Iterable, Iterator

from humotion.errors import InputError

MOTION_FILES = ("robot_motion.npz", "robot_motion.csv")
CHECK_FILE = "validation.json"
METRICS_FILE = "retarget_metrics.json"  # moved into place last: its presence marks a complete clip
MANIFEST = "manifest.csv"
BATCH_FILE = "batch.json"
TIMING_COLUMNS = ("frames_per_second", "seconds", "cpu_seconds")  # timings: they differ run to run


@dataclass(frozen=True)
class BatchSettings:
    """What every job of a batch does (picklable: sent to each worker).

    Attributes:
        robot: robot name or an absolute MJCF path (workers on other nodes cannot resolve a relative one).
        config: absolute path of the robot config YAML, or None for a known robot's bundled one.
        playback: retarget with the config's playback limits.
        check: run the physics check (:func:`humotion.sim.check.check`) on each clip.
    """

    robot: str = "humo20"
    config: str | None = None
    playback: bool = False
    check: bool = False

    def identity(self) -> dict:
        """The settings a resumed batch must share with the one that wrote the folder (``check``
        may be added later: a clip without ``validation.json`` is then incomplete)."""
        return {"robot": self.robot, "config": self.config, "playback": self.playback}


@dataclass(frozen=True)
class Clip:
    """One clip of a batch.

    Attributes:
        path: absolute path of the motion file (what workers read).
        source: the path as the user named it (recorded in the outputs, the same on every engine).
        rel: its path relative to the input folder, POSIX style (the manifest's key).
        out: absolute path of its output folder (the input tree mirrored under the output folder).
        dest: that folder relative to the output folder, POSIX style.
    """

    path: str
    source: str
    rel: str
    out: str
    dest: str


def absolute_if_path(name: str | None) -> str | None:
    """``name`` made absolute when it names an existing file (a robot MJCF or config), else as given."""
    if name is None or not Path(name).exists():
        return name
    return str(Path(name).resolve())


# -- planning ------------------------------------------------------------------------------

def find_clips(src, out, recursive: bool = False) -> list[Clip]:
    """The motion files in ``src`` (and its sub-folders with ``recursive``), sorted, each with its
    output folder: ``src/a/walk.bvh`` -> ``out/a/walk/``; two files with one stem in a folder
    (``walk.bvh``, ``walk.npz``) -> ``out/a/walk_bvh/``, ``out/a/walk_npz/``. Hidden files and
    folders, and anything under ``out`` (when it lies inside ``src``), are left out."""
    from humotion.motion.io import MOTION_SUFFIXES

    src, out = Path(src), Path(out)
    root, out_abs = src.resolve(), out.resolve()
    found = src.rglob("*") if recursive else src.glob("*")
    paths = []
    for p in found:
        rel = p.relative_to(src)
        if (p.suffix.lower() not in MOTION_SUFFIXES or any(part.startswith(".") for part in rel.parts)
                or not p.is_file() or p.resolve().is_relative_to(out_abs)):
            continue
        paths.append(rel)
    stems: dict[Path, int] = {}
    for rel in paths:
        stems[rel.with_suffix("")] = stems.get(rel.with_suffix(""), 0) + 1
    clips = []
    for rel in sorted(paths, key=lambda r: r.as_posix()):
        dest = rel.with_suffix("")
        if stems[dest] > 1:
            dest = rel.with_name(f"{rel.stem}_{rel.suffix[1:].lower()}")
        clips.append(Clip(path=str(root / rel), source=str(src / rel), rel=rel.as_posix(), out=str(out_abs / dest),
                          dest=dest.as_posix()))
    return clips


def is_complete(clip: Clip, settings: BatchSettings) -> bool:
    """True when ``clip``'s output folder holds every file ``settings`` asks for, written whole."""
    out = Path(clip.out)
    needed = [*MOTION_FILES, *([CHECK_FILE] if settings.check else [])]
    if not all((out / name).is_file() for name in needed):
        return False
    try:
        json.loads((out / METRICS_FILE).read_text())
    except (OSError, ValueError):
        return False
    return True


def claim_folder(out, settings: BatchSettings, src) -> None:
    """Record the batch's settings in ``out/batch.json``; refuse a folder written with others
    (resuming onto another robot or other limits would skip clips made for those)."""
    from humotion.fileio import write_json

    path = Path(out) / BATCH_FILE
    if path.is_file():
        try:
            before = json.loads(path.read_text())
        except ValueError:
            raise InputError("not a batch record (bad JSON): remove it or use another --out", path=path) from None
        for key, value in settings.identity().items():
            if before.get(key) != value:
                raise InputError(f"this folder holds a batch made with {key}={before.get(key)!r}, not {value!r}: "
                                 "use another --out", path=path, field=key)
    write_json(path, {**settings.identity(), "source": str(src)})


# -- the job --------------------------------------------------------------------------------

class ClipRunner:
    """A worker's state, built once (robot, IK, metrics, physics scene), and the per-clip job
    (``robot``: the Robot of ``settings`` where the caller has loaded it already)."""

    def __init__(self, settings: BatchSettings, robot=None):
        from humotion.retarget.ik import IkOptions
        from humotion.retarget.retarget import Retargeter
        from humotion.retarget.robots import load_robot

        self.settings = settings
        robot = robot or load_robot(settings.robot, settings.config)
        self.retargeter = Retargeter(robot, IkOptions(playback=settings.playback))
        self.sim = None
        if settings.check:
            from humotion.sim.scene import build_sim_robot

            self.sim = build_sim_robot(robot)

    def write(self, motion, out_dir) -> tuple[dict, dict | None]:
        """Retarget ``motion`` and write its files into ``out_dir`` (``validation.json`` too with
        ``check``, then the metrics); returns (metrics dict, validation dict or None)."""
        from humotion.retarget.output import write_result

        result = self.retargeter(motion)
        out = Path(out_dir)
        validation = None
        if self.sim is not None:
            from humotion.sim.check import check

            v = check(result.motion, self.sim)
            v.save(out / CHECK_FILE)
            validation = v.to_dict()
        return write_result(result, out), validation

    def run(self, clip: Clip) -> dict:
        """The job: retarget ``clip`` into its output folder; returns its manifest row (status
        ``failed`` with the error when anything raised: the folder then does not look complete)."""
        from humotion.motion.io import load_motion

        start, cpu = time.perf_counter(), time.process_time()
        staging = staging_dir(clip)
        try:
            shutil.rmtree(staging, ignore_errors=True)
            motion = load_motion(clip.path)
            motion.source = clip.source
            metrics, validation = self.write(motion, staging)
            commit(staging, Path(clip.out))
            row = manifest_row(clip, "ok", metrics=metrics, validation=validation)
        except Exception as e:  # one bad clip must not stop a dataset: it is reported, the rest go on
            shutil.rmtree(staging, ignore_errors=True)
            row = failed_row(clip, e)
        row.update(seconds=time.perf_counter() - start, cpu_seconds=time.process_time() - cpu)
        return row


def staging_dir(clip: Clip) -> Path:
    out = Path(clip.out)
    return out.parent / f".{out.name}.partial"


def commit(staging: Path, final: Path) -> None:
    """Move the staged files into ``final``: first drop its old metrics (the completion mark) and
    any stale outputs, then the new files, the metrics last."""
    final.mkdir(parents=True, exist_ok=True)
    for name in (METRICS_FILE, CHECK_FILE, *MOTION_FILES):
        (final / name).unlink(missing_ok=True)
    for p in sorted(staging.iterdir(), key=lambda p: p.name == METRICS_FILE):
        os.replace(p, final / p.name)
    staging.rmdir()


# -- the manifest ---------------------------------------------------------------------------

def _metric_columns() -> list[str]:
    from humotion.retarget.metrics import RetargetMetrics

    return [f.name for f in fields(RetargetMetrics) if f.name not in TIMING_COLUMNS]


CHECK_COLUMNS = ("check", "check_reasons", "check_min_com_margin_m", "check_min_zmp_margin_m",
                 "check_max_torque_ratio", "check_max_speed_ratio", "check_fell_at_s")


def manifest_columns() -> list[str]:
    return ["clip", "out", "status", "error", *_metric_columns(), *CHECK_COLUMNS, *TIMING_COLUMNS]


def manifest_row(clip: Clip, status: str, *, metrics: dict | None = None, validation: dict | None = None,
                 error: str = "") -> dict:
    """One manifest row; a check that did not run is ``not run``, its figures left empty."""
    row = {"clip": clip.rel, "out": clip.dest, "status": status, "error": error}
    for key in (*_metric_columns(), "frames_per_second"):
        row[key] = "" if metrics is None else metrics.get(key, "")
    if validation is None:
        row["check"] = "not run" if metrics is not None else ""
    else:
        row.update(check="passed" if validation["passed"] else "failed",
                   check_reasons="; ".join(validation["reasons"]),
                   check_min_com_margin_m=validation["min_margin_m"],
                   check_min_zmp_margin_m=validation["min_zmp_margin_m"],
                   check_max_torque_ratio=validation["max_torque_ratio"],
                   check_max_speed_ratio=validation["max_speed_ratio"],
                   check_fell_at_s=validation["fell_at_s"])
    return row


def failed_row(clip: Clip, error: BaseException | str) -> dict:
    text = error if isinstance(error, str) else (
        str(error) if isinstance(error, InputError) else f"{type(error).__name__}: {error}")
    return manifest_row(clip, "failed", error=" ".join(text.split()))


def skipped_row(clip: Clip) -> dict:
    """The row of a clip complete from an earlier run, its figures read back from its files."""
    out = Path(clip.out)
    metrics = json.loads((out / METRICS_FILE).read_text())
    validation = json.loads((out / CHECK_FILE).read_text()) if (out / CHECK_FILE).is_file() else None
    return manifest_row(clip, "skipped", metrics=metrics, validation=validation)


def write_manifest(path, rows: Iterable[dict]) -> Path:
    """Write the manifest CSV atomically, rows in the order given."""
    from humotion.fileio import write_text

    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=manifest_columns(), restval="", lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: ("" if v is None else v) for k, v in row.items()})
    return write_text(path, buf.getvalue())


# -- engines --------------------------------------------------------------------------------

class Engine:
    """Where a batch's jobs run. :meth:`run` yields each clip's manifest row as it finishes."""

    name = "engine"

    def __init__(self, workers: int | None = None):
        if workers is not None and workers < 1:
            raise InputError(f"workers must be at least 1, got {workers}", field="--workers")
        self.workers = workers

    def run(self, settings: BatchSettings, clips: list[Clip]) -> Iterator[dict]:
        raise NotImplementedError


_RUNNER: dict = {}


def _init_process(settings: BatchSettings) -> None:
    _RUNNER["runner"] = ClipRunner(settings)


def _run_in_process(clip: Clip) -> dict:
    return _RUNNER["runner"].run(clip)


@contextmanager
def _one_thread_per_worker():
    """Spawned workers start single-threaded in BLAS/OpenMP, as Ray starts its 1-CPU actors: one
    process per core, and the same arithmetic on both engines."""
    keys = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
    before = {k: os.environ.get(k) for k in keys}
    os.environ.update({k: "1" for k in keys})
    try:
        yield
    finally:
        for k, v in before.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


class LocalEngine(Engine):
    """Worker processes on this machine (default: one per CPU), each with its own runner."""

    name = "local"

    def run(self, settings, clips):
        if not clips:
            return
        workers = max(1, min(self.workers or os.cpu_count() or 1, len(clips)))
        pool = ProcessPoolExecutor(workers, mp_context=get_context("spawn"), initializer=_init_process,
                                   initargs=(settings,))
        try:
            with _one_thread_per_worker():  # held while the pool may start processes (it starts them on submit)
                futures = {pool.submit(_run_in_process, clip): clip for clip in clips}
            for future in as_completed(futures):
                try:
                    yield future.result()
                except Exception as e:  # a worker that died (killed, out of memory): its clips fail, a re-run retries
                    yield failed_row(futures[future], f"worker process: {type(e).__name__}: {e}")
        finally:
            pool.shutdown(wait=True, cancel_futures=True)


class ClipActor:
    """A Ray actor: one runner per worker, built when the actor starts."""

    def __init__(self, settings: BatchSettings):
        self.runner = ClipRunner(settings)

    def run(self, clip: Clip) -> dict:
        return self.runner.run(clip)


def import_ray():
    """The ``ray`` module, or an InputError saying how to install it."""
    try:
        import ray
    except ImportError:
        raise InputError("--engine ray needs Ray: pip install 'humotion[ray]' (on every node of the cluster)",
                         field="--engine") from None
    return ray


class RayEngine(Engine):
    """One Ray actor per worker (default: one per CPU of the cluster), each running its clips in
    turn. Connects to ``address`` (``auto``, ``HOST:6379``, ``ray://HOST:10001``), else does what
    ``ray.init()`` does ($RAY_ADDRESS, else the Ray last started on this machine, else a new local
    one); a Ray already initialised by the caller is used as it is and left running."""

    name = "ray"

    def __init__(self, workers: int | None = None, address: str | None = None):
        super().__init__(workers)
        self.address = address
        self.ray = import_ray()

    def run(self, settings, clips):
        if not clips:
            return
        ray = self.ray
        started = not ray.is_initialized()
        if started:
            local = {} if self.address else {"include_dashboard": False}  # a cluster is configured where it starts
            ray.init(address=self.address, logging_level="WARNING", **local)
        actor_cls = ray.remote(num_cpus=1)(ClipActor)
        actors = []
        try:
            workers = self.workers or max(1, int(ray.cluster_resources().get("CPU", 1)))
            actors = [actor_cls.remote(settings) for _ in range(min(workers, len(clips)))]
            todo = iter(clips)
            pending = {}

            def submit(actor):
                clip = next(todo, None)
                if clip is not None:
                    pending[actor.run.remote(clip)] = (actor, clip)

            for actor in actors:
                submit(actor)
            while pending:
                [ref], _ = ray.wait(list(pending), num_returns=1)
                actor, clip = pending.pop(ref)
                try:
                    row = ray.get(ref)
                except ray.exceptions.RayError as e:  # the actor died (node lost, out of memory): replace it
                    row = failed_row(clip, f"ray: {type(e).__name__}: {e}")
                    ray.kill(actor)
                    actor = actor_cls.remote(settings)
                    actors.append(actor)
                yield row
                submit(actor)
        finally:
            for actor in actors:
                ray.kill(actor)
            if started:
                ray.shutdown()


# -- the batch ------------------------------------------------------------------------------

@dataclass
class BatchReport:
    """What a batch did: ``rows`` (manifest rows in clip order) and the manifest's path."""

    rows: list[dict]
    manifest: Path

    def count(self, status: str) -> int:
        return sum(r["status"] == status for r in self.rows)


class Manifest:
    """A batch's ``manifest.csv``: one row per clip in clip order, rewritten atomically at most
    every ``flush_s`` seconds while the batch runs (a stopped batch leaves the rows it finished)."""

    def __init__(self, path, clips: list[Clip], rows: dict[str, dict], flush_s: float = 2.0):
        self.path, self.clips, self.by_clip, self.flush_s = Path(path), clips, dict(rows), flush_s
        self.written = time.monotonic()

    def add(self, row: dict) -> None:
        self.by_clip[row["clip"]] = row
        if time.monotonic() - self.written > self.flush_s:
            self.write()

    def rows(self) -> list[dict]:
        return [self.by_clip[c.rel] for c in self.clips if c.rel in self.by_clip]

    def write(self) -> Path:
        self.written = time.monotonic()
        return write_manifest(self.path, self.rows())


def plan_batch(src, out, settings: BatchSettings, recursive: bool = False) -> tuple[list[Clip], dict[str, dict]]:
    """The clips of ``src`` and the manifest rows of those already complete in ``out`` (skipped).
    Writes nothing."""
    src, out = Path(src), Path(out)
    if not src.is_dir():
        raise InputError("no such folder", path=src)
    clips = find_clips(src, out, recursive)
    if not clips:
        nested = "" if recursive or not find_clips(src, out, True) else " (there are some in its sub-folders: add --recursive)"
        raise InputError(f"no motion files (.bvh, .txt, .npz) in this folder{nested}", path=src)
    return clips, {c.rel: skipped_row(c) for c in clips if is_complete(c, settings)}


def run_batch(src, out, settings: BatchSettings, engine: Engine, recursive: bool = False,
              progress: bool = True) -> BatchReport:
    """Retarget every clip of ``src`` into the mirrored tree ``out`` on ``engine``, skipping the
    complete ones, with one progress bar over all clips; writes ``out/manifest.csv``. ``out`` is
    locked against a second run while this one writes into it."""
    from tqdm import tqdm

    from humotion.fileio import prepare_out_dir

    clips, done = plan_batch(src, out, settings, recursive)
    with prepare_out_dir(out):
        claim_folder(out, settings, src)
        for clip in clips:
            if clip.rel in done:
                shutil.rmtree(staging_dir(clip), ignore_errors=True)  # left by a run stopped while re-doing it
        manifest = Manifest(Path(out) / MANIFEST, clips, done)
        failed = 0
        with tqdm(total=len(clips), initial=len(done), unit="clip", disable=not progress,
                  desc=f"retarget {engine.name} -> {Path(settings.robot).stem}") as bar:
            for row in engine.run(settings, [c for c in clips if c.rel not in done]):
                manifest.add(row)
                failed += row["status"] == "failed"
                bar.update(1)
                if failed:
                    bar.set_postfix(failed=failed)
        manifest.write()
    return BatchReport(rows=manifest.rows(), manifest=manifest.path)
