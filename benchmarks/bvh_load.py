"""Read a 200 MB BVH (about 90 minutes of motion): the bulk numpy reader of
``humotion.motion.bvh`` against the line-by-line parser it replaced, run in the same process.

    python benchmarks/bvh_load.py [--mb 200] [--repeat 3] [--no-memory] [--options [--options-mb 20]]
    taskset -c 0 python benchmarks/bvh_load.py ...   # the figure on 1 CPU (the reader then uses 1 process)

Writes a Bandai-Namco-like BVH (23 joints x 6 channels, 30 fps, numbers as ``%.6g``) of about
``--mb`` megabytes into a temp dir, then prints for each reader the wall time (the best of
``--repeat`` runs, the two readers taking turns, so both see the same load on a shared
machine), the peak memory traced while it runs (tracemalloc: numpy arrays and Python objects
of this process; a separate, slower pass) and its ratio to the file size, and the speed-up.
The bulk reader runs twice: as ``read_bvh`` decides (worker processes, one per CPU this
process may use, for a MOTION section of 32 MB or more) and in this process alone
(``workers=1``). The parallel figure includes starting the worker pool on every run; the
first call of the process, which also starts the forkserver, is printed apart. Its traced
peak leaves out the workers and the shared memory they write the joint locations to (printed
apart: float32, 12 bytes per joint and frame). Target (issue 13): peak <= 3x the file size, >= 5x faster than the
old parser. The old parser lives only here, as the baseline.

``--options`` then times each candidate text-to-float parser on the first ``--options-mb`` MB
of the same MOTION section, in the reader's blocks of whole lines: ms per MB, the ratio to the
reader's own parser (``np.loadtxt``) and whether its values are bit for bit the same, and the
reader's speed-up over the old parser *projected* from the measured times (the reader's time
with its parse time replaced by the option's). The thread rows run 2 threads (the figure on
1 core is the single-thread row above them); a parser that holds the GIL gains nothing. The
last row is a reference, not a candidate: a compiled C++ parser (scipy's fast_matrix_market)
on the numbers rewritten one per line, the rewrite not timed and nothing validated.
"""

import argparse
import gc
import os
import re
import tempfile
import time
import tracemalloc
import warnings
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from humotion.errors import InputError
from humotion.motion.bvh import _CHANNELS, _Joint, read_bvh, unit_scale_from_extent
from humotion.motion.motion import Motion
from humotion.motion.rotations import Y_UP_TO_Z_UP, axis_rotation
from humotion.motion.skeleton import Skeleton

# -- the baseline: humotion.motion.bvh's reader before issue 13, line by line ------------------


def old_read_bvh(path) -> Motion:
    text = Path(path).read_text(encoding="utf-8", errors="strict")
    return old_parse_bvh(text, source=str(path))


def old_parse_bvh(text: str, *, source: str = "<bvh>", unit_scale: float | None = None, up: str = "y", action: str | None = None) -> Motion:
    """Parse BVH text; see :func:`read_bvh`."""
    if up not in ("y", "z"):
        raise InputError(f"up must be 'y' or 'z', got {up!r}", field="up")
    lines = text.splitlines()
    joints, motion_line = old_parse_hierarchy(lines, source)
    n_frames, frame_time, data = old_parse_motion(lines, motion_line, sum(len(j.channels) for j in joints), source)
    positions = old_forward_kinematics(joints, data)  # (T, J, 3) file frame and units
    if up == "y":
        positions = positions @ Y_UP_TO_Z_UP.T
        offsets = np.array([j.offset for j in joints]) @ Y_UP_TO_Z_UP.T
    else:
        offsets = np.array([j.offset for j in joints])
    if unit_scale is None:
        extent = float(np.ptp(positions[0, :, 2])) if n_frames else 0.0
        unit_scale = unit_scale_from_extent(extent)
    if not (np.isfinite(unit_scale) and unit_scale > 0):
        raise InputError(f"unit scale must be positive, got {unit_scale}", path=source, field="unit_scale")
    skeleton = Skeleton(tuple(j.name for j in joints), np.array([j.parent for j in joints]), offsets * unit_scale)
    return Motion(
        (positions * unit_scale).astype(np.float32),
        fps=old_tidy_fps(1.0 / frame_time),
        skeleton=skeleton,
        action=action,
        source=source,
        meta={"format": "bvh", "unit_scale": unit_scale},
    )


