"""robot-config proposals from structure and geometry: a y-up, bone-named or unnamed humanoid
loads with zero edits, stands z-up facing +x, its soles on the lowest faces."""

import re

import mujoco
import numpy as np
import pytest
import yaml

from humotion.retarget.propose import find_anatomy, propose_config
from humotion.retarget.robot_config import parse_robot_config
from humotion.retarget.robots import load_robot, robot_config_path

from test_frames import humanoid_xml


def _propose(tmp_path, **kw):
    xml = tmp_path / "bot.xml"
    xml.write_text(humanoid_xml(**kw))
    text = propose_config(xml)
    cfg = tmp_path / "bot.yaml"
    cfg.write_text(text)
    return xml, cfg, text


def _world(robot, q=None):
    d = mujoco.MjData(robot.model)
    d.qpos[:] = robot.reference_qpos if q is None else q
    mujoco.mj_kinematics(robot.model, d)
    return d


@pytest.mark.parametrize("axes", ["zup", "yup", "xup"])
@pytest.mark.parametrize("names", ["bones", "plain"])
def test_proposal_loads_unedited_and_stands_z_up_facing_x(tmp_path, axes, names):
    xml, cfg, text = _propose(tmp_path, axes=axes, names=names)
    assert ("\nframe:" in text) == (axes != "zup")
    robot = load_robot(xml, cfg)
    d = _world(robot)
    site = lambda n: d.site(n).xpos
    assert site("hm_head")[2] > site("hm_l_sole")[2] + 1.0
    assert site("hm_l_wrist")[1] > 0.15 and site("hm_r_wrist")[1] < -0.15  # left is +y
    # the T-posed arms hang in the reference pose, the hands' targets with them
    for s in "lr":
        assert site(f"hm_{s}_wrist")[2] < site(f"hm_{s}_elbow")[2] - 0.15 < site(f"hm_{s}_shoulder")[2] - 0.3
    assert site("hm_l_knee")[2] > site("hm_l_ankle")[2] and site("hm_l_hip")[1] > 0 > site("hm_r_hip")[1]
    # every target site (the root body's too: it is the one the frame turns) is level, facing +x
    m = robot.model
    for i in range(m.nsite):
        if m.site(i).name.startswith("hm_"):
            assert np.allclose(d.site_xmat[i].reshape(3, 3), np.eye(3), atol=1e-6), m.site(i).name
    assert np.allclose(site("hm_pelvis"), d.xpos[m.body(robot.config.root_body).id])
    # the sole sites sit on the lowest face of the foot boxes
    lowest = min(d.geom_xpos[g][2] - np.abs(d.geom_xmat[g].reshape(3, 3)[2]) @ robot.model.geom_size[g]
                 for g in range(robot.model.ngeom) if int(robot.model.geom_type[g]) == int(mujoco.mjtGeom.mjGEOM_BOX))
    assert abs(d.site("hm_l_sole").xpos[2] - lowest) < 1e-6


def test_splayed_zero_pose_gets_a_standing_reference_pose(tmp_path):
    xml, cfg, text = _propose(tmp_path, axes="yup", splay=0.3)
    raw = yaml.safe_load(text)
    assert raw["reference_pose"], "splayed legs need a reference pose"
    robot = load_robot(xml, cfg)
    d = _world(robot)
    for s in "lr":
        assert abs(d.site(f"hm_{s}_hip").xpos[1] - d.site(f"hm_{s}_ankle").xpos[1]) < 0.01
        assert np.allclose(d.site(f"hm_{s}_sole").xmat.reshape(3, 3), np.eye(3), atol=1e-3)  # level
    # the posture task and the physics check's posture start from it
    assert np.allclose(robot.posture(), robot.reference_qpos)
    spec_model = robot.spec().compile()
    assert np.allclose(spec_model.key("humotion_reference").qpos, robot.reference_qpos)


@pytest.mark.parametrize("axes", ["zup", "yup"])
def test_a_thigh_hung_outboard_of_its_hip_roll_gets_its_hip_over_the_ankle(tmp_path, axes):
    """As on the Unitree H1 (its thighs hang from pitch joints 115 mm outboard of the roll
    joints): the hip target sits over the ankle, so a human's stand asks for the robot's own
    stance width; at the roll joint, the sole targets came 60 mm inside each foot."""
    from humotion.motion.poses import pose
    from humotion.retarget.targets import build_targets

    xml, cfg, _ = _propose(tmp_path, axes=axes, hip_link=0.06)
    robot = load_robot(xml, cfg)
    d = _world(robot)
    for s in "lr":
        assert abs(d.site(f"hm_{s}_hip").xpos[1] - d.site(f"hm_{s}_ankle").xpos[1]) < 0.005
    p = pose("stand")[None].astype(np.float64)
    targets = build_targets(p, np.ones(p.shape[:2], bool), 25.0, robot)
    width = [f.pose[0, 5] for f in targets.frames if f.name in ("hm_l_sole", "hm_r_sole")]
    stands = d.site("hm_l_sole").xpos[1] - d.site("hm_r_sole").xpos[1]
    assert abs((width[0] - width[1]) - stands) < 0.01, (width, stands)


def test_collision_pairs_skip_bodies_touching_at_rest(tmp_path):
    xml, cfg, text = _propose(tmp_path)
    raw = yaml.safe_load(text)
    robot = load_robot(xml, cfg)
    m = robot.model
    d = _world(robot)
    mujoco.mj_collision(m, d)
    resting = {frozenset((m.body(int(m.geom_bodyid[c.geom1])).name, m.body(int(m.geom_bodyid[c.geom2])).name))
               for c in d.contact[:d.ncon]}
    pairs = {frozenset((a, b)) for x, y in raw["collision_pairs"] for a in x for b in y}
    assert pairs, "limbs that can swing into each other need pairs"
    assert not pairs & resting
    assert frozenset(("lradius", "rradius")) in pairs  # hand against hand (a clap)
    assert frozenset(("lradius", "spine")) in pairs  # forearm against the trunk
    # The upper arm too (the OP3 proposal's touched its torso on a wave), unless adjacent to it.
    assert frozenset(("lhumerus", "hips")) in pairs and frozenset(("lhumerus", "rhumerus")) in pairs
    assert frozenset(("lhumerus", "spine")) not in pairs


def test_an_arm_is_paired_with_itself_past_its_next_joint(tmp_path):
    """dm_control's CMU put its thumb into its own fingers on hands-on-hips, a pair the proposal
    never had (it paired limbs only with other limbs and the trunk). Within an arm, bodies that
    are not parent and child and do not touch at rest are paired too."""
    xml = tmp_path / "bot.xml"
    xml.write_text(humanoid_xml(arms="g1"))
    raw = yaml.safe_load(propose_config(xml))
    pairs = {frozenset((a, b)) for x, y in raw["collision_pairs"] for a in x for b in y}
    assert frozenset(("lscapula", "lpalm")) in pairs and frozenset(("lhumerus", "lpalm")) in pairs
    assert frozenset(("rscapula", "rwrist")) in pairs
    assert frozenset(("lhumerus", "lradius")) not in pairs and frozenset(("lwrist", "lpalm")) not in pairs  # parent, child



