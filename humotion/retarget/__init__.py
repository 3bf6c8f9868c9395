"""Retargeting: human joint locations onto a robot MJCF by mink IK, with every limit on.

``retarget(motion, robot) -> RetargetResult`` (robot motion + metrics); ``load_robot(name_or_mjcf,
config=None) -> Robot``; ``robot_pose_to_human(robot, angles) -> (positions (21, 3), mask (21,))``.
See docs/retarget.md. The names are imported on first use, so ``import humotion.retarget`` (and
``humotion --help``) loads neither mink nor mujoco.
"""

import sys
import types

from humotion import lazy_attributes

_NAMES = {
    "IkOptions": "humotion.retarget.ik:IkOptions",
    "KNOWN_ROBOTS": "humotion.retarget.robots:KNOWN_ROBOTS",
    "RetargetMetrics": "humotion.retarget.metrics:RetargetMetrics",
    "RetargetResult": "humotion.retarget.retarget:RetargetResult",
    "Retargeter": "humotion.retarget.retarget:Retargeter",
    "Robot": "humotion.retarget.robots:Robot",
    "RobotConfig": "humotion.retarget.robot_config:RobotConfig",
    "load_robot": "humotion.retarget.robots:load_robot",
    "load_robot_config": "humotion.retarget.robot_config:load_robot_config",
    "retarget": "humotion.retarget.retarget:retarget",
    "robot_pose_to_human": "humotion.retarget.inverse:robot_pose_to_human",
}
__all__ = sorted(_NAMES)
__getattr__, __dir__ = lazy_attributes(__name__, _NAMES)


class _CallablePackage(types.ModuleType):
    """Lets ``humotion.retarget(motion, robot)`` mirror ``humotion retarget`` while
    ``humotion.retarget`` stays the package."""

    def __call__(self, motion, robot, options=None):
        return self.retarget(motion, robot, options)

    def __setattr__(self, name, value):
        # Importing the submodule humotion.retarget.retarget binds it here by its name; the name
        # is the function (as `from humotion.retarget import retarget` has always given).
        if name == "retarget" and isinstance(value, types.ModuleType):
            value = value.retarget
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _CallablePackage
