"""Robot-motion exports for tracking-policy trainers, and their readers.

* **GMR pickle** (:func:`write_gmr_pkl`): the dict GMR's scripts save and its
  ``load_robot_motion`` reads (github.com/YanjieZe/GMR, ``scripts/*_to_robot_dataset.py`` and
  ``general_motion_retargeting/data_loader.py``)::

      fps             int (float where the rate is not whole), frames per second
      root_pos        (T, 3) float64 root position, metres, world frame z-up
      root_rot        (T, 4) float64 root quaternion x y z w
      dof_pos         (T, J) float64 joint angles, radians, MJCF joint order
      local_body_pos  (T, B, 3) float32 body origins with the root at the origin, unrotated
      link_body_list  list of B body names: the root body's subtree, MJCF (depth-first) order

* **BeyondMimic / mjlab CSV** (:func:`write_tracking_csv`): no header, one row per frame at
  the motion's rate: root position (3), root quaternion x y z w (4), joint angles in the
  MJCF's order; a JSON sidecar ``<stem>.joints.json`` names the columns and gives the fps
  (their ``csv_to_npz`` asks for ``--input_fps`` and the joint names).

The readers never run code from a file: the pickle reader accepts numpy arrays, numbers,
strings, lists and dicts only.
"""

from __future__ import annotations

import io
import json
import pickle
from pathlib import Path

import numpy as np

from humotion.errors import ConfigError, InputError
from humotion.fileio import atomic_write, write_json
from humotion.motion.robot_motion import RobotMotion

GMR_KEYS = ("fps", "root_pos", "root_rot", "dof_pos", "local_body_pos", "link_body_list")
CSV_SIDECAR_FORMAT = "humotion.tracking-csv"


def _wxyz_to_xyzw(q: np.ndarray) -> np.ndarray:
    return q[:, [1, 2, 3, 0]]


def _xyzw_to_wxyz(q: np.ndarray) -> np.ndarray:
    return q[:, [3, 0, 1, 2]]


def _require_free_joint(motion: RobotMotion) -> None:
    if not motion.has_free_joint:
        raise InputError("this format needs a floating base (root position and quaternion); "
                         "the robot motion has no free joint", field="has_free_joint")


def _fps_value(fps: float):
    return int(round(fps)) if abs(fps - round(fps)) < 1e-9 else float(fps)


# -- GMR pickle --------------------------------------------------------------------------
def gmr_motion_data(motion: RobotMotion, robot) -> dict:
    """GMR's motion dict of ``motion`` (fields in the module doc).

    Args:
        motion: the robot trajectory, qpos (T, 7 + J) with a free joint.
        robot: the :class:`~humotion.retarget.robots.Robot` it was made for (its MJCF gives
            the bodies).
    Raises:
        ConfigError: the motion's joints are not the robot's (names or order).
    """
    _require_free_joint(motion)
    if tuple(motion.joint_names) != tuple(robot.joint_names):
        raise ConfigError(f"the motion's {len(motion.joint_names)} joints are not robot {robot.name}'s "
                          f"{len(robot.joint_names)} joints in MJCF order; pass the robot it was made for",
                          field="robot")
    names, local = local_body_positions(robot.model, motion.qpos)
    return {
        "fps": _fps_value(motion.fps),
        "root_pos": motion.qpos[:, :3].copy(),
        "root_rot": _wxyz_to_xyzw(motion.qpos[:, 3:7]),
        "dof_pos": motion.qpos[:, 7:].copy(),
        "local_body_pos": local,
        "link_body_list": names,
    }


