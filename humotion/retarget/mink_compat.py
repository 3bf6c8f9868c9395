"""The one module that reaches into mink's private API (mink 1.3), so a mink upgrade breaks here,
loudly, and nowhere else.

:mod:`humotion.retarget.limits` builds its collision limit on
:class:`mink.CollisionAvoidanceLimit`'s broadphase partition of the geom pairs and reads
:class:`mink.ConfigurationLimit`'s limited ball joints; neither is public. :func:`problems` lists
what an installed mink lacks of it (``tests/retarget/test_mink_compat.py`` fails on any), and the
accessors raise :class:`~humotion.errors.RetargetError` naming the mink version and the missing
piece instead of an AttributeError deep in an IK solve.
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass

import mink
import mujoco
import numpy as np

from humotion.errors import RetargetError

SUPPORTED = "mink>=1.3,<1.4"
# Set on a CollisionAvoidanceLimit by its private _init_broadphase(model).
BROADPHASE_ATTRS = ("_ss_idx", "_ss_g1", "_ss_g2", "_ss_rsum", "_pg_idx", "_pg_plane", "_pg_other",
                    "_pg_rother", "_keep_idx")
_PROBE_XML = """<mujoco><worldbody><geom name="floor" type="plane" size="1 1 .1"/>
<body pos="0 0 1"><freejoint/><geom name="a" size=".1"/>
<body pos="0 0 .3"><joint type="ball" range="0 1" limited="true"/><geom name="b" size=".1"/>
<body pos="0 0 .3"><joint name="h" range="-1 1"/><geom name="c" size=".1"/></body></body></body>
</worldbody></mujoco>"""
PROBE_PAIRS = [(["floor", "a"], ["c"])]  # a plane-geom and a sphere-sphere pair of the probe model


@dataclass(frozen=True)
class Broadphase:
    """mink's partition of a limit's geom pairs (indices into its ``geom_id_pairs``): sphere-sphere
    pairs (``ss_*``: geoms, summed bounding radii), plane-geom pairs (``pg_*``: the plane, the
    other geom, its bounding radius) and pairs never culled (``keep_idx``). All 1-D arrays."""

    ss_idx: np.ndarray
    ss_g1: np.ndarray
    ss_g2: np.ndarray
    ss_rsum: np.ndarray
    pg_idx: np.ndarray
    pg_plane: np.ndarray
    pg_other: np.ndarray
    pg_rother: np.ndarray
    keep_idx: np.ndarray


def _incompatible(what: str) -> RetargetError:
    return RetargetError(f"mink {getattr(mink, '__version__', '?')} is incompatible with humotion.retarget.limits "
                         f"({what}); install {SUPPORTED}, or port humotion/retarget/mink_compat.py")


def geom_id_pairs(model: mujoco.MjModel, geom_pairs) -> list[tuple[int, int]]:
    """Sorted (geom1, geom2) ids mink keeps of ``geom_pairs`` (groups of geom names or ids): no
    pair within one weld or across a parent and child body, and contype / conaffinity honoured."""
    probe = mink.CollisionAvoidanceLimit(model, geom_pairs, broadphase=False)
    try:
        return sorted(probe.geom_id_pairs)
    except AttributeError:
        raise _incompatible("CollisionAvoidanceLimit has no geom_id_pairs") from None


def broadphase(limit: mink.CollisionAvoidanceLimit, model: mujoco.MjModel) -> Broadphase:
    """Partition ``limit.geom_id_pairs`` with mink's own broadphase set-up."""
    try:
        limit._init_broadphase(model)
        return Broadphase(*(getattr(limit, a) for a in BROADPHASE_ATTRS))
    except AttributeError as e:
        raise _incompatible(f"CollisionAvoidanceLimit broadphase: {e}") from None


def ball_qposadr(limit: mink.ConfigurationLimit) -> np.ndarray:
    """(n_ball,) qpos addresses of the limited ball joints whose angle rows mink's
    ConfigurationLimit appends last to its inequalities."""
    try:
        return limit._ball_qposadr
    except AttributeError:
        raise _incompatible("ConfigurationLimit has no _ball_qposadr") from None


def probe_model() -> mujoco.MjModel:
    """A floor and a three-body chain (free, ball, hinge joints) for checking mink against."""
    return mujoco.MjModel.from_xml_string(_PROBE_XML)


def problems() -> list[str]:
    """What the installed mink lacks of the private API above (empty: compatible)."""
    out = []
    params = inspect.signature(mink.CollisionAvoidanceLimit.__init__).parameters
    for name in ("geom_pairs", "collision_detection_distance", "broadphase"):
        if name not in params:
            out.append(f"CollisionAvoidanceLimit() takes no {name}=")
    if not callable(getattr(mink.CollisionAvoidanceLimit, "_init_broadphase", None)):
        out.append("CollisionAvoidanceLimit has no _init_broadphase(model)")
    model = probe_model()
    for check in (lambda: geom_id_pairs(model, PROBE_PAIRS),
                  lambda: broadphase(mink.CollisionAvoidanceLimit(model, PROBE_PAIRS), model),
                  lambda: ball_qposadr(mink.ConfigurationLimit(model))):
        try:
            check()
        except (RetargetError, TypeError) as e:
            out.append(str(e))
    limit = mink.ConfigurationLimit(model)
    out += [f"ConfigurationLimit has no {a}" for a in ("indices", "lower", "upper", "gain") if not hasattr(limit, a)]
    return out
