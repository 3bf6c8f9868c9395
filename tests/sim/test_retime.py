from dataclasses import replace

import numpy as np
import pytest

from humotion.errors import InputError
from humotion.retarget.robots import load_robot
from humotion.sim import scenarios
from humotion.sim.check import check_qpos
from humotion.sim.derivatives import accelerations, velocities
from humotion.sim.dynamics import analyse_feasibility
from humotion.sim.retime import Limits, measure, retime, retime_motion
from humotion.sim.settings import default_settings

FPS = 25.0


def _swing(sim, start=0.8, seconds=0.2, total=2.0, pitch=2.0, roll=0.0, base_yaw=0.0, base_x=0.0):
    """(T, nq) humo20 standing, its right arm swung ``pitch`` rad (shoulder pitch; ``roll`` rad
    of shoulder roll along a half sine, a curved path) in ``seconds`` from ``start``, at rest
    before and after; the base optionally turning ``base_yaw`` and sliding ``base_x`` with it.
    Also returns the path as a function of its phase in [0, 1]."""
    q0 = scenarios.standing_qpos(sim)
    cols = [int(sim.qpos_adr[sim.joint_names.index(n)]) for n in ("r_sho_pitch", "r_sho_roll")]

    def at(phase):
        q = np.tile(q0, (len(phase), 1))
        q[:, cols[0]] += pitch * phase
        q[:, cols[1]] += roll * np.sin(np.pi * phase)
        q[:, 0] += base_x * phase
        half = 0.5 * base_yaw * phase
        w, z = np.cos(half), np.sin(half)  # q0's base is upright, facing +x: a yaw on top of it
        q[:, 3:7] = np.stack([w, 0 * w, 0 * w, z], axis=1)
        return q

    t = np.arange(int(round(total * FPS))) / FPS
    u = np.clip((t - start) / seconds, 0.0, 1.0)
    return at(0.5 - 0.5 * np.cos(np.pi * u)), at


def _distance_to_path(qpos, at):
    """(T',) joint-space distance of each frame to the path ``at`` (sampled densely)."""
    dense = at(np.linspace(0.0, 1.0, 20001))
    return np.array([np.min(np.linalg.norm(dense - q, axis=1)) for q in qpos])


def test_feasible_motion_is_unchanged(sim):
    plan = scenarios.gesture(sim, seconds=2.0, amplitude=0.3, frequency=0.5)
    q = sim.model_qpos(plan)
    r = retime(sim, q, plan.fps)
    assert r.within_limits and r.stretch == 1.0 and r.segments == [] and not r.changed
    assert r.qpos is q
    assert np.array_equal(r.source_time_s, np.arange(len(q)) / plan.fps)


def test_too_fast_swing_is_slowed_only_there(sim):
    q, _ = _swing(sim)
    settings = default_settings()
    before = measure(sim, q, FPS, Limits.of_check(sim))
    assert before["torque"].max() > 2.0  # 2 rad in 0.2 s is far beyond the servo
    r = retime(sim, q, FPS)
    assert r.within_limits and r.stretch > 1.0
    # Checked as the check checks: inverse dynamics (mj_inverse) on the result, and its verdict.
    feas = analyse_feasibility(sim, r.qpos, FPS, settings)
    assert feas.torque_ratio.max() <= settings.torque_ratio_max * (1 + 1e-3)
    assert feas.speed_ratio.max() <= settings.speed_ratio_max * (1 + 1e-3)
    v = check_qpos(sim, r.qpos, FPS, settings, dynamic=False)
    assert not [x for x in v.reasons if "torque" in x or "speed" in x], v.reasons
    # Slowed only around the swing (0.8-1.0 s); before it the very same frames, after it the
    # original timing (one frame per original frame), never faster anywhere.
    assert all(0.6 <= s["from_s"] < s["to_s"] <= 1.2 for s in r.segments), r.segments
    assert all(s["factor"] > 1.0 and s["limit"] for s in r.segments)
    n_before = int(0.7 * FPS)
    assert np.array_equal(r.qpos[:n_before], q[:n_before])
    src = r.source_time_s
    assert np.all(np.diff(src) <= 1 / FPS + 1e-9) and src[0] == 0.0 and src[-1] == pytest.approx((len(q) - 1) / FPS)
    tail = src >= 1.1
    assert np.allclose(np.diff(src[tail]), 1 / FPS)
    # Starts and ends at rest, as the original does.
    assert np.array_equal(r.qpos[0], q[0]) and np.array_equal(r.qpos[-1], q[-1])
    qvel = velocities(sim.model, r.qpos, FPS)
    assert np.abs(qvel[[0, -1]]).max() < 1e-9


