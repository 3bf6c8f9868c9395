"""BVH reader and writer.

Reads any hierarchy with any channel order per joint and position channels on any joint
(a joint's position channels replace its OFFSET, as in the Bandai Namco files); rotations are
Euler degrees composed in the listed order (``Zrotation Xrotation Yrotation`` means
``R = Rz @ Rx @ Ry``). Space- or tab-indented files, scientific or fixed-point numbers.

Frames: a BVH file is y-up with the figure facing +Z; it is converted to humotion's z-up,
+x-forward frame by the cyclic permutation (x, y, z) = (Z, X, Y). Pass ``up="z"`` for a
file that is already z-up.

Units (the stated rule, override with ``unit_scale`` = metres per file unit): the vertical
extent of the first frame, in file units, decides: below 3 -> metres, below 300 ->
centimetres, otherwise millimetres.

End Sites with a non-zero offset become joints named ``<parent>_end``; zero-offset End Sites
(all of them in the Bandai Namco files) are dropped.

Reading: the hierarchy line by line, the MOTION frames in bulk by
:mod:`humotion.motion.number_table` (blocks of a megabyte into one float64 array, never the
whole file as text), forward kinematics in blocks of frames. A MOTION section of at least
``PARALLEL_MIN_BYTES`` is read by worker processes (one per CPU this process may use, started
by 'forkserver', never forked from a process that may hold torch threads), each its own
``TASK_BYTES`` of lines parsed and turned into joint locations written straight into shared
memory: the same arrays, bit for bit, and the same errors on the same lines as one process.
With one CPU, or less MOTION, one process does it all. A leading UTF-8 byte-order mark
is accepted. Bounded by :mod:`humotion.limits`: file size, joints, ``Frames``, the rate
``1 / Frame Time`` and the magnitude of every OFFSET and channel value (a value that would
overflow float32 is refused, naming its line).
"""

from __future__ import annotations

import io
import itertools
import multiprocessing
import os
import re
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from multiprocessing.shared_memory import SharedMemory
from pathlib import Path

import numpy as np

from humotion import limits
from humotion.errors import InputError
from humotion.fileio import atomic_write, decode_text, input_file
from humotion.motion.motion import Motion
from humotion.motion.number_table import (
    ByteRange,
    line_starts,
    max_line_bytes,
    read_table_lines,
    row_bound,
)
from humotion.motion.rotations import Y_UP_TO_Z_UP
from humotion.motion.skeleton import Skeleton

_CHANNELS = {"Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation"}


@dataclass
class _Joint:
    name: str
    parent: int
    offset: np.ndarray
    channels: list[str]
    line: int


def unit_scale_from_extent(extent: float) -> float:
    """Metres per file unit from the figure's vertical extent in file units (see module doc)."""
    if extent < 3.0:
        return 1.0
    if extent < 300.0:
        return 0.01
    return 0.001


PARALLEL_MIN_BYTES = 32 << 20  # below it, starting the worker processes costs more than they save
TASK_BYTES = 4 << 20  # of MOTION lines per task of a worker process
_FIRST_BYTES = 1 << 16  # the first frames, read in this process for the unit scale


def read_bvh(path, *, unit_scale: float | None = None, up: str = "y", action: str | None = None,
             workers: int | None = None) -> Motion:
    """Read a BVH file into a Motion on the file's own skeleton.

    Args:
        path: the .bvh file (a regular file of at most ``limits.MAX_MOTION_FILE_BYTES``).
        unit_scale: metres per file unit; None applies the extent rule of the module doc.
        up: "y" (the BVH convention, converted to z-up) or "z" (already z-up).
        action: optional action label to attach.
        workers: processes reading the frames; None: one per usable CPU when the MOTION
            section has at least ``PARALLEL_MIN_BYTES``, else 1 (this process alone).
    Returns:
        Motion with positions (T, J, 3) float32, metres, z-up, +x forward.
    Raises:
        InputError naming the file and line for any malformed content.
    """
    path = Path(path)
    input_file(path, max_bytes=limits.MAX_MOTION_FILE_BYTES)
    try:
        with open(path, "rb") as f:
            size = os.fstat(f.fileno()).st_size
            return _parse_stream(f, size, str(path), unit_scale, up, action, workers=workers)
    except OSError as e:
        raise InputError(f"cannot read ({e.strerror})", path=path) from None


