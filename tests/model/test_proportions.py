import numpy as np
import pytest

from humotion.model.proportions import PARENTS, BodyFit, known_lengths, reference_lengths
from humotion.motion.canonical import CANONICAL_JOINTS
from humotion.motion.poses import pose

J = len(PARENTS)
WRIST = CANONICAL_JOINTS.index("l_wrist")


def _stand(T: int = 10) -> np.ndarray:
    p = np.repeat(pose("stand")[None].astype(np.float64), T, axis=0)
    p[:, :, 0] += np.linspace(0.0, 0.3, T)[:, None]  # a few steps forward
    return p


def _lengths(p: np.ndarray) -> np.ndarray:
    return known_lengths(p, np.ones(p.shape[:-1], bool))


def test_a_body_that_is_the_models_own_is_left_as_it_is():
    p = _stand()
    mask = np.ones(p.shape[:2], bool)
    fit = BodyFit.between(p, mask, _lengths(p))
    assert fit is not None and abs(fit.leg_ratio - 1.0) < 1e-9
    assert np.allclose(fit.to_model(p, mask), p, atol=1e-5)
    assert np.allclose(fit.to_user(p), p, atol=1e-5)


def test_a_larger_body_is_carried_onto_the_models_bones_and_back():
    p = _stand()
    mask = np.ones(p.shape[:2], bool)
    model = _lengths(p) / 1.25
    fit = BodyFit.between(p, mask, model)
    on_model = fit.to_model(p, mask)
    assert np.allclose(_lengths(on_model)[1:], model[1:], rtol=1e-4)
    # The pelvis is scaled about the floor under where it starts: the feet stay on the floor.
    assert np.allclose(on_model[:, 0, 2], p[:, 0, 2] / 1.25, atol=1e-5)
    assert abs(on_model[:, :, 2].min() - p[:, :, 2].min() / 1.25) < 1e-5
    assert np.allclose(fit.to_user(on_model), p, atol=1e-4)


def test_a_joint_given_alone_is_placed_from_the_pelvis_at_the_chain_ratio():
    """A wrist key with nothing else in its frame (a keyframe file's raised hand): placed from
    the pelvis, interpolated between the frames that give it, at the model's chain length."""
    p = _stand(5)
    mask = np.ones(p.shape[:2], bool)
    mask[2] = False
    mask[2, WRIST] = True
    p[2, WRIST] = p[2, 0] + [0.05, 0.25, 0.96]
    model = _lengths(p) * 0.8
    fit = BodyFit.between(p, mask, model)
    out = fit.to_model(p, mask)
    pelvis = (p[1, 0] + p[3, 0]) / 2
    pelvis_m = fit.origin + (pelvis - fit.origin) * 0.8
    assert np.allclose(out[2, WRIST], pelvis_m + (p[2, WRIST] - pelvis) * 0.8, atol=1e-5)
    assert not out[2, 0].any() and not out[2, 1].any()  # what is not given stays empty


def test_nothing_to_fit_without_a_pelvis_or_a_whole_bone():
    p = _stand(3)
    mask = np.ones(p.shape[:2], bool)
    mask[:, 0] = False
    assert BodyFit.between(p, mask, _lengths(p)) is None
    only = np.zeros_like(mask)
    only[:, 0] = True
    assert BodyFit.between(p, only, _lengths(p)) is None


def test_a_bone_the_data_lacks_is_kept_as_drawn():
    """The Bandai sets have no hand joints: a length of 0 in the data must not fold the hand
    onto the wrist when the draw is carried back."""
    p = _stand(4)
    mask = np.ones(p.shape[:2], bool)
    model = _lengths(p)
    hand = CANONICAL_JOINTS.index("l_hand")
    model[hand] = 0.0
    back = BodyFit.between(p, mask, model).to_user(p)
    assert np.allclose(back[:, hand] - back[:, WRIST], p[:, hand] - p[:, WRIST], atol=1e-5)


def test_reference_lengths_are_a_list_with_zeros_where_nothing_is_known():
    p = _stand(4)[None]
    known = np.ones(p.shape[:-1], bool)
    known[..., CANONICAL_JOINTS.index("r_hand")] = False
    ref = reference_lengths(p, known)
    assert isinstance(ref, list) and len(ref) == J and ref[0] == 0.0
    assert ref[CANONICAL_JOINTS.index("r_hand")] == 0.0 and ref[WRIST] == pytest.approx(_lengths(p[0])[WRIST])


def test_window_lengths_take_the_given_bones_and_scale_the_reference_for_the_rest():
    """A window whose given frames give every bone but the forearms: those are measured, the
    forearms are the reference's scaled by the median ratio of the measured ones (here 1.1)."""
    from humotion.model.kinematics import bone_lengths
    from humotion.model.proportions import window_lengths

    p = _stand(4)
    mask = np.ones(p.shape[:2], bool)
    forearms = [CANONICAL_JOINTS.index(n) for n in ("l_wrist", "r_wrist")]
    mask[:, forearms] = False
    truth = np.concatenate([[0.0], bone_lengths(p[0])])
    reference = truth / 1.1
    got = window_lengths(p, mask, reference)
    assert np.isnan(got[0])
    measured = [j for j in range(1, len(truth)) if mask[0, j] and mask[0, PARENTS[j]]]
    assert np.allclose(got[measured], truth[measured], atol=1e-6)
    assert np.allclose(got[forearms], truth[forearms], rtol=1e-4)
    assert np.isnan(window_lengths(p, mask, None)[forearms]).all()
