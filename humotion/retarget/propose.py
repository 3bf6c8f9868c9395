"""Propose a retarget config from an MJCF's kinematic tree and geometry (names are hints only).

:func:`find_anatomy` reads the tree in the zero pose: limbs are pairs of mirror-image sibling
subtrees (same size, same distances from their parent); of the two largest pairs the legs are
the one reaching the extreme of the body, the arms the other; the head is the highest point of
the rest, the spine the path from the root to the arms' branch. Along a limb only bodies with a
bending joint count (a hinge across the limb, not a twist along it): the two longest adjacent
segments give shoulder-elbow-wrist / hip-knee-ankle, the chain's far end the hand.
:mod:`humotion.retarget.frames` then gives up and forward (a y-up, -y-facing model gets a
``frame:`` rotation), left/right comes from that geometry, and the standing ``reference_pose``
is solved (:func:`humotion.retarget.frames.standing_pose`: feet flat, knees bent, the CoM over
the soles; :func:`_fit_stance` bends the knees less where the stand would overload them). Soles
are the lowest faces of each foot's sole geoms in that pose; collision pairs are the
geom-touching, non-adjacent bodies of different limbs, minus those in contact at rest. Every
target is a site the config adds, at the joint centre (on the limb's line, not on a servo horn
or a bracket: a shoulder or hip where its axis passes the elbow's / knee's line),
level and facing forward in the standing pose, so the body frames' own orientations never
matter. Joints without a position servo get gains from what they carry standing
(:func:`humotion.sim.actuators.stance_servos`).

The proposal is YAML text that :func:`humotion.retarget.robot_config.parse_robot_config` accepts
as is; what was decided from names rather than geometry is said in comments.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field, replace
from pathlib import Path

import mujoco
import numpy as np

from humotion.errors import ConfigError
from humotion.retarget.frames import (
    Arm,
    Frame,
    Leg,
    bottom_points,
    detect_frame,
    horizontal_extent,
    hanging_arms,
    spans_area,
    standing_pose,
)
from humotion.retarget.robots import drop_stray_floors, pairs_as_contype

_HINGE = int(mujoco.mjtJoint.mjJNT_HINGE)
_BALL = int(mujoco.mjtJoint.mjJNT_BALL)
_LEG_WORDS = ("leg", "hip", "thigh", "knee", "shin", "calf", "ankle", "foot", "femur", "tibia", "toe")


@dataclass
class Limb:
    """One arm or leg: ``points`` are (body id, model-frame position (3,)) of its bending joints
    (shoulder/hip, elbow/knee, wrist/ankle) and ``tip`` the far end (hand or foot) point (3,)."""

    bodies: list[int]
    root: int
    top: tuple[int, np.ndarray]
    middle: tuple[int, np.ndarray]
    end: tuple[int, np.ndarray]
    tip: np.ndarray


@dataclass
class Anatomy:
    """What :func:`find_anatomy` found: limbs by side ("l"/"r"), head, torso, frame, stand."""

    root: int
    pelvis: int
    torso: int
    head: int
    head_point: np.ndarray
    arms: dict[str, Limb]
    legs: dict[str, Limb]
    frame: Frame
    reference_pose: dict[str, float] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    arms_down: dict[str, float] = field(default_factory=dict)  # the reference pose's arm angles (frames.hanging_arms)


# -- the tree ----------------------------------------------------------------------------------

def _children(m) -> dict[int, list[int]]:
    out: dict[int, list[int]] = {b: [] for b in range(m.nbody)}
    for b in range(1, m.nbody):
        out[int(m.body_parentid[b])].append(b)
    return out


def _subtree(kids, b) -> list[int]:
    out, stack = [], [b]
    while stack:
        x = stack.pop()
        out.append(x)
        stack.extend(reversed(kids[x]))
    return out


def _colliding(m, g) -> bool:
    return bool(m.geom_contype[g] or m.geom_conaffinity[g])


def _geom_points(m, d, g) -> np.ndarray:
    """(8, 3) corners of a geom's bounding box (capsule: its end centres and radius box), world."""
    R = d.geom_xmat[g].reshape(3, 3)
    c = d.geom_xpos[g] + R @ m.geom_aabb[g, :3]
    half = m.geom_aabb[g, 3:]
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    return c + (signs * half) @ R.T


def _signature(m, d, kids, parent, child) -> np.ndarray:
    """Sorted distances from ``parent`` to every body of ``child``'s subtree: mirror-invariant."""
    return np.sort([np.linalg.norm(d.xpos[b] - d.xpos[parent]) for b in _subtree(kids, child)])


def _limb_pairs(m, d, kids) -> list[tuple[int, int, int, float]]:
    """(parent, child a, child b, reach) for mirror-image sibling subtrees, longest reach first."""
    pairs = []
    for p in range(m.nbody):
        cs = kids[p]
        used = set()
        for i, a in enumerate(cs):
            for b in cs[i + 1:]:
                if a in used or b in used:
                    continue
                sa, sb = _signature(m, d, kids, p, a), _signature(m, d, kids, p, b)
                if len(sa) != len(sb) or sa[-1] < 1e-3:
                    continue
                if np.max(np.abs(sa - sb)) <= 0.01 + 0.05 * sa[-1]:
                    reach = max(_reach(m, d, kids, p, a), _reach(m, d, kids, p, b))
                    pairs.append((p, a, b, reach))
                    used |= {a, b}
    return sorted(pairs, key=lambda x: -x[3])


def _reach(m, d, kids, p, c) -> float:
    pts = [_geom_points(m, d, g) for b in _subtree(kids, c) for g in range(m.ngeom) if m.geom_bodyid[g] == b]
    pts = np.concatenate(pts) if pts else d.xpos[_subtree(kids, c)]
    return float(np.max(np.linalg.norm(pts - d.xpos[p], axis=1)))


def _far_point(m, d, bodies, origin) -> np.ndarray:
    """The geom centre (capsule: end centre; box: far face centre) farthest from ``origin``."""
    best, dist = d.xpos[bodies[-1]].copy(), -1.0
    for g in range(m.ngeom):
        if m.geom_bodyid[g] not in bodies:
            continue
        R = d.geom_xmat[g].reshape(3, 3)
        c = d.geom_xpos[g] + R @ m.geom_aabb[g, :3]
        half = m.geom_aabb[g, 3:]
        k = int(np.argmax(half))
        cands = [c] if int(m.geom_type[g]) == int(mujoco.mjtGeom.mjGEOM_SPHERE) else \
            [c + s * half[k] * R[:, k] for s in (-1, 1)]
        for p in cands:
            if np.linalg.norm(p - origin) > dist:
                best, dist = p, float(np.linalg.norm(p - origin))
    return best


def _main_chain(m, d, kids, start) -> list[int]:
    """Bodies from ``start`` down to the leaf that reaches farthest from it."""
    sub = _subtree(kids, start)
    leaf = max(sub, key=lambda b: np.linalg.norm(d.xpos[b] - d.xpos[start]) + 1e-6 * len(_path(m, b, start)))
    tips = {b: _far_point(m, d, [b], d.xpos[start]) for b in sub}
    leaf = max(sub, key=lambda b: np.linalg.norm(tips[b] - d.xpos[start]))
    return list(reversed(_path(m, leaf, start)))


def _path(m, b, top) -> list[int]:
    out = [b]
    while b != top and b > 0:
        b = int(m.body_parentid[b])
        out.append(b)
    return out


def _body_joints(m, body: int) -> range:
    """The joint ids of ``body``."""
    return range(m.body_jntadr[body], m.body_jntadr[body] + m.body_jntnum[body])


def _bends(m, d, b, direction) -> bool:
    """True when body ``b`` has a joint that bends the limb (a ball, or a hinge across it)."""
    for j in _body_joints(m, b):
        if int(m.jnt_type[j]) == _BALL:
            return True
        if int(m.jnt_type[j]) == _HINGE:
            axis = d.xaxis[j]
            if abs(np.dot(axis, direction)) < 0.8:
                return True
    return False


def _palm(m, kids, bodies: list[int]) -> int | None:
    """Index in ``bodies`` (an arm's main chain) of its hand: the first body from which two or
    more bodies with geoms branch (the fingers); None where the arm does not branch."""
    def has_geoms(b):
        return any(int(m.body_geomnum[x]) > 0 for x in _subtree(kids, b))
    return next((i for i, b in enumerate(bodies) if sum(has_geoms(c) for c in kids.get(b, [])) >= 2), None)


LINK_MIN = 0.2  # a link shorter than this share of the way to the limb's tip has no direction of its own