def parse_bvh(text: str, *, source: str = "<bvh>", unit_scale: float | None = None, up: str = "y", action: str | None = None) -> Motion:
    """Parse BVH text; see :func:`read_bvh`."""
    data = text.encode("utf-8")
    return _parse_stream(io.BytesIO(data), len(data), source, unit_scale, up, action)


def _parse_stream(f, size: int, source: str, unit_scale, up: str, action, *, workers: int | None = 1) -> Motion:
    """Parse the BVH in binary stream ``f`` (``size`` bytes; a file of path ``source`` unless
    ``workers`` is 1): the hierarchy and the MOTION header line by line, the frames in bulk
    (:mod:`humotion.motion.number_table`), by worker processes for a big file."""
    if up not in ("y", "z"):
        raise InputError(f"up must be 'y' or 'z', got {up!r}", field="up")
    lines = _Lines(f, source)
    joints = _parse_hierarchy(lines, source)
    head = _parse_motion_header(lines, source)
    frames = _Frames(joints, sum(len(j.channels) for j in joints), head[0], head[2], head[3], source,
                     Y_UP_TO_Z_UP if up == "y" else np.eye(3), unit_scale)
    offsets = np.array([j.offset for j in joints]) @ frames.to_z_up.T
    start = f.tell()
    n = _worker_count(workers, size - start)
    positions = _read_parallel(f, start, size, frames, n) if n > 1 else None
    if positions is None:  # one process (or a file the parallel split cannot cut: it says why)
        f.seek(start)
        positions = _read_serial(f, size - start, frames)
    unit_scale = frames.unit_scale
    if not np.isfinite(positions).all():
        raise InputError("joint locations overflow: the offsets or channel values are too large", path=source)
    skeleton = Skeleton(tuple(j.name for j in joints), np.array([j.parent for j in joints]), offsets * unit_scale)
    return Motion(
        positions,
        fps=_tidy_fps(1.0 / head[1]),
        skeleton=skeleton,
        action=action,
        source=source,
        meta={"format": "bvh", "unit_scale": unit_scale},
    )


_FK_FRAMES = 4096
_MAX_LINE = 1 << 16  # bytes of one hierarchy or header line


class _Lines:
    """The hierarchy and header lines of a binary stream, decoded (a leading byte-order mark
    dropped), with 1-based line numbers; leaves the stream just after the last line read."""

    def __init__(self, f, source: str):
        self.f, self.source, self.number = f, source, 0

    def next(self) -> str | None:
        """The next line without its end, or None at the end of the stream."""
        raw = self.f.readline(_MAX_LINE + 1)
        if not raw:
            return None
        self.number += 1
        if len(raw) > _MAX_LINE:
            raise InputError(f"line longer than {_MAX_LINE} bytes", path=self.source, line=self.number)
        return decode_text(raw, path=self.source, first_line=self.number).rstrip("\r\n")

    def next_nonblank(self) -> str | None:
        line = self.next()
        while line is not None and not line.strip():
            line = self.next()
        return line


def _tidy_fps(fps: float) -> float:
    """30.00003 (from 'Frame Time: 0.0333333') -> 30.0; other rates are kept as they are."""
    nearest = round(fps)
    return float(nearest) if nearest > 0 and abs(fps - nearest) < 1e-4 * fps else fps


def _parse_hierarchy(lines: _Lines, source: str) -> list[_Joint]:
    joints: list[_Joint] = []
    names: set[str] = set()
    stack: list[int] = []  # joint index per open brace; -2 marks an End Site
    pending: tuple[str, int] | None = None  # (name or "<end>", line) waiting for "{"
    first = lines.next_nonblank()
    if first is None or first.strip() != "HIERARCHY":
        raise InputError("expected HIERARCHY on the first line", path=source, line=max(lines.number, 1))
    while True:
        text = lines.next()
        if text is None:
            break
        lineno = lines.number
        tokens = text.split()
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
            if name in names:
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
                _add_joint(joints, names, _Joint(name, parent, np.zeros(3), [], lineno), source)
                stack.append(len(joints) - 1)
            pending = None
        elif key == "}":
            if not stack:
                raise InputError("unbalanced '}'", path=source, line=lineno)
            stack.pop()
        elif key == "OFFSET":
            if not stack:
                raise InputError("OFFSET outside a joint", path=source, line=lineno)
            offset = _floats(tokens[1:], 3, source, lineno, "OFFSET")
            if stack[-1] >= 0:
                joints[stack[-1]].offset = offset
            elif np.linalg.norm(offset) > 1e-9:
                parent = -2 - stack[-1]
                _add_joint(joints, names, _Joint(joints[parent].name + "_end", parent, offset, [], lineno), source)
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
            if not any(j.channels for j in joints):
                raise InputError("hierarchy has no CHANNELS: no motion to read", path=source, line=lineno)
            return joints
        else:
            raise InputError(f"unexpected {key!r} in hierarchy", path=source, line=lineno)
    raise InputError("no MOTION section", path=source, line=max(lines.number, 1))


