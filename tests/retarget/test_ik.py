"""The IK's limits on constructed cases: each one shown to bite (off -> violated, on -> held)."""

import numpy as np
import pytest

from humotion.retarget.ik import IkOptions
from humotion.retarget.retarget import Retargeter

from rt_helpers import J, motion_from, standing


def test_target_out_of_reach_stays_at_the_limit_and_is_reported(humo20_retargeter):
    p = standing(30)
    # Head thrown far back: the robot's head tilt (range [-1.2, 0.7]) cannot follow.
    p[:, J["head"]] = p[:, J["neck"]] + np.array([-0.10, 0.0, 0.02])
    res = humo20_retargeter(motion_from(p))
    lo, hi = humo20_retargeter.robot.joint_range("head_tilt")
    tilt = res.motion.angle("head_tilt")
    assert tilt[-1] == pytest.approx(hi, abs=2e-3)
    assert tilt.max() <= hi + 1e-6
    m = res.metrics
    assert m.joint_limit_violations == 0
    assert m.keypoint_error_max_mm > 30.0  # the missed head target is reported, not hidden
    assert res.motion.ik_residuals[-1] > res.motion.ik_residuals.min() * 0 + 1e-3


def _crossed_legs(frames=40):
    p = standing(frames)
    # Left knee and ankle swing across, through the right leg.
    s = np.linspace(0.0, 1.0, frames)[:, None]
    for j in ("l_knee", "l_ankle", "l_toe"):
        p[:, J[j], 1] -= 0.22 * s[:, 0]
    p[:, J["l_ankle"], 2] += 0.15 * s[:, 0]
    p[:, J["l_toe"], 2] += 0.15 * s[:, 0]
    return motion_from(p)


def test_pose_that_would_self_collide_does_not(humo20):
    motion = _crossed_legs()
    loose = Retargeter(humo20, IkOptions(collision_limit=False))(motion)
    assert loose.metrics.self_collision_frames > 0  # the case really collides without the limit
    held = Retargeter(humo20)(motion)
    assert held.metrics.self_collision_frames == 0
    assert held.metrics.min_self_distance_mm > 0.0


def _fast_arm_swing(frames=60, fps=30.0):
    p = standing(frames, fps)
    t = np.arange(frames) / fps
    a = 1.2 * np.sin(2 * np.pi * 3.0 * t)  # 3 Hz, large: the servo's 4.8 rad/s cannot keep up
    for side in ("l", "r"):
        sh = p[:, J[f"{side}_shoulder"]]
        for j, r in ((f"{side}_elbow", 0.28), (f"{side}_wrist", 0.53)):
            p[:, J[j], 0] = sh[:, 0] + r * np.sin(a)
            p[:, J[j], 2] = sh[:, 2] - r * np.cos(a)
    return motion_from(p, fps)


def test_joint_speeds_stay_under_the_servo_limit(humo20):
    motion = _fast_arm_swing()
    free = Retargeter(humo20, IkOptions(velocity_limit=False))(motion)
    assert free.metrics.velocity_limit_violations > 0
    held = Retargeter(humo20)(motion)
    assert held.metrics.velocity_limit_violations == 0
    assert held.metrics.max_velocity_ratio <= 1.0 + 1e-6
    speed = np.abs(np.diff(held.motion.joint_angles, axis=0)) * motion.fps
    assert speed.max() <= 4.8 + 1e-6


def test_playback_limits_bound_speed_and_acceleration(humo20):
    """For a motion the robot will play, a reversal takes the time the servo's torque needs."""
    motion = _fast_arm_swing()
    servo = Retargeter(humo20)(motion).motion.joint_angles
    playback = Retargeter(humo20, IkOptions(playback=True))(motion)
    q = playback.motion.joint_angles
    fps = motion.fps
    assert np.abs(np.diff(servo, n=2, axis=0)).max() * fps**2 > 40.0  # the servo-speed plan reverses hard
    assert np.abs(np.diff(q, axis=0)).max() * fps <= 3.0 + 1e-6
    # (within 5 %: the last step onto a range end, which the range's own approach shapes)
    assert np.abs(np.diff(q, n=2, axis=0)).max() * fps**2 <= 20.0 * 1.05
    assert playback.metrics.velocity_limit_violations == 0  # measured against the playback limits
    assert playback.metrics.max_velocity_ratio <= 1.0 + 1e-6


def _one_leg_stance(frames=60, fps=30.0):
    p = standing(frames, fps)
    t = np.arange(frames) / fps
    # Right foot lifted and circling; pelvis and trunk sway over the planted left foot.
    for j in ("r_ankle", "r_toe"):
        p[:, J[j], 2] += 0.12
        p[:, J[j], 0] += 0.10 * np.sin(2 * np.pi * t)
    p[:, J["r_knee"], 2] += 0.06
    upper = [J[n] for n in ("pelvis", "spine", "chest", "neck", "head", "l_shoulder", "l_elbow", "l_wrist",
                            "r_shoulder", "r_elbow", "r_wrist", "l_hip", "r_hip")]
    p[:, upper, 0] += 0.04 * np.sin(2 * np.pi * 0.5 * t)[:, None]
    return motion_from(p, fps)


