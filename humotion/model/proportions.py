"""Fitting a partial motion's body to the model's, and the model's output back to the user's.

A model learns the proportions of its training performers: the Bandai sets' shoulder joints sit
0.20 m apart where the keyframe library's stand (:mod:`humotion.motion.poses`) puts them 0.36 m
apart, and its head 0.64 m above the pelvis where the data's is 0.48. Keys written for another
body are out of the model's distribution: from the library's stand as its first key the v2 CVAE
walked its pelvis 0.46 m forward during a raised hand (0.03 m from the same stand on the data's
bones), and the robot fell.

:class:`BodyFit` carries a partial motion onto the model's bone lengths (each given joint moved
along its bones' directions from its nearest given ancestor, the pelvis scaled about the floor
by the legs' ratio) and the model's output back onto the user's (forward kinematics with the
user's lengths); :meth:`MotionModel.sample <humotion.model.sampling.MotionModel.sample>` then
blends the given entries back in. Lengths are those of the canonical skeleton's bones
``j -> parent(j)`` (index ``j``; 0 for the pelvis).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from humotion.model.kinematics import bone_lengths
from humotion.motion.canonical import CANONICAL, CANONICAL_JOINTS

PARENTS = np.asarray(CANONICAL.parents)
LEG = [CANONICAL_JOINTS.index(n) for n in ("l_knee", "l_ankle", "r_knee", "r_ankle")]
# A keyframe that overrides a library pose's wrist leaves the pose's elbow given: the bone
# between them is then no bone (the cheer's raised wrists 1 m from hanging elbows). The user's
# lengths are the lower quartile over the frames (such keys lengthen a bone far more often than
# they shorten it), and a joint is placed from the nearest given ancestor it is within REACH
# times the chain's length of.
USER_QUANTILE = 25.0
REACH = 1.2


def known_lengths(positions: np.ndarray, mask: np.ndarray, quantile: float = 50.0) -> np.ndarray:
    """(J,) length of each bone ``j -> parent(j)`` over the frames where both ends are given (the
    ``quantile`` of them, the median by default); NaN for a bone never given whole (and for the
    pelvis). positions: (..., T, J, 3), mask: (..., T, J) bool."""
    lengths = bone_lengths(positions.reshape(-1, *positions.shape[-2:]))
    m = mask.reshape(-1, mask.shape[-1])
    out = np.full(len(PARENTS), np.nan)
    for j in range(1, len(PARENTS)):
        both = m[:, j] & m[:, PARENTS[j]]
        if both.any():
            out[j] = float(np.percentile(lengths[both, j - 1], quantile))
    return out


def window_lengths(positions: np.ndarray, mask: np.ndarray, reference: np.ndarray | None) -> np.ndarray:
    """(J,) the bone lengths a window's synthesized frames take: those its given entries give
    whole (:func:`known_lengths`, their lower quartile as :class:`BodyFit` takes a user's: a key
    that overrides a pose's wrist lengthens the forearm in that frame), the rest from
    ``reference`` (the training data's, (J,) or None) scaled by the median ratio of the given ones
    to it; NaN where neither tells. positions: (T, J, 3), mask: (T, J)."""
    out = known_lengths(positions, mask, USER_QUANTILE)
    if reference is None:
        return out
    ref = np.asarray(reference, np.float64)
    both = np.isfinite(out) & (ref > 1e-6)
    scale = float(np.median(out[both] / ref[both])) if both.any() else 1.0
    return np.where(np.isfinite(out), out, np.where(ref > 1e-6, ref * scale, np.nan))


def reference_lengths(positions: np.ndarray, known: np.ndarray) -> list[float]:
    """The training windows' bone lengths (:func:`known_lengths`; positions (N, T, J, 3), known
    (N, T, J)) as a checkpoint stores them: a list of J floats, 0 for the pelvis and for a bone
    the data never gives whole."""
    out = np.nan_to_num(known_lengths(positions, known), nan=0.0)
    out[0] = 0.0
    return [float(x) for x in out]


def _ancestors(j: int) -> list[int]:
    out = []
    while PARENTS[j] >= 0:
        j = int(PARENTS[j])
        out.append(j)
    return out


def _chains() -> dict[int, dict[int, list[int]]]:
    """ancestor -> joint -> the bones (child indices) from the ancestor down to the joint."""
    out: dict[int, dict[int, list[int]]] = {}
    for j in range(len(PARENTS)):
        k, bones = j, []
        for a in _ancestors(j):
            bones.append(k)
            k = a
            out.setdefault(a, {})[j] = list(bones)
    return out


CHAINS = _chains()


def _interpolated(track: np.ndarray, given: np.ndarray) -> np.ndarray:
    """(T, 3) ``track`` linearly interpolated through its ``given`` (T,) frames, held outside."""
    t = np.arange(len(track))
    g = np.flatnonzero(given)
    return np.stack([np.interp(t, g, track[g, k]) for k in range(3)], axis=1)


@dataclass(frozen=True)
class BodyFit:
    """The map between a user's body (``user`` lengths) and a model's (``model`` lengths).

    Attributes:
        user, model: (J,) bone lengths (index j: the bone j -> parent(j); 0 for the pelvis).
        origin: (3,) the floor point under the first given pelvis, the centre of the pelvis's
            scaling.
        leg_ratio: model / user leg length (thighs and shins), the pelvis's scale about ``origin``.
    """

    user: np.ndarray
    model: np.ndarray
    origin: np.ndarray
    leg_ratio: float

    @classmethod
    def between(cls, positions: np.ndarray, mask: np.ndarray, model: np.ndarray) -> "BodyFit | None":
        """The fit of a partial motion (positions (T, J, 3), mask (T, J)) to ``model`` (J,)
        lengths; None where there is nothing to fit (no pelvis given, no bone given whole). A
        bone the partial never gives whole keeps the median ratio of those it gives."""
        if not mask[:, 0].any():
            return None
        user = known_lengths(positions, mask, USER_QUANTILE)
        model = np.asarray(model, np.float64)
        ok = np.isfinite(user) & (user > 1e-6) & (model > 1e-6)
        ok[0] = False
        if not ok.any():
            return None
        typical = float(np.median(model[ok] / user[ok]))
        user = np.where(ok, user, model / typical)  # a bone the data lacks (model 0) stays 0: kept as drawn
        user[0] = 0.0
        model = model.copy()
        model[0] = 0.0
        legs = user[LEG].sum()
        first = positions[int(np.flatnonzero(mask[:, 0])[0]), 0].astype(np.float64)
        return cls(user, model, np.array([first[0], first[1], 0.0]),
                   float(model[LEG].sum() / legs) if legs > 1e-6 and model[LEG].sum() > 1e-6 else typical)

    def _chain(self, a: int, j: int) -> tuple[float, float]:
        """(user, model) length of the chain from ancestor ``a`` down to ``j``."""
        chain = CHAINS[a][j]
        return float(self.user[chain].sum()), float(self.model[chain].sum())

    def _chain_ratio(self, a: int, j: int) -> float:
        """model / user length of the chain from ancestor ``a`` down to ``j``."""
        user, model = self._chain(a, j)
        return model / user if user > 1e-6 else 1.0

    def to_model(self, positions: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """(T, J, 3) the given entries of ``positions`` on the model's body (others 0): each
        given joint placed from its nearest given ancestor in its frame that it is within
        :data:`REACH` chain lengths of (else from the pelvis, interpolated in time) along the
        user's direction, at the model's chain length."""
        p = positions.astype(np.float64)
        out = np.zeros_like(p)
        pelvis = _interpolated(p[:, 0], mask[:, 0])
        pelvis_m = self.origin + (pelvis - self.origin) * self.leg_ratio
        out[:, 0] = np.where(mask[:, :1], pelvis_m, 0.0)
        for j in range(1, p.shape[1]):  # canonical joints are in topological order
            todo = mask[:, j].copy()
            for a in _ancestors(j):
                reach = REACH * self._chain(a, j)[0]
                sel = todo & mask[:, a] & (np.linalg.norm(p[:, j] - p[:, a], axis=-1) <= reach)
                out[sel, j] = out[sel, a] + (p[sel, j] - p[sel, a]) * self._chain_ratio(a, j)
                todo &= ~sel
            out[todo, j] = pelvis_m[todo] + (p[todo, j] - pelvis[todo]) * self._chain_ratio(0, j)
        return np.where(mask[..., None], out, 0.0).astype(np.float32)

    def to_user(self, positions: np.ndarray) -> np.ndarray:
        """(..., T, J, 3) complete motions on the model's body -> the user's: the pelvis scaled
        back about the origin, then each bone along its direction at the user's length."""
        p = np.asarray(positions, np.float32)
        out = np.empty_like(p)
        out[..., 0, :] = self.origin + (p[..., 0, :] - self.origin) / self.leg_ratio
        scale = np.where(self.model > 1e-6, self.user / np.maximum(self.model, 1e-6), 1.0).astype(np.float32)
        bones = (p[..., 1:, :] - p[..., PARENTS[1:], :]) * scale[1:, None]
        for j in range(1, p.shape[-2]):
            out[..., j, :] = out[..., PARENTS[j], :] + bones[..., j - 1, :]
        return out
