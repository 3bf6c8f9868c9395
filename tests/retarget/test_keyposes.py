"""Key poses: mirrored arms by forward kinematics, the reference between keys, a static solve
from a seed far off its key, and an arms-up -> stand -> arms-up motion that comes back to the
stand's own shoulder branch."""

import mujoco
import numpy as np
import pytest

from humotion.motion.canonical import CANONICAL
from humotion.motion.motion import Motion
from humotion.motion.poses import pose
from humotion.retarget.ik import IkOptions
from humotion.retarget.keyposes import (KeyPoses, mirror_map, reference_com, reference_posture,
                                        _mirror_name)
from humotion.retarget.retarget import Retargeter
from humotion.retarget.robots import frame_type_of, load_robot
from humotion.retarget.targets import build_targets, frame_pose


def test_mirror_names():
    assert _mirror_name("l_sho_roll") == "r_sho_roll"
    assert _mirror_name("right_elbow_joint") == "left_elbow_joint"
    assert _mirror_name("knee_l") == "knee_r"
    assert _mirror_name("head_pan") is None


@pytest.mark.parametrize("name", ["humo20", "g1"])
def test_mirrored_arm_is_the_mirror_image(name):
    robot = load_robot(name)
    rt = Retargeter(robot, IkOptions(playback=True, path_only=True))
    ks = rt.key_solver
    m = robot.model
    q = robot.posture().copy()
    rng = np.random.default_rng(0)
    for adr in ks.arms["l"]:
        j = int(np.flatnonzero(m.jnt_qposadr == adr)[0])
        lo, hi = m.jnt_range[j]
        q[adr] = rng.uniform(lo, hi) * 0.5 if m.jnt_limited[j] else rng.uniform(-1, 1)
    mirrored = ks.mirrored_arm(q, "r")
    d = mujoco.MjData(m)

    def wrist(qq, side):
        t = robot.config.target(f"{side}_wrist")
        d.qpos[:] = qq
        d.qpos[:7] = (0, 0, 0, 1, 0, 0, 0)
        mujoco.mj_kinematics(m, d)
        return frame_pose(m, d, t.frame, frame_type_of(m, t.frame, t.frame_type))[0]

    np.testing.assert_allclose(wrist(mirrored, "r"), wrist(q, "l") * [1, -1, 1], atol=2e-3)
    assert len(mirror_map(m)) >= 6


def test_reference_eases_between_key_solutions():
    keys = KeyPoses(np.array([0, 10]), np.array([[0.0, 0.0], [1.0, 2.0]]), ["a", "b"], np.zeros(2))
    ref = reference_posture(keys, 15, np.array([1]))
    assert ref[0, 1] == 0.0 and ref[10, 1] == 2.0 and ref[14, 1] == 2.0  # held after the last key
    assert ref[5, 1] == pytest.approx(1.0)  # smoothstep midpoint
    assert ref[1, 1] < 0.1 * 2.0  # at rest at the key


@pytest.mark.parametrize("name,seed,key", [("g1", "bow", "hands-on-hips"), ("humo20", "stand", "arms-up")])
def test_a_key_far_from_its_seed_is_reached_not_overshot(name, seed, key):
    """From a bow to hands on hips the full Gauss-Newton steps overshot and ended with a
    residual 12,700x the one from the key's own library solution (arms up from a stand: 1,000x);
    capped steps reach the key from either."""
    robot = load_robot(name)
    ks = Retargeter(robot, IkOptions(playback=True, path_only=True)).key_solver
    p = pose(key)[None].astype(np.float64)
    targets = build_targets(p, np.ones(p.shape[:2], bool), 25.0, robot)
    near = ks.solve_from(targets, 0, ks.library_solution(key))[1]
    far = ks.solve_from(targets, 0, ks.library_solution(seed))[1]
    assert far <= 10 * near + 1e-3, (far, near)


def test_the_com_path_eases_from_one_key_solutions_com_to_the_next():
    """A free body of one mass: its CoM is its position; two keys 0.3 m apart in x."""
    model = mujoco.MjModel.from_xml_string(
        "<mujoco><worldbody><body name='b'><freejoint/><geom size='0.1' mass='2'/></body></worldbody></mujoco>")
    q0, q1 = np.array([0, 0, 1, 1, 0, 0, 0.0]), np.array([0.3, -0.1, 1, 1, 0, 0, 0.0])
    keys = KeyPoses(np.array([0, 10]), np.stack([q0, q1]), ["a", "b"], np.zeros(2))
    com = reference_com(keys, 15, model, model.body("b").id)
    np.testing.assert_allclose(com[0], [0, 0], atol=1e-12)
    np.testing.assert_allclose(com[5], [0.15, -0.05], atol=1e-12)  # smoothstep midpoint
    np.testing.assert_allclose(com[14], [0.3, -0.1], atol=1e-12)  # held after the last key
    assert np.linalg.norm(com[1]) < 0.1 * 0.3  # at rest at the key