def test_a_leg_is_paired_with_itself_past_its_next_joint(tmp_path):
    """A run's heel kick folded the OP3's ankle 20 mm into its own hip link: no pair held them
    apart (legs were paired only with the other leg). Within a leg, bodies that are not parent
    and child and do not touch at rest are paired too."""
    xml = tmp_path / "bot.xml"
    xml.write_text(humanoid_xml())
    raw = yaml.safe_load(propose_config(xml))
    pairs = {frozenset((a, b)) for x, y in raw["collision_pairs"] for a in x for b in y}
    for s in "lr":
        assert frozenset((f"{s}femur", f"{s}foot")) in pairs  # the foot against its own thigh
        assert frozenset((f"{s}femur", f"{s}tibia")) not in pairs and frozenset((f"{s}tibia", f"{s}foot")) not in pairs

def test_anatomy_finds_limbs_by_structure_not_names(tmp_path):
    m = mujoco.MjModel.from_xml_string(humanoid_xml(names="plain"))
    a = find_anatomy(m)
    assert set(a.arms) == set(a.legs) == {"l", "r"}
    assert a.legs["l"].tip[1] > 0 and a.arms["r"].tip[1] < 0
    assert a.frame.is_identity and a.frame.evidence == "feet"


@pytest.mark.parametrize("name", ["humo20"])
def test_bundled_robot_proposal_loads_as_is(tmp_path, name):
    mjcf = robot_config_path(name).parent / f"{name}.xml"
    text = propose_config(mjcf)
    parse_robot_config(yaml.safe_load(text), path=tmp_path / "x.yaml")
    cfg = tmp_path / "p.yaml"
    cfg.write_text(text)
    robot = load_robot(mjcf, cfg)
    assert robot.config.target("l_wrist") is not None and len(robot.config.collision_pairs) > 0


def test_motor_driven_model_gets_an_actuators_section_and_servo_model_none(tmp_path):
    _, _, text = _propose(tmp_path, motors=True)
    raw = yaml.safe_load(text)
    joints = raw["actuators"]["joints"]
    assert len(joints) == 18  # 16 motors, and spine_y and neck with none
    assert all(joints[j]["force"] == 50 for j in joints if j not in ("spine_y", "neck"))  # ctrlrange 1 x gear 50
    assert joints["spine_y"]["force"] > 0  # no motor: from the mass
    assert "actuators" not in yaml.safe_load(propose_config(robot_config_path("humo20").parent / "humo20.xml"))


def test_servo_gains_follow_what_each_joint_carries(tmp_path):
    """A knee holds half the body up, an elbow only the forearm: kp 10x the gravity stiffness of
    the load, damping critical for its inertia (one mass-proportional kp gave both the same)."""
    _, _, text = _propose(tmp_path)
    joints = yaml.safe_load(text)["actuators"]["joints"]
    assert joints["lknee"]["kp"] > 20 * joints["lelbow"]["kp"]
    assert joints["lknee"]["kp"] == joints["rknee"]["kp"]
    # critical damping: kv / (2 sqrt(kp)) is the root of the load's inertia, far more at the knee
    root_inertia = {j: joints[j]["damping"] / (2 * joints[j]["kp"] ** 0.5) for j in ("lknee", "lelbow")}
    assert root_inertia["lknee"] > 5 * root_inertia["lelbow"]


def test_an_ankle_roll_on_its_own_link_carries_the_body_too(tmp_path):
    """The G1's ankle roll sits on the sole's link, below the pitch: counted as carrying only the
    foot, it got kp 1.9 N m/rad against the pitch's 1066."""
    _, _, text = _propose(tmp_path, roll_link=True)
    joints = yaml.safe_load(text)["actuators"]["joints"]
    assert joints["lankle_x"]["kp"] > 0.3 * joints["lankle_y"]["kp"]


def test_a_tall_robot_without_servos_stands_on_the_proposed_gains(tmp_path):
    """kp = 7 N m/rad per kg of mass ignores the lever: a figure twice the size (3 m, 290 kg) sags
    and falls 2.6 s into a still stand on such servos; gains from what each joint carries hold it."""
    from humotion.retarget.verify import verify_robot

    xml, cfg, text = _propose(tmp_path, scale=2.0)
    (row,) = verify_robot(load_robot(xml, cfg), clips=("stand",))
    assert row.figures["physics"] == "passed", row.failures
    raw = yaml.safe_load(text)
    mass = float(mujoco.MjModel.from_xml_path(str(xml)).body_subtreemass[0])
    raw["actuators"] = {"default": {"kp": 7.0 * mass, "damping": 0.35 * mass, "force": 1.7 * mass}}
    weak = tmp_path / "weak.yaml"
    weak.write_text(yaml.safe_dump(raw))
    (row,) = verify_robot(load_robot(xml, weak), clips=("stand",))
    assert row.figures["physics"] == "failed" and any("fell" in what for what, _ in row.failures)
    # The still plan balances: the table says so and which leg servo lagged it most.
    what, hint = next((w, h) for w, h in row.failures if "fell" in w)
    assert "the plan balances" in what and "rad off the plan" in what, what
    lagging = hint.split("actuators.joints.")[1].split(")")[0]
    assert lagging in ("lhip_x", "lhip_y", "lknee", "lankle_y", "lankle_x", "rhip_x", "rhip_y", "rknee", "rankle_y",
                       "rankle_x"), lagging


def test_a_straight_zero_pose_gets_a_bent_knee_stand_with_the_com_over_the_soles(tmp_path):
    xml, cfg, text = _propose(tmp_path)
    raw = yaml.safe_load(text)
    assert raw["reference_pose"]["lknee"] != 0 and 0.95 < raw["leg_reach"] < 0.99
    robot = load_robot(xml, cfg)
    d = _world(robot)
    mujoco.mj_comPos(robot.model, d)
    soles = np.mean([d.site(f"hm_{s}_sole").xpos for s in "lr"], axis=0)
    com = d.subtree_com[robot.model.body(robot.config.root_body).id]
    assert np.linalg.norm((com - soles)[:2]) < 0.01
    for s in "lr":  # the knee ahead of the hip-ankle line, the soles level
        hip, knee, ankle = (d.site(f"hm_{s}_{j}").xpos for j in ("hip", "knee", "ankle"))
        assert knee[0] > (hip[0] + ankle[0]) / 2 + 0.02
        assert np.allclose(d.site(f"hm_{s}_sole").xmat.reshape(3, 3), np.eye(3), atol=1e-3)