def old_tidy_fps(fps: float) -> float:
    """30.00003 (from 'Frame Time: 0.0333333') -> 30.0; other rates are kept as they are."""
    nearest = round(fps)
    return float(nearest) if nearest > 0 and abs(fps - nearest) < 1e-4 * fps else fps


def old_parse_hierarchy(lines: list[str], source: str) -> tuple[list[_Joint], int]:
    joints: list[_Joint] = []
    stack: list[int] = []  # joint index per open brace; -2 marks an End Site
    pending: tuple[str, int] | None = None  # (name or "<end>", line) waiting for "{"
    i = 0
    while i < len(lines) and not lines[i].strip():
        i += 1
    if i >= len(lines) or lines[i].strip() != "HIERARCHY":
        raise InputError("expected HIERARCHY on the first line", path=source, line=i + 1)
    i += 1
    while i < len(lines):
        lineno = i + 1
        tokens = lines[i].split()
        i += 1
        if not tokens:
            continue
        key = tokens[0]
        if key in ("ROOT", "JOINT"):
            if len(tokens) < 2:
                raise InputError(f"{key} without a name", path=source, line=lineno)
            if key == "ROOT" and stack:
                raise InputError("ROOT inside another joint", path=source, line=lineno)
            if key == "JOINT" and (not stack or stack[-1] < 0):
                raise InputError("JOINT outside a joint", path=source, line=lineno)
            name = " ".join(tokens[1:])
            if any(j.name == name for j in joints):
                raise InputError("duplicate joint name", path=source, line=lineno, field=name)
            pending = (name, lineno)
        elif key == "End":
            if not stack or stack[-1] < 0:
                raise InputError("End Site outside a joint", path=source, line=lineno)
            pending = ("<end>", lineno)
        elif key == "{":
            if pending is None:
                raise InputError("unexpected '{'", path=source, line=lineno)
            name, _ = pending
            if name == "<end>":
                stack.append(-2 - stack[-1])  # remember the parent as -2 - index
            else:
                parent = stack[-1] if stack else -1
                joints.append(_Joint(name, parent, np.zeros(3), [], lineno))
                stack.append(len(joints) - 1)
            pending = None
        elif key == "}":
            if not stack:
                raise InputError("unbalanced '}'", path=source, line=lineno)
            stack.pop()
        elif key == "OFFSET":
            if not stack:
                raise InputError("OFFSET outside a joint", path=source, line=lineno)
            offset = old_floats(tokens[1:], 3, source, lineno, "OFFSET")
            if stack[-1] >= 0:
                joints[stack[-1]].offset = offset
            elif np.linalg.norm(offset) > 1e-9:
                parent = -2 - stack[-1]
                joints.append(_Joint(joints[parent].name + "_end", parent, offset, [], lineno))
        elif key == "CHANNELS":
            if not stack or stack[-1] < 0:
                raise InputError("CHANNELS outside a joint", path=source, line=lineno)
            try:
                n = int(tokens[1])
            except (IndexError, ValueError):
                raise InputError("CHANNELS needs a count", path=source, line=lineno) from None
            chans = tokens[2:]
            if len(chans) != n:
                raise InputError(f"CHANNELS says {n} but lists {len(chans)}", path=source, line=lineno)
            unknown = [c for c in chans if c not in _CHANNELS]
            if unknown:
                raise InputError(f"unknown channel {unknown[0]!r}", path=source, line=lineno)
            if len(set(chans)) != len(chans):
                raise InputError("repeated channel", path=source, line=lineno)
            joints[stack[-1]].channels = chans
        elif key == "MOTION":
            if stack or pending is not None:
                raise InputError("MOTION before the hierarchy is closed", path=source, line=lineno)
            if not joints:
                raise InputError("hierarchy has no joints", path=source, line=lineno)
            return joints, i
        else:
            raise InputError(f"unexpected {key!r} in hierarchy", path=source, line=lineno)
    raise InputError("no MOTION section", path=source, line=len(lines))


