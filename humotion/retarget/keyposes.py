"""Key poses: each key solved on its own, as a small global problem, before the motion.

Greedy IK warm-started frame by frame follows the nearest local solution. An arm that swings
over the top can end on the far branch of the shoulder (pitch near +-pi, roll flipped) and
stay there, at its limits, long after the human's arm is down; the hands of a clap can stop a
hand's width apart because the elbow took the wrong way round. So every key frame is solved
first, from several seeds, with the joint ranges and self-collision as limits and no speed
bound:

* the robot's standing posture (placed at the key's root target),
* the previous key's solution,
* that solution with one arm replaced by the mirror image of the other,
* the solution of the library pose nearest the key (``humotion/motion/poses.yaml``),
* or, for another candidate through the same keys, that candidate's solution alone (``hint``).

The best collision-free solution (smallest weighted task residual; of equally good ones the
nearest the previous key's) is kept. When even it misses the key, the key is out of the robot's
reach or limits, and this nearest reachable pose is what the motion passes through (and what
:mod:`humotion.sim.fidelity` judges it against).
The frames between keys are tracked with a posture reference interpolated in joint space
between the key solutions (:func:`reference_posture`), so the robot passes through every key
and comes back to where the keys end.
"""

from __future__ import annotations

from dataclasses import dataclass

import mink
import mujoco
import numpy as np

from humotion.motion.canonical import CANONICAL_INDEX
from humotion.retarget.robots import body_of
from humotion.retarget.tasks import objective

SEED_ITERATIONS = 80  # most seeds settle in far fewer (CONVERGED)
SEED_DT = 0.2
# Levenberg-Marquardt damping of the static solves: the tracking IK's 1e-3 lets a near-singular
# arm (straight elbow, wrist at a range end) swing back and forth by a radian per solve.
SEED_DAMPING = 0.01
# The largest hinge change of one step (rad): halved after a step that raised the objective
# (taken back), grown 1.5x after one that lowered it; below MIN the seed has settled.
SEED_STEP_MAX, SEED_STEP_MIN = 0.5, 1e-3
SEED_HALVINGS = 4  # a step that ends in self-collision is halved up to this many times
CONVERGED = 1e-4  # relative residual improvement per solve below which a seed has settled
# Solutions whose residual is this close to the best reach the key equally well (a hand 1 cm
# off at the wrist weight 3 adds 9e-4): the one nearest the previous key's wins.
TIE_RELATIVE, TIE_ABSOLUTE = 0.1, 1e-3
# A key that gives a wrist alone says where the hand goes, not the elbow: the elbow (from the
# synthesized or interpolated human: for a raised hand, often still hanging by the side) then
# weighs this much, so the arm reaches the hand's way instead of bending toward that elbow.
UNGIVEN_WEIGHT = 0.1
KEY_LIMBS = (("l_elbow", "l_wrist", "l_hand"), ("r_elbow", "r_wrist", "r_hand"),
             ("l_knee", "l_ankle", "l_toe"), ("r_knee", "r_ankle", "r_toe"))


@dataclass
class KeyPoses:
    """The solved keys of one clip.

    Attributes:
        frames: (K,) int frame index of each key, increasing.
        qpos: (K, nq) float64 the chosen solution of each key.
        seeds: (K,) name of the seed each solution came from.
        residual: (K,) float weighted task residual of each solution (lower is better; how far it
            is from the key is judged by :mod:`humotion.sim.fidelity`).
    """

    frames: np.ndarray
    qpos: np.ndarray
    seeds: list[str]
    residual: np.ndarray

    def to_dict(self) -> dict:
        return {"frames": self.frames.tolist(), "qpos": np.round(self.qpos, 6).tolist(),
                "seeds": list(self.seeds), "residual": np.round(self.residual, 6).tolist()}


def key_frames_of(key_mask: np.ndarray) -> np.ndarray:
    """(K,) indices of the frames where ``key_mask`` (T, 21) constrains any joint."""
    return np.flatnonzero(np.asarray(key_mask, bool).any(axis=1))


def anchor_frames(num_frames: int, fps: float, every_s: float = 0.5) -> np.ndarray:
    """(K,) evenly spaced anchor frames (first and last included), for a recorded motion that
    has no keys of its own."""
    step = max(int(round(every_s * fps)), 1)
    frames = list(range(0, num_frames, step))
    if frames[-1] != num_frames - 1:
        frames.append(num_frames - 1)
    return np.asarray(frames, int)


