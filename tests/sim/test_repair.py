import numpy as np

from humotion.sim import scenarios
from humotion.sim.balance import analyse_balance
from humotion.sim.repair import repair


def test_repair_moves_the_com_inside_on_a_lean(sim, leaning):
    r = repair(leaning, sim)
    assert not r.before.passed
    assert r.repaired and r.after.passed, r.after.reasons
    b = analyse_balance(sim, sim.model_qpos(r.motion), r.motion.fps)
    assert b.com_margin.min() > 0.01
    assert r.changes["frames_resolved"] > 0 and r.changes["max_com_shift_m"] > 0.01
    # Stance feet stay where the plan put them.
    q0, q1 = sim.model_qpos(leaning), sim.model_qpos(r.motion)
    b0 = analyse_balance(sim, q0[:1], leaning.fps)
    b1 = analyse_balance(sim, q1[:1], leaning.fps)
    assert np.allclose(b0.supports[0].polygon, b1.supports[0].polygon, atol=2e-3)
    assert "repaired" in r.summary()
    assert "leaned" not in r.changes  # no fall with an ankle at its limit: nothing leans toward one


def test_passing_plan_is_left_alone(sim, standing):
    r = repair(standing, sim)
    assert r.repaired and r.motion is standing and r.changes["rounds"] == 0


def test_unrepairable_is_never_passed(sim):
    plan = scenarios.lift_foot_leaning(sim, seconds=2.0)
    r = repair(plan, sim)
    assert r.repaired == r.after.passed
    if not r.repaired:
        assert r.after.reasons and "UNREPAIRABLE" in r.summary()


def test_planned_hop_is_held_on_the_floor(sim, standing):
    """A plan that lifts the whole robot off the floor for a moment (a hop the servos cannot
    do) fails; the repair keeps the feet where they last stood."""
    q = sim.model_qpos(standing).copy()
    T = len(q)
    t = np.arange(T) / standing.fps
    q[:, 2] += 0.03 * np.clip(np.sin(np.pi * (t - 0.4) / 0.5), 0, None) * (t > 0.4) * (t < 0.9)  # 0.5 s bump
    hop = sim.robot_motion(q, standing.fps)
    r = repair(hop, sim)
    assert any(x.startswith("no foot") for x in r.before.reasons)
    assert r.repaired, r.after.reasons
    b = analyse_balance(sim, sim.model_qpos(r.motion), r.motion.fps)
    assert all(s.feet for s in b.supports)


def test_slowed_plan_records_original_times(sim):
    fast = scenarios.gesture(sim, seconds=1.5, amplitude=1.2, frequency=3.0)
    r = repair(fast, sim)
    assert r.changes["duration_after_s"] > r.changes["duration_before_s"]
    src = np.asarray(r.motion.meta["source_time_s"])
    assert len(src) == r.motion.num_frames and src[0] == 0.0
    assert np.all(np.diff(src) >= 0) and src[-1] <= fast.duration


def test_slow_down_keeps_the_path_and_slows_only_where_needed(sim):
    """A plan too fast for the servos is retimed along its own path (not stretched by fixed
    factors): the same frames before the slowed stretch, each slowed stretch named with the
    limit that binds, and the duration what the frames say."""
    fast = scenarios.gesture(sim, seconds=1.5, amplitude=1.2, frequency=3.0)
    r = repair(fast, sim)
    assert r.repaired and r.changes["frames_resolved"] == 0  # nothing to rebalance: only the timing
    seg = r.changes["stretched_segments"]
    assert seg and all(s["factor"] > 1.0 and s["from_s"] < s["to_s"] and s["limit"] for s in seg)
    assert r.changes["duration_after_s"] == r.motion.num_frames / fast.fps
    q0, q1 = sim.model_qpos(fast), sim.model_qpos(r.motion)
    first = int(seg[0]["from_s"] * fast.fps)
    assert first >= 1 and np.array_equal(q1[:first], q0[:first])
    src = np.asarray(r.motion.meta["source_time_s"])
    assert np.all(np.diff(src) <= 1 / fast.fps + 1e-5)  # never faster than planned
    assert "slowed" in r.summary()