def _add_joint(joints: list[_Joint], names: set[str], joint: _Joint, source: str) -> None:
    if len(joints) >= limits.MAX_BVH_JOINTS:
        raise InputError(f"more than {limits.MAX_BVH_JOINTS} joints", path=source, line=joint.line)
    joints.append(joint)
    names.add(joint.name)


def _floats(tokens: list[str], n: int, source: str, lineno: int, what: str) -> np.ndarray:
    if len(tokens) != n:
        raise InputError(f"{what} needs {n} numbers, got {len(tokens)}", path=source, line=lineno)
    try:
        values = np.array([float(t) for t in tokens])
    except ValueError:
        raise InputError(f"{what} has a non-number", path=source, line=lineno) from None
    if not np.isfinite(values).all():
        raise InputError(f"{what} has a NaN or infinity", path=source, line=lineno)
    if np.abs(values).max() > limits.MAX_BVH_VALUE:
        raise InputError(f"{what} has a value beyond +-{limits.MAX_BVH_VALUE:g} file units", path=source, line=lineno)
    return values


def _header_value(lines: _Lines, prefix: str, source: str) -> tuple[str, int]:
    """The value after ``prefix:`` on the next non-blank line, and that line's number."""
    text = lines.next_nonblank()
    if text is None or not re.match(rf"\s*{prefix}\s*:", text):
        raise InputError(f"expected '{prefix}:'", path=source, line=max(lines.number, 1))
    return text.split(":", 1)[1].strip(), lines.number


def _parse_motion_header(lines: _Lines, source: str) -> tuple[int, float, int, int]:
    """(Frames, Frame Time, the line of Frames, the line of the first frame)."""
    value, frames_line = _header_value(lines, "Frames", source)
    try:
        n_frames = int(value)
    except ValueError:
        raise InputError(f"Frames is not an integer: {value!r}", path=source, line=frames_line) from None
    if n_frames < 1:
        raise InputError("Frames must be at least 1", path=source, line=frames_line)
    limits.check_frames(n_frames, path=source, line=frames_line, field="Frames")
    value, line = _header_value(lines, "Frame Time", source)
    try:
        frame_time = float(value)
    except ValueError:
        raise InputError(f"Frame Time is not a number: {value!r}", path=source, line=line) from None
    if not (np.isfinite(frame_time) and frame_time > 0):
        raise InputError("Frame Time must be positive", path=source, line=line)
    limits.check_fps(1.0 / frame_time, path=source, line=line, field="Frame Time")
    return n_frames, frame_time, frames_line, line + 1


