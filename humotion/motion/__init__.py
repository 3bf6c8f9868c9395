"""Human motion data: skeletons, joint-location sequences, readers and writers, masks, datasets.

The names below are imported on first use (``import humotion.motion`` loads no numpy).
"""

from humotion import lazy_attributes

__all__ = ["CANONICAL", "CANONICAL_JOINTS", "Motion", "RobotMotion", "Skeleton", "to_canonical"]
__getattr__, __dir__ = lazy_attributes(__name__, {
    "CANONICAL": "humotion.motion.canonical:CANONICAL",
    "CANONICAL_JOINTS": "humotion.motion.canonical:CANONICAL_JOINTS",
    "to_canonical": "humotion.motion.canonical:to_canonical",
    "Motion": "humotion.motion.motion:Motion",
    "RobotMotion": "humotion.motion.robot_motion:RobotMotion",
    "Skeleton": "humotion.motion.skeleton:Skeleton",
})