def _limb(m, d, kids, parent, child, merge: float, hand: bool) -> Limb:
    bodies = _main_chain(m, d, kids, child)
    if hand and (palm := _palm(m, kids, bodies)) is not None:
        # A hand with fingers ends the arm at its palm: the human's wrist is the robot's, not a
        # fingertip (the G1's Dex3 hand made the wrist its elbow and a finger its wrist).
        bodies = bodies[:palm + 1]
    tip = _far_point(m, d, bodies[-1:], d.xpos[bodies[0]])
    points = []
    for k, b in enumerate(bodies):
        # Across the link the joint moves (to the next body), not toward the limb's far tip: a
        # bent zero-pose elbow (the H1's, the G1's) puts the tip off the upper arm's line, and
        # the twist hinge along it read as a second shoulder halfway down the arm.
        direction = tip - d.xpos[b]
        nxt = d.xpos[bodies[k + 1]] - d.xpos[b] if k + 1 < len(bodies) else direction
        if np.linalg.norm(nxt) > LINK_MIN * np.linalg.norm(direction):
            direction = nxt
        if np.linalg.norm(direction) > 1e-6 and _bends(m, d, b, direction / np.linalg.norm(direction)):
            if points and np.linalg.norm(d.xpos[b] - points[-1][1]) < merge:
                continue  # one joint centre (a 2- or 3-axis shoulder, hip or ankle)
            points.append((b, d.xpos[b].copy()))
    if not points:
        raise ConfigError(f"limb at body `{m.body(child).name}` has no bending joint", field="targets")
    if len(points) == 1:
        points.append(points[0])
    ends = points + [(bodies[-1], tip)]
    seg = [np.linalg.norm(ends[i + 1][1] - ends[i][1]) for i in range(len(ends) - 1)]
    # The two longest consecutive segments; an arm with a wrist joint past its elbow ends there
    # (a long hand after the G1's wrist made its forearm the upper arm).
    last = len(seg) - 1 - (hand and len(points) >= 3)
    i = int(np.argmax([seg[k] + seg[k + 1] for k in range(last)])) if last > 0 else 0
    top, middle, end = ends[i], ends[i + 1], ends[min(i + 2, len(ends) - 1)]
    if end[0] == bodies[-1] and np.allclose(end[1], tip):
        # A hand that is a geom of the forearm: a site at its centre; a welded foot: its origin.
        end = (middle[0], tip) if hand or bodies[-1] == middle[0] else (bodies[-1], d.xpos[bodies[-1]].copy())
    return Limb(bodies=_subtree(kids, child), root=child, top=top, middle=middle, end=end, tip=tip)


def _name_side(name: str) -> str | None:
    n = name.lower()
    if n.startswith(("l_", "left", "l")) and not n.startswith(("lower", "low", "lwaist")) or "_l_" in n \
            or n.endswith("_l") or "left" in n:
        return "l"
    if n.startswith(("r_", "right", "r")) or "_r_" in n or n.endswith("_r") or "right" in n:
        return "r"
    return None


# -- the anatomy ---------------------------------------------------------------------------------

def find_anatomy(m: mujoco.MjModel, knee_bend: float = 0.0) -> Anatomy:
    """Limbs, head, torso, frame and standing pose of the humanoid ``m`` (see the module docstring),
    the standing pose with the knees bent ``knee_bend`` (rad; :func:`humotion.retarget.frames.standing_pose`).

    Raises:
        ConfigError: the tree has not two pairs of mirror-image limbs.
    """
    d = mujoco.MjData(m)
    d.qpos[:] = m.qpos0
    mujoco.mj_kinematics(m, d)
    kids = _children(m)
    free = [j for j in range(m.njnt) if int(m.jnt_type[j]) == int(mujoco.mjtJoint.mjJNT_FREE)]
    root = int(m.jnt_bodyid[free[0]]) if free else kids[0][0]
    pairs = [p for p in _limb_pairs(m, d, kids) if p[0] in _subtree(kids, root)]
    if len(pairs) < 2:
        found = f"found {len(pairs)} pair{'s' if len(pairs) != 1 else ''} of mirror-image limbs"
        raise ConfigError(f"cannot find two arms and two legs ({found}"
                          + (": a legs-only biped?" if len(pairs) == 1 else "")
                          + "): a proposal maps the human's arms and legs and needs two pairs of mirror-image "
                          "limbs; robots without arms are not supported yet", field="targets")
    (pa, a1, a2, _), (pb, b1, b2, _) = pairs[:2]
    pts = np.concatenate([_geom_points(m, d, g) for g in range(m.ngeom) if m.geom_bodyid[g] > 0])
    ends = {k: (_far_point(m, d, _subtree(kids, c1), d.xpos[p]) + _far_point(m, d, _subtree(kids, c2), d.xpos[p])) / 2
            for k, (p, c1, c2) in (("a", (pa, a1, a2)), ("b", (pb, b1, b2)))}
    axis = ends["b"] - ends["a"]
    axis /= np.linalg.norm(axis)
    h = pts @ axis
    # The legs reach the extreme of the body along the axis between the two pairs' ends.
    a_extreme = ends["a"] @ axis - h.min()
    b_extreme = h.max() - ends["b"] @ axis
    legs_first = a_extreme <= b_extreme
    notes = []
    if abs(a_extreme - b_extreme) < 0.02 * (h.max() - h.min()):
        words = lambda c: sum(w in m.body(b).name.lower() for b in _subtree(kids, c) for w in _LEG_WORDS)
        legs_first = words(a1) >= words(b1)
        notes.append("legs told from arms by body names")
    (lp, l1, l2), (ap, r1, r2) = ((pa, a1, a2), (pb, b1, b2)) if legs_first else ((pb, b1, b2), (pa, a1, a2))
    leg_len = (_reach(m, d, kids, lp, l1) + _reach(m, d, kids, lp, l2)) / 2
    merge = 0.12 * leg_len
    legs = [_limb(m, d, kids, lp, c, merge, hand=False) for c in (l1, l2)]
    arms = [_limb(m, d, kids, ap, c, merge, hand=True) for c in (r1, r2)]
    limb_bodies = {b for lim in legs + arms for b in lim.bodies}
    rest = [g for g in range(m.ngeom) if m.geom_bodyid[g] > 0 and m.geom_bodyid[g] not in limb_bodies]
    feet_low = np.array([min((p for g in range(m.ngeom) if m.geom_bodyid[g] in lim.bodies
                              for p in _geom_points(m, d, g)), key=lambda p: p @ -axis * (1 if legs_first else -1))
                         for lim in legs])
    up_guess = axis if legs_first else -axis
    head_geom = max(rest, key=lambda g: (_geom_points(m, d, g) @ up_guess).max()) if rest else None
    head_point = (_geom_points(m, d, head_geom)[np.argmax(_geom_points(m, d, head_geom) @ up_guess)]
                  if head_geom is not None else d.xpos[ap] + 0.3 * leg_len * up_guess)
    head_body = int(m.geom_bodyid[head_geom]) if head_geom is not None else ap
    toe = _toe_direction(m, d, legs, up_guess)
    if toe is None and (toe := _knee_direction(m, legs, up_guess)) is not None:
        notes.append("facing told from the knees' bend (the feet have no toes): they flex the shins backward")
    left_hint = None
    sides = [_name_side(m.body(arm.root).name) for arm in arms]
    if set(sides) == {"l", "r"}:
        left_hint = arms[sides.index("l")].tip - arms[sides.index("r")].tip
    frame = detect_frame(head_point, feet_low, toe, left_hint)
    if frame.evidence == "names":
        notes.append("facing told from the arms' left/right names (the feet have no toes)")
    by_side = lambda limbs: dict(zip(("l", "r"), sorted(limbs, key=lambda lim: -(lim.tip @ frame.left))))
    legs_s, arms_s = by_side(legs), by_side(arms)
    legs_s = {s: legs_s[s] for s in ("l", "r")}
    hints = {s: _name_side(m.body(legs_s[s].root).name) for s in ("l", "r")}
    if None not in hints.values() and hints != {"l": "l", "r": "r"}:
        notes.append("left/right from geometry disagrees with the body names; geometry kept")
    spine_top = ap
    a = Anatomy(root=root, pelvis=lp, torso=spine_top, head=head_body, head_point=head_point,
                arms=arms_s, legs=legs_s, frame=frame, notes=notes)
    _stand(m, a, stance_legs(m, d, legs_s, frame.up, frame.forward), knee_bend)
    return a


def _hanging(m, lim: Limb, side: str) -> Arm:
    """``lim`` as :func:`humotion.retarget.frames.hanging_arms` takes it."""
    bodies = [b for b in _path(m, lim.end[0], lim.root) if b != lim.end[0]]
    joints = tuple(j for b in bodies for j in _hinges(m, b))
    return Arm(shoulder=lim.top[0], elbow=lim.middle[0], wrist=lim.end[0], joints=joints, side=1 if side == "l" else -1)