def mirror_map(model: mujoco.MjModel) -> list[tuple[int, int, float]]:
    """(qpos address, mirrored partner's qpos address, sign) for every hinge of a left/right
    symmetric robot, from the joint names (``l_``/``left``, ``r_``/``right``) and the axes in the
    zero pose: the mirror image (y -> -y) of a turn about axis a is a turn by minus the angle about
    the mirrored axis, so a partner whose axis is the mirror of a gets -q and one whose axis is
    its negation gets +q. Hinges without a partner are left out."""
    d = mujoco.MjData(model)
    mujoco.mj_kinematics(model, d)
    hinge = int(mujoco.mjtJoint.mjJNT_HINGE)
    axes, names = {}, {}
    for j in range(model.njnt):
        if int(model.jnt_type[j]) == hinge:
            names[model.joint(j).name] = j
            axes[j] = d.xaxis[j] / np.linalg.norm(d.xaxis[j])
    flip = np.array([1.0, -1.0, 1.0])
    out = []
    for name, j in names.items():
        partner = names.get(_mirror_name(name))
        if partner is None:
            continue
        dot = float(axes[partner] @ (flip * axes[j]))
        if abs(abs(dot) - 1.0) > 1e-3:
            continue
        out.append((int(model.jnt_qposadr[j]), int(model.jnt_qposadr[partner]), -1.0 if dot > 0 else 1.0))
    return out


_SIDE_PREFIXES = (("l_", "r_"), ("left_", "right_"), ("L_", "R_"))
_SIDE_SUFFIXES = (("_l", "_r"), ("_left", "_right"))


def _mirror_name(name: str) -> str | None:
    """The left/right partner's name (``l_sho_roll`` -> ``r_sho_roll``), or None."""
    for a, b in _SIDE_PREFIXES:
        for x, y in ((a, b), (b, a)):
            if name.startswith(x):
                return y + name[len(x):]
    for a, b in _SIDE_SUFFIXES:
        for x, y in ((a, b), (b, a)):
            if name.endswith(x):
                return name[: -len(x)] + y
    for x, y in (("left", "right"), ("right", "left")):
        if x in name:
            return name.replace(x, y, 1)
    return None


def arm_qadr(robot) -> dict[str, np.ndarray]:
    """{"l": ..., "r": ...} qpos addresses of each arm's hinges, from the kinematic tree: the
    hinges between a wrist target's body and the lowest body the two wrists share (the torso)."""
    m = robot.model
    wrists = {s: _target(robot, f"{s}_wrist") for s in ("l", "r")}
    if any(t is None for t in wrists.values()):
        return {"l": np.zeros(0, int), "r": np.zeros(0, int)}
    chains = {s: _ancestors(m, body_of(m, t.frame, t.frame_type)) for s, t in wrists.items()}
    common = next(b for b in chains["l"] if b in chains["r"])
    out = {}
    for side, chain in chains.items():
        bodies = chain[:chain.index(common)]
        out[side] = np.asarray(sorted(int(m.jnt_qposadr[j]) for b in bodies
                                      for j in range(m.body_jntadr[b], m.body_jntadr[b] + m.body_jntnum[b])
                                      if int(m.jnt_type[j]) == int(mujoco.mjtJoint.mjJNT_HINGE)), int)
    return out


def _ancestors(m: mujoco.MjModel, body: int) -> list[int]:
    """[body, its parent, ..., world]."""
    out = [body]
    while body > 0:
        body = int(m.body_parentid[body])
        out.append(body)
    return out


def _target(robot, joint: str):
    return next((t for t in robot.config.targets if t.joint == joint), None)