@dataclass
class _Frames:
    """What reading the frames needs (small: it goes to each worker process)."""

    joints: list[_Joint]
    channels: int
    n_frames: int
    frames_line: int
    first_line: int
    source: str
    to_z_up: np.ndarray  # (3, 3)
    unit_scale: float | None  # None until the first frame decides it

    def table(self, stream, size: int, first_line: int, rows: int) -> tuple[np.ndarray, int]:
        """((n, channels) values, lines) of at most ``rows`` frame lines of ``stream``."""
        return read_table_lines(stream, self.channels, rows, first_line=first_line, size=size, source=self.source,
                                what="frame", max_abs=limits.MAX_BVH_VALUE)

    def decide_unit_scale(self, data: np.ndarray) -> None:
        """Set ``unit_scale`` (if None) from the first frame of ``data`` (n >= 1, channels)."""
        if self.unit_scale is None:
            first = _forward_kinematics(self.joints, data[:1]) @ self.to_z_up.T
            self.unit_scale = unit_scale_from_extent(float(np.ptp(first[0, :, 2])))
        if not (np.isfinite(self.unit_scale) and self.unit_scale > 0):
            raise InputError(f"unit scale must be positive, got {self.unit_scale}", path=self.source,
                             field="unit_scale")

    def positions_into(self, out: np.ndarray, data: np.ndarray) -> None:
        """Joint locations (n, J, 3) float32 into ``out`` from frames ``data`` (n, channels)."""
        axes = np.argmax(self.to_z_up, axis=1)  # a permutation matrix: row i takes file axis axes[i]
        for t in range(0, len(data), _FK_FRAMES):  # in blocks: the rotations of every frame at once would be 9x the data
            rows = _forward_kinematics(self.joints, data[t:t + _FK_FRAMES]).transpose(1, 2, 0)  # (J, 3, n) contiguous
            into = out[t:t + _FK_FRAMES].transpose(1, 2, 0)
            for i, k in enumerate(axes):  # permuted, scaled and cast to float32 in one pass over each row
                np.multiply(rows[:, k], self.unit_scale, out=into[:, i], casting="same_kind")

    def shared(self, shm: SharedMemory, base: int, n: int) -> np.ndarray:
        """Rows ``base...base + n`` (n, J, 3) float32 of joint locations in ``shm``."""
        J = len(self.joints)
        return np.ndarray((n, J, 3), np.float32, buffer=shm.buf, offset=base * J * 12)

    def too_few(self, rows: int) -> InputError:
        return InputError(f"Frames says {self.n_frames} but the file has {rows} frame lines", path=self.source,
                          line=self.frames_line)


def _read_serial(f, size: int, frames: _Frames) -> np.ndarray:
    """(T, J, 3) float32 joint locations from the frames in stream ``f`` (``size`` bytes)."""
    data, _ = frames.table(f, size, frames.first_line, frames.n_frames)
    if len(data) < frames.n_frames:
        raise frames.too_few(len(data))
    frames.decide_unit_scale(data)
    positions = np.empty((frames.n_frames, len(frames.joints), 3), np.float32)
    frames.positions_into(positions, data)
    return positions


def _worker_count(workers: int | None, motion_bytes: int) -> int:
    if workers is not None:
        if workers < 1:
            raise InputError(f"workers must be at least 1, got {workers}", field="workers")
        return workers
    if motion_bytes < PARALLEL_MIN_BYTES:
        return 1
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def _read_parallel(f, start: int, size: int, frames: _Frames, workers: int) -> np.ndarray | None:
    """(T, J, 3) float32 joint locations, the frames ``[start, size)`` of file ``f`` cut at line
    starts into tasks for ``workers`` processes; the first task in this process, for the unit
    scale, and the second while the workers start. None where the serial reader must decide
    (no cut at a newline, no frame in the first task, more frame lines than stated: it names
    the line) or where worker processes cannot run (no shared memory, a worker that cannot start)."""
    cuts = line_starts(f, start, size, TASK_BYTES, max_line_bytes(frames.channels), first_step=_FIRST_BYTES)
    if not cuts or len(cuts) < 4:
        return None
    bases = np.cumsum([0] + [row_bound(b - a, frames.channels) for a, b in itertools.pairwise(cuts)])
    try:
        shm = SharedMemory(create=True, size=int(bases[-1]) * len(frames.joints) * 12)  # pages only as written
    except OSError:
        return None
    try:
        tasks = [(f.name, a, b, int(base), shm.name) for a, b, base in zip(cuts, cuts[1:], bases, strict=False)]
        done = [_task(frames, *tasks[0])]
        if done[0][0] == "ok" and done[0][1] == 0:
            return None
        if done[0][0] == "ok":
            frames.decide_unit_scale(done[0][3])
            context = multiprocessing.get_context("forkserver")
            context.set_forkserver_preload([__name__])  # a new worker starts with this module imported
            try:
                with ProcessPoolExecutor(min(workers, len(tasks) - 2), mp_context=context) as pool:
                    rest = pool.map(_task, [frames] * (len(tasks) - 2), *zip(*tasks[2:], strict=True))
                    done.append(_task(frames, *tasks[1]))
                    done += rest
            except BrokenProcessPool:  # e.g. a __main__ the workers cannot import (python - < script)
                return None
        return _gather(done, shm, bases, frames)
    finally:
        shm.close()
        shm.unlink()


