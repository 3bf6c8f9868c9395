"""Retargeting: human joint locations onto a robot MJCF by mink IK, with every limit on.

``retarget(motion, robot) -> RetargetResult`` (robot motion + metrics); ``load_robot(name_or_mjcf,
config=None) -> Robot``; ``robot_pose_to_human(robot, angles) -> (positions (21, 3), mask (21,))``.
See docs/retarget.md.
"""

import sys
import types

from humotion.retarget.ik import IkOptions
from humotion.retarget.inverse import robot_pose_to_human
from humotion.retarget.metrics import RetargetMetrics
from humotion.retarget.retarget import RetargetResult, Retargeter, retarget
from humotion.retarget.robot_config import RobotConfig, load_robot_config
from humotion.retarget.robots import KNOWN_ROBOTS, Robot, load_robot

__all__ = [
    "IkOptions", "KNOWN_ROBOTS", "RetargetMetrics", "RetargetResult", "Retargeter", "Robot", "RobotConfig",
    "load_robot", "load_robot_config", "retarget", "robot_pose_to_human",
]


class _CallablePackage(types.ModuleType):
    """Lets ``humotion.retarget(motion, robot)`` mirror ``humotion retarget`` while
    ``humotion.retarget`` stays the package."""

    def __call__(self, motion, robot, options: IkOptions | None = None) -> RetargetResult:
        return retarget(motion, robot, options)


sys.modules[__name__].__class__ = _CallablePackage
