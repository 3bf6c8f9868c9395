"""FloorClearance: the closed-form clearances agree with mj_geomDistance for every shape."""

import mujoco
import numpy as np
import pytest

from humotion.retarget.floor import FloorClearance

SHAPES = """
<mujoco>
  <worldbody>
    <geom name="floor" type="plane" size="0 0 0.05"/>
    <body name="b" pos="0 0 0.3">
      <freejoint/>
      <geom name="sphere" type="sphere" size="0.03" pos="0.1 0 0"/>
      <geom name="capsule" type="capsule" size="0.02 0.06" pos="-0.1 0 0" euler="0.4 0.3 0"/>
      <geom name="cylinder" type="cylinder" size="0.04 0.05" pos="0 0.1 0" euler="0.2 -0.7 0.1"/>
      <geom name="box" type="box" size="0.05 0.03 0.02" pos="0 -0.1 0" euler="0.3 0.2 0.9"/>
      <geom name="ellipsoid" type="ellipsoid" size="0.05 0.03 0.02" pos="0 0 0.1"/>
    </body>
  </worldbody>
</mujoco>
"""


@pytest.fixture(scope="module")
def shapes():
    m = mujoco.MjModel.from_xml_string(SHAPES)
    geoms = [m.geom(n).id for n in ("sphere", "capsule", "cylinder", "box", "ellipsoid")]
    return m, FloorClearance(m, geoms, m.geom("floor").id)


def _random_pose(m, d, rng):
    d.qpos[:3] = [0.0, 0.0, rng.uniform(-0.05, 0.3)]
    q = rng.normal(size=4)
    d.qpos[3:7] = q / np.linalg.norm(q)
    mujoco.mj_kinematics(m, d)


def test_closed_form_matches_geom_distance_above_and_below_the_floor(shapes):
    m, fc = shapes
    d = mujoco.MjData(m)
    rng = np.random.default_rng(0)
    ft = np.empty(6)
    below = 0
    for _ in range(200):
        _random_pose(m, d, rng)
        z = fc(d)
        for k, g in enumerate(fc.geoms):
            ref = mujoco.mj_geomDistance(m, d, int(g), fc.floor, 1.0, ft)
            assert z[k] == pytest.approx(ref, abs=1e-6), m.geom(g).name
            below += ref < 0
    assert below > 50  # the check covered penetrating poses too


def test_frames_are_evaluated_at_once_and_other_shapes_are_left_to_the_caller(shapes):
    m, fc = shapes
    d = mujoco.MjData(m)
    rng = np.random.default_rng(1)
    xpos, xmat, ref = [], [], []
    for _ in range(5):
        _random_pose(m, d, rng)
        xpos.append(d.geom_xpos[fc.geoms].copy())
        xmat.append(d.geom_xmat[fc.geoms].copy())
        ref.append(fc(d))
    z = fc.closed_form(np.array(xpos), np.array(xmat))
    assert z.shape == (5, 5)
    assert list(fc.other) == [4]  # the ellipsoid has no closed form
    assert np.isnan(z[:, 4]).all()
    np.testing.assert_allclose(z[:, :4], np.array(ref)[:, :4], atol=1e-12)
    assert (fc.lower_bound(np.array(xpos)) <= np.array(ref) + 1e-9).all()


def test_a_floor_away_from_the_origin_is_refused():
    m = mujoco.MjModel.from_xml_string(SHAPES.replace('size="0 0 0.05"/>', 'size="0 0 0.05" pos="0 0 0.1"/>'))
    with pytest.raises(ValueError, match="origin"):
        FloorClearance(m, [1], m.geom("floor").id)
