import mujoco
import numpy as np
import pytest

from humotion.errors import ConfigError
from humotion.sim.actuators import add_position_actuators
from humotion.sim.scenarios import standing
from humotion.sim.scene import build_sim_robot

ARM = """<mujoco><worldbody><body name="base"><joint name="a" axis="0 1 0"/><geom size="0.1"/>
<body name="link" pos="0 0 0.2"><joint name="b" axis="1 0 0"/><geom size="0.05"/></body></body></worldbody></mujoco>"""


def test_adds_one_servo_per_joint():
    spec = mujoco.MjSpec.from_string(ARM)
    names = add_position_actuators(spec, {"a": 30.0, "default": 10.0}, 2.0, kv=0.5)
    m = spec.compile()
    assert names == ["a_act", "b_act"] and m.nu == 2
    assert np.allclose(m.actuator_gainprm[:, 0], [30.0, 10.0])
    assert np.allclose(m.actuator_forcerange, [[-2, 2], [-2, 2]])
    assert np.allclose(m.actuator_biasprm[:, 2], -0.5)


def test_unknown_joint_is_named():
    spec = mujoco.MjSpec.from_string(ARM)
    with pytest.raises(ConfigError, match="elbow"):
        add_position_actuators(spec, 1.0, 1.0, joints=["elbow"])


def test_g1_without_actuators_gets_servos_and_stands():
    from humotion.motion.datasets import shared_root

    root = shared_root()
    g1 = None if root is None else root / "robots" / "unitree_g1" / "g1.xml"
    if g1 is None or not g1.exists():
        pytest.skip("../shared/robots/unitree_g1 absent")
    sim = build_sim_robot(str(g1))
    assert sim.model.nu == len(sim.joint_names) == 29
    assert np.isfinite(sim.force_limits).all()
    from humotion.sim.playback import simulate

    plan = standing(sim, seconds=1.0)
    assert simulate(sim, sim.model_qpos(plan), plan.fps).fell_at_s is None


# A torque-motor-driven humanoid (like dm_control's and gymnasium's): motors, a default class
# giving them gear and ctrlrange, and one joint ("c") with no actuator at all.
MOTORS = """<mujoco><default><motor ctrlrange="-1 1" ctrllimited="true" gear="30"/></default>
<worldbody><body name="base"><joint name="a" axis="0 1 0" range="-1 1"/><geom size="0.1"/>
<body name="link" pos="0 0 0.2"><joint name="b" axis="1 0 0" range="-1 1"/><geom size="0.05"/>
<body name="tip" pos="0 0 0.2"><joint name="c" axis="1 0 0"/><geom size="0.05"/></body></body></body></worldbody>
<actuator><motor joint="a" gear="80"/><motor joint="b"/><position joint="a" kp="1" name="already"/></actuator></mujoco>"""


def test_motors_are_replaced_by_servos_with_their_torque_range():
    from humotion.sim.actuators import default_servos, install_servos, unservoed_joints

    spec = mujoco.MjSpec.from_string(MOTORS)
    assert unservoed_joints(spec) == ["b", "c"]  # "a" has a position servo besides its motor
    servos = default_servos(spec, kp_per_kg=7.0, force_per_kg=1.7, kv_ratio=0.05)
    mass = spec.compile().body_subtreemass[0]
    assert servos["b"].force == pytest.approx(30.0) and "ctrlrange x gear" in servos["b"].source
    assert servos["c"].force == pytest.approx(1.7 * mass) and servos["c"].source.startswith("default")
    assert servos["b"].kp == pytest.approx(7.0 * mass) and servos["b"].kv == pytest.approx(0.35 * mass)
    install_servos(spec, servos)
    m = spec.compile()
    targets = sorted(m.joint(int(m.actuator_trnid[i, 0])).name for i in range(m.nu))
    assert targets == ["a", "a", "b", "c"]  # a's motor and servo kept, b's motor replaced, c added
    b = m.actuator("b_act")
    assert b.gear[0] == 1.0 and not b.ctrllimited[0]  # nothing inherited from the motor class
    assert np.allclose(b.forcerange, [-30.0, 30.0]) and b.biasprm[1] < 0
    motors_left = [i for i in range(m.nu) if m.actuator_biastype[i] == mujoco.mjtBias.mjBIAS_NONE
                   and m.actuator_trnid[i, 0] == m.joint("b").id]
    assert not motors_left