def _stand(m, a: Anatomy, legs: list[Leg], knee_bend: float, com_ahead: float = 0.0) -> None:
    """Solve ``a``'s reference pose: its hanging arms and the legs' stand
    (:func:`humotion.retarget.frames.standing_pose`) with them."""
    legs_pose = standing_pose(m, legs, a.frame.up, a.frame.forward, knee_bend, com_ahead=com_ahead, base=a.arms_down)
    a.reference_pose = {**a.arms_down, **legs_pose}


TINY_RANGE = np.radians(5.0)  # a joint range narrower than this barely moves
WARNING = "WARNING: "  # a note that starts so is printed by `humotion robot-config` as well


def _degree_ranges(spec: mujoco.MjSpec, m) -> list[str]:
    """A note where most hinge ranges are under :data:`TINY_RANGE` wide and the MJCF gives angles
    in degrees (MuJoCo's default): dm_control's CMU 2019 humanoid writes its ranges in radians
    (``range="-1.22173 0.349066"``) with no ``<compiler angle="radian"/>``, so every joint moves
    about a degree and `--verify` finds every arm "at its limit"."""
    hinges = [j for j in range(m.njnt) if int(m.jnt_type[j]) == _HINGE and m.jnt_limited[j]]
    tiny = [j for j in hinges if m.jnt_range[j, 1] - m.jnt_range[j, 0] < TINY_RANGE]
    if not spec.compiler.degree or len(tiny) <= len(hinges) / 2:
        return []
    j = tiny[0]
    lo, hi = np.degrees(m.jnt_range[j])
    return [f"{WARNING}{len(tiny)} of {len(hinges)} joint ranges are under {np.degrees(TINY_RANGE):g} deg wide: the MJCF "
            f"states angles in degrees (no <compiler angle=\"radian\"/>), so `{m.joint(j).name}` reads "
            f"{lo:.4g} .. {hi:.4g} as degrees; if they are radians, add that compiler line to the MJCF"]


def _foot_geoms(m, leg: Limb) -> list[int]:
    """Colliding geoms of the foot: the ankle body's and every body below it."""
    below = set(_subtree(_children(m), leg.end[0]))
    return [g for g in range(m.ngeom) if m.geom_bodyid[g] in below and _colliding(m, g)]


# A geom is part of the sole where it reaches this share of the foot's length from its outline
# (0.1 took the Menagerie G1's ankle-pitch box, 14 mm above its sphere soles, and tilted the stand).
SOLE_HULL = 0.05


def stance_legs(m, d, legs: dict[str, Limb], up, forward) -> list[Leg]:
    """The legs as :func:`humotion.retarget.frames.standing_pose` takes them (zero pose in ``d``):
    the sole geoms are the foot's geoms reaching down to its underside (heel and toes, however
    the zero pose tilts the foot; not an ankle servo hanging above the sole)."""
    out = []
    for leg in legs.values():
        low = {g: bottom_points(m, d, g, up) for g in _foot_geoms(m, leg)}
        sole: tuple[int, ...] = ()
        if low:
            pts = np.concatenate(list(low.values()))
            above = dict(zip(low, np.split(_above_outline(pts, up, forward), np.cumsum([len(p) for p in low.values()])[:-1])))
            tol = SOLE_HULL * horizontal_extent(pts, up)
            sole = tuple(g for g in low if above[g].min() <= tol)
        plane = _sole_plane(m, d, {g: (low[g], above[g]) for g in sole}, up) if low else None
        out.append(Leg(hip=leg.top[0], knee=leg.middle[0], ankle=leg.end[0], sole_geoms=sole, sole_plane=plane))
    return out


ON_UNDERSIDE_M = 0.002  # a lowest point this close to the underside's plane lies on it


def _sole_plane(m, d, sole: dict, up) -> tuple[int, tuple[float, float, float]] | None:
    """(body, normal in its frame) of the plane through the sole geoms' lowest points that lie on
    the underside (``sole``: geom -> (points (k, 3), heights above the underside (k,))), where
    they lie on one body and span an area; else None."""
    on = [(g, p[h <= ON_UNDERSIDE_M]) for g, (p, h) in sole.items()]
    on = [(g, p) for g, p in on if len(p)]
    if not on or len({int(m.geom_bodyid[g]) for g, _ in on}) != 1:
        return None
    pts = np.concatenate([p for _, p in on])
    if not spans_area(pts, up):
        return None
    normal = np.linalg.svd(pts - pts.mean(axis=0))[2][-1]
    normal = normal if normal @ up > 0 else -normal
    body = int(m.geom_bodyid[on[0][0]])
    return body, tuple(float(x) for x in d.xmat[body].reshape(3, 3).T @ normal)


UNDERSIDE_TILT = np.radians(30.0)  # the most a zero pose tilts a foot's sole from level


def _above_outline(pts, up, forward) -> np.ndarray:
    """(k,) height of each point (k, 3) above the foot's underside: the lower convex hull of the
    points, in 3-D (a foot the zero pose rolls sideways, as dm_control's CMU 2020 heel capsules
    side by side, has a tilted underside; seen from the side only, the higher capsule was not
    sole), else seen from the side (points in one plane)."""
    from scipy.spatial import ConvexHull, QhullError

    from humotion.geometry import convex_hull

    x, h = pts @ forward, pts @ up
    xyh = np.stack([x, pts @ np.cross(up, forward), h], axis=1)
    try:
        eq = ConvexHull(xyh).equations  # outward normals (nx, ny, nh) and offsets
    except (QhullError, ValueError):  # the points lie in a plane (two parallel capsules) or a line
        centre = xyh.mean(axis=0)
        normal = np.linalg.svd(xyh - centre)[2][-1]
        normal = -normal if normal[2] > 0 else normal  # facing down, as a lower facet's
        eq = np.append(normal, -normal @ centre)[None] if len(xyh) >= 3 else np.zeros((0, 4))
    # The underside: the hull's facets within UNDERSIDE_TILT of level (a steep facet runs up to a
    # link hanging beside the sole, the OP3's ankle-pitch mesh, which is not sole).
    lower = eq[eq[:, 2] < -np.cos(UNDERSIDE_TILT)]
    if len(lower):
        # Convex: under each point, the highest of the underside facets' planes.
        planes = -(xyh[:, :2] @ lower[:, :2].T + lower[:, 3]) / lower[:, 2]
        return h - planes.max(axis=1)
    hull = convex_hull(np.stack([x, h], axis=1))  # CCW from the leftmost: the lower chain first
    chain = hull[:int(np.argmax(hull[:, 0])) + 1]
    return h - np.interp(x, chain[:, 0], chain[:, 1])


KNEE_ASYMMETRY = 2.0  # a knee bends this many times further one way than the other: that way is its flexion


def _knee_direction(m, legs, up) -> np.ndarray | None:
    """Forward from the knees (unit, horizontal): a knee flexes the shin backward, the way its
    hinge's range reaches far (a human-like knee: [0, 2.6] rad), so forward is opposite to where
    flexing moves the ankle. None where a knee has no such hinge (a symmetric range or none)."""
    out = []
    kids, d = _children(m), mujoco.MjData(m)
    for leg in legs:
        hinges = [j for j in _hinges(m, leg.middle[0]) if m.jnt_limited[j]]
        if len(hinges) != 1:
            return None
        j = hinges[0]
        lo, hi = (float(x) for x in m.jnt_range[j])
        if max(abs(lo), abs(hi)) < KNEE_ASYMMETRY * max(min(abs(lo), abs(hi)), 1e-3):
            return None
        d.qpos[:] = m.qpos0
        mujoco.mj_kinematics(m, d)
        below = _subtree(kids, leg.middle[0])[1:]
        if not below:
            return None
        foot = min(below, key=lambda b: float(d.xpos[b] @ up))  # the lowest body the knee swings
        before = d.xpos[foot].copy()
        d.qpos[m.jnt_qposadr[j]] += 0.2 * (1.0 if abs(hi) > abs(lo) else -1.0)
        mujoco.mj_kinematics(m, d)
        move = d.xpos[foot] - before
        move -= (move @ up) * up
        if np.linalg.norm(move) < 1e-4:
            return None
        out.append(-move / np.linalg.norm(move))
    v = np.mean(out, axis=0)
    return v / np.linalg.norm(v) if np.linalg.norm(v) > 0.5 else None


def _toe_direction(m, d, legs, up) -> np.ndarray | None:
    """Mean ankle -> foot-centre direction, horizontal, or None where the feet are symmetric."""
    out = []
    for leg in legs:
        geoms = _foot_geoms(m, leg) or [g for g in range(m.ngeom) if m.geom_bodyid[g] == leg.end[0]]
        if not geoms:
            return None
        pts = np.concatenate([_geom_points(m, d, g) for g in geoms])
        flat = pts - np.outer(pts @ up, up)
        ankle = leg.end[1] - np.dot(leg.end[1], up) * up
        centre = (flat.min(axis=0) + flat.max(axis=0)) / 2
        extent = np.linalg.norm(flat.max(axis=0) - flat.min(axis=0))
        v = centre - ankle
        if np.linalg.norm(v) < 0.1 * extent:
            return None
        out.append(v / np.linalg.norm(v))
    v = np.mean(out, axis=0)
    return v if np.linalg.norm(v) > 0.5 else None