def test_an_elbow_target_sits_on_the_forearm_line_not_on_the_servo_horn(tmp_path):
    """The OP3's elbow link origin sits on its servo horn 19 mm off the forearm's line: a target
    there made the arm twist to put the horn on the human's line (arms up 21 deg off, torque
    2.4x). The target is where the elbow's axis passes the middle of the forearm."""
    xml, cfg, _ = _propose(tmp_path, horn=0.02)
    robot = load_robot(xml, cfg)
    d = _world(robot, robot.model.qpos0)  # zero pose: the arms straight out
    m = robot.model
    for s in "lr":
        origin = d.xpos[m.body(f"{s}radius").id]
        elbow, wrist = d.site(f"hm_{s}_elbow").xpos, d.site(f"hm_{s}_wrist").xpos
        assert abs(origin[2] - elbow[2]) > 0.015  # off the horn ...
        assert abs(elbow[2] - wrist[2]) < 1e-3  # ... onto the forearm's line
        assert abs(elbow[2] - d.site(f"hm_{s}_shoulder").xpos[2]) < 1e-3


def test_the_mjcfs_servo_speed_is_the_proposed_speed_limit(tmp_path):
    """humo20.xml states its servos' 4.8 rad/s; a proposal planning at 10 failed the physics
    check (2.1x the servo's speed) on arms up."""
    _, _, text = _propose(tmp_path, servo_speed=4.8)
    assert yaml.safe_load(text)["velocity_limits"] == {"default": 4.8}
    _, _, text = _propose(tmp_path)
    assert yaml.safe_load(text)["velocity_limits"] == {"default": 10.0}


def test_a_joints_damping_bounds_its_proposed_speed(tmp_path):
    """The physics check's inverse dynamics counts the MJCF's joint damping: at force / damping
    rad/s it takes the joint's whole force limit (Menagerie's OP3: 5 N m over 1.084 N m s/rad,
    4.6 rad/s, the XM430's own no-load speed), and a proposal planning at the 10 rad/s default
    failed the check's torques. Such joints get that speed; undamped ones keep the default."""
    xml = tmp_path / "bot.xml"
    text = humanoid_xml(motors=True)  # gear 50, ctrl +-1: 50 N m
    xml.write_text(text.replace('<joint name="lsho_x"', '<joint damping="10" name="lsho_x"'))
    assert yaml.safe_load(propose_config(xml))["velocity_limits"] == {"default": 10.0, "lsho_x": 5.0}
    xml.write_text(re.sub(r'<joint name="(\w+)" axis', r'<joint damping="20" name="\1" axis', text))
    speeds = yaml.safe_load(propose_config(xml))["velocity_limits"]
    assert all(speeds[j] == 2.5 for j in re.findall(r'<motor joint="(\w+)"', text))
    xml.write_text(re.sub(r'<joint name="(\w+)" axis', r'<joint damping="2" name="\1" axis', text))
    assert yaml.safe_load(propose_config(xml))["velocity_limits"] == {"default": 10.0}  # 25 rad/s: over the default


def test_the_proposed_feet_are_the_geoms_that_stand_on_the_floor(tmp_path):
    """humo20's ankle geom sits above its sole: a foot that included it has corners that never
    settle flat, and no foot is ever held (coverage 0.04 on a Bandai walk, 0.94 without it).
    The proposal names the sole geoms only, and holds the feet of a standing figure."""
    from humotion.retarget.retarget import Retargeter, stand_motion

    mjcf = robot_config_path("humo20").parent / "humo20.xml"
    cfg = tmp_path / "p.yaml"
    cfg.write_text(propose_config(mjcf))
    robot = load_robot(mjcf, cfg)
    assert {f.geoms for f in robot.config.feet} == {("l_foot_long", "l_foot_wide"), ("r_foot_long", "r_foot_wide")}
    metrics = Retargeter(robot)(stand_motion(30, 30.0)).metrics
    assert metrics.contact_coverage > 0.9


def test_a_foot_whose_frame_tilts_from_its_flat_sole_is_held_on_a_walk(tmp_path):
    """A dm_control CMU foot: its heel capsule pitched 8 deg in the foot body's frame, sphere toes
    on a hinge. Laid flat, the foot body's frame tilts from the sole, and IK sole corners boxed
    across the body's own z never read as down on a level sole frame: the CMU walks held their
    feet in 0.07 / 0.00 of the human's contact frames. The corners lie across the floor's side
    of the body in the standing pose (:func:`humotion.retarget.limits.body_sole_corners`), the
    sole frame level; the walk's feet are held."""
    from humotion.retarget.retarget import Retargeter
    from humotion.retarget.verify import load_verify_clips

    xml, cfg, _ = _propose(tmp_path, feet="tilted")
    robot = load_robot(xml, cfg)
    (walk,) = load_verify_clips(("walk",))
    metrics = Retargeter(robot)(walk).metrics
    assert metrics.contact_coverage >= 0.8


def test_a_shoulder_target_on_a_bracket_link_sits_on_the_arms_line(tmp_path):
    """The OP3's shoulder roll link (a servo bracket) has its origin and servo 19-24 mm off the
    arm's line: a shoulder target at the link's middle sat 2.2 mm in front of the elbow and
    wrist, an offset a straight arm makes only by bending the elbow and swinging the shoulder
    pitch, which at the T-pose (the arm along the pitch axis) swings freely: on arms up the pitch
    went 0.16 -> 0.20 -> -0.08 rad in 4 frames, 1.10x the servo's torque. The shoulder target is
    on the roll axis where it passes the elbow's line; the pitch holds still over the clip."""
    from humotion.retarget.retarget import Retargeter
    from humotion.retarget.verify import load_verify_clips

    xml, cfg, _ = _propose(tmp_path, bracket=0.02)
    robot = load_robot(xml, cfg)
    d = _world(robot, robot.model.qpos0)
    for s in "lr":  # zero pose: the arms straight out
        shoulder, elbow, wrist = (d.site(f"hm_{s}_{j}").xpos for j in ("shoulder", "elbow", "wrist"))
        line = (wrist - elbow) / np.linalg.norm(wrist - elbow)
        off = (shoulder - elbow) - ((shoulder - elbow) @ line) * line
        assert np.linalg.norm(off) < 1e-4
    res = Retargeter(robot)(load_verify_clips(("arms-up",))[0])
    pitch = res.motion.qpos[:, robot.model.joint("rsho_y").qposadr[0]]
    # No flip: at the T-pose the posture's pull (its hanging arms' pitch) turns the arm about
    # its own line, smoothly and back.
    assert np.abs(np.diff(pitch)).max() < 0.05 and np.ptp(pitch) < 0.1 and abs(pitch[-1] - pitch[0]) < 0.02


