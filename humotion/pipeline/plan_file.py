"""`Plan`: the result of ``humotion plan`` — human motion, robot motion and validation in one
versioned file (``plan.npz``), with a JSON summary (``plan.json``).

``plan.npz`` schema, version 1:

=====================  ===========================================================
``schema``             "humotion.plan"
``schema_version``     1
``meta_json``          JSON: keyframes file, robot, action, seed, versions, timings
``human_positions``    (T, 21, 3) float32 canonical joint locations, metres
``human_mask``         (T, 21) bool: True where the human location is known (all, once synthesized)
``key_mask``           (T, 21) bool: True where the keyframes constrained the joint
``human_fps``          float
``robot_qpos``         (T', nq) float64 MuJoCo qpos (free joint first)
``robot_fps``          float
``robot_joint_names``  (J,) str
``robot_name``         str
``validation_json``    JSON: the physics check (passed, reasons, margins, ...)
``retarget_json``      JSON: retarget quality metrics
``candidates_json``    JSON: one summary per candidate motion
``fidelity_json``      JSON: how faithfully the plan follows its keys (version 2)
=====================  ===========================================================

Version 1 files (no fidelity) still load; their fidelity is unknown (``faithful`` None).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from humotion import limits
from humotion.errors import InputError
from humotion.fileio import atomic_write, json_default, load_npz, write_json
from humotion.motion.canonical import CANONICAL
from humotion.motion.motion import Motion
from humotion.motion.robot_motion import RobotMotion

SCHEMA = "humotion.plan"
SCHEMA_VERSION = 2


@dataclass
class Plan:
    """A validated robot plan.

    Attributes:
        human: the chosen synthesized human Motion (canonical skeleton).
        robot_motion: the robot trajectory to play or stream.
        validation: the physics check of ``robot_motion`` (``passed`` is the verdict).
        key_mask: (T, 21) bool, True where the keyframes constrained ``human``.
        retarget_metrics: retarget quality metrics of ``robot_motion``.
        candidates: one summary dict per candidate that was tried.
        meta: provenance and timings.
        fidelity: how faithfully ``robot_motion`` follows the keys
            (:meth:`humotion.sim.fidelity.Fidelity.to_dict`; empty when unknown).
    """

    human: Motion
    robot_motion: RobotMotion
    validation: dict
    key_mask: np.ndarray | None = None
    retarget_metrics: dict = field(default_factory=dict)
    candidates: list = field(default_factory=list)
    meta: dict = field(default_factory=dict)
    fidelity: dict = field(default_factory=dict)

    @property
    def safe(self) -> bool:
        """The physics check's verdict."""
        return bool(self.validation.get("passed", False))

    @property
    def verdict(self) -> str:
        """``passed`` (safe and faithful), ``unsafe`` or ``unfaithful``."""
        from humotion.sim.fidelity import verdict

        return verdict(self.safe, self.fidelity)

    @property
    def passed(self) -> bool:
        from humotion.sim.fidelity import PASSED

        return self.verdict == PASSED

    def summary(self) -> dict:
        v = self.validation
        return {
            "schema": SCHEMA,
            "schema_version": SCHEMA_VERSION,
            "verdict": self.verdict,
            "passed": self.passed,
            "safe": self.safe,
            "faithful": (self.fidelity or {}).get("faithful"),
            "fallback": self.meta.get("fallback"),
            "stretch": (self.fidelity or {}).get("stretch"),
            "asked_duration_s": self.meta.get("asked_duration_s"),
            "fidelity": self.fidelity,
            "robot": self.robot_motion.robot,
            "duration_s": round(self.robot_motion.duration, 3),
            "frames": self.robot_motion.num_frames,
            "fps": self.robot_motion.fps,
            "action": self.human.action,
            "reasons": v.get("reasons", []),
            "min_margin_m": v.get("min_margin_m"),
            "min_zmp_margin_m": v.get("min_zmp_margin_m"),
            "validation_details": v.get("details"),
            "max_torque_ratio": v.get("max_torque_ratio"),
            "fell_at_s": v.get("fell_at_s"),
            "repaired": bool(self.meta.get("repaired", False)),
            "chosen_candidate": self.meta.get("chosen_candidate"),
            "candidates": self.candidates,
            "retarget": self.retarget_metrics,
            "meta": self.meta,
        }

    def save(self, path) -> Path:
        path = Path(path)
        rm = self.robot_motion
        arrays = {
            "schema": np.array(SCHEMA),
            "schema_version": np.int64(SCHEMA_VERSION),
            "meta_json": np.array(json.dumps(self.meta, default=str)),
            "human_positions": self.human.positions,
            "human_mask": self.human.mask,
            "human_fps": np.float64(self.human.fps),
            "key_mask": self.key_mask if self.key_mask is not None else np.zeros(self.human.mask.shape, bool),
            "human_action": np.array(self.human.action or ""),
            "robot_qpos": rm.qpos,
            "robot_fps": np.float64(rm.fps),
            "robot_joint_names": np.array(rm.joint_names),
            "robot_name": np.array(rm.robot),
            "robot_has_free_joint": np.bool_(rm.has_free_joint),
            "validation_json": np.array(json.dumps(self.validation, default=json_default)),
            "retarget_json": np.array(json.dumps(self.retarget_metrics, default=json_default)),
            "candidates_json": np.array(json.dumps(self.candidates, default=json_default)),
            "fidelity_json": np.array(json.dumps(self.fidelity, default=json_default)),
        }
        atomic_write(path, lambda f: np.savez_compressed(f, **arrays))
        return path

    def save_summary(self, path) -> Path:
        return write_json(path, self.summary())

    @classmethod
    def load(cls, path) -> "Plan":
        """Read a ``plan.npz``: the zip directory's sizes are checked before anything is read,
        nothing is unpickled, and the rates, frames and duration must lie within
        :mod:`humotion.limits`; InputError naming the file and field otherwise."""
        return cls.from_arrays(load_npz(path), path)

    @classmethod
    def from_arrays(cls, z: dict, path) -> "Plan":
        """A Plan from the arrays of a ``plan.npz`` (see :meth:`load`)."""
        path = Path(path)
        try:
            if "schema" not in z or str(z["schema"]) != SCHEMA:
                raise InputError("not a humotion plan file (no 'schema': humotion.plan)", path=path)
            version = int(z["schema_version"])
            if version > SCHEMA_VERSION:
                raise InputError(f"plan schema version {version} is newer than this humotion ({SCHEMA_VERSION})", path=path)
            human_fps = limits.check_fps(float(z["human_fps"]), path=path, field="human_fps")
            robot_fps = limits.check_fps(float(z["robot_fps"]), path=path, field="robot_fps")
            limits.check_frames(len(z["human_positions"]), path=path, field="human_positions")
            limits.check_frames(len(z["robot_qpos"]), path=path, field="robot_qpos")
            human = Motion(z["human_positions"], human_fps, CANONICAL, action=str(z["human_action"]) or None,
                           mask=z["human_mask"], source=str(path))
            rm = RobotMotion(z["robot_qpos"], robot_fps, tuple(str(s) for s in z["robot_joint_names"]),
                             robot=str(z["robot_name"]), has_free_joint=bool(z["robot_has_free_joint"]))
            limits.check_plan_duration(rm.duration, path=path, field="robot_qpos")
            return cls(human, rm, json.loads(str(z["validation_json"])), key_mask=z["key_mask"],
                       retarget_metrics=json.loads(str(z["retarget_json"])),
                       candidates=json.loads(str(z["candidates_json"])), meta=json.loads(str(z["meta_json"])),
                       fidelity=json.loads(str(z["fidelity_json"])) if "fidelity_json" in z else {})
        except InputError as e:
            if e.path is None:
                raise InputError(e.reason, path=path, line=e.line, field=e.field) from None
            raise
        except KeyError as e:
            raise InputError(f"not a humotion plan file (no {e.args[0]!r} array)", path=path) from None
        except (ValueError, TypeError, IndexError, RecursionError) as e:
            raise InputError(f"not a humotion plan file ({type(e).__name__}: {e})", path=path) from None


def load_robot_motion(path) -> RobotMotion:
    """A RobotMotion from a ``robot_motion.npz`` or the robot part of a ``plan.npz`` (read once,
    checked as :meth:`Plan.load` checks it)."""
    path = Path(path)
    z = load_npz(path)
    is_plan = "schema" in z and str(z["schema"]) == SCHEMA
    return Plan.from_arrays(z, path).robot_motion if is_plan else RobotMotion.from_arrays(z, path)


def plan_verdict(path) -> bool | None:
    """The ``passed`` verdict stored in a ``plan.npz``; None for a file that is not a plan."""
    try:
        z = load_npz(Path(path))
        if "schema" not in z or str(z["schema"]) != SCHEMA:
            return None
        return bool(json.loads(str(z["validation_json"])).get("passed", False))
    except (InputError, ValueError, KeyError, TypeError, RecursionError):
        return None