# -- the proposal ----------------------------------------------------------------------------------

def _standing_data(m, anatomy: Anatomy, zero: bool = False):
    """MjData in the reference pose (``zero``: the zero pose), kinematics done."""
    d = mujoco.MjData(m)
    d.qpos[:] = m.qpos0
    for j, a in ({} if zero else anatomy.reference_pose).items():
        d.qpos[m.joint(j).qposadr[0]] = a
    mujoco.mj_kinematics(m, d)
    return d


def _site(m, d, frame: Frame, body: int, point) -> dict:
    """A site on ``body`` at world ``point`` (model frame), level and facing forward when standing."""
    R = d.xmat[body].reshape(3, 3)
    pos = R.T @ (np.asarray(point) - d.xpos[body])
    axes = frame.rotation.T  # site axes = world axes after the frame rotation
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, (R.T @ axes).reshape(-1))
    return {"body": m.body(body).name, "pos": [round(float(x), 5) for x in pos],
            "quat": [round(float(x), 6) for x in q]}


SOLE_FACE_M = 0.01  # points this close above a foot's lowest point are its sole face


def _soles(m, d, anatomy: Anatomy) -> dict[str, tuple[np.ndarray, list[int], int]]:
    """side -> (sole centre (3,), sole geoms, sole body): the foot's geoms that reach down to
    the sole face in the standing pose, all on one body (:func:`_sole_body`), and the centre of
    their lowest points."""
    out = {}
    up = anatomy.frame.up
    for side, leg in anatomy.legs.items():
        geoms = _foot_geoms(m, leg)
        if not geoms:
            raise ConfigError(f"the {side} foot (body `{m.body(leg.end[0]).name}`) has no colliding geom",
                              field=f"feet.{'left' if side == 'l' else 'right'}.geoms")
        points = {g: bottom_points(m, d, g, up) for g in geoms}
        bottoms = {g: float((pts @ up).min()) for g, pts in points.items()}
        floor = min(bottoms.values())
        # The foot is what stands on the floor: an ankle geom above the sole would make its
        # corners (the soles' bounding box) tilt and never settle flat, so no foot is ever held.
        standing = [g for g in geoms if bottoms[g] <= floor + SOLE_FACE_M]
        body = _sole_body(m, standing)
        standing = [g for g in standing if int(m.geom_bodyid[g]) == body]
        low = np.concatenate([points[g] for g in standing])
        face = low[low @ up <= floor + SOLE_FACE_M]
        centre = (face.min(axis=0) + face.max(axis=0)) / 2
        out[side] = (centre - (centre @ up - floor) * up, standing, body)
    return out


def _sole_body(m, standing: list[int]) -> int:
    """The body whose geoms make the sole: of the bodies of the ``standing`` geoms, the one
    nearest the ankle. The IK pins the sole frame's body and takes a foot as down when all its
    corners are within millimetres of the floor: a second body behind a toe joint brings
    corners the pin does not hold. However the body's frame tilts from the sole, its corners
    lie on the sole (:func:`humotion.retarget.limits.body_sole_corners`: across the floor's
    side of the body in the standing pose)."""
    return min({int(m.geom_bodyid[g]) for g in standing}, key=lambda b: _depth(m, b))


def _depth(m, b: int) -> int:
    """Number of bodies between ``b`` and the world."""
    n = 0
    while b > 0:
        b, n = int(m.body_parentid[b]), n + 1
    return n


def _geom_name(m, g) -> str:
    return m.geom(g).name


def _collision_pairs(m, d, anatomy: Anatomy) -> list[tuple[list[str], list[str]]]:
    """Body groups of different limbs whose geoms can collide (:func:`humotion.retarget.metrics.collidable_pairs`
    in the standing pose of ``d``: what the all-pairs self-collision metric counts)."""
    kids = _children(m)
    # The parts that can swing into another limb: the whole arm (an upper arm swings into the
    # torso: the OP3's did, 0.2 mm, on a wave), the leg from the knee down, and the thighs.
    distal = {f"{s}_{k}": _subtree(kids, lim.root if k == "arm" else lim.middle[0])
              for k, limbs in (("leg", anatomy.legs), ("arm", anatomy.arms)) for s, lim in limbs.items()}
    thighs = [b for lim in anatomy.legs.values() for b in lim.bodies if b not in
              {x for v in distal.values() for x in v}]
    limb = {b for lim in [*anatomy.legs.values(), *anatomy.arms.values()] for b in lim.bodies}
    groups = dict(distal)
    groups["trunk"] = [b for b in _subtree(kids, anatomy.root) if b not in limb] + thighs
    for side in ("l", "r"):  # each leg whole against the other: a thigh meets the other's thigh or shin
        groups[f"{side}_leg"] = distal[f"{side}_leg"] + [b for b in thighs if b in anatomy.legs[side].bodies]
    # What can collide as the metric counts it (contype/conaffinity, not welded or parent and
    # child, not excluded by the MJCF, not touching in the standing pose): dm_control's CMU
    # humanoid excludes its clavicles from its neck, which overlap it by 11 cm at rest.
    from humotion.retarget.metrics import collidable_pairs

    def bodies(pairs) -> set:
        return {tuple(sorted((int(m.geom_bodyid[x]), int(m.geom_bodyid[y])))) for x, y in pairs}

    geoms = [g for g in range(m.ngeom) if _colliding(m, g)]
    apart = {tuple(p) for p in collidable_pairs(m, geoms, d.qpos).tolist()}
    touching = {tuple(p) for p in collidable_pairs(m, geoms, None).tolist()} - apart
    can = bodies(apart) - bodies(touching)  # no geom of the two touching at rest
    plan = [("l_leg", "r_leg"), ("l_arm", "trunk"), ("r_arm", "trunk"), ("l_arm", "r_arm")]
    pairs = [(b1, b2) for ga, gb in plan for b1 in groups[ga] for b2 in groups[gb] if tuple(sorted((b1, b2))) in can]
    # Within an arm too: a thumb into its own fingers (dm_control's CMU, hands on hips), a hand
    # into its own upper arm; parent and child, and what touches at rest, are left out by
    # ``can``. The chain from the shoulder to the arm's end joint and the first body of each
    # branch off it (a finger's, a thumb's) only: every segment of the G1's Dex3 fingers added 156
    # pairs and cost a third of its speed. Within a leg as well: a run's heel kick folded the
    # OP3's ankle 20 mm into its own hip link.
    for lim in [*anatomy.arms.values(), *anatomy.legs.values()]:
        chain = _path(m, lim.end[0], lim.root)
        core = chain + [c for b in chain for c in kids[b] if c not in chain]
        pairs += [(b1, b2) for i, b1 in enumerate(core) for b2 in core[i + 1:] if tuple(sorted((b1, b2))) in can]
    # One entry per (limb-body, group) keeps the YAML short and the pair set exact.
    merged: dict[tuple[int, str], list[int]] = {}
    for b1, b2 in pairs:
        merged.setdefault((b1, "x"), []).append(b2)
    def names(b) -> list[str]:
        # A config name is a geom's before a body's: where a geom shares its body's name (dm_control's
        # CMU: geom `lfemur` on body `lfemur`, beside `lfemur_upper`), the body's geoms are named.
        body = m.body(b).name
        if mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, body) < 0:
            return [body]
        geoms = [m.geom(g).name for g in range(m.ngeom) if m.geom_bodyid[g] == b and _colliding(m, g)]
        return geoms if all(geoms) else [body]

    return [(names(b1), [n for b in b2s for n in names(b)]) for (b1, _), b2s in merged.items()]


def _weights(part: str) -> str:
    return {"top": "position_weight: 0.0", "middle": "position_weight: 1.0",
            "end": "position_weight: 3.0"}[part]


def scenes_including(path: Path) -> list[Path]:
    """The MJCF files beside ``path`` that ``<include>`` it (Menagerie's and MuJoCo Playground's
    scene files: a floor, lights and the contact pairs around a robot file)."""
    pattern = re.compile(r"<include\s+file\s*=\s*[\"']([^\"']+)[\"']")
    out = []
    for other in sorted(path.parent.glob("*.xml")):
        if other == path:
            continue
        try:
            text = other.read_text(errors="replace")
        except OSError:
            continue
        if any(Path(f).name == path.name for f in pattern.findall(text)):
            out.append(other)
    return out


def _scene_hint(path: Path) -> str:
    """"; pass X (it includes this file)" for the scenes that include ``path``, else ""."""
    scenes = scenes_including(path)
    return f"; pass {' or '.join(s.name for s in scenes)} beside it (it includes this file)" if scenes else ""


