"""Propose a retarget config from an MJCF's body names and kinematic tree.

The root is the body with the free joint. Each limb is found by side (``l_``/``left``,
``r_``/``right``) and part keywords (hip, knee, ankle, shoulder, elbow, wrist, head); within a
side, the first body in tree order that matches a part wins (the chain's top joint). The foot
is the deepest body below the ankle, its colliding geoms are the foot geoms. The proposal is
YAML text with the body choices as comments to review; it validates with
:func:`humotion.retarget.robot_config.parse_robot_config` once the names are right.
"""

from __future__ import annotations

import re
from pathlib import Path

import mujoco

from humotion.errors import ConfigError

PARTS = {
    "hip": ("hip", "thigh", "upper_leg", "upperleg"),
    "knee": ("knee", "shin", "calf", "lower_leg", "lowerleg"),
    "ankle": ("ankle", "ank", "foot"),
    "shoulder": ("shoulder", "sho", "upper_arm", "upperarm"),
    "elbow": ("elbow", "el_", "_el", "forearm", "lower_arm"),
    "wrist": ("wrist", "hand", "palm"),
}
SIDES = {"l": ("l_", "left", "_l", "l"), "r": ("r_", "right", "_r", "r")}


def _side(name: str) -> str | None:
    n = name.lower()
    if n.startswith(("l_", "left")) or "_l_" in n or n.endswith("_l") or "left" in n:
        return "l"
    if n.startswith(("r_", "right")) or "_r_" in n or n.endswith("_r") or "right" in n:
        return "r"
    return None


def _matches(name: str, keys) -> bool:
    n = name.lower()
    return any(k in n for k in keys)


def _below(m, body: int, top: int) -> bool:
    """True when ``body`` is ``top`` or in its subtree."""
    while body > 0 and body != top:
        body = int(m.body_parentid[body])
    return body == top


def propose_config(mjcf) -> str:
    """YAML text of a proposed config for the robot in ``mjcf``."""
    path = Path(mjcf)
    try:
        m = mujoco.MjModel.from_xml_path(str(path))
    except Exception as e:
        raise ConfigError(f"cannot load MJCF: {e}", path=path) from None
    free = [j for j in range(m.njnt) if int(m.jnt_type[j]) == int(mujoco.mjtJoint.mjJNT_FREE)]
    if not free:
        raise ConfigError("the MJCF has no free joint: retargeting needs a floating base", path=path)
    root = m.body(m.jnt_bodyid[free[0]]).name
    bodies = [m.body(b).name for b in range(1, m.nbody)]
    choice: dict[str, str] = {}
    for side in ("l", "r"):
        for part, keys in PARTS.items():
            for b in bodies:
                if _side(b) == side and _matches(b, keys) and b not in choice.values():
                    if part == "ankle" and _matches(b, PARTS["knee"]):
                        continue
                    choice[f"{side}_{part}"] = b
                    break
    head = next((b for b in bodies if _matches(b, ("head",))), None)
    torso = next((b for b in bodies if b != root and _matches(b, ("torso", "chest", "waist_pitch"))), None)

    def deepest_below(b: str) -> str:
        bid = m.body(b).id
        best, depth = bid, 0
        for k in range(m.nbody):
            d, p = 0, k
            while p > 0 and p != bid:
                p, d = m.body_parentid[p], d + 1
            if p == bid and d > depth:
                best, depth = k, d
        return m.body(best).name

    def geoms_of(b: str) -> list[str]:
        bid = m.body(b).id
        return [m.geom(g).name or b for g in range(m.ngeom)
                if m.geom_bodyid[g] == bid and (m.geom_contype[g] or m.geom_conaffinity[g])]

    canon = {"hip": "hip", "knee": "knee", "ankle": "ankle", "shoulder": "shoulder", "elbow": "elbow", "wrist": "wrist"}
    weights = {"hip": 0.0, "knee": 1.0, "ankle": 0.0, "shoulder": 0.0, "elbow": 1.0, "wrist": 3.0}
    lines = [
        f"# Proposed by `humotion robot-config {path}`: review every body choice, then use with --config.",
        f"robot: {re.sub(r'[^A-Za-z0-9_-]', '_', path.stem)}",
        f"mjcf: {path.resolve()}",
        f"root_body: {root}",
        "posture_weight: 0.02",
        "targets:",
        f"  pelvis: {{frame: {root}, type: body, position_weight: 30.0, orientation_weight: 10.0, "
        f"orientation: {'pelvis' if torso else 'trunk'}}}",
    ]
    if torso:
        lines.append(f"  chest: {{frame: {torso}, type: body, position_weight: 0.5, orientation_weight: 0.5, orientation: torso}}")
    if head:
        lines.append(f"  head: {{frame: {head}, type: body, position_weight: 0.2}}")
    missing = []
    for side in ("l", "r"):
        for part in canon:
            key = f"{side}_{part}"
            if key in choice:
                lines.append(f"  {key}: {{frame: {choice[key]}, type: body, position_weight: {weights[part]}}}")
            else:
                missing.append(key)
    lines.append("feet:")
    feet_geoms = {}
    for side, word in (("l", "left"), ("r", "right")):
        ankle = choice.get(f"{side}_ankle")
        foot = deepest_below(ankle) if ankle else "FOOT_BODY"
        geoms = geoms_of(foot) if ankle else ["FOOT_GEOM"]
        feet_geoms[side] = geoms
        lines.append(f"  {word}: {{frame: {foot}, type: body, ankle: {side}_ankle, toe: {side}_toe, "
                     f"geoms: [{', '.join(geoms) or foot}]}}  # better: a site at the sole centre")
    lines += ["scale: {torso: auto, head: auto, arms: auto, legs: auto}",
              "velocity_limits: {default: 10.0}   # rad/s: put your motors' no-load speed here"]
    legs = {side: [g for part in ("knee", "ankle") if f"{side}_{part}" in choice
                   for g in geoms_of(choice[f"{side}_{part}"])] + feet_geoms[side] for side in ("l", "r")}
    lines.append("collision_pairs:")
    # The forearms against the trunk and the head (a clap, a hand to the chest), each side.
    trunk = [g for b in dict.fromkeys(x for x in (root, torso) if x) for g in geoms_of(b)]
    if head:  # the head's geoms may sit on a body below the one named head (pan -> tilt)
        trunk += [g for b in range(m.nbody) if _below(m, b, m.body(head).id) for g in geoms_of(m.body(b).name)]
    arms = {side: [g for part in ("elbow", "wrist") if f"{side}_{part}" in choice
                   for g in geoms_of(choice[f"{side}_{part}"])] for side in ("l", "r")}
    pairs = [(legs["l"], legs["r"])] + [(arms[side], trunk) for side in ("l", "r")]
    for a, b in pairs:
        if a and b:
            lines.append(f"  - [[{', '.join(dict.fromkeys(a))}], [{', '.join(dict.fromkeys(b))}]]")
    if lines[-1] == "collision_pairs:":
        lines[-1] = "collision_pairs: []"
    lines += ["actuators:", "  default: {kp: 40.0, damping: 2.0, force: 50.0}   # N m/rad, N m s/rad, N m"]
    if missing:
        lines.append(f"# not found by name (add by hand if the robot has them): {', '.join(missing)}")
    return "\n".join(lines) + "\n"
