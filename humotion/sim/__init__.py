"""humotion.sim: is a robot motion safe to play? Balance and feasibility checks in MuJoCo,
physics playback on position servos, repair, plots and video.

Main entry points: :func:`humotion.sim.check.check` (-> :class:`Validation`),
:func:`humotion.sim.repair.repair` (-> :class:`Repair`), :func:`simulate`,
:func:`build_sim_robot`; ``humotion check`` and ``humotion play`` on the command line
(:mod:`humotion.sim.cli`). (The functions ``check`` and ``repair`` are not re-exported here so
they do not hide their modules.)
"""

from humotion.sim.check import Validation
from humotion.sim.playback import Playback, simulate
from humotion.sim.repair import Repair
from humotion.sim.scene import SimRobot, build_sim_robot

__all__ = ["Validation", "Playback", "simulate", "Repair", "SimRobot", "build_sim_robot"]