def test_standing_foot_does_not_slide(humo20_retargeter):
    res = humo20_retargeter(_one_leg_stance())
    c = res.targets.contacts
    assert c[:, 0].all() and not c[:, 1].any()  # human: left planted, right in the air
    m = res.metrics
    assert m.foot_sliding_max_mm_per_frame < 0.5
    assert m.contact_height_max_mm < 5.0
    assert m.floor_penetration_mm <= 2.0


def _solve(robot, targets, fps, **options):
    r = Retargeter(robot, IkOptions(**options))
    q, pinned = r.solver.solve(targets, fps)
    return r.evaluator.evaluate(q, fps, targets, pinned)[0]


def test_robot_never_goes_below_the_floor(humo20):
    from humotion.retarget.targets import build_targets

    p = standing(40)
    targets = build_targets(p, np.ones(p.shape[:2], bool), 30.0, humo20)
    # Sole targets pushed 6 cm into the floor for the second half (no contact: nothing pins them).
    targets.contacts[:] = False
    for fr in targets.feet:
        fr.pose[20:, 6] -= 0.06
    assert _solve(humo20, targets, 30.0, floor_limit=False).floor_penetration_mm > 2.0
    assert _solve(humo20, targets, 30.0).floor_penetration_mm <= 2.0


def test_missing_joints_are_handled(humo20_retargeter):
    p = standing(30)
    mask = np.ones(p.shape[:2], bool)
    mask[:, [J["l_hand"], J["r_hand"], J["l_toe"], J["head"]]] = False  # never given
    mask[10:20, J["l_wrist"]] = False  # a gap
    p[~mask] = 0.0
    res = humo20_retargeter(motion_from(p, mask=mask))
    assert np.isfinite(res.motion.qpos).all()
    assert res.metrics.joint_limit_violations == 0
    assert res.metrics.hand_error_mean_mm < 30.0


def test_two_planted_feet_get_no_rows_against_each_other(humo20):
    """Both feet pinned cannot part: a foot-foot pair inside its margin would make every solve
    infeasible (on the benchmark clips: 544 failed solves, 8 %), so such pairs are skipped."""
    r = Retargeter(humo20)
    res = r(motion_from(standing(20)))
    assert res.motion.qpos.shape[0] == 20 and r.solver._feet_pairs.any()
    lim = r.solver._collision_limit
    assert lim.skip[r.solver._feet_pairs].all()  # standing: both pinned at the last frame
    assert not lim.skip[~r.solver._feet_pairs & ~r.solver._corner_pairs[(0, 1)]].any()


def test_leg_reach_keeps_the_knees_off_full_extension(humo20):
    """humo20's legs are scaled to 98 % of its own: a straight-legged human stand gives the
    robot bent knees, where a millimetre of pelvis height no longer swings them."""
    import dataclasses

    stand = motion_from(standing(20))
    bent = Retargeter(humo20)(stand).motion.angle("l_knee")[-1]
    full = dataclasses.replace(humo20, config=dataclasses.replace(humo20.config, leg_reach=1.0))
    straight = Retargeter(full)(stand).motion.angle("l_knee")[-1]
    assert humo20.config.leg_reach == 0.98
    assert bent > 0.3 and bent > straight + 0.15


def test_first_frame_keeps_configured_pairs_apart(humo20):
    # Wrist targets inside the belly from the first frame: the first frame's large settling steps
    # overshot the linearised collision rows (forearm 22 mm into the hip, 4 frames) before the
    # overshoot was redone in sub-steps.
    p = standing(4)
    p[:, J["l_wrist"]] = p[:, J["pelvis"]] + [0.02, 0.03, 0.15]
    p[:, J["r_wrist"]] = p[:, J["pelvis"]] + [0.02, -0.03, 0.15]
    res = Retargeter(humo20)(motion_from(p))
    assert res.metrics.self_collision_frames == 0
    assert res.metrics.min_self_distance_mm > 0.0


def test_a_landing_foot_is_held_from_the_frame_it_comes_down_in(humo20):
    """Touchdown was judged before a frame's solve, so every landing lost the frame the foot came
    down in: a run's 3-frame contacts read 2 of 3 held (held-out runs 0.684 on humo20 and the
    OP3). A foot that lands within a solve is held from that frame, at the pose it landed in."""
    import mujoco

    from humotion.retarget.verify import load_verify_clips

    (walk,) = load_verify_clips(("walk",))
    rt = Retargeter(humo20)
    res = rt(walk)
    solver, o = rt.solver, rt.solver.options
    qpos, pinned = solver.solve(res.targets, walk.fps)
    m, d = solver.model, mujoco.MjData(solver.model)
    human = res.targets.contacts
    landed = 0
    for t in range(1, len(qpos)):
        d.qpos[:] = qpos[t]
        mujoco.mj_kinematics(m, d)
        for s in range(2):
            corners = solver._corners[s]
            z = d.geom_xpos[corners, 2] - m.geom_size[corners, 0]
            down = z.min() <= o.touchdown_height and z.max() <= o.touchdown_height + o.touchdown_tilt
            if human[t, s] and not pinned[t - 1, s] and down:
                landed += 1
                assert pinned[t, s], (t, s, z)
    assert landed >= 2  # the walk's steps land
    assert res.metrics.contact_coverage >= 0.95