def local_body_positions(model, qpos: np.ndarray) -> tuple[list[str], np.ndarray]:
    """Body origins by MuJoCo forward kinematics with the floating base at the origin, unrotated.

    Args:
        model: an MjModel whose first joint is the free joint of the root body.
        qpos: (T, nq) generalized positions.
    Returns:
        (names of the B bodies of the root body's subtree in model order, (T, B, 3) float32 metres).
    """
    import mujoco

    root = int(model.jnt_bodyid[0])
    bodies = [b for b in range(model.nbody) if int(model.body_rootid[b]) == root]
    data = mujoco.MjData(model)
    out = np.empty((len(qpos), len(bodies), 3), np.float32)
    for t, q in enumerate(qpos):
        data.qpos[:] = q
        data.qpos[:7] = (0, 0, 0, 1, 0, 0, 0)
        mujoco.mj_kinematics(model, data)
        out[t] = data.xpos[bodies]
    return [model.body(b).name for b in bodies], out


def write_gmr_pkl(motion: RobotMotion, robot, path) -> Path:
    """Write GMR's pickle of ``motion`` atomically (see :func:`gmr_motion_data`)."""
    data = gmr_motion_data(motion, robot)
    atomic_write(path, lambda f: pickle.dump(data, f))
    return Path(path)


class _ArraysOnly(pickle.Unpickler):
    """Unpickles numpy arrays and plain containers; any other class is refused, so a pickle
    cannot run code."""

    _ALLOWED = {
        ("numpy", "ndarray"), ("numpy", "dtype"),
        ("numpy.core.multiarray", "_reconstruct"), ("numpy._core.multiarray", "_reconstruct"),
        ("numpy.core.multiarray", "scalar"), ("numpy._core.multiarray", "scalar"),
        ("numpy.core.numeric", "_frombuffer"), ("numpy._core.numeric", "_frombuffer"),  # pickle protocol 5
    }

    def find_class(self, module, name):
        if (module, name) in self._ALLOWED:
            return super().find_class(module, name)
        raise pickle.UnpicklingError(f"refusing to load {module}.{name}")


def read_gmr_pkl(path) -> dict:
    """GMR's motion dict from a pickle, checked for GMR's fields and shapes.

    Returns:
        dict with the keys of the module doc (arrays as numpy arrays).
    Raises:
        InputError: not a GMR motion pickle, or it holds anything but data.
    """
    path = Path(path)
    try:
        with open(path, "rb") as f:
            data = _ArraysOnly(f).load()
    except FileNotFoundError:
        raise InputError("no such file", path=path) from None
    except (pickle.UnpicklingError, EOFError, ValueError, TypeError, AttributeError, IndexError) as e:
        raise InputError(f"not a GMR motion pickle ({e})", path=path) from None
    if not isinstance(data, dict):
        raise InputError(f"not a GMR motion pickle (holds a {type(data).__name__}, not a dict)", path=path)
    for key in GMR_KEYS:
        if key not in data:
            raise InputError("not a GMR motion pickle (field missing)", path=path, field=key)
    T = _frames(data["root_pos"], 3, path, "root_pos")
    for key, width in (("root_rot", 4), ("dof_pos", None)):
        if _frames(data[key], width, path, key) != T:
            raise InputError(f"has {len(data[key])} frames, root_pos has {T}", path=path, field=key)
    if data["local_body_pos"] is not None:
        local = np.asarray(data["local_body_pos"])
        if local.ndim != 3 or local.shape[0] != T or local.shape[2] != 3:
            raise InputError(f"expected (T={T}, B, 3), got {local.shape}", path=path, field="local_body_pos")
    return data


def _frames(value, width: int | None, path, key: str) -> int:
    a = np.asarray(value)
    if a.ndim != 2 or (width is not None and a.shape[1] != width) or not np.isfinite(a).all():
        raise InputError(f"expected a finite (T, {width or 'J'}) array, got shape {a.shape}", path=path, field=key)
    return a.shape[0]