def old_floats(tokens: list[str], n: int, source: str, lineno: int, what: str) -> np.ndarray:
    if len(tokens) != n:
        raise InputError(f"{what} needs {n} numbers, got {len(tokens)}", path=source, line=lineno)
    try:
        values = np.array([float(t) for t in tokens])
    except ValueError:
        raise InputError(f"{what} has a non-number", path=source, line=lineno) from None
    if not np.isfinite(values).all():
        raise InputError(f"{what} has a NaN or infinity", path=source, line=lineno)
    return values


def old_header_value(lines: list[str], i: int, prefix: str, source: str) -> tuple[str, int]:
    while i < len(lines) and not lines[i].strip():
        i += 1
    if i >= len(lines) or not re.match(rf"\s*{prefix}\s*:", lines[i]):
        raise InputError(f"expected '{prefix}:'", path=source, line=min(i + 1, len(lines)))
    return lines[i].split(":", 1)[1].strip(), i + 1


def old_parse_motion(lines: list[str], i: int, n_channels: int, source: str) -> tuple[int, float, np.ndarray]:
    value, i = old_header_value(lines, i, "Frames", source)
    frames_line = i
    try:
        n_frames = int(value)
    except ValueError:
        raise InputError(f"Frames is not an integer: {value!r}", path=source, line=i) from None
    if n_frames < 1:
        raise InputError("Frames must be at least 1", path=source, line=i)
    value, i = old_header_value(lines, i, "Frame Time", source)
    try:
        frame_time = float(value)
    except ValueError:
        raise InputError(f"Frame Time is not a number: {value!r}", path=source, line=i) from None
    if not (np.isfinite(frame_time) and frame_time > 0):
        raise InputError("Frame Time must be positive", path=source, line=i)
    rows = [(k + 1, ln) for k, ln in enumerate(lines[i:], start=i) if ln.strip()]
    if len(rows) < n_frames:
        raise InputError(f"Frames says {n_frames} but the file has {len(rows)} frame lines", path=source, line=frames_line)
    if len(rows) > n_frames:
        raise InputError(f"Frames says {n_frames} but more frame lines follow", path=source, line=rows[n_frames][0])
    table = []
    for lineno, ln in rows:
        tokens = ln.split()
        if len(tokens) != n_channels:
            raise InputError(f"expected {n_channels} channel values, got {len(tokens)}", path=source, line=lineno)
        table.append(tokens)
    try:
        data = np.array(table, dtype=np.float64).reshape(n_frames, n_channels)
    except ValueError:
        for lineno, ln in rows:
            old_floats(ln.split(), n_channels, source, lineno, "frame")
        raise
    bad = ~np.isfinite(data)
    if bad.any():
        r = int(np.argwhere(bad)[0][0])
        raise InputError("frame has a NaN or infinity", path=source, line=rows[r][0])
    return n_frames, frame_time, data


def old_forward_kinematics(joints: list[_Joint], data: np.ndarray) -> np.ndarray:
    T = data.shape[0]
    world_R = np.zeros((len(joints), T, 3, 3))
    world_p = np.zeros((len(joints), T, 3))
    col = 0
    for j, joint in enumerate(joints):
        t = np.broadcast_to(joint.offset, (T, 3)).copy()
        R = np.broadcast_to(np.eye(3), (T, 3, 3)).copy()
        for ch in joint.channels:
            v = data[:, col]
            col += 1
            if ch.endswith("position"):
                t[:, "XYZ".index(ch[0])] = v
            else:
                R = R @ axis_rotation(ch[0], np.radians(v))
        if joint.parent < 0:
            world_R[j], world_p[j] = R, t
        else:
            pR = world_R[joint.parent]
            world_R[j] = pR @ R
            world_p[j] = world_p[joint.parent] + np.einsum("tij,tj->ti", pR, t)
    return world_p.transpose(1, 0, 2)




# -- the benchmark ---------------------------------------------------------------------------