# The pelvis target's orientation cost (1/rad) beside its position cost 30 (1/m). Where a robot
# cannot put its pelvis both where and as the human's is (the Unitree H1 on one leg: no ankle
# roll, so a sideways shift over the stance foot tilts the pelvis), the trunk's tilt is what
# reads as the gesture: at 10 (humo20's hand-written config) the H1 leant 23 deg where the
# performer leant 12 on the onboarding wave (11.3 deg off), 6.0 off at 15; every proposal's trunk
# is as near or nearer, hands within 1.5 mm. At 20 the OP3's speed-bound walk arms read 15.4 deg.
PELVIS_ORIENTATION = 15.0


def propose_config(mjcf) -> str:
    """YAML text of a proposed config for the humanoid in ``mjcf`` (loads with no edits)."""
    path = Path(mjcf)
    try:
        spec = mujoco.MjSpec.from_file(str(path))
        paired = pairs_as_contype(spec, path)  # as load_robot reads it
        m = spec.compile()
    except ConfigError:
        raise
    except Exception as e:
        raise ConfigError(f"cannot load MJCF: {e}{_scene_hint(path)}", path=path) from None
    try:
        a = find_anatomy(m, KNEE_BENDS[0])
        servos, loads, limits = _fit_stance(m, a, spec)
        a.notes += _degree_ranges(spec, m)
    except ConfigError as e:
        if e.field and e.field.startswith("feet.") and not any(_colliding(m, g) for g in range(m.ngeom)):
            raise ConfigError("no geom of the MJCF collides with anything (contype = conaffinity = 0 on every "
                              f"geom, no <pair>s): its contacts come from a scene{_scene_hint(path)}",
                              path=path, field=e.field) from None
        raise ConfigError(e.reason, path=path, field=e.field) from None
    soft = _soft_servos(spec, m, loads, limits)
    opened = _open_ranges(spec, m, a.reference_pose)
    if opened:
        a.notes.append(f"{WARNING}{len(opened)} of {_hinge_count(m)} hinges have no range in the MJCF: joint_ranges holds them "
                       "where their position servo can be commanded (else one turn); put the real joint's stops there")
    d, zero = _standing_data(m, a), _standing_data(m, a, zero=True)
    fr = a.frame
    sites: dict[str, dict] = {}
    targets: list[str] = []

    def add(joint, body, point, extra):
        sites[f"hm_{joint}"] = _site(m, d, fr, body, point)
        targets.append(f"  {joint}: {{frame: hm_{joint}, type: site, {extra}}}")

    waist = a.torso != a.pelvis
    add("pelvis", a.pelvis, d.xpos[a.pelvis], f"position_weight: 30.0, orientation_weight: {PELVIS_ORIENTATION:g}, "
        f"orientation: {'pelvis' if waist else 'trunk'}")
    if waist:
        add("chest", a.torso, d.xpos[a.torso], "position_weight: 0.5, orientation_weight: 0.5, orientation: torso")
    add("head", a.head, _head_centre(m, d, a), "position_weight: 0.2")
    canon = {"arms": ("shoulder", "elbow", "wrist"), "legs": ("hip", "knee", "ankle")}
    for kind, limbs in (("arms", a.arms), ("legs", a.legs)):
        for side, lim in limbs.items():
            centres = _limb_centres(m, d, zero, lim, hand=kind == "arms", left=fr.left)
            for part, name in zip(("top", "middle", "end"), canon[kind]):
                add(f"{side}_{name}", getattr(lim, part)[0], centres[part], _weights(part) if kind == "arms" or part != "end"
                    else "position_weight: 0.0")
    soles = _soles(m, d, a)
    feet = []
    for side, word in (("l", "left"), ("r", "right")):
        centre, geoms, body = soles[side]
        sites[f"hm_{side}_sole"] = _site(m, d, fr, body, centre)
        names = [_geom_name(m, g) or m.body(int(m.geom_bodyid[g])).name for g in geoms]
        feet.append(f"  {word}: {{frame: hm_{side}_sole, type: site, ankle: {side}_ankle, toe: {side}_toe, "
                    f"geoms: [{', '.join(dict.fromkeys(names))}]}}")
    lines = [f"# Proposed by `humotion robot-config {path.name}` from the kinematic tree and geometry.",
             f"robot: {re.sub(r'[^A-Za-z0-9_-]', '_', path.stem)}",
             f"mjcf: {path.resolve()}",
             f"root_body: {m.body(a.root).name}"]
    if not fr.is_identity or not _has_free(m):
        lines.append(f"# The model is {_axis_word(fr.up)}-up and faces {_axis_word(fr.forward)}: turned z-up, +x forward on load.")
        lines.append(f"frame: [{', '.join(f'{x:.6g}' for x in fr.quat)}]")
    if a.reference_pose:
        lines.append("# The standing reference pose: legs under the hips, soles flat, knees bent, CoM over the soles.")
        lines.append("reference_pose: {" + ", ".join(f"{j}: {v}" for j, v in a.reference_pose.items()) + "}")
    lines += [f"# {n}" for n in a.notes]
    gone = drop_stray_floors(mujoco.MjSpec.from_file(str(path)))
    if gone:
        lines.append(f"# Left out on load, the MJCF's own floor: {', '.join(gone)} (humotion's floor is z = 0).")
    if paired:
        lines.append(f"# The MJCF's geoms collide only through its {paired} explicit <pair>s: on load each of those geoms"
                     " gets contype/conaffinity bits that let exactly those pairs collide.")
    lines += ["posture_weight: 0.02", "targets:", *targets, "feet:", *feet, "sites:"]
    lines += [f"  {k}: {{body: {v['body']}, pos: {v['pos']}, quat: {v['quat']}}}" for k, v in sites.items()]
    lines += ["scale: {torso: auto, head: auto, arms: auto, legs: auto}",
              (f"leg_reach: {_leg_reach(m, d, a):.3f}   # the reference stand's hip-ankle span / leg length: "
               "a straight human leg keeps the knees bent as there"),
              _velocity_line(m, limits), _ik_line(m, d, a, soles)]
    lines += _actuator_lines(servos, soft, loads)
    lines += _range_lines(opened, _spring_ranges(m, limits, loads, a.reference_pose))
    pairs = _collision_pairs(m, d, a)
    lines.append("collision_pairs:" if pairs else "collision_pairs: []")
    lines += [f"  - [[{', '.join(x)}], [{', '.join(y)}]]" for x, y in pairs]
    return "\n".join(lines) + "\n"


KNEE_BENDS = (0.4, 0.25, 0.1)  # rad, tried in turn (see _fit_stance)
LOAD_MAX = 0.5  # a stand may load a knee joint with at most this share of its force limit


def _fit_stance(m, a: Anatomy, spec: mujoco.MjSpec):
    """Bend the knees of ``a``'s reference pose as far as :data:`KNEE_BENDS` allow while no knee
    joint carries more than :data:`LOAD_MAX` of its force limit standing (the least bent where
    none does: the table of ``--verify`` then says which torque is over); returns the servos the
    proposal gives the joints without one (:func:`humotion.sim.actuators.stance_servos`), the
    joints' :class:`~humotion.sim.actuators.Load` in that pose and their :func:`_force_limits`."""
    from humotion.sim.actuators import default_servos
    from humotion.sim.settings import default_settings

    st = default_settings()
    servos = default_servos(spec, st.kp_per_kg, st.force_per_kg, st.kv_ratio)
    limits = _force_limits(spec, servos)
    bounds = _narrowed(_open_ranges(spec, m, {}), _spring_bounds(m, limits))
    a.arms_down = hanging_arms(m, [_hanging(m, lim, s) for s, lim in a.arms.items()], a.frame.up, a.frame.left, bounds)
    if a.arms_down:
        a.notes.append("the zero pose holds the arms out: the reference pose lets them hang")
    knees = {m.joint(j).name for lim in a.legs.values() for j in _body_joints(m, lim.middle[0])}
    legs = None
    for bend in KNEE_BENDS:
        if bend != KNEE_BENDS[0] or a.arms_down:
            legs = legs or stance_legs(m, _standing_data(m, a, zero=True), a.legs, a.frame.up, a.frame.forward)
            _stand(m, a, legs, bend)
        loads = _loads(m, a)
        held = all(abs(loads[j].torque) <= LOAD_MAX * limits[j] for j in knees if j in limits and j in loads)
        if held:
            break
    a.notes.append(f"knees bent {bend:g} rad standing: the most of {', '.join(map(str, KNEE_BENDS))} rad that "
                   f"loads no knee past {LOAD_MAX:g} of its force limit" if held else
                   f"knees bent {bend:g} rad standing, the least tried: a knee carries over {LOAD_MAX:g} of its "
                   "force limit even so")
    loads = _shift_stance(m, a, legs, bend, loads, limits)
    return servos, loads, limits


