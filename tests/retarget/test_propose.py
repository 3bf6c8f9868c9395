"""robot-config proposals from structure and geometry: a y-up, bone-named or unnamed humanoid
loads with zero edits, stands z-up facing +x, its soles on the lowest faces."""

import mujoco
import numpy as np
import pytest
import yaml

from humotion.retarget.propose import find_anatomy, propose_config
from humotion.retarget.robot_config import parse_robot_config
from humotion.retarget.robots import load_robot, robot_config_path

from test_frames import humanoid_xml


def _propose(tmp_path, **kw):
    xml = tmp_path / "bot.xml"
    xml.write_text(humanoid_xml(**kw))
    text = propose_config(xml)
    cfg = tmp_path / "bot.yaml"
    cfg.write_text(text)
    return xml, cfg, text


def _world(robot, q=None):
    d = mujoco.MjData(robot.model)
    d.qpos[:] = robot.reference_qpos if q is None else q
    mujoco.mj_kinematics(robot.model, d)
    return d


@pytest.mark.parametrize("axes", ["zup", "yup", "xup"])
@pytest.mark.parametrize("names", ["bones", "plain"])
def test_proposal_loads_unedited_and_stands_z_up_facing_x(tmp_path, axes, names):
    xml, cfg, text = _propose(tmp_path, axes=axes, names=names)
    assert ("\nframe:" in text) == (axes != "zup")
    robot = load_robot(xml, cfg)
    d = _world(robot)
    site = lambda n: d.site(n).xpos
    assert site("hm_head")[2] > site("hm_l_sole")[2] + 1.0
    assert site("hm_l_wrist")[1] > 0.3 and site("hm_r_wrist")[1] < -0.3  # left is +y
    assert site("hm_l_knee")[2] > site("hm_l_ankle")[2] and site("hm_l_hip")[1] > 0 > site("hm_r_hip")[1]
    # every target site (the root body's too: it is the one the frame turns) is level, facing +x
    m = robot.model
    for i in range(m.nsite):
        if m.site(i).name.startswith("hm_"):
            assert np.allclose(d.site_xmat[i].reshape(3, 3), np.eye(3), atol=1e-6), m.site(i).name
    assert np.allclose(site("hm_pelvis"), d.xpos[m.body(robot.config.root_body).id])
    # the sole sites sit on the lowest face of the foot boxes
    lowest = min(d.geom_xpos[g][2] - np.abs(d.geom_xmat[g].reshape(3, 3)[2]) @ robot.model.geom_size[g]
                 for g in range(robot.model.ngeom) if int(robot.model.geom_type[g]) == int(mujoco.mjtGeom.mjGEOM_BOX))
    assert abs(d.site("hm_l_sole").xpos[2] - lowest) < 1e-6


def test_splayed_zero_pose_gets_a_standing_reference_pose(tmp_path):
    xml, cfg, text = _propose(tmp_path, axes="yup", splay=0.3)
    raw = yaml.safe_load(text)
    assert raw["reference_pose"], "splayed legs need a reference pose"
    robot = load_robot(xml, cfg)
    d = _world(robot)
    for s in "lr":
        assert abs(d.site(f"hm_{s}_hip").xpos[1] - d.site(f"hm_{s}_ankle").xpos[1]) < 0.01
        assert np.allclose(d.site(f"hm_{s}_sole").xmat.reshape(3, 3), np.eye(3), atol=1e-3)  # level
    # the posture task and the physics check's posture start from it
    assert np.allclose(robot.posture(), robot.reference_qpos)
    spec_model = robot.spec().compile()
    assert np.allclose(spec_model.key("humotion_reference").qpos, robot.reference_qpos)


def test_collision_pairs_skip_bodies_touching_at_rest(tmp_path):
    xml, cfg, text = _propose(tmp_path)
    raw = yaml.safe_load(text)
    robot = load_robot(xml, cfg)
    m = robot.model
    d = _world(robot)
    mujoco.mj_collision(m, d)
    resting = {frozenset((m.body(int(m.geom_bodyid[c.geom1])).name, m.body(int(m.geom_bodyid[c.geom2])).name))
               for c in d.contact[:d.ncon]}
    pairs = {frozenset((a, b)) for x, y in raw["collision_pairs"] for a in x for b in y}
    assert pairs, "limbs that can swing into each other need pairs"
    assert not pairs & resting
    assert frozenset(("lradius", "rradius")) in pairs  # hand against hand (a clap)
    assert frozenset(("lradius", "spine")) in pairs  # forearm against the trunk


def test_anatomy_finds_limbs_by_structure_not_names(tmp_path):
    m = mujoco.MjModel.from_xml_string(humanoid_xml(names="plain"))
    a = find_anatomy(m)
    assert set(a.arms) == set(a.legs) == {"l", "r"}
    assert a.legs["l"].tip[1] > 0 and a.arms["r"].tip[1] < 0
    assert a.frame.is_identity and a.frame.evidence == "feet"


@pytest.mark.parametrize("name", ["humo20"])
def test_bundled_robot_proposal_loads_as_is(tmp_path, name):
    mjcf = robot_config_path(name).parent / f"{name}.xml"
    text = propose_config(mjcf)
    parse_robot_config(yaml.safe_load(text), path=tmp_path / "x.yaml")
    cfg = tmp_path / "p.yaml"
    cfg.write_text(text)
    robot = load_robot(mjcf, cfg)
    assert robot.config.target("l_wrist") is not None and len(robot.config.collision_pairs) > 0


def test_motor_driven_model_gets_an_actuators_section_and_servo_model_none(tmp_path):
    _, _, text = _propose(tmp_path, motors=True)
    raw = yaml.safe_load(text)
    joints = raw["actuators"]["joints"]
    assert len(joints) == 16 and all(j["force"] == 50 for j in joints.values())  # ctrlrange 1 x gear 50
    assert raw["actuators"]["default"]["force"] > 0  # spine_y and neck have no motor: from the mass
    assert "actuators" not in yaml.safe_load(propose_config(robot_config_path("humo20").parent / "humo20.xml"))


def test_the_proposed_feet_are_the_geoms_that_stand_on_the_floor(tmp_path):
    """humo20's ankle geom sits above its sole: a foot that included it has corners that never
    settle flat, and no foot is ever held (coverage 0.04 on a Bandai walk, 0.94 without it).
    The proposal names the sole geoms only, and holds the feet of a standing figure."""
    from humotion.retarget.retarget import Retargeter, stand_motion

    mjcf = robot_config_path("humo20").parent / "humo20.xml"
    cfg = tmp_path / "p.yaml"
    cfg.write_text(propose_config(mjcf))
    robot = load_robot(mjcf, cfg)
    assert {f.geoms for f in robot.config.feet} == {("l_foot_long", "l_foot_wide"), ("r_foot_long", "r_foot_wide")}
    metrics = Retargeter(robot)(stand_motion(30, 30.0)).metrics
    assert metrics.contact_coverage > 0.9