def test_sim_robot_says_what_each_joint_torque_is_compared_against(tmp_path):
    xml = tmp_path / "motors.xml"
    xml.write_text(MOTORS.replace('<worldbody>', '<worldbody><body name="torso" pos="0 0 1"><freejoint/>'
                                  '<body name="l_foot"><geom size="0.1"/></body><body name="r_foot" pos="0.3 0 0"><geom size="0.1"/></body>')
                   .replace('</worldbody>', '</body></worldbody>'))
    sim = build_sim_robot(str(xml))
    limits = sim.torque_limits
    # "a" keeps the MJCF's position servo, which has no force limit: not compared, said so (not 0)
    assert limits["a"] == {"limit_nm": None, "source": "not compared: its actuator has no force limit"}
    assert limits["b"]["limit_nm"] == pytest.approx(30.0) and "motor" in limits["b"]["source"]
    assert limits["c"]["limit_nm"] == pytest.approx(1.7 * sim.total_mass)
    assert (sim.joint_actuator >= 0).all()


def test_gravity_loads_are_mujocos_gravity_torques_plus_the_floor_under_the_soles():
    """An arm joint carries its subtree: the torque is MuJoCo's gravity force on it (qfrc_bias at
    rest, fixed base); a leg joint also the floor's push, half the weight up at its sole."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "retarget"))
    from test_frames import humanoid_xml

    from humotion.sim.actuators import gravity_loads

    m = mujoco.MjModel.from_xml_string(humanoid_xml("zup", free=False))
    d = mujoco.MjData(m)
    d.qpos[m.joint("lsho_x").qposadr[0]] = 0.4  # arm raised: a lever
    d.qpos[m.joint("lknee").qposadr[0]] = 0.5
    mujoco.mj_forward(m, d)
    up = np.array([0.0, 0.0, 1.0])
    soles = {m.body(f"{s}foot").id: d.xpos[m.body(f"{s}foot").id] + [0.05, 0.0, -0.065] for s in "lr"}
    loads = gravity_loads(m, d, up, soles)
    weight = 9.81 * m.body_subtreemass[m.body("hips").id] / 2
    for name in ("lsho_x", "lelbow", "neck", "lknee", "lankle_y"):
        j = m.joint(name).id
        torque = -d.qfrc_bias[m.jnt_dofadr[j]]
        if name in ("lknee", "lankle_y"):
            foot = soles[m.body("lfoot").id]
            torque += d.xaxis[j] @ np.cross(foot - d.xanchor[j], weight * up)
        assert loads[name].torque == pytest.approx(torque, abs=1e-6), name
    assert loads["lsho_x"].stiffness > 0 and loads["lknee"].stiffness > 10 * loads["lelbow"].stiffness


def test_joint_force_limits_read_motors_and_servos_not_a_servos_position_range():
    from humotion.sim.actuators import joint_force_limits

    spec = mujoco.MjSpec.from_string(MOTORS.replace('name="already"', 'name="already" forcerange="-5 5" ctrlrange="-1 1"'))
    # a: its motor's 1 x gear 80, and the servo's forcerange 5 x the default class's gear 30 (not
    # its ctrlrange, a position); b: 1 x gear 30; c has no actuator
    assert joint_force_limits(spec) == {"a": 80.0 + 5.0 * 30.0, "b": 30.0}


def test_a_toe_beyond_the_sole_is_stiff_enough_to_carry_the_foots_share():
    """dm_control's CMU humanoid stands on its heel bodies with its toes on a hinge beyond them:
    the toe carries only itself standing, so its servo got 1e-3 of the stiffest joint's kp and the
    toes folded 0.8 rad as a bow leaned onto them. A joint beyond a sole body gets the toppling
    stiffness of the foot's share of the weight on its own lever; its inertia stays its own."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "retarget"))
    from test_frames import humanoid_xml

    from humotion.sim.actuators import gravity_loads

    m = mujoco.MjModel.from_xml_string(humanoid_xml("zup", free=False, feet="toes"))
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    up = np.array([0.0, 0.0, 1.0])
    soles = {m.body(f"{s}foot").id: d.xpos[m.body(f"{s}foot").id] for s in "lr"}
    loads = gravity_loads(m, d, up, soles)
    toe = m.joint("ltoe_y").id
    body = int(m.jnt_bodyid[toe])
    lever = float(np.linalg.norm(d.subtree_com[body] - d.xanchor[toe]))
    share = m.body_subtreemass[m.body("hips").id] / 2
    assert loads["ltoe_y"].stiffness == pytest.approx(share * 9.81 * lever, rel=1e-6)
    assert loads["ltoe_y"].inertia == pytest.approx(m.body_subtreemass[body] * lever ** 2 + m.dof_armature[m.jnt_dofadr[toe]])
    assert loads["ltoe_y"].stiffness > 0.05 * loads["lankle_y"].stiffness
