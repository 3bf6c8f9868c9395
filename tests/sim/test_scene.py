import mujoco
import numpy as np
import pytest

from humotion.errors import ConfigError, InputError
from humotion.sim.scene import build_sim_robot

# A two-legged toy without floor or actuators: the check must add both and find the feet.
TOY = """<mujoco><worldbody><body name="pelvis" pos="0 0 0.3"><freejoint/><geom type="box" size="0.05 0.08 0.03"/>
{legs}</body></worldbody></mujoco>"""
LEG = """<body name="{s}_thigh" pos="0 {y} -0.03"><joint name="{s}_hip" axis="0 1 0" range="-1 1"/>
<geom type="capsule" fromto="0 0 0 0 0 -0.2" size="0.02"/>
<body name="{s}_foot" pos="0 0 -0.22"><joint name="{s}_ankle" axis="0 1 0" range="-1 1"/>
<geom name="{s}_sole" type="box" size="0.06 0.03 0.01"/></body></body>"""


def _toy(tmp_path, names=("left", "right")):
    legs = "".join(LEG.format(s=s, y=y) for s, y in zip(names, (0.05, -0.05)))
    p = tmp_path / "toy.xml"
    p.write_text(TOY.format(legs=legs))
    return p


def test_mjcf_without_floor_or_actuators_gets_both(tmp_path):
    sim = build_sim_robot(str(_toy(tmp_path)))
    m = sim.model
    assert m.geom_type[sim.floor_geom] == mujoco.mjtGeom.mjGEOM_PLANE
    assert m.nu == 4 and (sim.joint_actuator >= 0).all()
    assert [sim.geom_name(sim.foot_geoms[s][0]) for s in ("left", "right")] == ["left_sole", "right_sole"]
    assert np.allclose(sim.force_limits, 1.7 * sim.total_mass)  # force_per_kg fallback
    assert sim.has_free_joint and sim.body_name(sim.root_body) == "pelvis"


def test_unnamed_feet_are_a_clear_config_error(tmp_path):
    with pytest.raises(ConfigError, match="foot_geoms"):
        build_sim_robot(str(_toy(tmp_path, names=("a", "b"))))


def test_robot_object_config_is_used():
    from humotion.retarget.robots import load_robot

    robot = load_robot("humo20")
    sim = build_sim_robot(robot)
    assert sim.name == "humo20" and sim.body_name(sim.root_body) == robot.config.root_body
    feet = {s: sorted(sim.geom_name(g) for g in sim.foot_geoms[s]) for s in ("left", "right")}
    assert feet == {f.side: sorted(f.geoms) for f in robot.config.feet}
    assert np.allclose(sim.velocity_limits, 4.8) and np.allclose(sim.force_limits, 4.1)
    assert build_sim_robot(robot) is sim  # cached for repeated checks of one robot


def test_unknown_robot_name_lists_bundled(tmp_path):
    with pytest.raises(InputError, match="humo20"):
        build_sim_robot("no_such_robot")
    with pytest.raises(InputError):
        build_sim_robot(str(tmp_path / "missing.xml"))


def test_a_floor_off_z0_in_the_mjcf_is_replaced_by_one_at_z0(tmp_path):
    # robosuite's GR1 lays its own floor 0.97 m below its root; the sim stood the robot on it
    # while the retargeter put the soles on z = 0 ("no foot on the floor").
    p = tmp_path / "toy.xml"
    p.write_text(_toy(tmp_path).read_text().replace(
        "<worldbody>", '<worldbody><geom name="low" type="plane" size="1 1 0.1" pos="0 0 -0.97"/>'))
    sim = build_sim_robot(str(p))
    planes = [g for g in range(sim.model.ngeom) if sim.model.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE]
    assert planes == [sim.floor_geom] and sim.model.geom_pos[sim.floor_geom, 2] == 0.0
    p.write_text(p.read_text().replace('pos="0 0 -0.97"', 'pos="0 0 0"'))
    kept = build_sim_robot(str(p))
    assert kept.geom_name(kept.floor_geom) == "low"  # the MJCF's own floor at z = 0 is the floor


def test_a_robot_whose_mjcf_floor_is_low_stands_in_the_check(tmp_path):
    from humotion.retarget.retarget import Retargeter, stand_motion
    from humotion.retarget.robots import ROBOTS_DIR, load_robot, robot_config_path
    from humotion.sim.check import check

    xml = (ROBOTS_DIR / "humo20" / "humo20.xml").read_text().replace(
        "<worldbody>", '<worldbody>\n    <geom name="low" type="plane" size="1 1 0.1" pos="0 0 -0.5"/>', 1)
    (tmp_path / "humo20.xml").write_text(xml)
    robot = load_robot(tmp_path / "humo20.xml", robot_config_path("humo20"))
    assert mujoco.mjtGeom.mjGEOM_PLANE not in robot.model.geom_type
    res = Retargeter(robot)(stand_motion(30, 30.0))
    verdict = check(res.motion, build_sim_robot(robot))
    assert verdict.passed, verdict.reasons


def test_toes_on_a_hinge_touching_the_floor_are_not_a_fall(tmp_path):
    """The proposal's sole geoms lie on one body (the heel, nearest the ankle); toes behind a toe
    hinge stand on the floor too. dm_control's CMU humanoid "fell at t=0.00s: ltoes0 touched the
    floor" standing still. Its toes are the foot's, and a shin on the floor is still a fall."""
    from test_frames import humanoid_xml

    from humotion.retarget.propose import propose_config
    from humotion.retarget.retarget import Retargeter, stand_motion
    from humotion.retarget.robots import load_robot
    from humotion.sim.check import check

    xml = tmp_path / "bot.xml"
    xml.write_text(humanoid_xml(feet="toes", motors=True))
    cfg = tmp_path / "bot.yaml"
    cfg.write_text(propose_config(xml))
    robot = load_robot(xml, cfg)
    sim = build_sim_robot(robot)
    m = sim.model
    toes = {g for g in range(m.ngeom) if m.body(int(m.geom_bodyid[g])).name in ("ltoes", "rtoes")}
    shins = {g for g in range(m.ngeom) if m.body(int(m.geom_bodyid[g])).name in ("ltibia", "rtibia")}
    assert toes and not toes & set(sim.all_foot_geoms.tolist())  # not sole geoms ...
    assert toes <= sim.foot_touch_geoms and not shins & sim.foot_touch_geoms  # ... but the foot's
    verdict = check(Retargeter(robot)(stand_motion(45, 30.0)).motion, sim)
    assert not any("touched the floor" in r for r in verdict.reasons), verdict.reasons