SOLE_KEEP = 0.25  # of its length, the CoM stays this far inside each sole's heel and toe (_shift_stance)
SHIFT_PROBE_M = 0.01


def _shift_stance(m, a: Anatomy, legs, bend: float, loads: dict, limits: dict) -> dict:
    """Move the reference pose's CoM along the feet, toward the joints that carry it, where the
    stand loads a leg joint past :data:`LOAD_MAX` of its force limit with the CoM over the middle
    of the soles: the least shift that loads none past it, within :data:`SOLE_KEEP` of either end
    of the soles, else the one that loads the worst joint least. Returns the loads of the pose kept.

    dm_control's CMU 2020 humanoid (67 kg on 20 N m ankle motors, its soles' middle 5 cm ahead of
    its ankles) needed 1.08x its ankle motors to stand over the middle of its feet, and fell; a
    person, too, stands with the CoM a few cm ahead of the ankles. The torques are linear in the
    shift (the floor's push moves with the CoM), so one probe finds it; the solved pose is checked.
    """
    names = {m.joint(j).name for lim in a.legs.values() for b in lim.bodies for j in _body_joints(m, b)}
    joints = sorted(j for j in names if j in loads and limits.get(j, 0.0) > 0)
    ratio = lambda L: np.array([abs(L[j].torque) / limits[j] for j in joints])
    if not joints or ratio(loads).max() <= LOAD_MAX:
        return loads
    legs = legs or stance_legs(m, _standing_data(m, a, zero=True), a.legs, a.frame.up, a.frame.forward)
    fw = a.frame.forward
    d = _standing_data(m, a)
    soles = _soles(m, d, a)
    room = []
    for c, geoms, _ in soles.values():
        ahead = np.concatenate([bottom_points(m, d, g, a.frame.up) for g in geoms]) @ fw - c @ fw
        keep = SOLE_KEEP * (ahead.max() - ahead.min())
        room.append((ahead.min() + keep, ahead.max() - keep))
    lo, hi = max(r[0] for r in room), min(r[1] for r in room)
    if lo >= hi:
        return loads

    def solve(shift):
        _stand(m, a, legs, bend, shift)
        return _loads(m, a, shift)

    base, base_pose = np.array([loads[j].torque for j in joints]), dict(a.reference_pose)
    probe = solve(SHIFT_PROBE_M)
    slope = (np.array([probe[j].torque for j in joints]) - base) / SHIFT_PROBE_M
    limit = np.array([limits[j] for j in joints])
    shifts = np.linspace(lo, hi, 201)
    worst = (np.abs(base[None] + shifts[:, None] * slope[None]) / limit[None]).max(axis=1)
    fits = worst <= LOAD_MAX
    shift = float(shifts[fits][np.argmin(np.abs(shifts[fits]))] if fits.any() else shifts[np.argmin(worst)])
    shifted = solve(shift)
    if ratio(shifted).max() >= ratio(loads).max():
        a.reference_pose = base_pose
        return loads
    top = joints[int(np.argmax(ratio(loads)))]
    a.notes.append(f"the CoM stands {abs(shift) * 1000:.0f} mm {'ahead of' if shift > 0 else 'behind'} the soles' middle: "
                   f"there {top} carries {ratio(loads).max():.2f} of its force limit, here {ratio(shifted).max():.2f}")
    return shifted


def _force_limits(spec: mujoco.MjSpec, servos: dict) -> dict[str, float]:
    """joint -> torque limit (N m): the MJCF's own actuators', else the servo the proposal gives it."""
    from humotion.sim.actuators import joint_force_limits

    return {**joint_force_limits(spec), **{j: sv.force for j, sv in servos.items()}}


def _open_ranges(spec: mujoco.MjSpec, m, reference: dict) -> dict[str, tuple[float, float]]:
    """joint -> (lo, hi) rad for the hinges the MJCF leaves unlimited: the positions the joint's
    position servo can be commanded to (its ctrlrange over its gear), else one turn either side
    of the zero pose; widened to hold the reference pose. Menagerie's OP3 states no range: its
    IK wound a shoulder to -6.2 rad, past the servo's +-pi, and swung it at the speed limit."""
    from humotion.sim.actuators import is_position_servo, joint_actuators

    acts = joint_actuators(spec)
    out = {}
    for j in range(m.njnt):
        if m.jnt_limited[j] or int(m.jnt_type[j]) != _HINGE:
            continue
        name = m.joint(j).name
        zero = float(m.qpos0[m.jnt_qposadr[j]])
        lo, hi = zero - np.pi, zero + np.pi
        for act in acts.get(name, []):
            gear = float(act.gear[0]) or 1.0
            if is_position_servo(act) and act.ctrllimited != mujoco.mjtLimited.mjLIMITED_FALSE and act.ctrlrange[1] > act.ctrlrange[0]:
                lo, hi = sorted(float(c) / gear for c in act.ctrlrange)
        if name in reference:
            lo, hi = min(lo, reference[name]), max(hi, reference[name])
        out[name] = (np.ceil(lo * 1e4) / 1e4, np.floor(hi * 1e4) / 1e4)  # rounded inward
    return out


def _narrowed(ranges: dict, more: dict) -> dict[str, tuple[float, float]]:
    """joint -> (lo, hi): ``ranges`` and ``more`` together, a joint in both within both."""
    out = dict(ranges)
    for j, (lo, hi) in more.items():
        olo, ohi = out.get(j, (lo, hi))
        out[j] = (max(lo, olo), min(hi, ohi))
    return out


def _range_lines(open_ranges: dict, sprung: dict) -> list[str]:
    """The ``joint_ranges:`` section: the unlimited hinges' (:func:`_open_ranges`) and the sprung
    joints' (:func:`_spring_ranges`)."""
    lines = []
    if open_ranges:
        lines += [f"# {len(open_ranges)} hinges the MJCF leaves unlimited (see the WARNING above)."]
    if sprung:
        lines += ["# Joints whose MJCF spring (stiffness) their motor cannot hold over the whole range: kept",
                  f"# where the spring takes at most {SPRING_SHARE:g} of the torque the standing load leaves."]
    ranges = _narrowed(open_ranges, sprung)
    return lines + ["joint_ranges:", *(f"  {j}: [{lo:g}, {hi:g}]" for j, (lo, hi) in ranges.items())] if ranges else []


SPRING_SHARE = 0.5  # of a sprung joint's torque left after its standing load, the spring may take


def _spring_bounds(m, limits: dict) -> dict[str, tuple[float, float]]:
    """joint -> (lo, hi) rad around its spring's rest where the spring takes at most
    :data:`SPRING_SHARE` of the joint's torque limit, for the sprung joints (the arms let down
    stay there; :func:`_spring_ranges` then counts the standing load too)."""
    out = {}
    for j in range(m.njnt):
        name, k = m.joint(j).name, float(m.jnt_stiffness[j])
        if k > 0 and name in limits:
            rest, half = float(m.qpos_spring[m.jnt_qposadr[j]]), SPRING_SHARE * limits[name] / k
            out[name] = (rest - half, rest + half)
    return out


def _spring_ranges(m, limits: dict, loads: dict, reference: dict) -> dict[str, tuple[float, float]]:
    """joint -> (lo, hi) rad, for the joints whose MJCF spring (``stiffness``) their motor cannot
    hold over the whole range: the angles from the spring's rest at which the spring takes at
    most :data:`SPRING_SHARE` of the torque the standing load leaves, within the MJCF range and
    around the reference pose. dm_control's CMU humanoid gives a clavicle a 200 N m/rad spring and
    a 20 N m motor: held 0.175 rad off its rest (at its range's end) the spring alone needs 35 N m.
    ``limits``: :func:`_force_limits`."""
    out = {}
    for j in range(m.njnt):
        name, k = m.joint(j).name, float(m.jnt_stiffness[j])
        if k <= 0 or name not in limits or int(m.jnt_type[j]) not in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE):
            continue
        adr = int(m.jnt_qposadr[j])
        rest = float(m.qpos_spring[adr])
        free = max(limits[name] - abs(loads[name].torque - k * (reference.get(name, m.qpos0[adr]) - rest))
                   if name in loads else limits[name], 0.0)
        half = SPRING_SHARE * free / k
        lo, hi = rest - half, rest + half
        if m.jnt_limited[j]:
            lo, hi = max(lo, float(m.jnt_range[j, 0])), min(hi, float(m.jnt_range[j, 1]))
        if name in reference:
            lo, hi = min(lo, reference[name]), max(hi, reference[name])
        if lo > hi:  # the spring's rest lies outside the range: the end nearest it
            lo = hi = float(np.clip(rest, m.jnt_range[j, 0], m.jnt_range[j, 1]))
        full = m.jnt_range[j] if m.jnt_limited[j] else (-np.inf, np.inf)
        if lo > full[0] + 1e-4 or hi < full[1] - 1e-4:
            out[name] = (round(lo, 4), round(hi, 4))
    return out