JOINTS = ["Hips", "Spine", "Chest", "Neck", "Head", "Shoulder_L", "UpperArm_L", "LowerArm_L", "Hand_L",
          "Shoulder_R", "UpperArm_R", "LowerArm_R", "Hand_R", "UpperLeg_L", "LowerLeg_L", "Foot_L", "Toes_L",
          "UpperLeg_R", "LowerLeg_R", "Foot_R", "Toes_R", "Chest2", "Spine2"]
PARENTS = [-1, 0, 1, 2, 3, 2, 5, 6, 7, 2, 9, 10, 11, 0, 13, 14, 15, 0, 17, 18, 19, 1, 21]


def write_big_bvh(path: Path, megabytes: float, seed: int = 0) -> int:
    """A BVH of about ``megabytes`` MB; returns its frame count."""
    rng = np.random.default_rng(seed)
    children = {j: [k for k, p in enumerate(PARENTS) if p == j] for j in range(len(JOINTS))}
    out = ["HIERARCHY"]

    def emit(j, depth):
        pad = "\t" * depth
        out.append(f"{pad}{'ROOT' if PARENTS[j] < 0 else 'JOINT'} {JOINTS[j]}")
        out.append(f"{pad}{{")
        out.append(f"{pad}\tOFFSET {rng.uniform(-20, 20):.5g} {rng.uniform(5, 30):.5g} {rng.uniform(-5, 5):.5g}")
        out.append(f"{pad}\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation")
        for k in children[j]:
            emit(k, depth + 1)
        if not children[j]:
            out.append(f"{pad}\tEnd Site\n{pad}\t{{\n{pad}\t\tOFFSET 0 0 0\n{pad}\t}}")
        out.append(f"{pad}}}")

    emit(0, 0)
    # one second of smooth motion with Bandai-like magnitudes, tiled: rotations in degrees,
    # positions in centimetres, and the tiny values written in scientific notation
    t = np.linspace(0, 2 * np.pi, 30, endpoint=False)[:, None]
    base = rng.uniform(-90, 90, (1, len(JOINTS) * 6)) * np.sin(t + rng.uniform(0, 6, (1, len(JOINTS) * 6)))
    base[:, 2::6] *= 1e-7
    block = "\n".join(" ".join(f"{v:.6g}" for v in row) for row in base) + "\n"
    reps = max(1, int(megabytes * 1e6 / len(block)))
    with open(path, "w") as f:
        f.write("\n".join(out) + f"\nMOTION\nFrames:\t{30 * reps}\nFrame Time:\t0.0333333\n")
        f.writelines(block for _ in range(reps))
    return 30 * reps


def _timed(fn, path) -> float:
    gc.collect()
    t = time.perf_counter()
    fn(path)
    return time.perf_counter() - t


def _peak(fn, path) -> int:
    gc.collect()
    tracemalloc.start()
    m = fn(path)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    del m
    return peak


# -- the parser options (issue 13 item 9) -----------------------------------------------------


def motion_blocks(path: Path, megabytes: float, block: int = 1 << 20) -> list[bytes]:
    """The first ``megabytes`` of the MOTION frames of ``path`` in blocks of whole lines."""
    raw = path.read_bytes()
    start = raw.index(b"\n", raw.index(b"Frame Time")) + 1
    body = raw[start:start + int(megabytes * 1e6)]
    body = body[:body.rfind(b"\n") + 1]
    blocks, at = [], 0
    while at < len(body):
        cut = body.find(b"\n", at + block) + 1 or len(body)
        blocks.append(body[at:cut])
        at = cut
    return blocks


def _lines(block: bytes) -> list[bytes]:
    return block.split(b"\n")[:-1]


def _fromstring(block: bytes) -> np.ndarray:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        return np.fromstring(block, sep=" ")


def _threads(parse):
    def run(blocks):
        with ThreadPoolExecutor(2) as pool:
            return list(pool.map(parse, blocks))
    return run


def _per_block(parse):
    return lambda blocks: [parse(b) for b in blocks]