def test_the_path_is_kept_base_included(sim):
    """A curved arm path with the base turning and sliding along: every retimed frame lies on
    the original path (the base's quaternion stays a unit quaternion). Between frames the
    path is a spline through them: far closer to the true path than straight chords."""
    q, at = _swing(sim, seconds=0.4, pitch=1.6, roll=0.5, base_yaw=0.3, base_x=0.02)
    r = retime(sim, q, FPS)
    assert r.stretch > 1.0 and r.within_limits
    assert np.allclose(np.linalg.norm(r.qpos[:, 3:7], axis=1), 1.0)
    assert _distance_to_path(q, at).max() < 1e-4  # the dense sampling's resolution
    assert _distance_to_path(r.qpos, at).max() < 1e-3  # rad / m; frames up to 0.25 rad apart
    chords = 0.5 * (q[1:] + q[:-1])  # what joining the frames by straight lines would give
    assert _distance_to_path(chords, at).max() > 1e-2


def test_playback_limits_hold_on_the_result(sim):
    """retime_motion with the config's playback limits: speed <= 3 rad/s, acceleration <= 20
    rad/s^2 (finite differences of the result) and the servo torque (mj_inverse)."""
    robot = load_robot("humo20")
    q, _ = _swing(sim, pitch=1.5, roll=0.3)
    plan = sim.robot_motion(q, FPS, meta={"note": "swing"})
    out, info = retime_motion(plan, robot, playback=True)
    assert out is not plan and info["limits"] == "playback" and info["within_limits"]
    qo = sim.model_qpos(out)
    qvel = velocities(sim.model, qo, FPS)
    speed = np.abs(qvel[:, sim.dof_adr])
    acc = np.abs(accelerations(qvel, FPS)[:, sim.dof_adr])
    assert speed.max() <= 3.0 * (1 + 1e-3) and acc.max() <= 20.0 * (1 + 1e-3)
    feas = analyse_feasibility(sim, qo, FPS)
    assert feas.torque_ratio.max() <= 1.0 + 1e-3
    assert info["stretch"] == pytest.approx(out.num_frames / plan.num_frames) and info["stretch"] > 1.0
    assert out.meta["note"] == "swing" and len(out.meta["source_time_s"]) == out.num_frames
    assert len(info["source_time_s"]) == out.num_frames and info["segments"]


def test_servo_speed_limits_are_looser_than_playback(sim):
    q, _ = _swing(sim, pitch=1.5)
    plan = sim.robot_motion(q, FPS)
    robot = load_robot("humo20")
    fast, info_fast = retime_motion(plan, robot, playback=False)
    slow, info_slow = retime_motion(plan, robot, playback=True)
    assert info_fast["limits"] == "servo" and 1.0 < info_fast["stretch"] < info_slow["stretch"]


def test_the_torque_speed_line_is_what_keeps_the_check_passing(sim):
    """humo20's servos lose torque with speed (the MJCF's joint damping, 0.85 N m s/rad =
    4.1 N m / 4.8 rad/s, which the check charges). Retimed as if they did not, the swing fails
    the check's torque limit; with the line it passes."""
    limits = Limits.of_check(sim)
    assert np.allclose(limits.torque_speed, 0.85) and np.allclose(limits.torque, 4.1)
    q, _ = _swing(sim)
    no_line = retime(sim, q, FPS, replace(limits, torque_speed=np.zeros_like(limits.torque_speed)), max_rounds=1)
    assert analyse_feasibility(sim, no_line.qpos, FPS).torque_ratio.max() > 1.0 + 1e-3
    with_line = retime(sim, q, FPS, limits)
    assert with_line.within_limits and with_line.stretch > no_line.stretch