def _loads(m, a: Anatomy, ahead: float = 0.0) -> dict:
    """Per joint :class:`~humotion.sim.actuators.Load` in ``a``'s reference pose, on both soles
    (keyed by the sole's body: an ankle roll below the anatomy's ankle body holds the weight too),
    the floor pushing ``ahead`` (m) forward of each sole's middle."""
    from humotion.sim.actuators import gravity_loads

    d = _standing_data(m, a)
    soles = _soles(m, d, a)
    return gravity_loads(m, d, a.frame.up, {soles[s][2]: soles[s][0] + ahead * a.frame.forward for s in ("l", "r")})


MARGIN_PER_M = 0.016  # collision margin per metre of standing height (the G1's own config: 20 mm at 1.3 m)


def _ik_line(m, d, a: Anatomy, soles) -> str:
    """``ik:`` collision margin and detection distance for the robot's size: a tall robot's
    hands swing centimetres between solves and its servos lag further behind the plan, so a
    10 mm margin lets the GR1's hands into its thighs in physics; 25 mm keeps them out."""
    low = min(float(np.dot(soles[s][0], a.frame.up)) for s in ("l", "r"))
    height = float(np.dot(_head_centre(m, d, a), a.frame.up)) - low
    margin = float(np.clip(MARGIN_PER_M * height, 0.01, 0.03))
    return (f"ik: {{damping: {PROPOSED_DAMPING:g}, collision_margin: {margin:.3f}, collision_distance: "
            f"{max(0.04, 3 * margin):.3f}}}   # margin {MARGIN_PER_M * 1000:g} mm per metre of standing height "
            f"({height:.2f} m), 10-30 mm")


# The IK's damping (cost on each solve's joint step) in a proposal: at the 1e-3 default a joint no
# target holds but the posture (dm_control's CMU 2020 wrist twists, its hands against its thighs
# with 16-18 collision rows at their margin) alternated +-0.02 rad frame by frame, 1.19x its ankle
# motors standing in physics; at 1e-2, 0.71x.
PROPOSED_DAMPING = 0.01


def _leg_reach(m, d, a: Anatomy) -> float:
    """Mean over the legs of hip-ankle distance / (thigh + shin) between their targets' joint
    centres in the pose of ``d``: what the retarget's leg scaling (``leg_reach``) multiplies."""
    zero = _standing_data(m, a, zero=True)

    def reach(leg):
        hip, knee, ankle = (_limb_centres(m, d, zero, leg, hand=False, left=a.frame.left)[k] for k in ("top", "middle", "end"))
        return np.linalg.norm(ankle - hip) / (np.linalg.norm(knee - hip) + np.linalg.norm(ankle - knee))
    return float(np.clip(np.mean([reach(leg) for leg in a.legs.values()]), 0.5, 1.0))


# An MJCF servo's kp under this many times its load's gravity stiffness m g r standing is replaced
# (the proposal's own servos have 10x). A lean of theta loads it m g r sin(theta): at 2x (the
# Booster T1's hips, kp 75, RL gains) a bow lagged 0.19 rad and every candidate fell; at 5x the
# T1's and the MJX G1's bows plan at 1.01x.
SOFT_RATIO = 5.0


def _soft_servos(spec: mujoco.MjSpec, m, loads: dict, limits: dict) -> dict:
    """joint -> :class:`~humotion.sim.actuators.Servo` (the MJCF's kp, damping gain kv and force
    limit) for the joints whose MJCF position servo is too soft for the robot's gestures: kp under
    :data:`SOFT_RATIO` x the gravity stiffness m g r of the joint's standing load (below 1x the pose
    topples; gains written for a learned policy's own feedback: Booster T1's kp 75 at ankles that
    carry 89 N m/rad). ``m``: ``spec`` compiled; ``limits``: :func:`_force_limits`."""
    from humotion.sim.actuators import Servo, is_position_servo, joint_actuators

    out = {}
    for j, acts in joint_actuators(spec).items():
        kp = sum(float(act.gainprm[0]) for act in acts if is_position_servo(act))
        if j in loads and j in limits and kp > 0 and kp < SOFT_RATIO * loads[j].stiffness:
            # kv as compiled (a dampratio resolved): the position servos (bias -kp q - kv qdot) on j
            on = ((m.actuator_trntype == mujoco.mjtTrn.mjTRN_JOINT) & (m.actuator_trnid[:, 0] == m.joint(j).id)
                  & (m.actuator_biasprm[:, 1] < 0))
            out[j] = Servo(kp=kp, kv=float(-m.actuator_biasprm[on, 2].sum()), force=limits[j], source="MJCF force limit")
    return out


def _actuator_lines(servos: dict, soft: dict, loads: dict) -> list[str]:
    """The ``actuators:`` section for the joints the MJCF drives by torque motors or not at all
    (the physics check gives them position servos): force from each motor's torque range, else
    from the mass (:func:`humotion.sim.actuators.default_servos`), and for the joints whose MJCF
    servo is too soft (``soft``, :func:`_soft_servos`: force kept); kp and damping from what the
    joint carries standing (:func:`humotion.sim.actuators.stance_servos`)."""
    from humotion.sim.actuators import UNREAL_FORCE, stance_servos
    from humotion.sim.settings import default_settings

    if not servos and not soft:
        return []
    armature = default_settings().armature
    entry = lambda sv: f"{{kp: {sv.kp:.4g}, damping: {sv.kv:.4g}, force: {sv.force:.4g}}}"
    lines = []
    if servos:
        lines += [f"# {len(servos)} joints have no position servo (motors or none): the check gives them servos,",
                  "# force from each motor's ctrlrange x gear (else from the mass); kp 10x the gravity stiffness",
                  "# m g r of what the joint carries standing, damping critical for its inertia m r^2."]
    if soft:
        worst = min(soft, key=lambda j: soft[j].kp / loads[j].stiffness)
        lines += [f"# {len(soft)} joints' MJCF servos are too soft for gestures (kp under {SOFT_RATIO:g}x the gravity stiffness",
                  f"# m g r of their standing load: {worst} kp {soft[worst].kp:.4g} against {loads[worst].stiffness:.4g} N m/rad);",
                  "# the check uses these in their place: kp as above, the MJCF's damping ratio and force limits kept."]
    unreal = {j: sv.force for j, sv in servos.items() if sv.force >= UNREAL_FORCE}
    if unreal:
        worst = max(unreal, key=unreal.get)
        lines += [f"# {len(unreal)} joints' motor ranges are beyond any humanoid's motor ({worst}: {unreal[worst]:.4g} N m):",
                  "# the torque check compares against them, which checks nothing; put your motors' peak torques in force."]
    merged = stance_servos({**servos, **soft}, loads, armature=armature)
    # A replaced servo keeps the MJCF's damping ratio (kv grows as sqrt(kp)): damped critically for
    # the whole body's toppling inertia instead, the G1's ankles (kv 184 for its 4.9) lagged 0.15
    # rad in a bow and it fell.
    for j, sv in soft.items():
        if sv.kv > 0:
            merged[j] = replace(merged[j], kv=sv.kv * float(np.sqrt(merged[j].kp / sv.kp)))
    return [*lines, "actuators:", "  joints:", *(f"    {j}: {entry(sv)}" for j, sv in merged.items())]


DEFAULT_SPEED = 10.0  # rad/s, where the MJCF states none: a human's joints at a brisk walk


def _velocity_line(m, limits: dict) -> str:
    """``velocity_limits:``: the MJCF's own servo speed (custom numeric ``servo_max_velocity``,
    which the physics check holds the robot to: planning faster fails it); else, per joint, the
    speed at which its MJCF damping takes the joint's whole force limit (``limits``,
    :func:`_force_limits`), where under DEFAULT_SPEED: the check's inverse dynamics counts that
    damping, so no faster motion passes it. Menagerie's OP3 damps its joints at 1.084 N m s/rad
    for 5 N m servos: 4.6 rad/s, the XM430's own no-load speed."""
    i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_NUMERIC, "servo_max_velocity")
    if i >= 0:
        return (f"velocity_limits: {{default: {float(m.numeric_data[m.numeric_adr[i]]):g}}}   "
                "# rad/s: the MJCF's servo_max_velocity")
    damped = {}
    for j in range(m.njnt):
        name, b = m.joint(j).name, float(m.dof_damping[m.jnt_dofadr[j]])
        if int(m.jnt_type[j]) == _HINGE and b > 0 and name in limits:
            speed = float(np.floor(limits[name] / b * 100) / 100)
            if speed < DEFAULT_SPEED:
                damped[name] = speed
    if damped and len(damped) == _hinge_count(m) and len(set(damped.values())) == 1:
        return (f"velocity_limits: {{default: {next(iter(damped.values())):g}}}   # rad/s: where the MJCF's joint "
                "damping takes the whole force limit; put your motors' no-load speed here")
    if not damped:
        return f"velocity_limits: {{default: {DEFAULT_SPEED:g}}}   # rad/s: put your motors' no-load speed here"
    return "\n".join([f"velocity_limits:   # rad/s: put your motors' no-load speed here; {len(damped)} joints where the",
                      "  # MJCF's joint damping takes the whole force limit", f"  default: {DEFAULT_SPEED:g}",
                      *(f"  {j}: {v:g}" for j, v in damped.items())])


