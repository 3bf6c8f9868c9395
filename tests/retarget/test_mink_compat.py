"""The installed mink has every private piece humotion.retarget.limits relies on; an incompatible
one fails here with what is missing, and the accessors raise a RetargetError that says so."""

import mink
import numpy as np
import pytest

from humotion.errors import RetargetError
from humotion.retarget import mink_compat


def test_installed_mink_has_the_private_api_limits_uses():
    missing = mink_compat.problems()
    assert not missing, (f"mink {mink.__version__} lacks what humotion/retarget/mink_compat.py relies on: "
                         + "; ".join(missing) + f". Pin {mink_compat.SUPPORTED} or port mink_compat.py.")


def test_broadphase_partitions_every_pair_once_with_its_geoms():
    model = mink_compat.probe_model()
    limit = mink.CollisionAvoidanceLimit(model, mink_compat.PROBE_PAIRS)
    pairs = limit.geom_id_pairs
    assert sorted(pairs) == mink_compat.geom_id_pairs(model, mink_compat.PROBE_PAIRS)
    bp = mink_compat.broadphase(limit, model)
    idx = np.concatenate([bp.ss_idx, bp.pg_idx, bp.keep_idx])
    assert sorted(idx.tolist()) == list(range(len(pairs)))
    assert len(bp.ss_idx) == 1 and len(bp.pg_idx) == 1  # the probe has one pair of each kind
    assert {pairs[bp.ss_idx[0]]} == {(int(bp.ss_g1[0]), int(bp.ss_g2[0]))}
    assert bp.ss_rsum[0] == pytest.approx(model.geom_rbound[bp.ss_g1[0]] + model.geom_rbound[bp.ss_g2[0]])
    assert model.geom(int(bp.pg_plane[0])).name == "floor"
    assert bp.pg_rother[0] == pytest.approx(model.geom_rbound[bp.pg_other[0]])


def test_ball_qposadr_is_the_limited_ball_joint():
    model = mink_compat.probe_model()
    np.testing.assert_array_equal(mink_compat.ball_qposadr(mink.ConfigurationLimit(model)), [7])


def test_a_limit_without_the_private_api_raises_a_clear_error():
    model = mink_compat.probe_model()
    with pytest.raises(RetargetError, match=r"mink .* is incompatible .*_init_broadphase.*install mink>=1.3,<1.4"):
        mink_compat.broadphase(mink.VelocityLimit(model), model)
    with pytest.raises(RetargetError, match="_ball_qposadr"):
        mink_compat.ball_qposadr(mink.VelocityLimit(model))


def test_no_other_module_reaches_into_mink_privately():
    from pathlib import Path

    import humotion

    private = ("_init_broadphase", "_ball_qposadr") + tuple("self." + a + " " for a in mink_compat.BROADPHASE_ATTRS)
    root = Path(humotion.__file__).parent
    offenders = [f"{p.relative_to(root)}: {name}" for p in root.rglob("*.py") if p.name != "mink_compat.py"
                 for name in private if name in p.read_text(encoding="utf-8")]
    assert not offenders, f"mink's private API used outside humotion/retarget/mink_compat.py: {offenders}"