@pytest.mark.parametrize("mjcf, clip", [("robotis_op3/op3.xml", "arms-up"), ("unitree_g1/g1.xml", "bow")])
def test_real_robots_proposals_hold_the_clip_that_failed(tmp_path, shared, mjcf, clip):
    """The OP3's arms up (its shoulder pitch flipped at the T-pose: 1.10x the servo's torque) and
    the G1's bow (its hip targets on the hip pitch links' origins, 53 mm inside the thighs' line,
    put the knee targets inside the knees: at the bow's straight knee the IK alternated between
    two solutions frame by frame, knee -0.08 / +0.03 rad, and the G1 fell 2.7 s in). With the
    shoulder and hip targets on the limb's line both pass, the knees and shoulders held still."""
    from humotion.retarget.verify import verify_robot

    xml = shared / "robots" / mjcf
    cfg = tmp_path / "p.yaml"
    cfg.write_text(propose_config(xml))
    robot = load_robot(xml, cfg)
    (row,) = verify_robot(robot, clips=(clip,))
    assert row.passed, row.failures
    d = _world(robot, robot.model.qpos0)
    for s in "lr":  # zero pose (legs straight): the hip target above the knee's
        off = d.site(f"hm_{s}_hip").xpos - d.site(f"hm_{s}_knee").xpos
        assert np.linalg.norm(off[:2]) < 0.01, off


def test_the_collision_margin_grows_with_the_robots_height(tmp_path):
    """A 1.5 m robot's hands swing centimetres between solves and its servos lag the plan: the
    GR1's 10 mm margin let its hands into its thighs in physics (25 mm keeps them out)."""
    margins = {}
    for scale in (0.5, 1.0, 1.8):
        (tmp_path / f"s{scale}").mkdir()
        _, cfg, _ = _propose(tmp_path / f"s{scale}", scale=scale)
        config = parse_robot_config(yaml.safe_load(cfg.read_text()), path=cfg)
        margins[scale] = (config.collision_margin, config.collision_distance)
    assert margins[0.5][0] <= margins[1.0][0] < margins[1.8][0] <= 0.03
    assert min(m for m, _ in margins.values()) >= 0.01
    assert all(d >= 3 * m - 1e-9 for m, d in margins.values())


def test_a_floor_off_z0_in_the_mjcf_is_said_in_the_proposal(tmp_path):
    """The GR1's file lays its own floor 0.97 m below its root; every model built from the
    config leaves it out, and the proposal says so."""
    xml = tmp_path / "bot.xml"
    xml.write_text(humanoid_xml().replace("<worldbody>", '<worldbody><geom name="low" type="plane" size="1 1 0.1" pos="0 0 -0.97"/>', 1))
    text = propose_config(xml)
    assert "# Left out on load, the MJCF's own floor: plane `low` at z = -0.970 m" in text
    cfg = tmp_path / "bot.yaml"
    cfg.write_text(text)
    robot = load_robot(xml, cfg)
    assert mujoco.mjtGeom.mjGEOM_PLANE not in robot.model.geom_type


def test_a_proposal_damps_its_ik_steps(tmp_path):
    """dm_control's CMU 2020 wrist twists, held by the posture only, alternated +-0.02 rad frame by
    frame with its hands against its thighs at the IK's 1e-3 damping (1.19x its ankle motors
    standing); Apollo's bow spiked a wrist roll to 2.7x its motor. Proposals damp at 1e-2 (both
    pass); a hand-written config keeps its own (humo20's: the default)."""
    from humotion.retarget.propose import PROPOSED_DAMPING

    xml, cfg, _ = _propose(tmp_path)
    assert load_robot(xml, cfg).config.ik_damping == PROPOSED_DAMPING == 0.01
    assert load_robot("humo20").config.ik_damping == 1e-3


def test_weak_ankles_stand_with_the_com_nearer_them(tmp_path):
    """dm_control's CMU 2020 humanoid (67 kg on 20 N m ankle motors) stood with its CoM over the
    middle of its feet, 8 cm ahead of its ankles: 1.08x the motors, and it fell. A stand that
    loads a leg joint past LOAD_MAX of its limit moves the CoM toward the ankles (here 3.4 cm:
    1.72x -> 0.5) and stands; strong ankles keep it over the middle."""
    import re

    from humotion.retarget.propose import LOAD_MAX
    from humotion.retarget.verify import verify_robot

    def ahead_of_ankles(gear):
        xml = tmp_path / f"bot{gear}.xml"
        xml.write_text(re.sub(r'<motor joint="([lr])ankle_y" gear="50"', rf'<motor joint="\1ankle_y" gear="{gear}"',
                              humanoid_xml(motors=True)))
        cfg = tmp_path / f"bot{gear}.yaml"
        cfg.write_text(text := propose_config(xml))
        robot = load_robot(xml, cfg)
        d = _world(robot)
        mujoco.mj_comPos(robot.model, d)
        return robot, text, d.subtree_com[1][0] - d.xpos[robot.model.body("lfoot").id][0]

    strong, text, strong_ahead = ahead_of_ankles(50)
    assert "CoM stands" not in text
    weak, text, weak_ahead = ahead_of_ankles(5)
    ratios = re.search(r"behind the soles' middle: there lankle_y carries ([\d.]+) of its force limit, here ([\d.]+)", text)
    assert ratios and float(ratios[1]) > 1.5 and float(ratios[2]) <= LOAD_MAX + 0.01
    assert 0.0 < weak_ahead < strong_ahead - 0.02
    (row,) = verify_robot(weak, clips=("stand",))
    assert row.passed, row.failures


def test_a_joint_spring_its_motor_cannot_hold_narrows_the_joints_range(tmp_path):
    """dm_control's CMU humanoid springs its clavicles at 200 N m/rad against 20 N m motors: the
    retarget held one 0.175 rad off the spring's rest (its range's end) and the check read 35 N m.
    The proposal keeps a sprung joint where the spring takes at most half of what its motor has
    left standing, and its servo's kp counts the spring; an unsprung joint keeps its range."""
    xml = tmp_path / "bot.xml"
    xml.write_text(humanoid_xml(motors=True).replace('<joint name="lsho_x"', '<joint stiffness="500" name="lsho_x"'))
    cfg = tmp_path / "bot.yaml"
    cfg.write_text(propose_config(xml))
    raw = yaml.safe_load(cfg.read_text())
    lo, hi = raw["joint_ranges"]["lsho_x"]
    assert -50 / 500 / 2 <= lo < 0 < hi <= 50 / 500 / 2  # gear 50 x ctrlrange 1, half of it, over 500 N m/rad
    assert set(raw["joint_ranges"]) == {"lsho_x"}
    assert raw["actuators"]["joints"]["lsho_x"]["kp"] >= 10 * 500 > raw["actuators"]["joints"]["rsho_x"]["kp"]
    robot = load_robot(xml, cfg)
    j = robot.model.joint("lsho_x").id
    assert np.allclose(robot.model.jnt_range[j], [lo, hi], atol=1e-4)