def _toward(m, d, zero, lim: Limb, body: int) -> np.ndarray:
    """(3,) where the limb goes on from ``body`` in the pose of ``d``: its next body toward the
    limb's end, else the tip (:func:`_tip`)."""
    path = _path(m, lim.end[0], body)
    return d.xpos[path[-2]].copy() if len(path) > 1 and path[-1] == body else _tip(d, zero, lim)


def _tip(d, zero, lim: Limb) -> np.ndarray:
    """(3,) the limb's tip (found in the zero pose ``zero``) where it is in the pose of ``d``: a
    reference pose that lets T-pose arms hang carries the hands down with them."""
    b = lim.bodies[-1]
    local = zero.xmat[b].reshape(3, 3).T @ (lim.tip - zero.xpos[b])
    return d.xpos[b] + d.xmat[b].reshape(3, 3) @ local


def _limb_centres(m, d, zero, lim: Limb, hand: bool, left: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """:func:`_limb_points`; a leg's hip (``left``: the model's left direction) then straight
    above its ankle across the body in the pose of ``d`` (:func:`_over_the_ankle`)."""
    out = _limb_points(m, d, zero, lim, hand)
    return out if hand or left is None else _over_the_ankle(out, left)


def _limb_points(m, d, zero, lim: Limb, hand: bool) -> dict[str, np.ndarray]:
    """part ("top", "middle", "end") -> (3,) the limb's target point in the pose of ``d``: joint
    centres (:func:`_joint_centre`), the hand's tip for an arm's end (``hand``), and the top
    (shoulder, hip) on its hinge's axis where that axis passes nearest the middle joint's centre
    in the zero pose ``zero`` (limbs straight): the middle or origin of a bracket link sits off
    the limb's line. A shoulder target a few mm in front of the elbow and wrist (the OP3's) asks a
    straight arm for an offset it makes only by bending the elbow and swinging the shoulder
    pitch, which at the T-pose (arm along the pitch axis) swings freely and flips; hip targets
    inside the thighs' line (the G1's hip pitch origins, 53 mm) put the knee targets inside the
    knees, and at a straight knee the IK alternated between two solutions frame by frame."""
    out = {part: _joint_centre(m, d, getattr(lim, part)[0], _toward(m, d, zero, lim, getattr(lim, part)[0]))
           for part in ("top", "middle", "end")}
    if hand:
        out["end"] = _tip(d, zero, lim)
    top, mid = lim.top[0], lim.middle[0]
    hinges = _hinges(m, top)
    if top == mid or len(hinges) != 1:
        return out
    mid0 = zero.xpos[mid] + zero.xmat[mid].reshape(3, 3) @ _local(d, mid, out["middle"])
    p, axis = zero.xanchor[hinges[0]], zero.xaxis[hinges[0]]
    if abs((mid0 - p) @ axis) > 0.5 * np.linalg.norm(mid0 - p):
        # a twist along the limb (a shoulder yaw): its axis is the limb's line
        return out
    twist = _twist_axis(m, zero, top, mid, mid0) if hand else None
    if twist is not None:
        # An arm's line is its twist hinge's axis (the H1's and G1's shoulder yaw): the
        # shoulder is where that line passes the top hinge's axis. Their pitch axes are tilted
        # 16-25 deg: the point on the pitch axis nearest the elbow sat 84 mm inside the H1's arm.
        # (A leg keeps its hip above the knee: the G1's hip yaw axis passes 19 mm ahead of it.)
        top0 = _nearest_on(twist, (p, axis))
    else:
        top0 = p + ((mid0 - p) @ axis) * axis
    out["top"] = d.xpos[top] + d.xmat[top].reshape(3, 3) @ _local(zero, top, top0)
    return out


def _over_the_ankle(centres: dict[str, np.ndarray], left: np.ndarray) -> dict[str, np.ndarray]:
    """``centres`` with the hip ("top") moved across the body (along ``left``) to straight above
    the ankle ("end"): the targets hang the human's leg from the hip target, and the human
    stands with the ankles under the hips. The H1's hip roll joint is 115 mm inboard of the
    pitch joint its thigh hangs from: its knee and sole targets came 115 mm inside its feet,
    which its 1-DoF ankles cannot reach flat (its static key solves diverged from its stand)."""
    left = np.asarray(left, float) / np.linalg.norm(left)
    out = dict(centres)
    out["top"] = centres["top"] + float((centres["end"] - centres["top"]) @ left) * left
    return out


TWIST_DEG = 25.0  # a hinge whose axis is this close to a limb's length turns it about itself


def _twist_axis(m, zero, top: int, mid: int, mid0) -> tuple[np.ndarray, np.ndarray] | None:
    """(point, unit axis) in the zero pose of a hinge between ``top`` and ``mid`` that turns the
    limb about its own length (its axis within :data:`TWIST_DEG` of the way to the middle joint
    ``mid0``), or None."""
    for body in _path(m, int(m.body_parentid[mid]), top):
        if body == top:
            continue
        for j in _hinges(m, body):
            p, axis = zero.xanchor[j], zero.xaxis[j]
            along = mid0 - p
            if np.linalg.norm(along) > 1e-6 and abs(axis @ along) > np.cos(np.radians(TWIST_DEG)) * np.linalg.norm(along):
                return p, axis
    return None


def _nearest_on(line, other) -> np.ndarray:
    """(3,) the point on ``line`` (point, unit direction) nearest the line ``other``."""
    (p, u), (q, v) = line, other
    w, b = p - q, float(u @ v)
    den = 1.0 - b * b
    if den < 1e-9:  # parallel: any point; the one nearest q
        return p - (w @ u) * u
    t = (b * (v @ w) - (u @ w)) / den
    return p + t * u


def _local(d, body: int, point) -> np.ndarray:
    """(3,) world ``point`` in ``body``'s frame, pose of ``d``."""
    return d.xmat[body].reshape(3, 3).T @ (np.asarray(point) - d.xpos[body])


def _hinge_count(m) -> int:
    return int(np.sum(m.jnt_type == _HINGE))


def _hinges(m, body: int) -> list[int]:
    return [j for j in _body_joints(m, body) if int(m.jnt_type[j]) == _HINGE]


def _joint_centre(m, d, body: int, toward) -> np.ndarray:
    """(3,) the joint centre of a limb body: where its one hinge's axis, across the limb (the
    way to ``toward`` (3,)), passes the middle of the link it moves (a servo link's origin sits on its
    horn, off the limb's line: an elbow target there makes the arm twist to put the horn on the
    human's line); else (several hinges meeting, a ball, a twist along the limb, no joint) the
    body origin."""
    hinges = _hinges(m, body)
    geoms = [g for g in range(m.ngeom) if m.geom_bodyid[g] == body]
    along = np.asarray(toward) - d.xpos[body]
    if len(hinges) != 1 or not geoms or abs(d.xaxis[hinges[0]] @ along) > 0.5 * np.linalg.norm(along):
        return d.xpos[body].copy()
    p, axis = d.xanchor[hinges[0]], d.xaxis[hinges[0]]
    middle = np.mean([d.geom_xpos[g] + d.geom_xmat[g].reshape(3, 3) @ m.geom_aabb[g, :3] for g in geoms], axis=0)
    return p + ((middle - p) @ axis) * axis


def _head_centre(m, d, a: Anatomy) -> np.ndarray:
    """The head's centre: the highest non-limb geom's centre."""
    best = None
    for g in range(m.ngeom):
        if m.geom_bodyid[g] == a.head and (best is None or (d.geom_xpos[g] @ a.frame.up) > (d.geom_xpos[best] @ a.frame.up)):
            best = g
    return d.geom_xpos[best].copy() if best is not None else d.xpos[a.head].copy()


def _has_free(m) -> bool:
    return any(int(m.jnt_type[j]) == int(mujoco.mjtJoint.mjJNT_FREE) for j in range(m.njnt))


def _axis_word(v) -> str:
    k = int(np.argmax(np.abs(v)))
    return ("-" if v[k] < 0 else "+") + "xyz"[k] if abs(v[k]) > 0.99 else str(np.round(v, 2).tolist())
