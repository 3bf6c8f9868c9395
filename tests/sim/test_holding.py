import mink
import mujoco
import numpy as np
import pytest

from humotion.sim import scenarios
from humotion.sim.holding import (HoldingTorque, HoldingTorqueTask, held_joints, holding_torques, leg_joints,
                                  soft_clipped)
from humotion.sim.ik import BalanceIK


def _random_pose(sim, seed=0):
    rng = np.random.default_rng(seed)
    q = scenarios.standing_qpos(sim)
    q[7:] += rng.normal(0.0, 0.4, sim.model.nq - 7)
    q[3:7] = [0.9, 0.1, 0.3, -0.2]
    q[3:7] /= np.linalg.norm(q[3:7])
    return q


def test_held_joints_are_those_that_carry_no_foot(sim):
    held = {sim.joint_names[k] for k in held_joints(sim)}
    legs = {sim.joint_names[k] for k in leg_joints(sim)}
    assert held == {"head_pan", "head_tilt", "l_sho_pitch", "l_sho_roll", "l_el", "r_sho_pitch", "r_sho_roll", "r_el"}
    assert not held & legs and len(held) + len(legs) == len(sim.joint_names)


def test_holding_torque_is_what_inverse_dynamics_needs_at_rest(sim):
    m = sim.model
    ids = [m.joint(sim.joint_names[k]).id for k in held_joints(sim)]
    hold = HoldingTorque(m, ids)
    d = mujoco.MjData(m)
    d.qpos[:] = _random_pose(sim)
    mujoco.mj_forward(m, d)  # qvel = 0: the bias is gravity alone
    want = d.qfrc_bias[hold.dadr] - d.qfrc_passive[hold.dadr]
    assert np.abs(want).max() > 0.05
    np.testing.assert_allclose(hold.torque(d), want, atol=1e-9)


def test_holding_jacobian_matches_finite_differences(sim):
    m = sim.model
    hold = HoldingTorque(m, [m.joint(sim.joint_names[k]).id for k in held_joints(sim)])
    q = _random_pose(sim, seed=1)
    d = mujoco.MjData(m)

    def torque(qq):
        d.qpos[:] = qq
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        return hold.torque(d)

    torque(q)
    J = hold.jacobian(d)
    num = np.zeros_like(J)
    for i in range(m.nv):
        dq = np.zeros(m.nv)
        dq[i] = 1e-6
        qa, qb = q.copy(), q.copy()
        mujoco.mj_integratePos(m, qa, dq, 1.0)
        mujoco.mj_integratePos(m, qb, -dq, 1.0)
        num[:, i] = (torque(qa) - torque(qb)) / 2e-6
    assert np.abs(num).max() > 0.1
    np.testing.assert_allclose(J, num, atol=1e-6)


def test_soft_clip_keeps_small_torques_and_caps_large_ones():
    lim = np.full(5, 2.0)
    tau = np.array([0.5, -1.0, 2.0, 5.0, -40.0])
    out = soft_clipped(tau, lim)
    np.testing.assert_allclose(out[:2], tau[:2], atol=5e-3)
    assert np.all(np.abs(out) <= lim) and np.all(np.sign(out) == np.sign(tau))
    np.testing.assert_allclose(out[3:], [2.0, -2.0], atol=1e-6)
    x = np.linspace(0.0, 4.0, 401)
    y = soft_clipped(x, np.full_like(x, 2.0))
    assert np.all(np.diff(y) >= 0) and np.abs(np.diff(y, 2)).max() < 0.01  # monotone and smooth


def test_the_task_eases_a_pose_to_a_limit_with_the_feet_kept(sim):
    """Arms held straight out ahead: the shoulders' holding torque is brought down to half of
    what the pose needs, the feet do not move, and the arms come down to do it."""
    q = scenarios.standing_qpos(sim)
    for side, sign in (("l", 1.0), ("r", -1.0)):
        q[sim.qpos_adr[sim.joint_names.index(f"{side}_sho_pitch")]] = sign * 1.4
    cols = [sim.joint_names.index(n) for n in ("l_sho_pitch", "r_sho_pitch")]
    need = holding_torques(sim, q[None], cols)[0]
    assert np.abs(need).min() > 0.05
    task = HoldingTorqueTask(sim.model, [sim.model.joint(sim.joint_names[k]).id for k in cols],
                             0.5 * np.abs(need), cost=10.0)
    assert task.aim(need)
    ik = BalanceIK(sim)
    feet = {s: ik.foot_pose(q, s) for s in ik.foot_names}
    eased = ik.solve(q, q, com_xy=ik.com(q)[:2], feet=feet, hold=task)
    got = holding_torques(sim, eased[None], cols)[0]
    np.testing.assert_allclose(np.abs(got), np.abs(task.target), rtol=0.05)
    for s, pose in feet.items():
        assert np.linalg.norm(ik.foot_pose(eased, s).translation() - pose.translation()) < 2e-3
    assert np.abs(eased[sim.qpos_adr[cols]] - q[sim.qpos_adr[cols]]).max() > 0.1


def test_an_inactive_task_adds_nothing(sim):
    q = scenarios.standing_qpos(sim)
    k = sim.joint_names.index("l_sho_pitch")
    task = HoldingTorqueTask(sim.model, [sim.model.joint("l_sho_pitch").id], [10.0], cost=10.0)
    assert not task.aim(holding_torques(sim, q[None], [k])[0])
    cfg = mink.Configuration(sim.model)
    cfg.update(q)
    assert not task.compute_error(cfg).any() and not task.compute_jacobian(cfg).any()


@pytest.mark.parametrize("bad", [0.0, 1.5])
def test_hold_fraction_is_validated(tmp_path, bad):
    from humotion.errors import ConfigError
    from humotion.sim.settings import DEFAULTS_PATH, load_settings

    text = DEFAULTS_PATH.read_text().replace("hold_fraction: 0.85", f"hold_fraction: {bad}")
    path = tmp_path / "s.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError, match="hold_fraction"):
        load_settings(path)