def test_hinges_the_mjcf_leaves_unlimited_get_the_range_their_servo_can_be_commanded_over(tmp_path):
    """Menagerie's OP3 states no joint range: the IK wound a shoulder to -6.2 rad, past its
    servo's +-pi, at the speed limit. The proposal ranges an unlimited hinge where its position
    servo can be commanded (ctrlrange over gear), a motor-driven one a turn either way; a limited
    hinge keeps the MJCF's range."""
    xml = tmp_path / "bot.xml"
    text = humanoid_xml(motors=True)
    for j in ("lsho_x", "rsho_x"):
        text = re.sub(f'(<joint name="{j}" axis="[^"]*") range="-2 2"', r'\1 limited="false"', text)
    text = text.replace('<motor joint="rsho_x" gear="50" ctrlrange="-1 1"/>',
                        '<position joint="rsho_x" gear="2" kp="100" ctrlrange="-3 2.4"/>')
    xml.write_text(text)
    m = mujoco.MjModel.from_xml_path(str(xml))
    assert not m.jnt_limited[m.joint("lsho_x").id] and not m.jnt_limited[m.joint("rsho_x").id]
    cfg = tmp_path / "bot.yaml"
    cfg.write_text(propose_config(xml))
    assert "# WARNING: 2 of 18 hinges have no range in the MJCF" in cfg.read_text()
    raw = yaml.safe_load(cfg.read_text())
    ranges = raw["joint_ranges"]
    assert set(ranges) == {"lsho_x", "rsho_x"}
    # The T-posed arms hang in the reference pose, the servoed one only as far as its servo turns.
    assert raw["reference_pose"]["rsho_x"] == pytest.approx(1.2, abs=1e-3) and raw["reference_pose"]["lsho_x"] < -1.0
    assert np.allclose(ranges["rsho_x"], [-1.5, 1.2], atol=1e-4)  # ctrlrange / gear
    assert np.allclose(ranges["lsho_x"], [-np.pi, np.pi], atol=2e-4) and abs(ranges["lsho_x"][1]) <= np.pi
    robot = load_robot(xml, cfg)
    for j in ("lsho_x", "rsho_x"):
        k = robot.model.joint(j).id
        assert robot.model.jnt_limited[k] and np.allclose(robot.model.jnt_range[k], ranges[j], atol=1e-4)


def test_pairs_the_mjcf_excludes_are_not_proposed(tmp_path):
    """An MJCF may exclude body pairs from contact (dm_control's CMU humanoid: the clavicles and
    the neck, 11 cm into each other at rest). The physics never collides them and no metric counts
    them; a configured pair that overlaps from the start stalls the IK's first frame."""
    xml = tmp_path / "bot.xml"
    xml.write_text(humanoid_xml().replace("</worldbody>", '</worldbody><contact><exclude body1="lradius" body2="rradius"/></contact>'))
    raw = yaml.safe_load(propose_config(xml))
    pairs = {frozenset((a, b)) for x, y in raw["collision_pairs"] for a in x for b in y}
    assert frozenset(("lradius", "rradius")) not in pairs
    assert frozenset(("lradius", "spine")) in pairs and frozenset(("lhumerus", "rhumerus")) in pairs


def test_a_body_named_like_one_of_its_geoms_is_paired_by_all_its_geoms(tmp_path):
    """dm_control's CMU humanoids name a thigh's lower capsule after its body (`lfemur`) beside
    `lfemur_upper`; a config name is a geom's before a body's, so the proposed pair `lfemur` -
    `rfemur` kept the lower capsules apart only, and the upper ones met in 6 frames of a walk.
    Such a body is paired by its geoms' names."""
    import re

    from humotion.retarget.robots import collision_geoms

    xml = tmp_path / "bot.xml"
    text = humanoid_xml()
    for s in "lr":  # name the thigh's capsule after its body, and give it an upper one
        text = re.sub(rf'(<body name="{s}femur"[^>]*>(?:<joint[^>]*/>)*)<geom ',
                      rf'\1<geom name="{s}femur_upper" type="sphere" size="0.06" pos="0 0 -0.06"/><geom name="{s}femur" ', text)
    assert 'name="lfemur_upper"' in text and 'name="rfemur"' in text
    xml.write_text(text)
    raw = yaml.safe_load(propose_config(xml))
    m = mujoco.MjModel.from_xml_path(str(xml))
    covered = {frozenset((ga, gb)) for x, y in raw["collision_pairs"]
               for a in x for b in y for ga in collision_geoms(m, a) for gb in collision_geoms(m, b)}
    upper = frozenset((m.geom("lfemur_upper").id, m.geom("rfemur_upper").id))
    assert upper in covered and frozenset((m.geom("lfemur").id, m.geom("rfemur").id)) in covered


def test_a_robot_without_toes_or_side_names_faces_the_way_its_knees_bend(tmp_path):
    """Booster's T1 (Menagerie): box feet centred on the ankles and arm links named AL1, AR1: the
    proposal could not tell which way it faces. A knee flexes the shin backward, the way its
    range reaches far; a y-up model on ball feet with plain names stands facing +x from that."""
    import re

    from humotion.errors import ConfigError

    base = humanoid_xml(axes="yup", feet="ball", names="plain")
    with pytest.raises(ConfigError, match="which way the robot faces"):
        find_anatomy(mujoco.MjModel.from_xml_string(base))
    xml = tmp_path / "bot.xml"
    xml.write_text(re.sub(r'(<joint name="[lr]knee" axis="[^"]*") range="-2 2"', r'\1 range="-0.1 2.5"', base))
    text = propose_config(xml)
    assert "facing told from the knees" in text
    cfg = tmp_path / "bot.yaml"
    cfg.write_text(text)
    robot = load_robot(xml, cfg)
    m = robot.model
    d = _world(robot)
    foot = int(np.argmin(d.geom_xpos[:, 2]))  # the lowest ball: a foot
    before = d.geom_xpos[foot].copy()
    knee = m.joint("lknee" if d.geom_xpos[foot, 1] > 0 else "rknee")
    d.qpos[knee.qposadr[0]] += 1.0  # flexed
    mujoco.mj_kinematics(m, d)
    assert d.geom_xpos[foot, 0] < before[0] - 0.1  # the shin swings back: the robot faces +x
    assert d.site("hm_l_wrist").xpos[1] > 0.15 > -0.15 > d.site("hm_r_wrist").xpos[1]


def test_an_arm_with_fingers_ends_at_its_palm(tmp_path):
    """A hand whose fingers branch from the palm (the G1's Dex3, the CMU humanoid's) ends the
    arm there: the wrist target on a fingertip made the G1's forearm its upper arm."""
    finger = '<body name="{n}" pos="{p}"><joint name="{n}_j" axis="0 0 1" range="-1 1"/><geom type="capsule" fromto="0 0 0 {d}" size="0.008"/></body>'

    def hand(side):
        y = 0.25 * side
        fingers = "".join(finger.format(n=f"{'l' if side > 0 else 'r'}{k}", p=f"0 {y + 0.04 * side:.3f} {dz}",
                                        d=f"0 {0.08 * side:.3f} 0") for k, dz in (("f1", 0.015), ("f2", -0.015)))
        return (f'<body name="{"l" if side > 0 else "r"}palm" pos="0 0 0"><geom type="box" pos="0 {y + 0.02 * side:.3f} 0" '
                f'size="0.01 0.02 0.03"/>{fingers}</body>')

    xml = tmp_path / "bot.xml"
    text = humanoid_xml()
    for side, name in ((1, "lradius"), (-1, "rradius")):
        i = text.index(f'<body name="{name}"')
        j = text.index("</body>", i)
        text = text[:j] + hand(side) + text[j:]
    xml.write_text(text)
    a = find_anatomy(mujoco.MjModel.from_xml_path(str(xml)))
    for side, arm in a.arms.items():
        names = {n: mujoco.MjModel.from_xml_path(str(xml)).body(arm_part[0]).name
                 for n, arm_part in (("top", arm.top), ("middle", arm.middle), ("end", arm.end))}
        assert names["top"].endswith("humerus") and names["middle"].endswith("radius"), names
        assert abs(arm.tip[1]) < 0.45 + 0.30  # within the palm (the forearm starts at 0.45), not a fingertip (0.82)