class KeyPoseSolver:
    """Solves key frames of a clip for one robot (shares the IK solver's model, task and limits)."""

    def __init__(self, ik):
        self.ik = ik
        self.model = ik.model
        self.mirror = mirror_map(self.model)
        self.arms = arm_qadr(ik.robot)
        self._library: dict[str, np.ndarray] = {}

    # -- seeds ---------------------------------------------------------------------------------

    def mirrored_arm(self, q: np.ndarray, into: str) -> np.ndarray:
        """``q`` with the ``into`` arm ("l" or "r") set to the mirror image of the other arm."""
        out = q.copy()
        dest = set(self.arms.get(into, np.zeros(0, int)).tolist())
        for a, b, sign in self.mirror:
            if b in dest:
                out[b] = sign * q[a]
        return out

    def library_solution(self, name: str) -> np.ndarray:
        """(nq,) the robot's solution of the library pose ``name``, solved on first use."""
        if name not in self._library:
            from humotion.motion.poses import pose
            from humotion.retarget.targets import build_targets

            p = pose(name)[None].astype(np.float64)
            targets = build_targets(p, np.ones(p.shape[:2], bool), 25.0, self.ik.robot)
            self._library[name] = self.solve_from(targets, 0, self.ik.initial_q(targets))[0]
        return self._library[name]

    # -- solving -------------------------------------------------------------------------------

    def solve_from(self, targets, t: int, seed: np.ndarray,
                   given: np.ndarray | None = None) -> tuple[np.ndarray, float]:
        """The static IK solution of frame ``t`` of ``targets`` from ``seed`` (nq,) and its
        task residual without the posture term (inf when it ends in self-collision)."""
        ik = self.ik
        task = self._task(targets, t, given)
        conf = ik.configuration
        conf.update(self._placed(seed, targets, t))
        # In playback the weight stays over the feet the key stands on: the IK's CoM centring
        # and its support limit, as in the tracking.
        ik.centre_task.feet = ik._support.feet = tuple(int(s) for s in np.flatnonzero(targets.contacts[t]))
        ik.centre_task.target = None  # the centre of those feet
        tasks = ik.tasks(task)
        limits = ik.base_limits + ([ik._support] if ik.options.playback else [])
        residual, reach, current = np.inf, SEED_STEP_MAX, objective(conf, tasks)[0]
        hinges = slice(6, None) if ik.robot.has_free_joint else slice(None)
        for it in range(SEED_ITERATIONS):
            q0 = conf.q.copy()
            try:
                v = mink.solve_ik(conf, tasks, SEED_DT, "daqp", damping=SEED_DAMPING, limits=limits)
            except mink.NoSolutionFound:
                break
            # A full Gauss-Newton step from far off the key (an arm from overhead to the hips;
            # the H1's bent zero-pose elbows; its 1-DoF ankles that cannot put the soles both
            # flat and where a narrower human stood) overshoots: uncapped, the H1's residual
            # went 148 -> 881 -> 10743 with its soles 20 cm off. No joint turns more than
            # ``reach`` a step; a step that raises the objective is taken back, ``reach`` halved.
            largest = float(np.abs(v[hinges]).max(initial=0.0)) * SEED_DT
            if largest > reach:
                v = v * (reach / largest)
            conf.integrate_inplace(v, SEED_DT)
            for _ in range(SEED_HALVINGS):
                # A long step crosses a configured pair's gap its linearised limit did not see
                # coming (the H1's hanging forearms into its hips: every seed of its stand ended
                # in self-collision and the keys were solved from the least bad): shorter.
                if not ik._penetrating(conf):
                    break
                conf.update(q0)
                v = v * 0.5
                conf.integrate_inplace(v, SEED_DT)
            stepped, own = objective(conf, tasks)
            if stepped > current:
                conf.update(q0)
                reach *= 0.5
                if reach < SEED_STEP_MIN:
                    break
                continue
            current, reach = stepped, min(reach * 1.5, SEED_STEP_MAX)
            previous, residual = residual, own
            if it > 2 and previous - residual < CONVERGED * previous:
                break
        return conf.q.copy(), self._residual(conf, task, len(targets.frames))

    def _residual(self, conf, task, num_frames: int) -> float:
        """Task residual of ``conf`` over ``num_frames`` frames of ``task`` (inf in self-collision)."""
        if self.ik._penetrating(conf):
            return np.inf
        _, err, _ = task.compute_qp_residual(conf)
        rows = 6 * num_frames  # the posture rows are left out: reaching the key is what counts
        return float(err[:rows] @ err[:rows])

    def solve(self, targets, frames: np.ndarray, human: np.ndarray | None = None,
              hint: KeyPoses | None = None, given: np.ndarray | None = None) -> KeyPoses:
        """Solve every key frame of ``targets``.

        Args:
            targets: the clip's IK targets (:func:`humotion.retarget.targets.build_targets`).
            frames: (K,) key frame indices.
            human: (T, 21, 3) the human positions the targets came from (to pick the nearest
                library pose); None skips the library seed.
            hint: these keys solved for another motion through the same keyframes: each key's
                solution there is its only seed (the other motion met the same keys).
            given: (T, 21) the joints each key gives (the keyframe file's); a limb a key gives
                in part weighs the joints it leaves out less (:data:`UNGIVEN_WEIGHT`). None:
                every joint as the targets have it.
        Returns:
            KeyPoses.
        """
        frames = np.asarray(frames, int)
        given = None if given is None else np.asarray(given, bool)
        stand = self.ik.posture_q
        qs, seeds, residuals, alternatives = [], [], [], []
        prev = None
        use_hint = hint is not None and np.array_equal(hint.frames, frames)
        for k, t in enumerate(frames):
            if use_hint:
                q, r = self.solve_from(targets, int(t), hint.qpos[k], None if given is None else given[t])
                qs.append(q)
                residuals.append(r)
                seeds.append(f"hint ({hint.seeds[k]})")
                prev = q
                continue
            cands = [("stand", stand)]
            if prev is not None:
                cands += [("previous key", prev), ("previous key, right arm mirroring the left", self.mirrored_arm(prev, "r")),
                          ("previous key, left arm mirroring the right", self.mirrored_arm(prev, "l"))]
            if human is not None:
                name, q_lib = self._nearest_library(human[t])
                cands.append((f"library pose {name}", q_lib))
            key_given = None if given is None else given[t]
            solved = [(name, *self.solve_from(targets, int(t), seed, key_given)) for name, seed in cands]
            ranked = self._ranked(solved, stand if prev is None else prev, from_key=prev is not None)
            name, q, r = ranked[0]
            alternatives.append(ranked)
            residuals.append(r)
            qs.append(q)
            seeds.append(name)
            prev = q
        if alternatives:
            self._clear_ways(qs, seeds, residuals, alternatives)
        return KeyPoses(frames, np.array(qs).reshape(len(frames), self.model.nq), seeds, np.array(residuals))

    def _clear_ways(self, qs: list, seeds: list, residuals: list, alternatives: list) -> None:
        """Where the straight joint-space way from one key's solution to the next passes through
        the body, take another solution of one of the two keys (of those that reach it as well)
        whose ways to both neighbours are clear. Keys are chosen one after the other, so a stand
        reached from a T-pose keeps the T-pose's wrist, with the hand tucked against the hip,
        and the next key's reach forward then takes the hand through the hip (in place)."""
        K = len(qs)
        for k in range(K - 1):
            if self.way_clear(qs[k], qs[k + 1]):
                continue
            for i in (k, k + 1):
                clear = [(name, q, r) for name, q, r in alternatives[i]
                         if (i == 0 or self.way_clear(qs[i - 1], q)) and (i == K - 1 or self.way_clear(q, qs[i + 1]))]
                if clear:
                    seeds[i], qs[i], residuals[i] = clear[0]
                    break

    def _ranked(self, solved: list, previous: np.ndarray, from_key: bool = False) -> list:
        """The solutions that reach the key (task residual within ``TIE`` of the best), best
        first: the least joint motion from ``previous`` (of two shoulder branches that put the
        hand on the key, the one the arm is already on). A solution in self-collision is taken
        only when every seed ends in one. ``from_key``: ``previous`` is the last key's solution,
        and those whose straight joint-space way from it is free of self-collision come first
        (the tracking eases along that way; a hand cannot come through the hip to a solution on
        its far side)."""
        ok = [s for s in solved if np.isfinite(s[2])] or [(n, q, r) for n, q, r in solved]
        best = min(r for _, _, r in ok)
        near = [s for s in ok if s[2] <= best * (1.0 + TIE_RELATIVE) + TIE_ABSOLUTE]
        qadr = self.ik.hinge_qadr
        near.sort(key=lambda s: float(np.sum((s[1][qadr] - previous[qadr]) ** 2)))
        if from_key:
            near.sort(key=lambda s: not self.way_clear(previous, s[1]))  # stable: nearest first within each
        return near

    def way_clear(self, q0: np.ndarray, q1: np.ndarray, steps: int = 16) -> bool:
        """True when no configured self-collision pair overlaps along the straight joint-space
        way from ``q0`` to ``q1`` (hinges; ``steps`` points, the ends excluded)."""
        conf, qadr = self.ik.configuration, self.ik.hinge_qadr
        q = np.array(q1, float)
        for u in np.linspace(0.0, 1.0, steps + 2)[1:-1]:
            q[qadr] = q0[qadr] + u * (q1[qadr] - q0[qadr])
            conf.update(q)
            if self.ik._penetrating(conf):
                return False
        return True

    def _nearest_library(self, human_t: np.ndarray) -> tuple[str, np.ndarray]:
        """The library pose closest to ``human_t`` (21, 3) in arm and leg directions."""
        J = CANONICAL_INDEX
        limbs = [("l_shoulder", "l_wrist"), ("r_shoulder", "r_wrist"), ("l_shoulder", "l_elbow"),
                 ("r_shoulder", "r_elbow"), ("pelvis", "head"), ("l_hip", "l_ankle"), ("r_hip", "r_ankle")]

        def dirs(p):
            v = np.array([p[J[b]] - p[J[a]] for a, b in limbs])
            return v / np.maximum(np.linalg.norm(v, axis=1, keepdims=True), 1e-9)

        from humotion.motion.poses import pose, pose_names

        d = dirs(human_t)
        names = pose_names()
        name = names[int(np.argmin([float(np.sum((dirs(pose(n)) - d) ** 2)) for n in names]))]
        return name, self.library_solution(name)

    def _task(self, targets, t: int, given: np.ndarray | None = None):
        """The IK's stacked task set to frame ``t``: planted feet weigh as much as pins; in a
        limb the key gives only in part (a wrist), the joints it leaves out weigh
        :data:`UNGIVEN_WEIGHT` (``given``: (21,) the joints the key gives; None: all weigh as set)."""
        ik = self.ik
        task = ik.stacked_task(targets)
        for k, fr in enumerate(targets.frames):
            task.pos_target[k] = fr.pose[t, 4:]
            task.rot_target[k] = _rot(fr.pose[t, :4])
            if given is not None and _left_out(fr.joint, given):
                task.cost[k] *= UNGIVEN_WEIGHT
        K = len(targets.frames)
        for s, k in enumerate((K - 2, K - 1)):
            if targets.contacts[t, s]:
                task.cost[k] *= np.array([1, 1, 4, 2, 2, 1]) * 20.0
        return task

    def _placed(self, seed: np.ndarray, targets, t: int) -> np.ndarray:
        """``seed``'s joint angles with its base at the key's root target (position and yaw)."""
        q = np.asarray(seed, float).copy()
        if self.ik.robot.has_free_joint:
            q[:7] = self.ik.initial_q(_one_frame(targets, t))[:7]
        return q