def test_arms_up_stand_arms_up_comes_back_to_the_stands_own_branch():
    robot = load_robot("humo20")
    fps = 25.0
    up, stand = pose("arms-up").astype(np.float64), pose("stand").astype(np.float64)
    keys_at = [0, 30, 55, 85, 125]
    key_poses = [stand, up, stand, up, stand]
    t = np.arange(126)
    p = np.empty((126, 21, 3))
    for (a, pa), (b, pb) in zip(zip(keys_at, key_poses), zip(keys_at[1:], key_poses[1:])):
        u = ((t[a:b + 1] - a) / (b - a))[:, None, None]
        p[a:b + 1] = pa + (pb - pa) * u
    motion = Motion(p.astype(np.float32), fps, CANONICAL)
    r = Retargeter(robot, IkOptions(playback=True, path_only=True))(motion, np.array(keys_at))
    m = robot.model
    shoulders = [robot.model.joint(n).id for n in robot.joint_names if "sho" in n]
    for k, f in zip(range(len(keys_at)), keys_at):
        q = r.motion.qpos[f]
        np.testing.assert_allclose(q[7:], r.keys.qpos[k, 7:], atol=0.1)
        if key_poses[k] is stand:
            # Back on the stand's own branch: the shoulders as the first stand has them (after
            # an arm over the top, the far branch had pitch near +-pi and the roll flipped).
            for j in shoulders:
                a = m.jnt_qposadr[j]
                assert abs(q[a] - r.keys.qpos[0, a]) < 0.1, (m.joint(j).name, q[a], r.keys.qpos[0, a])
    assert np.abs(r.motion.qpos[-1, 7:] - r.keys.qpos[-1, 7:]).max() <= 0.1


def _arm_through_the_hip():
    """humo20's key solver, its stand, and two left-arm poses: one whose straight way from the
    stand takes the forearm through the hip (``blocked``), one whose way is clear."""
    robot = load_robot("humo20")
    rt = Retargeter(robot, IkOptions(playback=True))
    ks, m = rt.key_solver, rt.solver.model
    stand = rt.solver.posture_q.copy()

    def arm(pitch, elbow):
        q = stand.copy()
        q[m.joint("l_sho_pitch").qposadr[0]], q[m.joint("l_el").qposadr[0]] = pitch, elbow
        return q

    return ks, stand, arm(0.5, -1.32), arm(-1.2, -1.2)


def test_a_key_solution_the_arm_cannot_reach_from_the_last_key_is_passed_over():
    """Of two equally good solutions, the nearest is taken, unless the straight joint-space way
    from the previous key to it runs through the body (the forearm through the hip): then the
    one whose way is clear."""
    ks, stand, blocked, clear = _arm_through_the_hip()
    assert not ks.way_clear(stand, blocked) and ks.way_clear(stand, clear)
    solved = [("blocked", blocked, 0.01), ("clear", clear, 0.01)]
    assert ks._ranked(solved, stand)[0][0] == "blocked"  # the nearer of two equals
    assert ks._ranked(solved, stand, from_key=True)[0][0] == "clear"


def test_a_key_is_chosen_again_when_the_way_to_the_next_key_runs_through_the_body():
    """Keys are chosen one after the other: a key's nearest solution can leave the next key's
    only through the body (a G1 stand reached from a T-pose kept a wrist tucked against the hip,
    then a reach forward took the hand through the hip and the tracking wedged it there). Another
    solution of either key, with clear ways on both sides, is taken instead."""
    ks, stand, blocked, clear = _arm_through_the_hip()
    assert not ks.way_clear(blocked, stand) and ks.way_clear(clear, stand)
    # The earlier key has another solution.
    qs, seeds, res = [blocked, stand], ["blocked", "stand"], [0.01, 0.01]
    ks._clear_ways(qs, seeds, res, [[("blocked", blocked, 0.01), ("clear", clear, 0.01)], [("stand", stand, 0.01)]])
    assert seeds == ["clear", "stand"] and qs[0] is clear
    # The later key has.
    qs, seeds = [stand, blocked], ["stand", "blocked"]
    ks._clear_ways(qs, seeds, res, [[("stand", stand, 0.01)], [("blocked", blocked, 0.01), ("clear", clear, 0.01)]])
    assert seeds == ["stand", "clear"]


def test_a_key_that_gives_a_wrist_alone_leaves_its_elbow_out():
    from humotion.motion.canonical import CANONICAL_INDEX as J
    from humotion.retarget.keyposes import _left_out

    given = np.zeros(21, bool)
    given[J["l_wrist"]] = True
    assert _left_out("l_elbow", given)  # that arm is given in part: its elbow weighs less
    assert not _left_out("l_wrist", given)
    assert not _left_out("r_elbow", given)  # the other arm is not given at all: tracked as is
    assert not _left_out("pelvis", given)


def test_a_key_solve_whose_long_step_crosses_a_pair_takes_shorter_steps(tmp_path):
    """A key solve's long steps (dt 0.2) crossed a configured pair's gap its linearised limit
    did not see coming: on the H1 proposal every seed of the stand key ended with the forearms
    in the hips, the key was solved from the least bad of them (the right elbow at its limit)
    and every plan through stand keys fell. A step that ends in self-collision is halved."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from test_frames import humanoid_xml

    from humotion.retarget.propose import propose_config
    from humotion.retarget.targets import build_targets
    from humotion.retarget.verify import load_verify_clips

    xml = tmp_path / "bot.xml"
    xml.write_text(humanoid_xml(arms="g1"))  # hanging arms, bent elbows, a long hand
    cfg = tmp_path / "bot.yaml"
    cfg.write_text(propose_config(xml))
    robot = load_robot(xml, cfg)
    rt = Retargeter(robot, IkOptions(playback=True, path_only=True))
    p = load_verify_clips(("arms-up",))[0].positions.astype(np.float64)
    targets = build_targets(p, np.ones(p.shape[:2], bool), 25.0, robot)
    q, residual = rt.key_solver.solve_from(targets, len(p) - 1, rt.solver.posture_q)
    assert np.isfinite(residual) and residual < 10.0  # reached, and clear of every configured pair
