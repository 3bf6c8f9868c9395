"""humotion: keyframes in, a motion a real humanoid robot can perform out.

Pipeline (one subpackage each): ``motion`` (data) -> ``model`` (CVAE synthesis) ->
``retarget`` (mink IK onto an MJCF) -> ``sim`` (MuJoCo balance check) -> ``hardware``
(Dynamixel stream); ``pipeline`` ties them together.

The Python API mirrors the CLI::

    import humotion
    plan = humotion.plan("keys.yaml", robot="humo20", samples=8, out="plan")   # humotion plan
    motion = humotion.load_motion("clip.bvh")                                  # humotion inspect
    result = humotion.retarget(motion, "humo20")                               # humotion retarget
    validation = humotion.check(result.motion, "humo20")                       # humotion check
    report = humotion.stream(plan.robot_motion, "virtual")                     # humotion stream
"""

__version__ = "0.1.0"

_API = {
    "plan": ("humotion.pipeline.planner", "plan"),
    "load_keyframes": ("humotion.pipeline.keyframes", "load_keyframes"),
    "load_motion": ("humotion.motion.io", "load_motion"),
    "load_robot": ("humotion.retarget.robots", "load_robot"),
    "load_model": ("humotion.model", "load_model"),
    "check": ("humotion.sim.check", "check"),
    "stream": ("humotion.hardware.stream", "stream_motion"),
    "Motion": ("humotion.motion.motion", "Motion"),
    "RobotMotion": ("humotion.motion.robot_motion", "RobotMotion"),
    "Plan": ("humotion.pipeline.plan_file", "Plan"),
}


def __getattr__(name):
    # Imported on first use, so `import humotion` stays light (no torch, no mujoco).
    if name in _API:
        import importlib

        module, attr = _API[name]
        value = getattr(importlib.import_module(module), attr)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'humotion' has no attribute {name!r}")


def __dir__():
    return sorted(list(globals()) + list(_API))
