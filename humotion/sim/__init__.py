"""humotion.sim: is a robot motion safe to play? Balance and feasibility checks in MuJoCo,
physics playback on position servos, repair, plots and video.

Main entry points: :func:`humotion.sim.check.check` (-> :class:`Validation`),
:func:`humotion.sim.repair.repair` (-> :class:`Repair`), :func:`simulate`,
:func:`build_sim_robot`; ``humotion check`` and ``humotion play`` on the command line
(:mod:`humotion.sim.cli`). (The functions ``check`` and ``repair`` are not re-exported here so
they do not hide their modules.) The names are imported on first use, so ``import humotion.sim``
(and ``humotion --help``) loads no mujoco.
"""

from humotion import lazy_attributes

__all__ = ["Validation", "Playback", "simulate", "Repair", "SimRobot", "build_sim_robot"]
__getattr__, __dir__ = lazy_attributes(__name__, {
    "Validation": "humotion.sim.check:Validation",
    "Playback": "humotion.sim.playback:Playback",
    "simulate": "humotion.sim.playback:simulate",
    "Repair": "humotion.sim.repair:Repair",
    "SimRobot": "humotion.sim.scene:SimRobot",
    "build_sim_robot": "humotion.sim.scene:build_sim_robot",
})
