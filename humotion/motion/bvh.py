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
"""

from __future__ import annotations

import io
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from humotion.errors import InputError
from humotion.fileio import atomic_write
from humotion.motion.motion import Motion
from humotion.motion.rotations import Y_UP_TO_Z_UP, axis_rotation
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


def read_bvh(path, *, unit_scale: float | None = None, up: str = "y", action: str | None = None) -> Motion:
    """Read a BVH file into a Motion on the file's own skeleton.

    Args:
        path: the .bvh file.
        unit_scale: metres per file unit; None applies the extent rule of the module doc.
        up: "y" (the BVH convention, converted to z-up) or "z" (already z-up).
        action: optional action label to attach.
    Returns:
        Motion with positions (T, J, 3) float32, metres, z-up, +x forward.
    Raises:
        InputError naming the file and line for any malformed content.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8", errors="strict")
    except FileNotFoundError:
        raise InputError("no such file", path=path) from None
    except (UnicodeDecodeError, IsADirectoryError, PermissionError) as e:
        raise InputError(f"cannot read as text ({type(e).__name__})", path=path) from None
    return parse_bvh(text, source=str(path), unit_scale=unit_scale, up=up, action=action)


def parse_bvh(text: str, *, source: str = "<bvh>", unit_scale: float | None = None, up: str = "y", action: str | None = None) -> Motion:
    """Parse BVH text; see :func:`read_bvh`."""
    if up not in ("y", "z"):
        raise InputError(f"up must be 'y' or 'z', got {up!r}", field="up")
    lines = text.splitlines()
    joints, motion_line = _parse_hierarchy(lines, source)
    n_frames, frame_time, data = _parse_motion(lines, motion_line, sum(len(j.channels) for j in joints), source)
    positions = _forward_kinematics(joints, data)  # (T, J, 3) file frame and units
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
        fps=_tidy_fps(1.0 / frame_time),
        skeleton=skeleton,
        action=action,
        source=source,
        meta={"format": "bvh", "unit_scale": unit_scale},
    )


def _tidy_fps(fps: float) -> float:
    """30.00003 (from 'Frame Time: 0.0333333') -> 30.0; other rates are kept as they are."""
    nearest = round(fps)
    return float(nearest) if nearest > 0 and abs(fps - nearest) < 1e-4 * fps else fps


def _parse_hierarchy(lines: list[str], source: str) -> tuple[list[_Joint], int]:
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
            offset = _floats(tokens[1:], 3, source, lineno, "OFFSET")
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


def _floats(tokens: list[str], n: int, source: str, lineno: int, what: str) -> np.ndarray:
    if len(tokens) != n:
        raise InputError(f"{what} needs {n} numbers, got {len(tokens)}", path=source, line=lineno)
    try:
        values = np.array([float(t) for t in tokens])
    except ValueError:
        raise InputError(f"{what} has a non-number", path=source, line=lineno) from None
    if not np.isfinite(values).all():
        raise InputError(f"{what} has a NaN or infinity", path=source, line=lineno)
    return values


def _header_value(lines: list[str], i: int, prefix: str, source: str) -> tuple[str, int]:
    while i < len(lines) and not lines[i].strip():
        i += 1
    if i >= len(lines) or not re.match(rf"\s*{prefix}\s*:", lines[i]):
        raise InputError(f"expected '{prefix}:'", path=source, line=min(i + 1, len(lines)))
    return lines[i].split(":", 1)[1].strip(), i + 1


def _parse_motion(lines: list[str], i: int, n_channels: int, source: str) -> tuple[int, float, np.ndarray]:
    value, i = _header_value(lines, i, "Frames", source)
    frames_line = i
    try:
        n_frames = int(value)
    except ValueError:
        raise InputError(f"Frames is not an integer: {value!r}", path=source, line=i) from None
    if n_frames < 1:
        raise InputError("Frames must be at least 1", path=source, line=i)
    value, i = _header_value(lines, i, "Frame Time", source)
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
            _floats(ln.split(), n_channels, source, lineno, "frame")
        raise
    bad = ~np.isfinite(data)
    if bad.any():
        r = int(np.argwhere(bad)[0][0])
        raise InputError("frame has a NaN or infinity", path=source, line=rows[r][0])
    return n_frames, frame_time, data


def _forward_kinematics(joints: list[_Joint], data: np.ndarray) -> np.ndarray:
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