def _fromfile(path: Path, blocks: list[bytes]):
    """np.fromfile over the same frames read from the file itself (no Python bytes at all)."""
    raw = path.read_bytes()
    start = raw.index(b"\n", raw.index(b"Frame Time")) + 1
    count = sum(len(b.split()) for b in blocks)

    def run(_):
        with open(path, "rb") as f:
            f.seek(start)
            return [np.fromfile(f, sep=" ", count=count)]
    return run


def _compiled_reference(path: Path, blocks: list[bytes]):
    """scipy's fast_matrix_market (C++, fast_float: correctly rounded) on the same numbers
    rewritten one per line into a Matrix Market file beside ``path``: the speed of a compiled
    parser. Only the parse is timed, not the rewrite, and it checks nothing (the rest of a line
    after a number is skipped), so it could not replace the reader as it is."""
    try:
        import scipy.io._fast_matrix_market as fmm
    except ImportError:
        return "scipy without fast_matrix_market (scipy < 1.12)"
    lines = sum(b.count(b"\n") for b in blocks)
    cols = len(blocks[0].split(b"\n", 1)[0].split()) if blocks else 0
    mtx = path.with_suffix(".mtx")
    with open(mtx, "wb") as f:
        f.write(b"%%%%MatrixMarket matrix array real general\n%d %d\n" % (cols, lines))
        f.writelines(b.replace(b" ", b"\n") for b in blocks)

    def run(_):
        fmm.PARALLELISM = 1
        return [fmm.mmread(str(mtx)).T]
    return run


def parser_options(path: Path, blocks: list[bytes]):
    """(name, run(blocks) -> list of arrays, or the reason it is not measured)."""
    loadtxt = lambda b: np.loadtxt(_lines(b), dtype=np.float64, comments=None, ndmin=2, encoding="latin1")
    return [
        ("np.loadtxt (the reader's)", _per_block(loadtxt)),
        ("np.loadtxt delimiter=' '", _per_block(lambda b: np.loadtxt(_lines(b), comments=None, ndmin=2,
                                                                      delimiter=" ", encoding="latin1"))),
        ("np.fromstring sep=' '", _per_block(_fromstring)),
        ("np.fromfile sep=' ' (whole)", _fromfile(path, blocks)),
        ("bytes.split + np.array", _per_block(lambda b: np.array(b.split(), dtype=np.float64))),
        ("np.loadtxt, 2 threads", _threads(loadtxt)),
        ("np.fromstring, 2 threads", _threads(_fromstring)),
        ("torch", "no text-to-float function: torch.frombuffer, from_file and load read binary"),
        ("compiled, parse only (ref.)", _compiled_reference(path, blocks)),
    ]


def _best(fn, arg, repeat: int):
    best, out = float("inf"), None
    for _ in range(repeat):
        gc.collect()
        t = time.perf_counter()
        out = fn(arg)
        best = min(best, time.perf_counter() - t)
    return best, out


def _flat(arrays) -> np.ndarray:
    return np.concatenate([np.asarray(a, np.float64).ravel() for a in arrays]) if arrays else np.empty(0)