def test_a_link_box_above_the_soles_does_not_tilt_the_stand(tmp_path):
    """The Menagerie G1's ankle-pitch link carries a small collision box 14 mm above its roll
    link's sphere soles: taken for part of the sole, the stand levelled it with them and tilted
    the foot (15 mm heel to toe). The sole is what lies on the foot's underside."""
    xml = tmp_path / "bot.xml"
    xml.write_text(humanoid_xml(roll_link=True).replace(
        '<body name="lroll">', '<geom type="box" pos="0 0 -0.039" size="0.006 0.018 0.012"/><body name="lroll">'))
    cfg = tmp_path / "bot.yaml"
    cfg.write_text(propose_config(xml))
    robot = load_robot(xml, cfg)
    m = robot.model
    d = _world(robot)
    sole = next(g for g in range(m.ngeom) if m.body(int(m.geom_bodyid[g])).name == "lroll")
    R = d.geom_xmat[sole].reshape(3, 3)
    corners = [d.geom_xpos[sole] + R @ (np.array([sx, sy, -1.0]) * m.geom_size[sole]) for sx in (-1, 1) for sy in (-1, 1)]
    heights = [c[2] for c in corners]
    assert max(heights) - min(heights) < 1e-3, heights


def test_a_foot_whose_capsules_meet_above_the_sole_stands_level_on_it(tmp_path):
    """The Unitree H1's heel and toe capsules meet 11 mm above the line their ends stand on:
    levelling every capsule end, the stand tilted the foot 2 deg onto its heel, physics laid it
    flat and the robot leant 4 deg forward of its plan and fell bowing. The stand levels the
    underside's plane."""
    xml = tmp_path / "bot.xml"
    xml.write_text(humanoid_xml(feet="arch"))
    cfg = tmp_path / "bot.yaml"
    cfg.write_text(propose_config(xml))
    robot = load_robot(xml, cfg)
    m = robot.model
    d = _world(robot)
    foot = m.body("lfoot").id
    ends = [d.geom_xpos[g] + s * m.geom_size[g, 1] * d.geom_xmat[g].reshape(3, 3)[:, 2]
            for g in range(m.ngeom) if m.geom_bodyid[g] == foot for s in (-1, 1)]
    heights = sorted(e[2] for e in ends)
    # heel end, toe end and both ends of the toe bar on one level; the two meeting ends 11 mm up
    assert heights[3] - heights[0] < 5e-4 and heights[4] - heights[3] > 0.009, heights


def test_an_arm_like_the_g1s_maps_shoulder_elbow_and_wrist_to_its_joints(tmp_path):
    """The Unitree G1's and H1's arms hang with the elbow bent 90 deg in the zero pose, a twist
    (yaw) hinge 10 cm down the upper arm and, on the G1, a long hand past the wrist. Judged
    against the far hand, the twist hinge read as the shoulder, and the forearm and hand as the
    longest two segments made the wrist the elbow; the arms-up arm was 15-18 deg off. The
    shoulder is where the twist axis (the upper arm's line) passes the pitch axis, which the
    G1 tilts 16 deg: the point of that axis nearest the elbow sat inside the arm."""
    from humotion.retarget.propose import KNEE_BENDS

    xml = tmp_path / "bot.xml"
    xml.write_text(humanoid_xml(arms="g1"))
    m = mujoco.MjModel.from_xml_path(str(xml))
    arm = find_anatomy(m, KNEE_BENDS[0]).arms["l"]
    assert [m.body(b).name for b in (arm.top[0], arm.middle[0], arm.end[0])] == ["lscapula", "lradius", "lpalm"]
    cfg = tmp_path / "bot.yaml"
    cfg.write_text(propose_config(xml))
    robot = load_robot(xml, cfg)
    d = mujoco.MjData(robot.model)
    mujoco.mj_kinematics(robot.model, d)
    site = d.site_xpos[robot.model.site("hm_l_shoulder").id]
    yaw, pitch = robot.model.joint("lsho_z").id, robot.model.joint("lsho_y").id
    off = site - d.xanchor[yaw]
    assert np.linalg.norm(off - (off @ d.xaxis[yaw]) * d.xaxis[yaw]) < 1e-3  # on the upper arm's line
    gap = site - d.xanchor[pitch]
    assert np.linalg.norm(gap - (gap @ d.xaxis[pitch]) * d.xaxis[pitch]) < 0.015  # at the pitch axis


def test_an_mjcf_servo_too_soft_to_stand_is_replaced_in_the_check(tmp_path):
    """Menagerie's Booster T1 gives every joint kp 75 (gains for a learned policy's own feedback)
    while its ankles carry 89 N m/rad of gravity stiffness: on its own servos every still pose fell
    backward at 0.8 s. The proposal gives such joints servos of their own, the MJCF's force limit
    kept (here the joints' actuatorfrcrange, the T1's only bound), which the check installs in the
    MJCF servos' place; the light elbow keeps its own."""
    from humotion.retarget.verify import verify_robot
    from humotion.sim.scene import build_sim_robot

    soft = re.sub(r'<motor joint="(\w+)" gear="50" ctrlrange="-1 1"/>', r'<position joint="\1" kp="20" kv="2"/>',
                  humanoid_xml(motors=True)).replace(
        '<compiler angle="radian"/>', '<compiler angle="radian"/><default><joint actuatorfrcrange="-300 300"/></default>')
    xml = tmp_path / "bot.xml"
    xml.write_text(soft)
    cfg = tmp_path / "bot.yaml"
    cfg.write_text(propose_config(xml))
    raw = yaml.safe_load(cfg.read_text())
    joints = raw["actuators"]["joints"]
    assert {"lknee", "rknee"} <= set(joints) and "lelbow" not in joints
    servoed = {j: v for j, v in joints.items() if j not in ("spine_y", "neck")}  # these two have no actuator
    assert all(v["force"] == 300 and v["kp"] > 2 * 20 for v in servoed.values())
    # the MJCF's damping ratio kept (kv 2 at kp 20): not damped for the whole body's inertia
    assert all(abs(v["damping"] - 2 * np.sqrt(v["kp"] / 20)) < 0.01 * v["damping"] for v in servoed.values())
    robot = load_robot(xml, cfg)
    sim = build_sim_robot(robot)
    k = sim.joint_names.index("lknee")
    assert "in place of the MJCF's servo" in sim.force_limit_sources[k]
    assert sim.model.actuator_gainprm[sim.joint_actuator[k], 0] == joints["lknee"]["kp"]
    (row,) = verify_robot(robot, clips=("stand",))
    assert row.figures["physics"] == "passed", row.failures
    del raw["actuators"]
    own = tmp_path / "own.yaml"
    own.write_text(yaml.safe_dump(raw))
    (row,) = verify_robot(load_robot(xml, own), clips=("stand",))
    assert row.figures["physics"] == "failed" and any("fell" in what for what, _ in row.failures)


