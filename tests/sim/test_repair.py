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


def test_passing_plan_is_left_alone(sim, standing):
    r = repair(standing, sim)
    assert r.repaired and r.motion is standing and r.changes["rounds"] == 0


def test_unrepairable_is_never_passed(sim):
    plan = scenarios.lift_foot_leaning(sim, seconds=2.0)
    r = repair(plan, sim)
    assert r.repaired == r.after.passed
    if not r.repaired:
        assert r.after.reasons and "UNREPAIRABLE" in r.summary()
