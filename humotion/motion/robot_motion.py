"""`RobotMotion`: a joint trajectory for one MJCF robot, passed from retargeting to the
physics check and the servo stream.

qpos follows MuJoCo's layout for the model: when the robot has a free joint, columns 0..2
are the root position (metres, world frame, z-up) and 3..6 the root quaternion (w, x, y, z);
the remaining columns are hinge angles in radians, in the MJCF's joint order.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from humotion import limits
from humotion.errors import InputError
from humotion.fileio import atomic_write, load_npz


@dataclass
class RobotMotion:
    """A robot trajectory.

    Attributes:
        qpos: (T, nq) float64 MuJoCo generalized positions.
        fps: frames per second.
        joint_names: names of the hinge joints whose angles fill qpos[:, root_dofs:], in order.
        robot: robot name or MJCF path it was made for.
        has_free_joint: True when qpos[:, :7] is a floating base (pos + wxyz quaternion).
        ik_residuals: (T,) float64 per-frame IK residual (metres), if it came from IK.
        meta: free-form provenance (source file, config, metrics).
    """

    qpos: np.ndarray
    fps: float
    joint_names: tuple[str, ...]
    robot: str = ""
    has_free_joint: bool = True
    ik_residuals: np.ndarray | None = None
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        self.qpos = np.asarray(self.qpos, dtype=np.float64)
        self.joint_names = tuple(self.joint_names)
        if self.qpos.ndim != 2:
            raise InputError(f"qpos must be (T, nq), got {self.qpos.shape}", field="qpos")
        expected = self.root_dofs + len(self.joint_names)
        if self.qpos.shape[1] != expected:
            raise InputError(
                f"qpos has {self.qpos.shape[1]} columns, expected {expected} "
                f"({self.root_dofs} root + {len(self.joint_names)} joints)",
                field="qpos",
            )
        if not np.isfinite(self.qpos).all():
            t = int(np.argwhere(~np.isfinite(self.qpos))[0][0])
            raise InputError(f"non-finite qpos at frame {t}", field="qpos")
        if not (np.isfinite(self.fps) and self.fps > 0):
            raise InputError(f"fps must be positive, got {self.fps}", field="fps")
        self.fps = float(self.fps)

    @property
    def root_dofs(self) -> int:
        return 7 if self.has_free_joint else 0

    @property
    def num_frames(self) -> int:
        return self.qpos.shape[0]

    @property
    def duration(self) -> float:
        return self.num_frames / self.fps

    @property
    def joint_angles(self) -> np.ndarray:
        """(T, J) hinge angles, radians, in ``joint_names`` order."""
        return self.qpos[:, self.root_dofs:]

    def angle(self, name: str) -> np.ndarray:
        """(T,) angle of joint ``name`` in radians."""
        try:
            return self.joint_angles[:, self.joint_names.index(name)]
        except ValueError:
            raise InputError("unknown robot joint", field=name) from None

    # -- files -------------------------------------------------------------------------
    def save(self, path) -> Path:
        """Write an ``.npz`` atomically (temp file, then rename)."""
        path = Path(path)
        arrays = {
            "qpos": self.qpos,
            "fps": np.float64(self.fps),
            "joint_names": np.array(self.joint_names, dtype=str),
            "robot": np.array(self.robot),
            "has_free_joint": np.bool_(self.has_free_joint),
            "meta_json": np.array(json.dumps(self.meta, default=str)),
        }
        if self.ik_residuals is not None:
            arrays["ik_residuals"] = np.asarray(self.ik_residuals, np.float64)
        atomic_write(path, lambda f: np.savez(f, **arrays))
        return path

    @classmethod
    def load(cls, path) -> "RobotMotion":
        """Read a ``robot_motion.npz`` (sizes, rate and duration checked: :mod:`humotion.limits`)."""
        return cls.from_arrays(load_npz(path), path)

    @classmethod
    def from_arrays(cls, z: dict, path=None) -> "RobotMotion":
        """A RobotMotion from the arrays of a ``robot_motion.npz``; InputError naming ``path``
        and the field for a missing array, a rate outside ``limits.FPS_RANGE``, too many
        frames or a motion longer than ``limits.MAX_PLAN_DURATION_S``."""
        try:
            fps = limits.check_fps(float(z["fps"]), path=path, field="fps")
            limits.check_frames(len(z["qpos"]), path=path, field="qpos")
            rm = cls(
                qpos=z["qpos"],
                fps=fps,
                joint_names=tuple(str(s) for s in z["joint_names"]),
                robot=str(z["robot"]) if "robot" in z else "",
                has_free_joint=bool(z["has_free_joint"]) if "has_free_joint" in z else True,
                ik_residuals=z["ik_residuals"] if "ik_residuals" in z else None,
                meta=json.loads(str(z["meta_json"])) if "meta_json" in z else {},
            )
            limits.check_plan_duration(rm.duration, path=path, field="qpos")
            return rm
        except InputError as e:
            if e.path is None:
                raise InputError(e.reason, path=path, field=e.field) from None
            raise
        except KeyError as e:
            raise InputError(f"not a robot-motion .npz (no {e.args[0]!r} array)", path=path) from None
        except (ValueError, TypeError, RecursionError) as e:
            raise InputError(f"not a robot-motion .npz ({type(e).__name__}: {e})", path=path) from None
