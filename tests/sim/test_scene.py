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