def _task(frames: _Frames, path: str, start: int, stop: int, base: int, shm_name: str):
    """Read the frame lines ``[start, stop)`` of ``path`` into rows ``base...`` of the shared
    memory: ("ok", rows, lines, the values when unit scale is unset) or ("error", reason, line
    within the task, 1-based)."""
    shm = SharedMemory(name=shm_name)
    try:
        with open(path, "rb") as f:
            rows = row_bound(stop - start, frames.channels)
            try:
                data, lines = frames.table(ByteRange(f, start, stop), stop - start, 1, rows)
            except InputError as e:
                return "error", e.reason, e.line
        if frames.unit_scale is None:
            return "ok", len(data), lines, data  # the first task: this process goes on with it
        out = frames.shared(shm, base, len(data))
        frames.positions_into(out, data)
        del out
        return "ok", len(data), lines, None
    finally:
        shm.close()


def _gather(done: list, shm: SharedMemory, bases: np.ndarray, frames: _Frames) -> np.ndarray | None:
    """The tasks' rows one after another, or the first error on its line in the file."""
    most = min(frames.n_frames, int(bases[-1]))  # bounded by the bytes, whatever Frames says
    positions = np.empty((most, len(frames.joints), 3), np.float32)
    rows, line = 0, frames.first_line
    for k, result in enumerate(done):
        if result[0] == "error":
            raise InputError(result[1], path=frames.source, line=line + result[2] - 1)
        n, lines, data = result[1:]
        if rows + n > frames.n_frames:
            return None
        if data is not None:
            frames.positions_into(positions[rows:rows + n], data)
        else:
            shared = frames.shared(shm, int(bases[k]), n)
            positions[rows:rows + n] = shared
            del shared
        rows, line = rows + n, line + lines
    if rows < frames.n_frames:
        raise frames.too_few(rows)
    return positions


# The plane (i, k) an axis rotation turns: R[i, i] = R[k, k] = cos, R[k, i] = sin, R[i, k] = -sin.
_PLANE = {"X": (1, 2), "Y": (2, 0), "Z": (0, 1)}


def _forward_kinematics(joints: list[_Joint], data: np.ndarray) -> np.ndarray:
    """Joint locations (T, J, 3) in the file's frame and units from frames (T, channels).

    Rotations are kept as (3, 3, T) arrays (each entry one contiguous row of T values), so an
    Euler channel is a mix of two columns and a product of rotations is 27 vector operations,
    instead of T small matrix products.
    """
    T = data.shape[0]
    channels = np.ascontiguousarray(data.T)  # (C, T): each channel one contiguous row
    parents = {joint.parent for joint in joints}
    # only the rotations of joints with children move anything: a leaf's are not computed
    is_rot = np.array([ch.endswith("rotation") and j in parents for j, joint in enumerate(joints)
                       for ch in joint.channels])
    angles = np.radians(channels[is_rot])
    cos, sin = np.cos(angles), np.sin(angles)
    rot_row = np.cumsum(is_rot) - 1  # channel -> its row in cos / sin
    world_R: list[np.ndarray | None] = [None] * len(joints)  # None: no rotation (identity)
    world_p = np.empty((len(joints), 3, T))
    col = 0
    for j, joint in enumerate(joints):
        first, col = col, col + len(joint.channels)
        t = _local_translation(joint, channels[first:col])
        pR = world_R[joint.parent] if joint.parent >= 0 else None
        base = world_p[joint.parent] if joint.parent >= 0 else 0.0
        world_p[j] = base + (t if pR is None else _apply(pR, t))
        if j in parents:
            R = _local_rotation(joint, cos, sin, rot_row[first:col], T)
            world_R[j] = R if pR is None else (pR if R is None else _compose(pR, R))
    return world_p.transpose(2, 0, 1)


def _local_translation(joint: _Joint, channels: np.ndarray) -> np.ndarray:
    """(3, T) translation of ``joint`` from its own channel rows ``channels`` (c, T): its
    position channels where it has them, its OFFSET elsewhere."""
    axes = {ch[0]: k for k, ch in enumerate(joint.channels) if ch.endswith("position")}
    if tuple(axes) == ("X", "Y", "Z") and list(axes.values()) == [0, 1, 2]:
        return channels[:3]  # the usual layout: no copy
    t = np.repeat(np.asarray(joint.offset, np.float64)[:, None], channels.shape[1], axis=1)
    for axis, k in axes.items():
        t["XYZ".index(axis)] = channels[k]
    return t


