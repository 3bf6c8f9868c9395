"""Targets: per-limb scaling to the robot, ground alignment from the data, orientations."""

import numpy as np
import pytest

from humotion.retarget.targets import (build_targets, frame_from_axes, orientation_rule, reach_from_shoulder,
                                      zero_pose_frames)

from rt_helpers import standing


def _targets(robot, p):
    return build_targets(p, np.ones(p.shape[:2], bool), 30.0, robot)


def test_bones_are_scaled_to_the_robot_segments(humo20):
    p = standing(10)
    tg = _targets(humo20, p)
    zero = zero_pose_frames(humo20)
    by = {f.joint: f for f in tg.frames}
    for joint, parent in (("l_wrist", "l_elbow"), ("r_wrist", "r_elbow")):
        d = np.linalg.norm(by[joint].pose[0, 4:] - by[parent].pose[0, 4:])
        robot = np.linalg.norm(zero[by[joint].name][0] - zero[by[parent].name][0])
        assert d == pytest.approx(robot, rel=1e-3)


def test_ground_alignment_does_not_depend_on_where_the_data_puts_the_floor(humo20):
    p = standing(10)
    a = _targets(humo20, p)
    lifted = p.copy()
    lifted[:, :, 2] += 0.37  # a capture whose floor is 37 cm up
    b = _targets(humo20, lifted)
    for fa, fb in zip(a.frames, b.frames):
        np.testing.assert_allclose(fa.pose, fb.pose, atol=1e-6)
    for sole in a.feet:
        assert np.abs(sole.pose[:, 6]).max() < 1e-6  # soles on z = 0 while standing


def test_standing_figure_has_neutral_orientations():
    p = standing(3)
    present = np.ones(21, bool)
    for kind in ("pelvis", "trunk", "torso", "head"):
        np.testing.assert_allclose(orientation_rule(kind, p, present), np.tile(np.eye(3), (3, 1, 1)), atol=1e-6)
    # Turning the figure 90 degrees about z turns the pelvis frame with it.
    R = np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1.0]])
    turned = p @ R.T
    np.testing.assert_allclose(orientation_rule("pelvis", turned, present)[0], R, atol=1e-6)
    assert frame_from_axes(np.array([[0, 1.0, 0]]), np.array([[0, 0, 1.0]])).shape == (1, 3, 3)


def test_limbs_are_scaled_by_the_bones_the_keys_give(humo20):
    """A hand-written key that puts the elbow 11 cm from the shoulder (the stand has 28 cm):
    interpolated, most frames carry that short upper arm. Scaled from the given full-body keys
    the arm keeps the stand's scale; scaled from the filled frames it would double."""
    from rt_helpers import J

    fps, T = 25.0, 60
    p = standing(T, fps)
    sho = p[0, J["r_shoulder"]]
    key = np.array([0.05, -0.1, 0.0]) + sho  # elbow 11 cm out from the shoulder, at its height
    u = np.clip(1.0 - np.abs(np.arange(T) - 30) / 25.0, 0, 1)[:, None]
    p[:, J["r_elbow"]] = p[:, J["r_elbow"]] + u * (key - p[:, J["r_elbow"]])
    mask = np.ones((T, 21), bool)
    given = np.zeros((T, 21), bool)
    given[[0, T - 1]] = True  # the two stand keys, whole bodies
    given[30, [J["r_elbow"]]] = True
    stand = build_targets(standing(T, fps), mask, fps, humo20).scale_info["r_elbow"]
    from_keys = build_targets(p, mask, fps, humo20, given=given).scale_info["r_elbow"]
    from_frames = build_targets(p, mask, fps, humo20).scale_info["r_elbow"]
    assert from_keys == pytest.approx(stand, rel=1e-6)
    assert from_frames > 1.3 * stand


