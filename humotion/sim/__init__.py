"""humotion.sim: is a robot motion safe to play? Balance and feasibility checks in MuJoCo,
physics playback on position servos, repair, plots and video.

Main entry points: :func:`check` (-> :class:`Validation`), :func:`repair` (-> :class:`Repair`),
:func:`simulate`, :func:`build_sim_robot`; ``humotion check`` and ``humotion play`` on the
command line (:mod:`humotion.sim.cli`).
"""

from humotion.sim.check import Validation, check
from humotion.sim.playback import Playback, simulate
from humotion.sim.repair import Repair, repair
from humotion.sim.scene import SimRobot, build_sim_robot

__all__ = ["Validation", "check", "Playback", "simulate", "Repair", "repair", "SimRobot", "build_sim_robot"]
