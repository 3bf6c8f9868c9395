import mujoco
import numpy as np
import pytest

from humotion.errors import ConfigError
from humotion.sim.actuators import add_position_actuators
from humotion.sim.scene import build_sim_robot
from humotion.sim.scenarios import standing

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
