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
    "plan": "humotion.pipeline.planner:plan",
    "load_keyframes": "humotion.pipeline.keyframes:load_keyframes",
    "load_motion": "humotion.motion.io:load_motion",
    "load_robot": "humotion.retarget.robots:load_robot",
    "load_model": "humotion.model:load_model",
    "check": "humotion.sim.check:check",
    "stream": "humotion.hardware.stream:stream_motion",
    "Motion": "humotion.motion.motion:Motion",
    "RobotMotion": "humotion.motion.robot_motion:RobotMotion",
    "Plan": "humotion.pipeline.plan_file:Plan",
    "export": "humotion.pipeline.export:export",
    # The subpackage is itself callable (humotion/retarget/__init__.py), so importing it is the function.
    "retarget": "humotion.retarget",
}

__all__ = sorted(_API)


def lazy_attributes(package: str, names: dict[str, str]):
    """``(__getattr__, __dir__)`` for a package whose public names are imported on first use.

    Args:
        package: the package's ``__name__``.
        names: {attribute: "module:attr"} (a name bound to an object of a module), or
            {attribute: "module"} (the name is that module itself).
    Returns:
        the two module-level functions; assign them in the package's ``__init__``.
    """
    import importlib
    import sys

    def __getattr__(name):
        if name not in names:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        module, _, attr = names[name].partition(":")
        value = importlib.import_module(module)
        if attr:
            value = getattr(value, attr)
            setattr(sys.modules[package], name, value)  # later lookups skip __getattr__
        return value

    def __dir__():
        return sorted(set(vars(sys.modules[package])) | set(names))

    return __getattr__, __dir__


# Each name is imported on first use, so `import humotion` stays light (no torch, no mujoco).
__getattr__, __dir__ = lazy_attributes(__name__, _API)