def print_options(path: Path, megabytes: float, repeat: int, t_new: float, t_old: float, size: int) -> None:
    """Time each parser option on the MOTION blocks; project the reader's speed-up from it."""
    blocks = motion_blocks(path, megabytes)
    mb = sum(len(b) for b in blocks) / 1e6
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    print(f"\nparser options on {mb:.1f} MB of MOTION frames ({cores} cores; baseline in this process: "
          f"old reader {t_old / size * 1e9:.1f} ms/MB, bulk reader {t_new / size * 1e9:.1f} ms/MB)")
    print(f"{'parser':30s} {'ms/MB':>7s} {'x loadtxt':>9s} {'same values':>12s} {'projected reader speed-up':>26s}")
    ref_time = reference = None
    for name, run in parser_options(path, blocks):
        if isinstance(run, str):
            print(f"{name:30s} {'null':>7s}  not measured: {run}")
            continue
        t, out = _best(run, blocks, repeat)
        values = _flat(out)
        if reference is None:
            ref_time, reference = t, values
        same = values.shape == reference.shape and np.array_equal(values.view(np.uint64), reference.view(np.uint64))
        per_mb = t / mb  # seconds per MB
        reader = t_new - (ref_time / mb - per_mb) * size / 1e6  # the reader with this parse time instead
        print(f"{name:30s} {per_mb * 1e3:7.2f} {ref_time / t:9.2f} {'bit for bit' if same else 'NO':>12s} "
              f"{t_old / reader:25.1f}x")
    target = t_old / 5
    other = t_new - ref_time / mb * size / 1e6
    need = (f"a parse of {(target - other) / size * 1e9:.1f} ms/MB or less" if target > other
            else "out of reach of a faster parse alone")
    print(f"5x needs the reader in {target / size * 1e9:.1f} ms/MB: its parts other than the parse take "
          f"{other / size * 1e9:.1f} ms/MB, so {need}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--mb", type=float, default=200.0, help="size of the generated BVH (default 200 MB)")
    ap.add_argument("--repeat", type=int, default=3, help="timed runs of each reader, taking turns (default 3)")
    ap.add_argument("--no-memory", action="store_true", help="skip the traced-memory passes (they are slow)")
    ap.add_argument("--options", action="store_true", help="also time each candidate parser (see above)")
    ap.add_argument("--options-mb", type=float, default=20.0, help="MB of MOTION frames the options parse (default 20)")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "big.bvh"
        frames = write_big_bvh(path, a.mb)
        size = path.stat().st_size
        print(f"file: {size / 1e6:.1f} MB, {frames} frames ({frames / 30 / 60:.1f} min at 30 fps), "
              f"{len(JOINTS)} joints x 6 channels")
        cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
        cold = _timed(read_bvh, path)
        print(f"CPUs this process may use: {cpus}; first read_bvh call"
              f"{' (it also starts the forkserver)' if cpus > 1 else ''}: {cold:.2f} s")
        serial = lambda p: read_bvh(p, workers=1)
        m_new, m_one, m_old = read_bvh(path), serial(path), old_read_bvh(path)
        same = np.allclose(m_new.positions, m_old.positions, rtol=0, atol=1e-6)
        exact = bool(np.array_equal(m_new.positions, m_old.positions))
        one_same = bool(np.array_equal(m_new.positions.view(np.uint32), m_one.positions.view(np.uint32)))
        shared_mb = m_new.positions.nbytes / 1e6
        del m_new, m_one, m_old
        t_new = t_one = t_old = float("inf")
        for _ in range(a.repeat):
            t_new = min(t_new, _timed(read_bvh, path))
            t_one = min(t_one, _timed(serial, path))
            t_old = min(t_old, _timed(old_read_bvh, path))
        print(f"{'reader':28s} {'time s':>8s} {'peak MB':>9s} {'x file':>7s} {'x old':>6s}")
        peaks = {}
        for name, fn, t in (("bulk (humotion.motion.bvh)", read_bvh, t_new), ("bulk, workers=1", serial, t_one),
                            ("line by line (before)", old_read_bvh, t_old)):
            if a.no_memory:
                print(f"{name:28s} {t:8.2f} {'-':>9s} {'-':>7s} {t_old / t:6.2f}")
                continue
            peaks[name] = p = _peak(fn, path)
            print(f"{name:28s} {t:8.2f} {p / 1e6:9.1f} {p / size:7.2f} {t_old / t:6.2f}")
        print(f"speed-up: {t_old / t_new:.2f}x (target >= 5x), workers=1: {t_old / t_one:.2f}x; same positions "
              f"as before: {'bit for bit' if exact else ('within 1e-6 m' if same else 'NO')}, as workers=1: "
              f"{'bit for bit' if one_same else 'NO'}")
        if cpus > 1:
            print(f"shared memory of the parallel path (not in its traced peak): {shared_mb:.1f} MB")
        if peaks:
            new_peak = peaks["bulk (humotion.motion.bvh)"]
            print(f"bulk reader peak: {new_peak / size:.2f}x the file (target <= 3x)")
        if a.options:
            print_options(path, a.options_mb, a.repeat, t_new, t_old, size)


if __name__ == "__main__":
    main()
