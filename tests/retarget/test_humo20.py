"""The bundled humo20 robot loads with plain mujoco, matches the OP3's joints, and stands."""

from pathlib import Path

import mujoco
import numpy as np
import pytest

import humotion

ROBOT_DIR = Path(humotion.__file__).parent / "assets" / "robots" / "humo20"
OP3_JOINTS = (
    "head_pan", "head_tilt", "l_sho_pitch", "l_sho_roll", "l_el", "r_sho_pitch", "r_sho_roll", "r_el",
    "l_hip_yaw", "l_hip_roll", "l_hip_pitch", "l_knee", "l_ank_pitch", "l_ank_roll",
    "r_hip_yaw", "r_hip_roll", "r_hip_pitch", "r_knee", "r_ank_pitch", "r_ank_roll",
)


@pytest.fixture(scope="module")
def scene():
    return mujoco.MjModel.from_xml_path(str(ROBOT_DIR / "scene.xml"))


def test_robot_has_op3_joints_ranges_and_servo_actuators(scene):
    m = scene
    hinge = [m.joint(i).name for i in range(m.njnt) if m.jnt_type[i] == mujoco.mjtJoint.mjJNT_HINGE]
    assert tuple(hinge) == OP3_JOINTS
    assert m.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE
    for name in OP3_JOINTS:
        j = m.joint(name)
        assert j.limited[0], name
        lo, hi = j.range
        assert -np.pi < lo < 0 <= hi < np.pi or -np.pi < lo <= 0 < hi < np.pi, name
    assert m.nu == 20
    np.testing.assert_allclose(m.actuator_forcerange, np.tile([-4.1, 4.1], (20, 1)))
    # Actuator control ranges inherit the joint ranges.
    for a in range(m.nu):
        np.testing.assert_allclose(m.actuator_ctrlrange[a], m.jnt_range[m.actuator_trnid[a, 0]])
    for site in ("head", "l_hand", "r_hand", "l_foot", "r_foot", "pelvis"):
        assert m.site(site).id >= 0
    assert 2.8 < m.body_subtreemass[1] < 3.6  # the OP3 without cables/battery, kg


def test_same_link_offsets_as_op3(scene):
    op3 = Path(__file__).resolve().parents[2] / ".." / "shared" / "robots" / "robotis_op3" / "op3.xml"
    if not op3.exists():
        pytest.skip("../shared/robots/robotis_op3 not present")
    ref = mujoco.MjModel.from_xml_path(str(op3))
    for b in range(2, ref.nbody):  # body 1 is the floating base, placed differently
        name = ref.body(b).name
        np.testing.assert_allclose(scene.body(name).pos, ref.body(b).pos, atol=1e-9, err_msg=name)
        np.testing.assert_allclose(scene.body(name).mass, ref.body(b).mass, rtol=1e-6, err_msg=name)
    for j in range(1, ref.njnt):
        np.testing.assert_allclose(scene.joint(ref.joint(j).name).axis, ref.joint(j).axis, err_msg=ref.joint(j).name)


def test_stand_keyframe_has_no_self_contact_and_feet_on_floor(scene):
    m = scene
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.keyframe("stand").id)
    mujoco.mj_forward(m, d)
    floor = m.geom("floor").id
    for c in d.contact[: d.ncon]:
        assert floor in (c.geom1, c.geom2), (m.geom(c.geom1).name, m.geom(c.geom2).name)
    for foot in ("l_foot", "r_foot"):
        assert abs(d.site(foot).xpos[2]) < 1e-3


def test_stands_in_physics_for_two_seconds(scene):
    m = scene
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.keyframe("stand").id)
    mujoco.mj_forward(m, d)
    h0 = d.site("pelvis").xpos[2]
    for _ in range(int(2.0 / m.opt.timestep)):
        mujoco.mj_step(m, d)
    assert abs(d.site("pelvis").xpos[2] - h0) < 0.01
    up = d.site("pelvis").xmat.reshape(3, 3)[:, 2]
    assert up[2] > np.cos(np.radians(10))  # torso within 10 degrees of upright
    assert np.linalg.norm(d.site("pelvis").xpos[:2]) < 0.02