def test_an_mjcf_servo_that_holds_a_stand_but_not_a_bow_is_replaced(tmp_path):
    """Booster T1's hips (kp 75) hold its stand at 2x their gravity stiffness, but a bow loads
    them m g r sin(theta): they lagged 0.19 rad and every bow candidate fell. A servo under
    SOFT_RATIO (5) x its standing load's stiffness is replaced; one above it is kept."""
    import humotion.retarget.propose as P

    m = mujoco.MjModel.from_xml_string(humanoid_xml(motors=True))
    spec = mujoco.MjSpec.from_string(humanoid_xml(motors=True))
    a = P.find_anatomy(m, P.KNEE_BENDS[0])
    _, loads, _ = P._fit_stance(m, a, spec)
    k = loads["lhip_y"].stiffness
    for ratio, replaced in ((3.0, True), (6.0, False)):
        text = humanoid_xml(motors=True).replace('<motor joint="lhip_y" gear="50" ctrlrange="-1 1"/>',
                                                 f'<position joint="lhip_y" kp="{ratio * k:.3f}" kv="1" forcerange="-50 50"/>')
        xml = tmp_path / f"bot{ratio}.xml"
        xml.write_text(text)
        raw = yaml.safe_load(propose_config(xml))
        assert ("lhip_y" in raw["actuators"]["joints"]) == replaced, ratio


def test_a_foot_the_zero_pose_rolls_keeps_both_of_its_sole_geoms(tmp_path):
    """dm_control's CMU 2020 heel is two capsules side by side, which its zero pose rolls
    sideways: seen only from the side, the higher one sat 12 mm above the underside and was not
    sole, and the foot stood on a line (0 cm^2: "cannot stand"). The underside is the foot's
    lower hull in 3-D, within 30 deg of level; a link hanging beside it stays off (the OP3's
    ankle-pitch mesh, test_bundled_robot_proposal_loads_as_is)."""
    box = '<geom type="box" pos="0.0500 0.0000 -0.0500" size="0.1000 0.0400 0.0150"/>'

    def heels(s):
        return (f'<geom name="{s}heel_a" type="capsule" fromto="-0.05 0.03 -0.05 0.15 0.03 -0.05" size="0.015"/>'
                f'<geom name="{s}heel_b" type="capsule" fromto="-0.05 -0.03 -0.062 0.15 -0.03 -0.062" size="0.015"/>')

    text = humanoid_xml()
    assert text.count(box) == 2
    left, rest = text.split(box, 1)
    xml = tmp_path / "bot.xml"
    xml.write_text(left + heels("l") + rest.replace(box, heels("r")))
    cfg = tmp_path / "bot.yaml"
    cfg.write_text(propose_config(xml))
    raw = yaml.safe_load(cfg.read_text())
    assert set(raw["feet"]["left"]["geoms"]) == {"lheel_a", "lheel_b"}
    assert set(raw["feet"]["right"]["geoms"]) == {"rheel_a", "rheel_b"}
    from humotion.retarget.verify import sole_areas

    assert min(sole_areas(load_robot(xml, cfg)).values()) > 1e-3  # 10 cm^2 and more: a sole, not a line


@pytest.mark.parametrize("floor", ["pairs only", "collides"])
def test_geoms_that_collide_only_through_explicit_pairs_collide_as_the_pairs_say(tmp_path, floor):
    """Menagerie's Apptronik Apollo sets contype = conaffinity = 0 on every geom and lists its
    contacts as <pair>s (soles with the floor, thigh with thigh): robot-config stopped at "the l
    foot has no colliding geom". On load the pairs become contype/conaffinity bits that let
    exactly those pairs collide: the feet are found, the stand holds in physics on the floor
    pairs, and the all-pairs metric counts the MJCF's own self pair, not one it did not list.
    Menagerie's MJX G1 scene pairs its feet with a floor that collides with everything: its pairs
    were left as pairs, and the check read a foot capsule on the floor as a fall."""
    from humotion.retarget.metrics import collidable_pairs
    from humotion.retarget.verify import verify_robot

    box = '<geom type="box" pos="0.0500 0.0000 -0.0500" size="0.1000 0.0400 0.0150"/>'
    text = humanoid_xml()
    left, rest = text.split(box, 1)
    text = left + box.replace("<geom ", '<geom name="lsole" ') + rest.replace(box, box.replace("<geom ", '<geom name="rsole" '))
    text = text.replace('<compiler angle="radian"/>',
                        '<compiler angle="radian"/><default><geom contype="0" conaffinity="0"/></default>')
    bits = ' contype="1" conaffinity="1"' if floor == "collides" else ""
    text = text.replace("<worldbody>", f'<worldbody><geom name="floor" type="plane" size="0 0 0.05"{bits}/>')
    thigh = re.search(r'<body name="lfemur"[^>]*>(?:<joint[^>]*/>)*<geom ', text)
    text = text[:thigh.end()] + 'name="lthigh" ' + text[thigh.end():]
    thigh = re.search(r'<body name="rfemur"[^>]*>(?:<joint[^>]*/>)*<geom ', text)
    text = text[:thigh.end()] + 'name="rthigh" ' + text[thigh.end():]
    pairs = ('<contact><pair geom1="lsole" geom2="floor" condim="6"/><pair geom1="rsole" geom2="floor" condim="6"/>'
             '<pair geom1="lthigh" geom2="rthigh"/></contact>')
    xml = tmp_path / "bot.xml"
    xml.write_text(text.replace("</worldbody>", "</worldbody>" + pairs))
    cfg = tmp_path / "bot.yaml"
    cfg.write_text(propose_config(xml))
    raw = yaml.safe_load(cfg.read_text())
    assert raw["feet"]["left"]["geoms"] == ["lsole"] and raw["feet"]["right"]["geoms"] == ["rsole"]
    assert "3 explicit <pair>s" in cfg.read_text()
    robot = load_robot(xml, cfg)
    m = robot.model
    assert m.npair == 0 and m.geom_condim[m.geom("lsole").id] == 6
    robot_geoms = [g for g in range(m.ngeom) if m.geom_bodyid[g] != 0 and (m.geom_contype[g] or m.geom_conaffinity[g])]
    names = {tuple(sorted((m.geom(int(a)).name, m.geom(int(b)).name))) for a, b in collidable_pairs(m, robot_geoms, None)}
    assert names == {("lthigh", "rthigh")}
    (row,) = verify_robot(robot, clips=("stand",))
    assert row.figures["physics"] == "passed", row.failures


