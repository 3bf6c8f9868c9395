"""The keyframe file: what a person writes by hand to ask for a motion.

.. code-block:: yaml

    duration: 4.0            # seconds (required)
    fps: 25                  # frames per second of the plan (default 25)
    action: wave-right-hand  # optional action label for the model
    keys:
      - {time: 0.0, pose: stand}                      # a named pose (humotion.motion.poses)
      - {time: 1.2, joints: {r_wrist: [0.25, -0.35, 1.75]}}   # partial targets, metres
      - {time: 2.0, from_file: {path: clip.bvh, frame: 40}}   # or `time: 1.3` (seconds)
      - {time: 3.0, robot_pose: {robot: humo20, angles: {r_sho_pitch: -1.2}}}
      - {time: 4.0, pose: stand}

Positions are in the figure's frame at the start: metres, z-up, +x forward, the figure
standing at the origin with its feet on z = 0. A ``from_file`` frame is moved so its pelvis
is over the origin (its height is kept). A key's ``joints`` may also sit beside ``pose`` or
``from_file`` to override single joints of that pose. A joint of an arm or a leg given so
replaces that limb of the pose below its shoulder or hip: the pose's other joints there (elbow,
wrist, hand; knee, ankle, toe) are left out unless ``joints`` gives them too (a wrist raised over
the pose's hanging elbow would be an arm a metre long).

Validated on load: unknown fields, joints or poses; times not increasing or beyond the
duration; NaN; a position out of human reach; a duration or fps outside
``humotion.limits.KEYFRAME_DURATION_S`` / ``FPS_RANGE``; two keys on one frame (a key would be
lost). Every error names the file and line.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from humotion import limits
from humotion.errors import InputError
from humotion.motion.canonical import CANONICAL, CANONICAL_JOINTS
from humotion.motion.motion import Motion
from humotion.motion.poses import pose as named_pose
from humotion.motion.poses import pose_names, rest_pose
from humotion.yamlfile import LineDict, load_yaml

DEFAULT_FPS = 25.0
_TOP = {"duration", "fps", "action", "keys", "name", "description"}
_KEY = {"time", "pose", "joints", "from_file", "robot_pose"}
_SOURCES = ("pose", "from_file", "robot_pose")
# How far each joint can be from the standing pelvis (0, 0, ~0.95 m), metres: beyond it no
# 1.7 m human standing at the origin reaches.
_REACH = {"wrist": 1.25, "hand": 1.35, "elbow": 1.0, "shoulder": 0.75, "head": 0.85, "neck": 0.7,
          "chest": 0.6, "spine": 0.45, "pelvis": 0.6, "hip": 0.65, "knee": 1.0, "ankle": 1.2, "toe": 1.3}
_Z_RANGE = (-0.02, 2.4)


@dataclass
class Key:
    """One keyframe.

    Attributes:
        time: seconds.
        positions: (21, 3) float32 canonical joint locations (zeros where not given).
        given: (21,) bool, True for joints the key constrains.
        kind: "pose", "joints", "from_file" or "robot_pose".
        line: line of the key in its file.
    """

    time: float
    positions: np.ndarray
    given: np.ndarray
    kind: str
    line: int | None = None
    label: str = ""


@dataclass
class Keyframes:
    duration: float
    fps: float
    keys: list[Key]
    action: str | None = None
    path: str = ""
    meta: dict = field(default_factory=dict)
    action_line: int | None = None

    def num_frames(self, fps: float | None = None) -> int:
        return int(round(self.duration * (fps or self.fps))) + 1

    def key_frames(self, fps: float | None = None, rate_name: str = "the file's") -> list[int]:
        """The frame of each key at ``fps`` (default: the file's); InputError naming the key
        and its line when two keys fall on one frame (one of them would be lost)."""
        fps = fps or self.fps
        last = self.num_frames(fps) - 1
        frames = [min(int(round(key.time * fps)), last) for key in self.keys]
        for i in range(1, len(frames)):
            if frames[i] == frames[i - 1]:
                a, b = self.keys[i - 1], self.keys[i]
                raise InputError(f"keys at {a.time:g} s and {b.time:g} s fall on the same frame at {fps:g} fps "
                                 f"({rate_name} rate): one would be lost; move them apart or raise fps",
                                 path=self.path or None, line=b.line, field=f"keys[{i}].time")
        return frames

    def check_action(self, action: str | None, known, *, from_file: bool | None = None) -> None:
        """InputError when ``action`` is not one of ``known`` (a model's labels; None: any),
        naming the file and line of ``action:`` when the label is the file's, else the
        ``--action`` option."""
        if action is None or known is None or action in known:
            return
        if from_file is None:
            from_file = action == self.action
        where = {"path": self.path or None, "line": self.action_line, "field": "action"} if from_file else \
            {"field": "--action"}
        raise InputError(f"unknown action label {action!r}; the model knows: {', '.join(known)}", **where)

    def to_partial_motion(self, fps: float | None = None, rate_name: str = "the file's") -> Motion:
        """The keys as a masked canonical Motion at ``fps`` (default: the file's):
        positions (T, 21, 3), mask True where a key gives the joint. InputError when two keys
        fall on one frame at that rate (see :meth:`key_frames`)."""
        fps = fps or self.fps
        T = self.num_frames(fps)
        pos = np.zeros((T, len(CANONICAL_JOINTS), 3), np.float32)
        mask = np.zeros((T, len(CANONICAL_JOINTS)), bool)
        for key, t in zip(self.keys, self.key_frames(fps, rate_name)):
            pos[t, key.given] = key.positions[key.given]
            mask[t, key.given] = True
        return Motion(pos, fps, CANONICAL, action=self.action, mask=mask, source=self.path or "keyframes",
                      meta={"keyframes": self.path})


def load_keyframes(path) -> Keyframes:
    """Read and validate a keyframe YAML file (see the module doc)."""
    path = Path(path)
    doc = load_yaml(path)
    return parse_keyframes(doc, path)


def _err(msg, path, node: LineDict | None = None, key=None, field=None):
    line = None if node is None else (node.line_of(key) if key is not None else node.line)
    return InputError(msg, path=path, line=line, field=field or (str(key) if key is not None else None))


def _number(node, key, path, *, positive=False, within: tuple[float, float] | None = None, unit: str = "") -> float:
    v = node[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise _err(f"must be a number, got {v!r}", path, node, key)
    v = float(v)
    if not np.isfinite(v):
        raise _err("must be finite (NaN or infinity given)", path, node, key)
    if positive and v <= 0:
        raise _err(f"must be positive, got {v:g}", path, node, key)
    if within is not None and not within[0] <= v <= within[1]:
        raise _err(f"must lie in {within[0]:g}..{within[1]:g}{unit} (humotion.limits), got {v:g}", path, node, key)
    return v


def parse_keyframes(doc, path="<keyframes>") -> Keyframes:
    """Validate a parsed keyframe document (dicts from :func:`humotion.yamlfile.load_yaml`)."""
    if not isinstance(doc, dict):
        raise InputError("a keyframe file is a mapping with duration and keys", path=path, line=1)
    if not isinstance(doc, LineDict):
        doc = _as_linedict(doc)
    unknown = set(doc) - _TOP
    if unknown:
        k = sorted(unknown)[0]
        raise _err(f"unknown field; known: {', '.join(sorted(_TOP))}", path, doc, k)
    for req in ("duration", "keys"):
        if req not in doc:
            raise _err(f"missing required field '{req}'", path, doc, field=req)
    duration = _number(doc, "duration", path, positive=True, within=limits.KEYFRAME_DURATION_S, unit=" s")
    fps = _number(doc, "fps", path, positive=True, within=limits.FPS_RANGE, unit=" fps") if "fps" in doc else DEFAULT_FPS
    limits.check_frames(int(round(duration * fps)) + 1, path=path, line=doc.line_of("duration"), field="duration")
    action = doc.get("action")
    if action is not None and not isinstance(action, str):
        raise _err("must be a label string", path, doc, "action")
    keys_node = doc["keys"]
    if not isinstance(keys_node, list) or not keys_node:
        raise _err("must be a non-empty list of keys", path, doc, "keys")
    keys = []
    last_time = -np.inf
    for i, node in enumerate(keys_node):
        key = _parse_key(node, i, path, doc.line_of("keys"))
        if key.time <= last_time:
            raise InputError(f"key times must increase: {key.time:g} s after {last_time:g} s", path=path, line=key.line,
                             field=f"keys[{i}].time")
        if key.time > duration + 1e-9:
            raise InputError(f"time {key.time:g} s is beyond the duration {duration:g} s", path=path, line=key.line,
                             field=f"keys[{i}].time")
        last_time = key.time
        keys.append(key)
    kf = Keyframes(duration=duration, fps=fps, keys=keys, action=action, path=str(path),
                   action_line=doc.line_of("action") if action is not None else None)
    kf.key_frames()
    return kf


def _as_linedict(d):
    if isinstance(d, dict):
        out = LineDict({k: _as_linedict(v) for k, v in d.items()})
        out.lines = {}
        return out
    if isinstance(d, list):
        return [_as_linedict(v) for v in d]
    return d


def _parse_key(node, i: int, path, list_line) -> Key:
    where = f"keys[{i}]"
    if not isinstance(node, LineDict):
        raise InputError("a key is a mapping with a time and a pose, joints, from_file or robot_pose", path=path,
                         line=list_line, field=where)
    unknown = set(node) - _KEY
    if unknown:
        k = sorted(unknown)[0]
        raise _err(f"unknown key field; known: {', '.join(sorted(_KEY))}", path, node, k, f"{where}.{k}")
    if "time" not in node:
        raise _err("missing 'time' (seconds)", path, node, field=f"{where}.time")
    t = _number(node, "time", path)
    if t < 0:
        raise _err("time must not be negative", path, node, "time", f"{where}.time")
    sources = [s for s in _SOURCES if s in node]
    if len(sources) > 1:
        raise _err(f"give one of {', '.join(_SOURCES)}, not {' and '.join(sources)}", path, node, sources[1], f"{where}.{sources[1]}")
    if not sources and "joints" not in node:
        raise _err(f"needs one of {', '.join(_SOURCES)} or joints", path, node, field=where)
    J = len(CANONICAL_JOINTS)
    positions = np.zeros((J, 3), np.float32)
    given = np.zeros(J, bool)
    kind = sources[0] if sources else "joints"
    label = ""
    if kind == "pose":
        name = node["pose"]
        if not isinstance(name, str) or name not in pose_names():
            raise _err(f"unknown pose {name!r}; bundled poses: {', '.join(pose_names())}", path, node, "pose", f"{where}.pose")
        positions[:] = named_pose(name)
        given[:] = True
        label = name
    elif kind == "from_file":
        positions[:], given[:] = _from_file(node, where, path)
        label = str(node["from_file"].get("path"))
    elif kind == "robot_pose":
        positions[:], given[:] = _robot_pose(node, where, path)
        label = str(node["robot_pose"].get("robot"))
    if "joints" in node:
        jn = node["joints"]
        if not isinstance(jn, LineDict) or not jn:
            raise _err("joints is a mapping of canonical joint -> [x, y, z] metres", path, node, "joints", f"{where}.joints")
        for name, value in jn.items():
            if name not in CANONICAL_JOINTS:
                raise _err(f"unknown joint; canonical joints: {', '.join(CANONICAL_JOINTS)}", path, jn, name, f"{where}.joints.{name}")
            arr = _vector(value, path, jn, name, f"{where}.joints.{name}")
            j = CANONICAL_JOINTS.index(name)
            positions[j], given[j] = arr, True
        if kind != "joints":
            _drop_overridden_limbs(given, set(jn))
    _check_reach(positions, given, path, node.line, where)
    return Key(time=t, positions=positions, given=given, kind=kind, line=node.line, label=label)


# Each limb from its root (kept: the trunk holds it) down.
LIMBS = tuple(tuple(f"{side}_{j}" for j in chain) for side in "lr"
              for chain in (("shoulder", "elbow", "wrist", "hand"), ("hip", "knee", "ankle", "toe")))


def _drop_overridden_limbs(given: np.ndarray, explicit: set) -> None:
    """In place: on each limb a key's ``joints`` overrides part of, the base pose's joints below
    the limb's root that ``joints`` does not give are no longer given."""
    for limb in LIMBS:
        if explicit.intersection(limb):
            for name in limb[1:]:
                if name not in explicit:
                    given[CANONICAL_JOINTS.index(name)] = False


def _vector(value, path, node, key, field) -> np.ndarray:
    if not isinstance(value, (list, tuple)) or len(value) != 3 or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value):
        raise _err(f"a position is [x, y, z] in metres, got {value!r}", path, node, key, field)
    arr = np.array(value, np.float32)
    if not np.isfinite(arr).all():
        raise _err("position has a NaN or infinity", path, node, key, field)
    return arr


def _check_reach(positions, given, path, line, where) -> None:
    pelvis = rest_pose()[0]
    for j in np.flatnonzero(given):
        name = CANONICAL_JOINTS[j]
        reach = _REACH[name.split("_")[-1]]
        p = positions[j]
        d = float(np.linalg.norm(p - pelvis))
        if d > reach or not (_Z_RANGE[0] <= p[2] <= _Z_RANGE[1]):
            raise InputError(
                f"{name} at [{p[0]:.2f}, {p[1]:.2f}, {p[2]:.2f}] m is out of human reach "
                f"({d:.2f} m from the pelvis, at most {reach:.2f} m; height in {_Z_RANGE[0]}..{_Z_RANGE[1]} m)",
                path=path, line=line, field=f"{where}.joints.{name}",
            )


def _from_file(node, where, path):
    from humotion.motion.io import load_motion

    spec = node["from_file"]
    if not isinstance(spec, LineDict) or "path" not in spec:
        raise _err("from_file needs a path and a frame or time", path, node, "from_file", f"{where}.from_file")
    src = Path(str(spec["path"]))
    if not src.is_absolute():
        src = Path(path).parent / src
    try:
        motion = load_motion(src)
    except InputError as e:
        raise InputError(f"from_file: {e}", path=path, line=spec.line_of("path"), field=f"{where}.from_file.path") from None
    if "frame" in spec:
        frame = spec["frame"]
        if not isinstance(frame, int) or isinstance(frame, bool):
            raise _err("frame must be an integer", path, spec, "frame", f"{where}.from_file.frame")
    elif "time" in spec:
        frame = int(round(_number(spec, "time", path) * motion.fps))
    else:
        frame = 0
    if not 0 <= frame < motion.num_frames:
        raise _err(f"frame {frame} is outside the file's {motion.num_frames} frames", path, spec,
                   "frame" if "frame" in spec else "time", f"{where}.from_file")
    p = motion.positions[frame].copy()
    given = motion.mask[frame].copy()
    if given[0]:
        p[:, :2] -= p[0, :2]
    p[~given] = 0.0
    return p, given


def _robot_pose(node, where, path):
    spec = node["robot_pose"]
    if not isinstance(spec, LineDict) or "robot" not in spec or "angles" not in spec:
        raise _err("robot_pose needs robot and angles {joint: radians}", path, node, "robot_pose", f"{where}.robot_pose")
    angles = spec["angles"]
    if not isinstance(angles, LineDict):
        raise _err("angles is a mapping joint -> radians", path, spec, "angles", f"{where}.robot_pose.angles")
    for name, v in angles.items():
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
            raise _err(f"angle must be a finite number of radians, got {v!r}", path, angles, name, f"{where}.robot_pose.angles.{name}")
    from humotion.retarget.robots import load_robot
    from humotion.retarget import robot_pose_to_human

    try:
        robot = load_robot(str(spec["robot"]))
        p, given = robot_pose_to_human(robot, {str(k): float(v) for k, v in angles.items()})
    except InputError as e:
        raise InputError(f"robot_pose: {e.reason}", path=path, line=spec.line_of("angles"),
                         field=f"{where}.robot_pose.{e.field or 'robot'}") from None
    return np.asarray(p, np.float32), np.asarray(given, bool)