def test_a_first_frame_whose_long_steps_overshoot_into_a_pair_settles_in_shorter_ones(tmp_path):
    """Arms hanging with the elbows bent forward, the shoulders close enough that the hands
    must pass the thighs to hang (as MuJoCo Playground's MJX G1 from its reference pose): the
    first frame's 0.2 s steps overshot into the hand-thigh pair and it stopped after one solve,
    and the next frames swung the arms at the speed limit (0.33 rad a frame). Halving the step
    instead, the clip starts where the human stands."""
    import re

    from test_frames import humanoid_xml

    from humotion.retarget.propose import propose_config
    from humotion.retarget.robots import load_robot
    from humotion.retarget.verify import load_verify_clips

    text = humanoid_xml(arms="g1")
    for side, y in (("l", 0.12), ("r", -0.12)):
        text = re.sub(rf'(<body name="{side}scapula" pos=")([-\d.]+) [-\d.]+ ', rf'\g<1>\g<2> {y:.4f} ', text)
    xml = tmp_path / "bot.xml"
    xml.write_text(text)
    cfg = tmp_path / "bot.yaml"
    cfg.write_text(propose_config(xml))
    res = Retargeter(load_robot(xml, cfg))(load_verify_clips(("stand",))[0])
    steps = np.abs(np.diff(res.motion.qpos[:8, 7:], axis=0)).max(axis=1)
    assert steps.max() < 0.1, steps


def test_a_heavily_damped_config_still_settles_its_first_frame(tmp_path, shared):
    """A proposal damps the tracking's steps at 1e-2 (against frame-to-frame chatter). At that
    damping the first frame's light targets (the OP3's head, weight 0.2) crept in by 5 % a solve
    and took the 60-solve cap, 2.2e-3 rad short of where they settle; the first frame's solves
    now damp at most 1e-3."""
    from humotion.retarget.propose import propose_config
    from humotion.retarget.robots import load_robot
    from humotion.retarget.verify import load_verify_clips

    xml = shared / "robots" / "robotis_op3" / "op3.xml"
    cfg = tmp_path / "op3.yaml"
    cfg.write_text(propose_config(xml))
    robot = load_robot(xml, cfg)
    assert robot.config.ik_damping == pytest.approx(1e-2)
    clip = load_verify_clips(("t-pose",))[0]
    settled = Retargeter(robot)(clip).motion.qpos[0]
    longer = Retargeter(robot, IkOptions(first_frame_iterations=400))(clip).motion.qpos[0]
    assert np.abs(settled[7:] - longer[7:]).max() < 2e-4



def test_a_first_frame_at_a_straight_knee_that_bends_both_ways_settles(tmp_path):
    """A bow's first frame on a robot whose knees bend both ways (range -2..2), its soles pinned:
    full Gauss-Newton steps flipped the straight knees by 0.25 rad each solve and never settled
    (0.2 rad from where 400 solves end), so the next frames swung them at the speed limit. A step
    that turns back on the one before now halves the steps' cap: settled."""
    from test_frames import humanoid_xml

    from humotion.motion.poses import pose
    from humotion.retarget.propose import propose_config
    from humotion.retarget.robots import load_robot

    xml, cfg = tmp_path / "bot.xml", tmp_path / "bot.yaml"
    xml.write_text(humanoid_xml())
    cfg.write_text(propose_config(xml))
    robot = load_robot(xml, cfg)
    clip = motion_from(np.repeat(pose("bow")[None].astype(np.float64), 3, axis=0))
    settled = Retargeter(robot)(clip).motion.qpos[0]
    longer = Retargeter(robot, IkOptions(first_frame_iterations=400))(clip).motion.qpos[0]
    assert np.abs(settled[7:] - longer[7:]).max() < 1e-3


def test_a_sole_held_under_a_fast_leg_stays_on_its_pin(shared_data):
    """A run's stance sweeps the G1's leg more than 0.25 rad a frame: its two sub-steps held the
    pinned sole to first order only and left it up to 1.0 mm off its pin a frame (dm_control's
    CMU: 2.9). Sub-steps that leave a pinned sole off its pin are redone twice as fine."""
    from humotion.motion.io import load_motion
    from humotion.retarget.robots import load_robot

    run = load_motion(shared_data / "bandai-namco-2" / "data" / "dataset-2_run_normal_001.bvh")
    m = Retargeter(load_robot("g1"))(run).metrics
    assert m.contact_coverage >= 0.9
    assert m.foot_sliding_max_mm_per_frame <= 0.5, m.foot_sliding_max_mm_per_frame