def test_a_wrist_given_without_its_elbow_is_reached_from_the_shoulder():
    """A key gives a raised wrist; the elbow (interpolated) still hangs by the side. Scaled
    segment by segment (upper arm x1.0, forearm x0.5) the hand's target would sit 0.11 m above
    the shoulder; from the shoulder, by the arm's length ratio, it is at arm's length, straight up,
    and the elbow on the way to it."""
    from humotion.motion.canonical import CANONICAL_INDEX as J

    p = np.zeros((2, 21, 3))
    p[:, J["l_shoulder"]] = [0, 0.2, 1.4]
    p[:, J["l_elbow"]] = [0, 0.2, 1.1]   # hanging: 0.3 below the shoulder
    p[:, J["l_wrist"]] = [0, 0.2, 1.9]   # given: 0.5 above the shoulder
    pos = {"l_shoulder": np.tile([0, 0.1, 1.0], (2, 1)), "l_elbow": np.zeros((2, 3)), "l_wrist": np.zeros((2, 3))}
    key_joints = np.zeros((2, 21), bool)
    key_joints[1, J["l_wrist"]] = True
    # robot upper arm 0.3 (scale 1.0 of a 0.3 human upper arm), forearm 0.125 (0.5 of 0.25)
    reach_from_shoulder(pos, p, ("l_shoulder", "l_elbow", "l_wrist"), [0.3, 0.125],
                        {"l_elbow": 1.0, "l_wrist": 0.5}, key_joints)
    k = 0.425 / 0.55
    np.testing.assert_allclose(pos["l_wrist"][1], [0, 0.1, 1.0 + k * 0.5])
    np.testing.assert_allclose(pos["l_elbow"][1], [0, 0.1, 1.0 + 0.3 / 0.425 * k * 0.5])
    np.testing.assert_allclose(pos["l_wrist"][0], 0.0)  # not a key that leaves the elbow out: untouched


@pytest.mark.parametrize("facing", [0.0, np.pi])
def test_a_slanted_trunk_keeps_its_own_slant_turned_as_the_human_faces(tmp_path, facing):
    """Booster T1's chest frame sits 62 mm behind its waist's: scaled from the human's upright
    spine, the chest target stood straight over the waist, the arms hung from there pulled its
    soles 6 cm off their targets and its arms 24 deg off the human's. The offset keeps the robot's
    slant, turned the way the human faces."""
    from humotion.retarget.propose import propose_config
    from humotion.retarget.robots import load_robot
    from scipy.spatial.transform import Rotation

    from test_frames import humanoid_xml

    xml = tmp_path / "bot.xml"
    xml.write_text(humanoid_xml().replace('<body name="spine" pos="0.0000 0.0000 0.1000">',
                                          '<body name="spine" pos="-0.0600 0.0000 0.1000">'))
    assert "-0.0600 0.0000 0.1000" in xml.read_text()
    cfg = tmp_path / "bot.yaml"
    cfg.write_text(propose_config(xml))
    robot = load_robot(xml, cfg)
    zero = zero_pose_frames(robot)
    by = {t.joint: t.frame for t in robot.config.targets}
    slant = zero[by["chest"]][0] - zero[by["pelvis"]][0]
    p = standing(3) @ Rotation.from_rotvec([0, 0, facing]).as_matrix().T
    got = {f.joint: f.pose[0, 4:] for f in _targets(robot, p).frames}
    offset = got["chest"] - got["pelvis"]
    turned = Rotation.from_rotvec([0, 0, facing]).apply(slant)
    cos = offset @ turned / (np.linalg.norm(offset) * np.linalg.norm(turned))
    assert np.degrees(np.arccos(min(cos, 1.0))) < 2.0, (offset, turned)