def _local_rotation(joint: _Joint, cos: np.ndarray, sin: np.ndarray, rows: np.ndarray, T: int) -> np.ndarray | None:
    """(3, 3, T) rotation of ``joint``'s rotation channels composed in their order, from the
    rows ``rows`` (one per channel) of ``cos`` / ``sin``; None without rotation channels."""
    R = None
    for ch, row in zip(joint.channels, rows):
        if not ch.endswith("rotation"):
            continue
        c, s = cos[row], sin[row]
        if R is None:
            R = np.zeros((3, 3, T))
            R[0, 0] = R[1, 1] = R[2, 2] = 1.0
        i, k = _PLANE[ch[0]]
        Ri = R[:, i].copy()
        R[:, i] = c * Ri + s * R[:, k]  # R @ axis_rotation: columns i and k mix
        R[:, k] = c * R[:, k] - s * Ri
    return R


def _compose(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """(3, 3, T) products A @ B."""
    return A[:, 0, None] * B[None, 0] + A[:, 1, None] * B[None, 1] + A[:, 2, None] * B[None, 2]


def _apply(A: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(3, T) products A @ v for A (3, 3, T), v (3, T)."""
    return A[:, 0] * v[0] + A[:, 1] * v[1] + A[:, 2] * v[2]


def write_bvh(motion: Motion, path, *, unit_scale: float = 0.01) -> Path:
    """Write a Motion as BVH (y-up, file units = ``unit_scale`` metres, centimetres by default).

    Joint locations are stored as per-joint position channels relative to the parent (with
    zero rotation channels), the layout of the Bandai Namco files, so any joint-location
    sequence round-trips exactly and opens in Blender. Missing joints (mask False) are
    written at their parent's location plus the rest offset.
    """
    sk = motion.skeleton
    to_file = Y_UP_TO_Z_UP  # (Z, X, Y) -> (X, Y, Z) is the transpose's inverse: v_file = M.T @ v_ours
    pos = motion.positions.astype(np.float64).copy()
    for j in range(sk.num_joints):
        missing = ~motion.mask[:, j]
        if missing.any():
            base = pos[missing, sk.parents[j]] if sk.parents[j] >= 0 else 0.0
            pos[missing, j] = base + sk.offsets[j]
    local = pos - np.where(sk.parents[None, :, None] >= 0, pos[:, np.maximum(sk.parents, 0)], 0.0)
    local = (local @ to_file) / unit_scale  # ours -> file frame (row vectors)
    offsets = (sk.offsets.astype(np.float64) @ to_file) / unit_scale

    out = io.StringIO()
    out.write("HIERARCHY\n")

    def emit(j: int, depth: int):
        pad = "  " * depth
        out.write(f"{pad}{'ROOT' if sk.parents[j] < 0 else 'JOINT'} {sk.names[j]}\n{pad}{{\n")
        out.write(f"{pad}  OFFSET {offsets[j][0]:.6f} {offsets[j][1]:.6f} {offsets[j][2]:.6f}\n")
        out.write(f"{pad}  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n")
        kids = sk.children(j)
        for k in kids:
            emit(k, depth + 1)
        if not kids:
            out.write(f"{pad}  End Site\n{pad}  {{\n{pad}    OFFSET 0 0 0\n{pad}  }}\n")
        out.write(f"{pad}}}\n")

    roots = [j for j in range(sk.num_joints) if sk.parents[j] < 0]
    if len(roots) != 1:
        raise InputError(f"BVH needs exactly one root joint, skeleton has {len(roots)}")
    order: list[int] = []

    def preorder(j):
        order.append(j)
        for k in sk.children(j):
            preorder(k)

    preorder(roots[0])
    emit(roots[0], 0)
    out.write(f"MOTION\nFrames: {motion.num_frames}\nFrame Time: {1.0 / motion.fps:.8f}\n")
    zeros = np.zeros((motion.num_frames, 3))
    table = np.concatenate([np.concatenate([local[:, j], zeros], axis=1) for j in order], axis=1)
    np.savetxt(out, table, fmt="%.6f")
    atomic_write(path, lambda f: f.write(out.getvalue()), mode="w")
    return Path(path)
