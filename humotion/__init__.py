"""humotion: keyframes in, a motion a real humanoid robot can perform out.

Pipeline (one subpackage each): ``motion`` (data) -> ``model`` (CVAE synthesis) ->
``retarget`` (mink IK onto an MJCF) -> ``sim`` (MuJoCo balance check) -> ``hardware``
(Dynamixel stream); ``pipeline`` ties them together (CLI and API).
"""

__version__ = "0.1.0"
