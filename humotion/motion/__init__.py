"""Human motion data: skeletons, joint-location sequences, readers and writers, masks, datasets."""

from humotion.motion.canonical import CANONICAL, CANONICAL_JOINTS, to_canonical
from humotion.motion.motion import Motion
from humotion.motion.robot_motion import RobotMotion
from humotion.motion.skeleton import Skeleton

__all__ = ["CANONICAL", "CANONICAL_JOINTS", "Motion", "RobotMotion", "Skeleton", "to_canonical"]
