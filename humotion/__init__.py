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
    humotion.export("plan/plan.npz", "gmr-pkl", "wave.pkl")                    # humotion export

``humotion.retarget`` is both the function and the subpackage: the package is callable, so
``humotion.retarget(motion, "humo20")`` and ``import humotion.retarget.robots`` both work.
Every name in ``__all__`` works on a fresh ``import humotion``; each is imported on first use,
so ``import humotion`` stays light (no torch, no mujoco). Reference: docs/api.md.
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
    "export": ("humotion.pipeline.export", "export"),
}
# The subpackage is itself callable (humotion/retarget/__init__.py), so importing it is the function.
_CALLABLE_PACKAGES = ("retarget",)

__all__ = sorted([*_API, *_CALLABLE_PACKAGES])


def __getattr__(name):
    # Imported on first use, so `import humotion` stays light (no torch, no mujoco).
    import importlib

    if name in _CALLABLE_PACKAGES:
        return importlib.import_module(f"{__name__}.{name}")  # the import binds it in this namespace
    if name in _API:
        module, attr = _API[name]
        value = getattr(importlib.import_module(module), attr)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'humotion' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