def test_cap_slows_where_asked_and_keeps_the_rest(sim):
    plan = scenarios.gesture(sim, seconds=2.0, amplitude=0.3, frequency=0.5)
    q = sim.model_qpos(plan)
    T = len(q)
    cap = np.ones(T)
    cap[T // 3: T // 2] = 0.5
    r = retime(sim, q, plan.fps, cap=cap)
    assert r.stretch > 1.0 and r.within_limits
    assert r.segments and {s["limit"] for s in r.segments} == {"cap"}
    assert np.all(np.diff(r.source_time_s) <= 1 / plan.fps + 1e-9)
    first = int(0.8 * (T // 3))
    assert np.array_equal(r.qpos[:first], q[:first])


def test_one_and_two_frame_motions(sim):
    q0 = scenarios.standing_qpos(sim)
    col = int(sim.qpos_adr[sim.joint_names.index("r_sho_pitch")])
    one = retime(sim, q0[None], FPS)
    assert one.stretch == 1.0 and len(one.qpos) == 1 and one.source_time_s.tolist() == [0.0]
    two = np.tile(q0, (2, 1))
    two[1, col] += 0.05  # 1.25 rad/s: fine
    r = retime(sim, two, FPS)
    assert r.stretch == 1.0 and r.qpos is two
    two[1, col] = q0[col] + 0.5  # 12.5 rad/s: too fast
    r = retime(sim, two, FPS)
    assert r.within_limits and len(r.qpos) > 2
    assert np.array_equal(r.qpos[0], two[0]) and np.array_equal(r.qpos[-1], two[-1])
    assert np.all(np.diff(r.qpos[:, col]) >= 0)  # along the path, never back
    assert r.source_time_s[-1] == pytest.approx(1 / FPS)


def test_bad_input_is_a_clear_error(sim):
    q0 = scenarios.standing_qpos(sim)
    with pytest.raises(InputError):
        retime(sim, q0, FPS)  # (nq,), not (T, nq)
    with pytest.raises(InputError):
        retime(sim, np.tile(q0, (3, 1)), 0.0)
    with pytest.raises(InputError):
        retime(sim, np.tile(q0, (3, 1)), FPS, cap=np.array([1.0, 0.0, 1.0]))


def test_a_static_overload_is_reported_not_slowed_for(sim):
    """A joint whose load standing still on the path is over its limit cannot be helped by
    timing: the retimer says so and does not crawl along the path for it."""
    plan = scenarios.gesture(sim, seconds=2.0, amplitude=0.3, frequency=0.5)
    q = sim.model_qpos(plan)
    limits = Limits.of_check(sim)
    still = sim.model_qpos(scenarios.standing(sim, seconds=0.5, fps=plan.fps))
    static = measure(sim, still, plan.fps, limits)["torque"].max(axis=0) * limits.torque
    j = int(np.argmax(static))  # a leg joint: the gesture moves only the arms
    assert not np.ptp(q[:, sim.qpos_adr[j]])
    weak = limits.torque.copy()
    weak[j] = 0.5 * static[j]
    r = retime(sim, q, plan.fps, replace(limits, torque=weak))
    assert not r.within_limits and r.frames_over > 0
    assert sim.joint_names[j] in r.note and "timing cannot fix" in r.note
    assert r.stretch < 1.1


def test_a_quick_lean_is_slowed_until_its_zmp_stays_over_the_feet(sim):
    """A 4 cm lean in 0.4 s: the CoM stays over the feet but the ZMP leaves them by ~4 cm;
    retimed with the ZMP rows it stays inside, and the slowed stretch says ZMP."""
    from humotion.sim.balance import analyse_balance

    q = sim.model_qpos(scenarios.lean(sim, distance=0.04, seconds=0.4, fps=FPS))
    q = np.vstack([q, np.repeat(q[-1:], 10, axis=0)])
    settings = default_settings()
    before = analyse_balance(sim, q, FPS, settings)
    assert before.com_margin.min() > 0.02 and before.zmp_margin.min() < -0.02
    plain = retime(sim, q, FPS)
    assert plain.stretch == 1.0  # within the servo limits: unchanged without the ZMP rows
    r = retime(sim, q, FPS, zmp_margin=0.0)
    after = analyse_balance(sim, r.qpos, FPS, settings)
    assert after.zmp_margin.min() >= settings.zmp_margin_m and r.zmp_frames_over == 0
    assert 1.0 < r.stretch < 2.0
    assert r.segments and all(s["limit"] == "ZMP" for s in r.segments)


def test_a_cap_is_kept_where_no_timing_meets_the_limits(sim):
    """The repair slows a plan around a fall by capping its path speed; where TOPP-RA found no
    timing within the limits (a proposal for the G1 bowing: its controllable set broke off two
    gridpoints before the end), the retime returned the plan unchanged and the cap did
    nothing, round after round, while the robot fell. Asked for a cap, a plan gets at least
    that, said in the note."""
    plan = scenarios.gesture(sim, seconds=2.0)
    q = sim.model_qpos(plan)
    # A joint moving from the first frame that may not move at all: no timing meets that.
    j = sim.joint_names.index("l_sho_roll")
    base = Limits.of_check(sim)
    limits = replace(base, velocity=np.where(np.arange(len(sim.joint_names)) == j, 0.0, base.velocity))
    capped = retime(sim, q, plan.fps, limits, cap=np.full(len(q), 0.5))
    assert capped.stretch == pytest.approx(2.0, abs=0.05) and "slowed to the requested cap only" in capped.note
    assert not capped.within_limits and capped.segments and capped.segments[0]["limit"] == "cap"