def test_the_body_is_carried_ahead_of_the_feet_as_the_reference_stand_carries_it(tmp_path, humo20):
    """A robot whose standing reference pose carries its pelvis ahead of its ankles (its foot
    reaches far ahead of the ankle: dm_control's CMU, the H1, the GR1T2) stood as a human does,
    pelvis over ankles, with its CoM at its heels. The body above the legs is carried ahead of
    the feet by the reference stand's offset; a robot that stands with them aligned keeps the
    human's."""
    from humotion.motion.poses import pose
    from humotion.retarget.robots import load_robot, robot_config_path
    from humotion.retarget.targets import stance_offset

    assert stance_offset(humo20) == 0.0
    src = robot_config_path("humo20")
    text = src.read_text().replace("mjcf: humo20.xml", f"mjcf: {src.parent / 'humo20.xml'}")
    for side in "lr":  # the ankles as targets, to measure the pelvis against
        text = text.replace(f"{side}_ankle:    {{frame: {side}_ankle_c, type: site, position_weight: 0.0}}",
                            f"{side}_ankle:    {{frame: {side}_ankle_c, type: site, position_weight: 0.1}}")
    (tmp_path / "upright.yaml").write_text(text)
    (tmp_path / "leaning.yaml").write_text(text.replace(
        "posture_keyframe: stand\n", "posture_keyframe: stand\nreference_pose: {l_hip_pitch: 0.15, r_hip_pitch: -0.15}\n"))
    upright, leaning = (load_robot(src.parent / "humo20.xml", tmp_path / f"{n}.yaml") for n in ("upright", "leaning"))
    offset = stance_offset(leaning)
    assert abs(offset) > 0.02 and abs(stance_offset(upright)) < 1e-3, offset

    def pelvis_ahead(robot):
        p = pose("stand")[None].repeat(3, axis=0).astype(np.float64)
        tg = build_targets(p, np.ones(p.shape[:2], bool), 25.0, robot)
        at = {f.joint: f.pose[0, 4] for f in tg.frames if f.joint}
        return at["pelvis"] - 0.5 * (at["l_ankle"] + at["r_ankle"]), tg.scale_info["stance_offset_m"]

    base, zero = pelvis_ahead(upright)
    moved, told = pelvis_ahead(leaning)
    assert zero == pytest.approx(0.0, abs=1e-3) and told == pytest.approx(offset)
    assert moved - base == pytest.approx(offset, abs=2e-3)


def test_the_stance_offset_is_a_standing_robots_and_eases_out_as_the_human_steps():
    """Carried ahead while walking, the H1's trailing leg reached past full stretch and its
    pelvis tilted 10 deg: the offset holds while the pelvis is still and eases out as it moves."""
    from humotion.retarget.targets import STEP_SPEED, standing_weight

    fps = 30.0
    t = np.arange(150) / fps
    x = np.where(t < 2.0, 0.0, 1.0 * (t - 2.0))  # stands 2 s, then walks at 1 m/s
    pelvis = np.stack([x, np.zeros_like(x), np.full_like(x, 0.9)], axis=1)
    w = standing_weight(pelvis, fps)
    assert np.allclose(w[: int(1.5 * fps)], 1.0) and np.allclose(w[int(2.6 * fps):], 0.0)
    assert np.all(np.abs(np.diff(w)) <= 1.0 / (0.5 * fps) + 1e-9)  # eased, not switched
    assert STEP_SPEED < 1.0


@pytest.mark.parametrize("name", ["g1", "humo20"])
def test_a_bow_leaves_the_sole_targets_where_the_feet_stand(name):
    """Stand -> bow -> stand with the human's feet still: the G1's pelvis frame sits 10 cm above
    its hip joints, and turning the hips about it with the bowing pelvis slid the sole targets
    6 cm back (humo20 1.6 cm). Turned about the hips, the soles' targets stay put."""
    from humotion.motion.poses import pose
    from humotion.retarget.robots import load_robot

    stand, bow = pose("stand").astype(np.float64), pose("bow").astype(np.float64)
    u = np.concatenate([np.linspace(0, 1, 25), np.ones(10), np.linspace(1, 0, 25)])[:, None, None]
    p = stand + u * (bow - stand)
    robot = load_robot(name)
    targets = build_targets(p, np.ones(p.shape[:2], bool), 25.0, robot)
    for sole in targets.frames[-2:]:
        assert np.ptp(sole.pose[:, 4:6], axis=0).max() < 0.005, (sole.name, np.ptp(sole.pose[:, 4:6], axis=0))
