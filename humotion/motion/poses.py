"""The bundled pose library: named canonical poses (``poses.yaml`` beside this module).

``pose("bow")`` returns (21, 3) float32 canonical joint locations, metres, the figure at the
origin facing +x with its feet on the floor (z = 0).
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np
from humotion.errors import ConfigError, InputError
from humotion.motion.canonical import CANONICAL, CANONICAL_INDEX, CANONICAL_JOINTS
from humotion.yamlfile import load_yaml

POSES_FILE = Path(__file__).with_name("poses.yaml")
_FIELDS = {"trunk_pitch", "head_pitch", "knee_bend", "l_upper", "l_fore", "r_upper", "r_fore"}
J = CANONICAL_INDEX


def rest_pose() -> np.ndarray:
    """(21, 3) float32 rest pose: the canonical offsets accumulated, feet on the floor."""
    p = np.zeros((len(CANONICAL_JOINTS), 3), np.float64)
    for j, parent in enumerate(CANONICAL.parents):
        p[j] = CANONICAL.offsets[j] + (p[parent] if parent >= 0 else 0.0)
    p[:, 2] -= min(p[J["l_toe"], 2], p[J["r_toe"], 2]) - 0.03  # toe joint 3 cm above the floor
    return p.astype(np.float32)


def _length(child: str) -> float:
    return float(np.linalg.norm(CANONICAL.offsets[J[child]]))


def _unit(v, where: str) -> np.ndarray:
    v = np.asarray(v, np.float64)
    n = np.linalg.norm(v)
    if v.shape != (3,) or not np.isfinite(v).all() or n < 1e-9:
        raise ConfigError("a direction must be 3 finite numbers, not all zero", path=POSES_FILE, field=where)
    return v / n


def _pitch(angle_deg: float) -> np.ndarray:
    """Rotation about +y that leans +z towards +x by ``angle_deg``."""
    a = np.radians(angle_deg)
    return np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])


def build_pose(spec: dict, name: str = "?") -> np.ndarray:
    """Canonical joint locations (21, 3) float32 from a pose spec (see poses.yaml)."""
    unknown = set(spec) - _FIELDS
    if unknown:
        raise ConfigError(f"unknown pose field; known: {', '.join(sorted(_FIELDS))}", path=POSES_FILE, field=f"{name}.{sorted(unknown)[0]}")
    p = rest_pose().astype(np.float64)
    # Knees: bend both knees, keep the ankles, lower everything above them.
    bend = float(spec.get("knee_bend", 0.0))
    if bend:
        thigh, shank = _length("l_knee"), _length("l_ankle")
        a = np.radians(bend)
        # ankle fixed, shank tilts forward by a/2, thigh back by a/2
        drop = (thigh + shank) - (thigh + shank) * np.cos(a / 2)
        for side in "lr":
            ankle = p[J[f"{side}_ankle"]]
            knee = ankle + shank * np.array([np.sin(a / 2), 0, np.cos(a / 2)])
            p[J[f"{side}_knee"]] = knee
        upper = [J[n] for n in CANONICAL_JOINTS if not n.endswith(("knee", "ankle", "toe"))]
        p[upper, 2] -= drop
        p[upper, 0] += (shank - thigh) * np.sin(a / 2)
    # Arms before the lean, in the upright trunk frame.
    for side in "lr":
        sh = p[J[f"{side}_shoulder"]]
        upper = _unit(spec.get(f"{side}_upper", [0, 0, -1]), f"{name}.{side}_upper")
        fore = _unit(spec.get(f"{side}_fore", spec.get(f"{side}_upper", [0, 0, -1])), f"{name}.{side}_fore")
        p[J[f"{side}_elbow"]] = sh + _length(f"{side}_elbow") * upper
        p[J[f"{side}_wrist"]] = p[J[f"{side}_elbow"]] + _length(f"{side}_wrist") * fore
        p[J[f"{side}_hand"]] = p[J[f"{side}_wrist"]] + _length(f"{side}_hand") * fore
    # Head nod about the neck.
    nod = float(spec.get("head_pitch", 0.0))
    if nod:
        neck = p[J["neck"]]
        p[J["head"]] = neck + _pitch(nod) @ (p[J["head"]] - neck)
    # Trunk lean about the pelvis.
    lean = float(spec.get("trunk_pitch", 0.0))
    if lean:
        pelvis = p[J["pelvis"]].copy()
        above = [J[n] for n in CANONICAL_JOINTS if n != "pelvis" and not n.endswith(("hip", "knee", "ankle", "toe"))]
        p[above] = pelvis + (p[above] - pelvis) @ _pitch(lean).T
    return p.astype(np.float32)


@lru_cache(maxsize=1)
def _library() -> dict[str, np.ndarray]:
    raw = load_yaml(POSES_FILE) or {}
    if not isinstance(raw, dict):
        raise ConfigError("expected a mapping of pose name -> spec", path=POSES_FILE)
    return {str(k): build_pose(v or {}, str(k)) for k, v in raw.items()}


def pose_names() -> list[str]:
    return list(_library())


def pose(name: str) -> np.ndarray:
    """(21, 3) float32 joint locations of a bundled pose."""
    lib = _library()
    if name not in lib:
        raise InputError(f"unknown pose; bundled poses: {', '.join(lib)}", field=name)
    return lib[name].copy()