def _left_out(joint: str, given: np.ndarray) -> bool:
    """Whether a key that gives ``given`` (21,) leaves ``joint`` out of a limb it gives in part."""
    for limb in KEY_LIMBS:
        if joint in limb:
            return not given[CANONICAL_INDEX[joint]] and any(given[CANONICAL_INDEX[j]] for j in limb)
    return False


def _rot(quat: np.ndarray) -> np.ndarray:
    from humotion.motion.rotations import matrix_from_quat

    return matrix_from_quat(np.asarray(quat)[None])[0]


def _one_frame(targets, t: int):
    from humotion.retarget.targets import Frame, Targets

    frames = [Frame(f.name, f.kind, f.joint, f.position_weight, f.orientation_weight, f.pose[t:t + 1])
              for f in targets.frames]
    return Targets(frames, targets.contacts[t:t + 1], targets.scale_info, targets.human[t:t + 1])


def _eased(frames: np.ndarray, num_frames: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(i, j, u), each (T,): the keys before and after each frame and the smoothstep from one to
    the other (0 at key i, 1 at key j: at rest at each key); held before the first key and after
    the last (i = j, u = 0)."""
    f = np.asarray(frames, int)
    t = np.arange(num_frames)
    i = np.clip(np.searchsorted(f, t, side="right") - 1, 0, len(f) - 1)
    j = np.minimum(i + 1, len(f) - 1)
    u = np.clip((t - f[i]) / np.maximum(f[j] - f[i], 1), 0.0, 1.0)
    return i, j, np.where(j == i, 0.0, u * u * (3.0 - 2.0 * u))


def reference_posture(keys: KeyPoses, num_frames: int, qadr: np.ndarray) -> np.ndarray:
    """(T, nq) posture reference: the key solutions' hinge angles (``qadr``) eased in joint
    space from one key to the next (:func:`_eased`). Other columns are copied from the key
    before."""
    i, j, u = _eased(keys.frames, num_frames)
    ref = keys.qpos[i].copy()
    ref[:, qadr] += u[:, None] * (keys.qpos[j][:, qadr] - keys.qpos[i][:, qadr])
    return ref


def reference_com(keys: KeyPoses, num_frames: int, model: mujoco.MjModel, root: int) -> np.ndarray:
    """(T, 2) ground projection of the centre of mass (of body ``root``'s subtree) eased from
    each key solution's to the next's (:func:`_eased`).

    The tracking pulls the CoM along this path: each key's solution stands balanced, and between
    two keys the weight moves from one stance to the other, whatever the limbs do on the way
    (an arm held back by its elbow limit no longer leans the whole body to the heel edge)."""
    d = mujoco.MjData(model)
    com = np.empty((len(keys.frames), 2))
    for k, q in enumerate(keys.qpos):
        d.qpos[:] = q
        mujoco.mj_kinematics(model, d)
        mujoco.mj_comPos(model, d)
        com[k] = d.subtree_com[root, :2]
    i, j, u = _eased(keys.frames, num_frames)
    return com[i] + u[:, None] * (com[j] - com[i])