def test_a_robot_file_whose_contacts_come_from_its_scene_names_the_scene(tmp_path):
    """Menagerie's MJX G1 (g1_mjx.xml) turns every contact off and its scene_mjx.xml gives the
    <pair>s: robot-config on the robot file said only "the l foot has no colliding geom". It now
    says why and names the scene beside it that includes the file; the scene itself proposes."""
    from humotion.errors import ConfigError

    box = '<geom type="box" pos="0.0500 0.0000 -0.0500" size="0.1000 0.0400 0.0150"/>'
    left, rest = humanoid_xml().split(box, 1)
    text = left + box.replace("<geom ", '<geom name="lsole" ') + rest.replace(box, box.replace("<geom ", '<geom name="rsole" '))
    text = text.replace('<compiler angle="radian"/>',
                        '<compiler angle="radian"/><default><geom contype="0" conaffinity="0"/></default>')
    (tmp_path / "bot.xml").write_text(text)
    (tmp_path / "scene.xml").write_text(
        '<mujoco><include file="bot.xml"/><worldbody><geom name="floor" type="plane" size="0 0 0.05"/></worldbody>'
        '<contact><pair geom1="lsole" geom2="floor"/><pair geom1="rsole" geom2="floor"/></contact></mujoco>')
    with pytest.raises(ConfigError) as e:
        propose_config(tmp_path / "bot.xml")
    assert "collides with anything" in str(e.value) and "pass scene.xml" in str(e.value), str(e.value)
    raw = yaml.safe_load(propose_config(tmp_path / "scene.xml"))
    assert raw["feet"]["left"]["geoms"] == ["lsole"]


def test_menagerie_op3s_proposal_keeps_its_servos_range_and_speed(tmp_path, shared):
    """Menagerie's OP3 states no joint ranges and no servo speed: its proposal ranged nothing (a
    shoulder wound to -6.2 rad in a wave, past the servo's +-pi) and planned at 10 rad/s, twice
    what its damping lets a 5 N m servo turn (frames sub-stepped at the speed limit: half the
    bundled robots' throughput). Now every hinge keeps within the servo's ctrlrange and 4.61 rad/s."""
    xml = shared / "robots" / "robotis_op3" / "op3.xml"
    raw = yaml.safe_load(propose_config(xml))
    assert raw["velocity_limits"] == {"default": 4.61}
    m = mujoco.MjModel.from_xml_path(str(xml))
    hinges = [m.joint(j).name for j in range(m.njnt) if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
    assert set(raw["joint_ranges"]) == set(hinges)
    assert all(-np.pi <= lo < hi <= np.pi for lo, hi in raw["joint_ranges"].values())


def test_a_robot_without_ankle_roll_leans_as_the_human_leans_on_one_leg(tmp_path):
    """Without ankle roll a robot cannot shift its pelvis sideways over the stance foot without
    tilting it: at the pelvis orientation cost 10 (humo20's), the Unitree H1 leant 23 deg where
    the performer leant 12 on one leg in the onboarding wave. The proposal weighs the pelvis's
    orientation 20 (per rad, beside 30 per m): the trunk, which reads as the gesture, comes
    first. A synthetic H1-like robot (hips hung outboard, ankles pitch only) standing on its left
    leg while the human leans 12 deg: the trunk within 2 deg of the human's (3.3 at 10)."""
    from rt_helpers import J, motion_from, standing

    from humotion.retarget.retarget import Retargeter
    from humotion.retarget.verify import trunk_tilt

    text = humanoid_xml(hip_link=0.06)
    text = re.sub(r'<joint name="[lr]ankle_x"[^>]*/>', "", text)
    text = re.sub(r'<motor joint="[lr]ankle_x"[^>]*/>', "", text)
    xml, cfg = tmp_path / "bot.xml", tmp_path / "bot.yaml"
    xml.write_text(text)
    cfg.write_text(propose_config(xml))
    robot = load_robot(xml, cfg)
    T = 60
    pos = standing(T)
    s = np.clip(np.arange(T) / 20.0, 0, 1)
    legs = ("l_hip", "l_knee", "l_ankle", "l_toe", "r_hip", "r_knee", "r_ankle", "r_toe")
    upper = [J[n] for n in J if n not in legs]
    for t in range(T):
        a = np.radians(12) * s[t]
        lean = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
        p0 = pos[t, J["pelvis"]].copy()
        pos[t, upper] = p0 + (pos[t, upper] - p0) @ lean.T
        pos[t, upper, 1] += 0.06 * s[t]
        pos[t, [J["l_hip"], J["r_hip"]], 1] += 0.06 * s[t]
    lift = np.clip((np.arange(T) - 25) / 10.0, 0, 1) * 0.10
    for n in ("r_ankle", "r_toe"):
        pos[:, J[n], 2] += lift
    pos[:, J["r_knee"], 2] += 0.5 * lift
    pos[:, J["r_knee"], 0] += 0.5 * lift
    res = Retargeter(robot)(motion_from(pos))
    off, human = trunk_tilt(robot, res.motion.qpos, res.targets)
    assert human.max() == pytest.approx(12.0, abs=0.5)
    assert off.max() < 2.5


def test_a_legs_only_biped_is_refused_saying_it_has_no_arms():
    """The Berkeley Humanoid (Menagerie) has legs only: the proposal said it needs "two pairs of
    mirror-image limbs". It now says it found one pair, a legs-only biped, which is not supported."""
    from humotion.errors import ConfigError

    leg = ('<body name="{s}thigh" pos="0 {y} -0.05"><joint name="{s}hip" axis="0 1 0"/>'
           '<geom type="capsule" fromto="0 0 0 0 0 -0.3" size="0.03"/>'
           '<body name="{s}shin" pos="0 0 -0.3"><joint name="{s}knee" axis="0 1 0"/>'
           '<geom type="capsule" fromto="0 0 0 0 0 -0.3" size="0.03"/>'
           '<body name="{s}foot" pos="0 0 -0.3"><joint name="{s}ankle" axis="0 1 0"/>'
           '<geom type="box" pos="0.04 0 -0.02" size="0.08 0.04 0.015"/></body></body></body>')
    xml = ('<mujoco><worldbody><body name="pelvis" pos="0 0 0.7"><freejoint/>'
           '<geom type="box" size="0.08 0.12 0.05"/>' + leg.format(s="l", y=0.08) + leg.format(s="r", y=-0.08)
           + '</body></worldbody></mujoco>')
    with pytest.raises(ConfigError, match="found 1 pair of mirror-image limbs: a legs-only biped"):
        find_anatomy(mujoco.MjModel.from_xml_string(xml))
