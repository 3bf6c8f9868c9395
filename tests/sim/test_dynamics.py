import numpy as np

from humotion.sim import scenarios
from humotion.sim.check import check
from humotion.sim.derivatives import velocities
from humotion.sim.dynamics import analyse_feasibility


def test_inverse_dynamics_ankles_carry_the_lean(sim):
    """Held still, leaning: the two ankle-pitch servos together hold m g times the CoM's lever
    arm over the ankles (statics the inverse dynamics must reproduce)."""
    plan = scenarios.lean(sim, distance=0.04, seconds=2.0)
    q = sim.model_qpos(plan)
    feas = analyse_feasibility(sim, q, plan.fps)
    import mujoco

    d = mujoco.MjData(sim.model)
    d.qpos[:] = q[-1]
    mujoco.mj_kinematics(sim.model, d)
    mujoco.mj_comPos(sim.model, d)
    ankles = [sim.joint_names.index(n) for n in ("l_ank_pitch", "r_ank_pitch")]
    ankle_x = np.mean([d.xanchor[sim.model.dof_jntid[sim.dof_adr[k]]][0] for k in ankles])
    lever = d.subtree_com[0, 0] - ankle_x
    expected = sim.total_mass * 9.81 * abs(lever)
    got = np.abs(feas.torque[-1, ankles]).sum()
    assert abs(got - expected) < 0.1 * expected + 0.02


def test_torque_over_the_limit_is_caught(sim):
    fast = scenarios.gesture(sim, seconds=1.5, amplitude=1.2, frequency=3.0)
    v = check(fast, sim, dynamic=False)
    assert v.max_torque_ratio > 1.0
    assert not v.passed
    worst = max(v.torque_ratio_per_joint, key=v.torque_ratio_per_joint.get)
    assert "sho" in worst or "el" in worst
    assert any("torque" in r and "x its limit" in r for r in v.reasons)


def test_slow_gesture_within_limits(sim):
    slow = scenarios.gesture(sim, seconds=2.0)
    feas = analyse_feasibility(sim, sim.model_qpos(slow), slow.fps)
    assert feas.torque_ratio.max() < 1.0 and feas.speed_ratio.max() < 1.0
    assert feas.floor_penetration.max() < 1e-3 and not feas.non_foot_floor.any()


def test_floor_penetration_is_measured(sim, standing):
    q = sim.model_qpos(standing).copy()
    q[:, 2] -= 0.02
    feas = analyse_feasibility(sim, q, standing.fps, qvel=velocities(sim.model, q, standing.fps))
    assert np.allclose(feas.floor_penetration, 0.02, atol=2e-3)


def humo20_without_servos(drop):
    """The bundled humo20 as the physics check sees it, its actuators on joints where
    ``drop(joint name)`` taken out of the MJCF."""
    import mujoco

    from humotion.retarget.robots import load_robot
    from humotion.sim.scene import build_sim_robot

    spec = mujoco.MjSpec.from_file(str(load_robot("humo20").mjcf))
    for act in [a for a in spec.actuators if drop(a.target)]:
        spec.delete(act)
    kept = len(spec.actuators)
    for key in spec.keys:
        key.ctrl = np.zeros(kept)
    spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05])
    return build_sim_robot(spec.compile())


def test_joint_without_servo_is_compared_with_nothing(sim):
    """No actuator on the knees: their torque ratio is NaN (not 0) and they are named."""
    from humotion.sim.dynamics import uncompared_joints

    knees_out = humo20_without_servos(lambda joint: joint.endswith("knee"))
    assert uncompared_joints(knees_out) == {"l_knee": "not compared: no actuator drives it", "r_knee": "not compared: no actuator drives it"}
    assert uncompared_joints(sim) == {}
    slow = scenarios.gesture(knees_out, seconds=1.0)
    feas = analyse_feasibility(knees_out, knees_out.model_qpos(slow), slow.fps)
    k = knees_out.joint_names.index("l_knee")
    assert np.isnan(feas.torque_ratio[:, k]).all()
    assert np.isfinite(np.delete(feas.torque_ratio, [k, knees_out.joint_names.index("r_knee")], 1)).all()
    assert np.abs(feas.torque[:, k]).max() > 0  # the torque is still computed, only not compared