def test_slow_down_ramps_back_to_one():
    from humotion.sim.repair import slow_down

    mask = np.zeros(40, bool)
    mask[20] = True
    f = slow_down(40, 10.0, mask, 2.0, 0.3)  # 3 frames at 2x on each side, then a 3-frame ramp
    assert f[17:24].tolist() == [2.0] * 7 and f[:15].tolist() == [1.0] * 15 and f[26:].tolist() == [1.0] * 14
    assert np.all(np.diff(f[14:18]) > 0) and np.all(np.diff(f[23:27]) < 0)
    assert slow_down(5, 10.0, np.zeros(5, bool), 2.0, 0.3).tolist() == [1.0] * 5


def test_a_pose_a_joint_cannot_hold_is_eased_and_said(sim):
    """Arms held out ahead, on shoulders too weak to hold them there: the check fails on the
    shoulders' torque; the repair lowers the arms until the shoulders hold them with
    ``hold_fraction`` of their limit, passes, and says which joint it eased and by how much."""
    from humotion.sim.check import check_qpos
    from humotion.sim.holding import holding_torques
    from humotion.sim.settings import default_settings

    q = scenarios.standing_qpos(sim)
    cols = [sim.joint_names.index(n) for n in ("l_sho_pitch", "r_sho_pitch")]
    for c, sign in zip(cols, (1.0, -1.0)):
        q[sim.qpos_adr[c]] = sign * 1.4
    fps = 30.0
    plan = np.tile(q, (60, 1))
    need = np.abs(holding_torques(sim, plan[-1:], cols)[0]).min()
    weak = scenarios.weakened(sim, ["l_sho_pitch", "r_sho_pitch"], 0.7 * need)
    motion = weak.robot_motion(plan, fps)
    r = repair(motion, weak)
    assert any("sho_pitch torque" in x for x in r.before.reasons), r.before.reasons
    assert r.repaired and r.after.passed, r.after.reasons
    eased = r.changes["eased"]
    assert set(eased) == {"l_sho_pitch", "r_sho_pitch"}
    fraction = default_settings().repair.hold_fraction
    q1 = weak.model_qpos(r.motion)
    held = np.abs(holding_torques(weak, q1, cols)).max(0)
    assert np.all(held <= fraction * 0.7 * need * 1.05)
    assert np.abs(q1[-1, weak.qpos_adr[cols]]).max() < 1.4 - 0.1  # the arms came down
    assert "eased" in r.summary() and "sho_pitch needed" in r.summary()
    # Judged honestly afterwards: the eased plan is the one checked.
    assert check_qpos(weak, q1, r.motion.fps).passed


def test_lean_toward_moves_the_com_toward_the_ankle_axes_at_most_reach(sim):
    """The CoM 50 mm ahead of humo20's ankle-pitch axes (their axes run across the foot): the
    lean points back at them, ``reach`` long, and never past the axes' line."""
    import mujoco

    from humotion.sim.repair import lean_toward

    q = scenarios.standing_qpos(sim)[None]
    cols = [sim.joint_names.index(n) for n in ("l_ank_pitch", "r_ank_pitch")]
    d = mujoco.MjData(sim.model)
    d.qpos[:] = q[0]
    mujoco.mj_kinematics(sim.model, d)
    anchors = np.array([d.xanchor[sim.model.joint(sim.joint_names[k]).id, :2] for k in cols])
    com = (anchors.mean(0) + [0.05, 0.0])[None]
    short = lean_toward(sim, q, cols, com, 0.015)[0]
    assert np.allclose(short, [-0.015, 0.0], atol=2e-3), short
    far = lean_toward(sim, q, cols, com, 1.0)[0]
    assert np.allclose(far, [-0.05, 0.0], atol=3e-3), far

