"""Write a retarget result: ``robot_motion.npz``, ``robot_motion.csv``, ``retarget_metrics.json``.

The CSV has one row per frame: root position (x, y, z, metres), root quaternion (w, x, y, z),
then the joint angles (radians) in the MJCF's joint order -- the layout humanoid
tracking-policy trainers read. All files are written atomically.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from humotion.fileio import write_json, write_text


def robot_motion_csv(motion) -> str:
    """CSV text of a RobotMotion (header row, then (T, 7 + J) values)."""
    header = ["root_x", "root_y", "root_z", "root_qw", "root_qx", "root_qy", "root_qz", *motion.joint_names]
    buf = io.StringIO()
    buf.write(",".join(header) + "\n")
    np.savetxt(buf, motion.qpos, delimiter=",", fmt="%.6f")
    return buf.getvalue()


def write_result(result, out_dir) -> dict:
    """Write the three files of ``result`` (a RetargetResult) into ``out_dir``; returns the metrics dict."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    result.motion.save(out / "robot_motion.npz")
    write_text(out / "robot_motion.csv", robot_motion_csv(result.motion))
    metrics = result.metrics.to_dict()
    metrics["robot"] = result.motion.robot
    metrics["source"] = result.motion.meta.get("source", "")
    write_json(out / "retarget_metrics.json", metrics)
    return metrics