def gmr_to_robot_motion(data: dict, *, robot: str = "") -> RobotMotion:
    """A RobotMotion of a GMR motion dict (joint names are not in GMR's file: ``dof_<i>``)."""
    qpos = np.concatenate([np.asarray(data["root_pos"], np.float64),
                           _xyzw_to_wxyz(np.asarray(data["root_rot"], np.float64)),
                           np.asarray(data["dof_pos"], np.float64)], axis=1)
    names = tuple(f"dof_{i}" for i in range(qpos.shape[1] - 7))
    return RobotMotion(qpos, float(data["fps"]), names, robot=robot)


# -- BeyondMimic / mjlab CSV ---------------------------------------------------------------
def csv_sidecar_path(csv_path) -> Path:
    """The JSON beside a tracking CSV: ``walk.csv`` -> ``walk.joints.json``."""
    p = Path(csv_path)
    return p.with_name(p.stem + ".joints.json")


def tracking_csv_text(motion: RobotMotion) -> str:
    """Headerless CSV text: (T, 7 + J) root position, root quaternion x y z w, joint angles."""
    _require_free_joint(motion)
    rows = np.concatenate([motion.qpos[:, :3], _wxyz_to_xyzw(motion.qpos[:, 3:7]), motion.qpos[:, 7:]], axis=1)
    buf = io.StringIO()
    np.savetxt(buf, rows, delimiter=",", fmt="%.9g")
    return buf.getvalue()


def write_tracking_csv(motion: RobotMotion, path) -> tuple[Path, Path]:
    """Write the CSV and its sidecar JSON (fps, robot, columns, joint names) atomically.

    Returns:
        (csv path, sidecar path).
    """
    text = tracking_csv_text(motion)
    sidecar = csv_sidecar_path(path)
    meta = {
        "format": CSV_SIDECAR_FORMAT,
        "csv": Path(path).name,
        "fps": _fps_value(motion.fps),
        "frames": motion.num_frames,
        "robot": motion.robot,
        "quaternion": "xyzw",
        "columns": ["root_x", "root_y", "root_z", "root_qx", "root_qy", "root_qz", "root_qw", *motion.joint_names],
        "joint_names": list(motion.joint_names),
    }
    atomic_write(path, lambda f: f.write(text), mode="w")
    write_json(sidecar, meta)
    return Path(path), sidecar


def read_tracking_csv(path) -> RobotMotion:
    """A RobotMotion from a headerless tracking CSV and its sidecar JSON.

    Raises:
        InputError: the sidecar is missing or malformed, or the CSV does not match it.
    """
    path = Path(path)
    sidecar = csv_sidecar_path(path)
    if not path.exists():
        raise InputError("no such file", path=path)
    try:
        meta = json.loads(sidecar.read_text())
    except FileNotFoundError:
        raise InputError(f"a headerless CSV needs its sidecar {sidecar.name} (fps and joint names) beside it",
                         path=path) from None
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise InputError(f"not JSON ({e})", path=sidecar) from None
    if not isinstance(meta, dict) or meta.get("format") != CSV_SIDECAR_FORMAT:
        raise InputError(f"not a humotion CSV sidecar (format is not {CSV_SIDECAR_FORMAT!r})", path=sidecar, field="format")
    try:
        rows = np.loadtxt(path, delimiter=",", ndmin=2)
    except ValueError as e:
        raise InputError(f"not a numeric CSV ({e})", path=path) from None
    names = tuple(str(n) for n in meta.get("joint_names", []))
    if rows.shape[1] != 7 + len(names):
        raise InputError(f"has {rows.shape[1]} columns; the sidecar names 7 + {len(names)}", path=path)
    qpos = np.concatenate([rows[:, :3], _xyzw_to_wxyz(rows[:, 3:7]), rows[:, 7:]], axis=1)
    try:
        fps = float(meta["fps"])
    except (KeyError, TypeError, ValueError):
        raise InputError("fps missing or not a number", path=sidecar, field="fps") from None
    try:
        return RobotMotion(qpos, fps, names, robot=str(meta.get("robot", "")))
    except InputError as e:
        raise InputError(e.reason, path=path, field=e.field) from None
