"""Frames: a y-up, backwards model is detected and turned z-up, +x forward in one place."""

import mujoco
import numpy as np
import pytest

from humotion.errors import ConfigError
from humotion.retarget.frames import apply_frame, detect_frame, frame_from_axes, hanging_arms, snap_axis, standing_pose


def _axes(forward, left, up) -> np.ndarray:
    """(3, 3) model <- standard (x forward, y left, z up): columns are the model's forward, left, up."""
    return np.array([forward, left, up], float).T


# A model's frame: "zup" is humotion's own; "yup": up +y, forward +z, left +x (a y-up model);
# "xup": up +x, forward +y, left +z (neither y-up nor z-up, no axis where it belongs).
AXES = {"zup": _axes((1, 0, 0), (0, 1, 0), (0, 0, 1)),
        "yup": _axes((0, 0, 1), (1, 0, 0), (0, 1, 0)),
        "xup": _axes((0, 1, 0), (0, 0, 1), (1, 0, 0))}


TILT_DEG = 8.0


def humanoid_xml(axes="zup", splay=0.0, motors=False, names="bones", free=True, scale=1.0, feet="box",
                 horn=0.0, servo_speed=None, roll_link=False, bracket=0.0, arms="t", hip_link=0.0) -> str:
    """A small humanoid MJCF: capsule limbs, box feet (toes ahead of the ankle), a sphere head.

    ``axes`` picks the model frame (AXES), ``splay`` (rad) spreads the legs sideways in the zero
    pose, ``motors`` adds motor actuators, ``names`` "bones" (femur, tibia, ...) or "plain" (b0..),
    ``scale`` multiplies every length, ``feet`` "box", "ball" (a sphere: no sole), "arch" (capsules
    as the Unitree H1's: heel and toe meet above the sole, a toe bar across) or "toes" (a heel
    box and a toe body on a hinge, pitched 0.3 rad toes-down in the zero pose) or "tilted" (as a
    dm_control CMU foot: a heel capsule pitched TILT_DEG toes-down in its body's frame, sphere toes
    on a hinge: flat on the floor, the foot body's frame tilts from the sole), ``horn`` (m) puts
    the elbow body's origin that far along its hinge axis off the forearm's line (a servo horn),
    ``servo_speed`` (rad/s) adds the custom numeric ``servo_max_velocity``, ``roll_link`` puts the
    ankle's roll hinge and the foot on a link of their own below the pitch (as on the G1);
    ``bracket`` (m) gives each shoulder an OP3's layout: a pitch link (its hinge along the T-posed
    arm) and below it a roll link whose origin and servo box sit that far forward of the arm's line;
    ``arms`` "t" (T-posed) or "g1" (as the Unitree G1's: hanging, a pitch link turned 16 deg
    about x, a roll link turned back, a yaw (twist) link 10 cm down the upper arm, the elbow
    bent 90 deg forward, wrist roll and pitch links and a long hand); ``hip_link`` (m) puts each
    hip's roll hinge on a link of its own and the pitch hinge and thigh that far outboard of it
    (as on the Unitree H1, 115 mm).
    """
    M = AXES[axes]
    count = iter(range(1000))

    def v(*p):
        return " ".join(f"{x:.4f}" for x in M @ (scale * np.array(p, float)))

    def nm(bone):
        return bone if names == "bones" else f"b{next(count)}"

    def capsule(a, b, r):
        return f'<geom type="capsule" fromto="{v(*a)} {v(*b)}" size="{scale * r:.4f}"/>'

    def box(c, half):
        h = scale * np.abs(M @ np.array(half, float))
        return f'<geom type="box" pos="{v(*c)}" size="{h[0]:.4f} {h[1]:.4f} {h[2]:.4f}"/>'

    def sphere(c, r):
        return f'<geom type="sphere" pos="{v(*c)}" size="{scale * r:.4f}"/>'

    def hinge(name, axis):
        return f'<joint name="{name}" axis="{v(*axis)}" range="-2 2"/>'

    def foot(s):
        if feet == "ball":
            return sphere((0, 0, -0.04), 0.04)
        if feet == "tilted":  # the heel pitched TILT_DEG toes-down in its body's frame, sphere toes on a hinge
            drop = 0.12 * np.tan(np.radians(TILT_DEG))
            return (f'{capsule((-0.03, 0, -0.04), (0.09, 0, -0.04 - drop), 0.02)}'
                    f'<body name="{nm(s + "toes")}" pos="{v(0.12, 0, -0.04 - drop)}">{hinge(s + "toe_y", (0, 1, 0))}'
                    f'{sphere((0, 0.025, 0), 0.02)}{sphere((0, -0.025, 0), 0.02)}</body>')
        if feet == "arch":  # as the Unitree H1's: heel and toe capsules meeting 11 mm above the sole, a toe bar
            return (f'{capsule((-0.035, 0, -0.056), (0.02, 0, -0.045), 0.014)}'
                    f'{capsule((0.02, 0, -0.045), (0.115, 0, -0.056), 0.014)}'
                    f'{capsule((0.14, -0.03, -0.056), (0.14, 0.03, -0.056), 0.014)}')
        if feet == "toes":
            toe = (0.07, 0, -0.05)  # the hinge at the heel's front edge: heel and toes can lie flat
            return (f'{box((0.0, 0, -0.05), (0.07, 0.04, 0.015))}'
                    f'<body name="{nm(s + "toes")}" pos="{v(*toe)}" quat="{_quat(M, (0, 0.3, 0))}">'
                    f'{hinge(s + "toe_y", (0, 1, 0))}<geom type="box" pos="{0.05 * scale:.4f} 0 0" '
                    f'size="{0.05 * scale:.4f} {0.04 * scale:.4f} {0.015 * scale:.4f}"/></body>')
        return box((0.05, 0, -0.05), (0.1, 0.04, 0.015))

    def leg(s, side):
        dy = 0.6 * np.sin(splay) * side
        dz = 0.6 * np.cos(splay) - 0.6
        hips = (f'<body name="{nm(s + "femur")}" pos="{v(0, 0.1 * side, -0.1)}">'
                f'{hinge(s + "hip_x", (1, 0, 0))}{hinge(s + "hip_y", (0, 1, 0))}')
        if hip_link:
            hips = (f'<body name="{nm(s + "pelvisroll")}" pos="{v(0, 0.1 * side, -0.1)}">{hinge(s + "hip_x", (1, 0, 0))}'
                    f'{sphere((0, 0, 0), 0.03)}<body name="{nm(s + "femur")}" pos="{v(0, hip_link * side, 0)}">'
                    f'{hinge(s + "hip_y", (0, 1, 0))}')
        return (hips +
                f'{capsule((0, 0, 0), (0, dy * 0.5, -0.3 - dz * 0.5), 0.05)}'
                f'<body name="{nm(s + "tibia")}" pos="{v(0, dy * 0.5, -0.3 - dz * 0.5)}">{hinge(s + "knee", (0, 1, 0))}'
                f'{capsule((0, 0, 0), (0, dy * 0.5, -0.3 - dz * 0.5), 0.04)}'
                f'<body name="{nm(s + "foot")}" pos="{v(0, dy * 0.5, -0.3 - dz * 0.5)}">'
                + (f'<inertial pos="0 0 0" mass="0.1" diaginertia="1e-4 1e-4 1e-4"/>{hinge(s + "ankle_y", (0, 1, 0))}'
                   f'<body name="{nm(s + "roll")}">{hinge(s + "ankle_x", (1, 0, 0))}{foot(s)}</body>' if roll_link else
                   f'{hinge(s + "ankle_y", (0, 1, 0))}{hinge(s + "ankle_x", (1, 0, 0))}{foot(s)}')
                + '</body></body></body>' + ('</body>' if hip_link else ''))

    def g1_arm(s, side):
        tilt = _quat(M, (0.28 * side, 0, 0))
        back = _quat(M, (-0.28 * side, 0, 0))
        hand = (f'<body name="{nm(s + "wrist")}" pos="{v(0.1, 0, -0.01)}">{hinge(s + "wrist_x", (1, 0, 0))}'
                f'{sphere((0, 0, 0), 0.02)}<body name="{nm(s + "palm")}" pos="{v(0.04, 0, 0)}">'
                f'{hinge(s + "wrist_y", (0, 1, 0))}{box((0.09, 0, 0), (0.08, 0.02, 0.03))}</body></body>')
        return (f'<body name="{nm(s + "scapula")}" pos="{v(0, 0.2 * side, 0.4)}" quat="{tilt}">'
                f'{hinge(s + "sho_y", (0, 1, 0))}{sphere((0, 0, 0), 0.03)}'
                f'<body name="{nm(s + "clavicle")}" pos="{v(0, 0.038 * side, -0.014)}" quat="{back}">'
                f'{hinge(s + "sho_x", (1, 0, 0))}{box((0, 0, 0), (0.02, 0.02, 0.02))}'
                f'<body name="{nm(s + "humerus")}" pos="{v(0, 0.006 * side, -0.1)}">{hinge(s + "sho_z", (0, 0, 1))}'
                f'{capsule((0, 0, 0), (0, 0, -0.08), 0.03)}'
                f'<body name="{nm(s + "radius")}" pos="{v(0.016, 0, -0.08)}">{hinge(s + "elbow", (0, 1, 0))}'
                f'{capsule((0, 0, 0), (0.1, 0, -0.01), 0.025)}{hand}</body></body></body></body>')

    def arm(s, side):
        if arms == "g1":
            return g1_arm(s, side)
        forearm = (f'<body name="{nm(s + "radius")}" pos="{v(-bracket, 0.25 * side, horn)}">'
                   f'{hinge(s + "elbow", (0, 0, 1))}{capsule((0, 0, -horn), (0, 0.22 * side, -horn), 0.03)}'
                   f'{sphere((0, 0.25 * side, -horn), 0.04)}</body>')
        if bracket:
            return (f'<body name="{nm(s + "scapula")}" pos="{v(0, 0.2 * side, 0.45)}">{hinge(s + "sho_y", (0, 1, 0))}'
                    f'{sphere((0, 0, 0), 0.03)}<body name="{nm(s + "humerus")}" pos="{v(bracket, 0, 0)}">'
                    f'{hinge(s + "sho_x", (1, 0, 0))}{box((0, 0.03 * side, 0), (0.02, 0.02, 0.02))}'
                    f'{capsule((-bracket, 0, 0), (-bracket, 0.25 * side, 0), 0.035)}{forearm}</body></body>')
        return (f'<body name="{nm(s + "humerus")}" pos="{v(0, 0.2 * side, 0.45)}">'
                f'{hinge(s + "sho_x", (1, 0, 0))}{hinge(s + "sho_y", (0, 1, 0))}'
                f'{capsule((0, 0, 0), (0, 0.25 * side, 0), 0.035)}{forearm}</body>')

    root_joint = '<freejoint name="root"/>' if free else ""
    acts = ""
    if motors:
        joints = [f"{s}{j}" for s in ("l", "r") for j in ("hip_x", "hip_y", "knee", "ankle_y", "ankle_x",
                                                            "sho_x", "sho_y", "elbow")]
        acts = "<actuator>" + "".join(f'<motor joint="{j}" gear="50" ctrlrange="-1 1"/>' for j in joints) + "</actuator>"
    custom = "" if servo_speed is None else f'<custom><numeric name="servo_max_velocity" data="{servo_speed}"/></custom>'
    return (f'<mujoco model="bot"><compiler angle="radian"/>{custom}<worldbody><body name="{nm("hips")}" pos="{v(0, 0, 0.98)}">{root_joint}'
            f'{capsule((0, -0.1, 0), (0, 0.1, 0), 0.06)}{leg("l", 1)}{leg("r", -1)}'
            f'<body name="{nm("spine")}" pos="{v(0, 0, 0.1)}">{hinge("spine_y", (0, 1, 0))}'
            f'{capsule((0, 0, 0.05), (0, 0, 0.4), 0.1)}{arm("l", 1)}{arm("r", -1)}'
            f'<body name="{nm("skull")}" pos="{v(0, 0, 0.5)}">{hinge("neck", (0, 0, 1))}'
            f'{sphere((0, 0, 0.1), 0.09)}</body></body></body></worldbody>{acts}</mujoco>')


def _quat(M, euler) -> str:
    """wxyz text of the rotation ``euler`` (xyz, rad, in humotion's axes) seen in the model frame ``M``."""
    q = np.zeros(4)
    mujoco.mju_euler2Quat(q, np.asarray(euler, float), "xyz")
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, q)
    mujoco.mju_mat2Quat(q, (M @ R.reshape(3, 3) @ M.T).reshape(-1))
    return " ".join(f"{x:.6f}" for x in q)


@pytest.mark.parametrize("axes", ["yup", "xup"])
def test_axes_name_the_model_frames_they_build(axes):
    m = mujoco.MjModel.from_xml_string(humanoid_xml(axes))
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    up = {"yup": 1, "xup": 0}[axes]
    head, foot = d.xpos[m.body("skull").id], d.xpos[m.body("lfoot").id]
    assert int(np.argmax(np.abs(head - foot))) == up and head[up] > foot[up] + 1.0


def test_snap_axis_snaps_near_axes_only():
    assert np.allclose(snap_axis([0.1, 0.99, 0.0]), [0, 1, 0])
    v = snap_axis([1.0, 1.0, 0.0])
    assert np.allclose(v, [2 ** -0.5, 2 ** -0.5, 0])


def test_y_up_model_facing_plus_z_gets_the_rotation_to_z_up_plus_x():
    f = detect_frame(head=np.array([0, 1.6, 0]), feet=np.array([[0.1, 0, 0], [-0.1, 0, 0]]),
                     toe_direction=np.array([0, 0, 1.0]), left_hint=None)
    assert np.allclose(f.rotation @ [0, 1, 0], [0, 0, 1])  # up -> z
    assert np.allclose(f.rotation @ [0, 0, 1], [1, 0, 0])  # forward -> x
    assert np.allclose(f.rotation @ [1, 0, 0], [0, 1, 0])  # left -> y
    assert f.evidence == "feet" and not f.is_identity


def test_no_toes_and_no_names_is_a_clear_error():
    with pytest.raises(ConfigError, match="frame"):
        detect_frame(np.array([0, 0, 1.6]), np.zeros((2, 3)), None, None)


def test_vertical_forward_is_refused():
    with pytest.raises(ConfigError):
        frame_from_axes([0, 0, 1], [0, 0, 1], "feet")


def _positions(m, d, names):
    return {n: d.xpos[m.body(n).id].copy() for n in names}


def test_apply_frame_turns_a_y_up_model_to_stand_z_up_facing_x():
    spec = mujoco.MjSpec.from_string(humanoid_xml("yup"))
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, AXES["yup"].T.reshape(-1).copy())  # world <- model
    apply_frame(spec, "hips", quat)
    m = spec.compile()
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    p = _positions(m, d, ["skull", "lfoot", "rfoot", "lradius", "rradius"])
    assert p["skull"][2] > p["lfoot"][2] + 1.0  # head above feet, z-up
    assert p["lradius"][1] > 0.3 > -0.3 > p["rradius"][1]  # left arm at +y
    assert np.allclose(d.qpos[3:7], [1, 0, 0, 0])  # identity base quaternion = standing
    # the toes (box centre ahead of the ankle) point +x
    g = [i for i in range(m.ngeom) if m.geom_bodyid[i] == m.body("lfoot").id][0]
    assert d.geom_xpos[g][0] - p["lfoot"][0] > 0.04
    # joint angles keep their meaning: the same knee angle bends the same way in both models
    z = mujoco.MjModel.from_xml_string(humanoid_xml("zup"))
    dz = mujoco.MjData(z)
    for model, data in ((m, d), (z, dz)):
        data.qpos[model.joint("lknee").qposadr[0]] = 0.5
        mujoco.mj_kinematics(model, data)
    rel = lambda mm, dd: dd.xpos[mm.body("lfoot").id] - dd.xpos[mm.body("hips").id]
    assert np.allclose(rel(m, d), rel(z, dz), atol=1e-6)


def test_apply_frame_adds_a_free_joint_where_the_root_has_none():
    spec = mujoco.MjSpec.from_string(humanoid_xml("zup", free=False))
    apply_frame(spec, "hips", [1, 0, 0, 0])
    m = spec.compile()
    assert int(m.jnt_type[0]) == int(mujoco.mjtJoint.mjJNT_FREE) and m.jnt_bodyid[0] == m.body("hips").id


def _legs(m, names=("femur", "tibia", "foot")):
    """Both :class:`Leg` of a :func:`humanoid_xml` model, every foot geom in the sole."""
    from humotion.retarget.frames import Leg

    def below(b, top):
        while b > 0 and b != top:
            b = int(m.body_parentid[b])
        return b == top

    out = []
    for s in "lr":
        hip, knee, ankle = (m.body(s + n).id for n in names)
        out.append(Leg(hip, knee, ankle, tuple(g for g in range(m.ngeom) if below(int(m.geom_bodyid[g]), ankle))))
    return out


def _posed(m, pose):
    d = mujoco.MjData(m)
    for j, a in pose.items():
        d.qpos[m.joint(j).qposadr[0]] = a
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)
    return d


def _sole_heights(m, d, leg):
    from humotion.retarget.frames import bottom_points

    return np.concatenate([bottom_points(m, d, g, np.array([0, 0, 1.0])) for g in leg.sole_geoms])


UP, FORWARD = np.array([0, 0, 1.0]), np.array([1.0, 0, 0])


def test_standing_pose_brings_splayed_legs_under_the_hips():
    m = mujoco.MjModel.from_xml_string(humanoid_xml("zup", splay=0.3))
    pose = standing_pose(m, _legs(m), UP, FORWARD)
    assert pose, "a splayed zero pose must get a reference pose"
    d = _posed(m, pose)
    for s in "lr":
        hip, foot = d.xpos[m.body(f"{s}femur").id], d.xpos[m.body(f"{s}foot").id]
        assert abs(hip[1] - foot[1]) < 0.01


def test_standing_pose_bends_the_knees_forward_and_keeps_the_com_over_the_soles():
    """A straight knee is singular (the OP3 proposal's stand flipped its knees by 0.33 rad per
    frame and drew 1.9x the knee servo's torque): the reference stand bends them, soles level,
    the CoM over the middle of the soles."""
    from humotion.retarget.frames import knee_bend_of

    m = mujoco.MjModel.from_xml_string(humanoid_xml("zup"))
    legs = _legs(m)
    d = _posed(m, standing_pose(m, legs, UP, FORWARD, knee_bend=0.4))
    soles = []
    for leg in legs:
        assert abs(knee_bend_of(m, d, leg, UP, FORWARD) - 0.4) < 0.01
        assert d.xpos[leg.knee][0] > (d.xpos[leg.hip][0] + d.xpos[leg.ankle][0]) / 2  # the knee ahead
        pts = _sole_heights(m, d, leg)
        assert np.ptp(pts[:, 2]) < 1e-3  # flat on the floor
        soles.append(pts)
    centre = np.concatenate(soles).mean(axis=0)
    com = d.subtree_com[m.body("hips").id]
    assert np.linalg.norm((com - centre)[:2]) < 0.005


def test_standing_pose_stands_the_com_where_it_is_asked_with_the_arms_held():
    """``com_ahead`` moves the CoM along the feet (a robot whose ankles cannot hold it over the
    middle of its soles stands nearer them); ``base`` holds other joints (hanging arms) while the
    legs are solved, and the CoM counts them."""
    m = mujoco.MjModel.from_xml_string(humanoid_xml("zup"))
    legs = _legs(m)
    arms = {"lsho_x": -1.4, "rsho_x": 1.4}
    for ahead in (0.0, -0.03):
        pose = standing_pose(m, legs, UP, FORWARD, knee_bend=0.4, com_ahead=ahead, base=arms)
        assert not set(arms) & set(pose)
        d = _posed(m, {**arms, **pose})
        centre = np.concatenate([_sole_heights(m, d, leg) for leg in legs]).mean(axis=0)
        com = d.subtree_com[m.body("hips").id]
        assert abs(com[0] - centre[0] - ahead) < 0.005 and abs(com[1] - centre[1]) < 0.005


def _arms(m, names=("humerus", "radius", "radius")):
    from humotion.retarget.frames import Arm

    out = []
    for s, side in (("l", 1), ("r", -1)):
        shoulder, elbow, wrist = (m.body(s + n).id for n in names)
        joints = tuple(j for j in range(m.njnt) if m.jnt_bodyid[j] in (shoulder, elbow) and m.jnt_type[j] == 3)
        out.append(Arm(shoulder, elbow, wrist, joints, side))
    return out


@pytest.mark.parametrize("axes", ["zup", "yup"])
def test_t_posed_arms_are_let_down_to_hang_and_hanging_arms_are_left(axes):
    """dm_control's CMU 2020 humanoid stands in a T-pose at zero: a reference pose with the arms
    out pulled a person's hanging arms up in every frame, and self-collision was judged with them
    out (its spine twisted at 5 rad/s to keep its arms off its chest). The arms hang
    HANG_OUT_DEG out from straight down; a bound (a spring the motor cannot hold) is kept; arms
    that hang already (the G1's) are left."""
    from humotion.retarget.frames import HANG_OUT_DEG, _pos

    m = mujoco.MjModel.from_xml_string(humanoid_xml(axes))
    M = AXES[axes]
    up, left = M @ [0, 0, 1.0], M @ [0, 1.0, 0]
    arms = _arms(m)
    pose = hanging_arms(m, arms, up, left)
    assert pose and all(j.startswith(("lsho", "rsho")) for j in pose)
    d = mujoco.MjData(m)
    adr = np.array([m.joint(j).qposadr[0] for j in pose])
    xpos = _pos(m, d, np.array(list(pose.values())), adr)
    for arm in arms:
        hand = xpos[arm.elbow] - xpos[arm.shoulder]
        hand /= np.linalg.norm(hand)
        assert abs(np.degrees(np.arccos(hand @ -up)) - HANG_OUT_DEG) < 3.0
        assert (hand @ left) * arm.side > 0  # out to its own side
    bounded = hanging_arms(m, arms, up, left, {"lsho_x": (-0.5, 0.5)})
    assert abs(bounded["lsho_x"]) <= 0.5 + 1e-6
    g1 = mujoco.MjModel.from_xml_string(humanoid_xml(axes, arms="g1"))
    assert hanging_arms(g1, _arms(g1, ("humerus", "radius", "wrist")), up, left) == {}


def test_standing_pose_lays_a_toes_down_foot_flat_heel_and_toes():
    """dm_control's CMU humanoid stands on its toes in the zero pose (the heel 33 mm up): a sole
    of the lowest geoms only put the CoM 14 cm behind the support. Heel and toes are laid level,
    the toe joint included."""
    m = mujoco.MjModel.from_xml_string(humanoid_xml("zup", feet="toes"))
    legs = _legs(m)
    zero = _posed(m, {})
    assert np.ptp(_sole_heights(m, zero, legs[0])[:, 2]) > 0.02  # toes below the heel
    pose = standing_pose(m, legs, UP, FORWARD, knee_bend=0.3)
    assert "ltoe_y" in pose and "rtoe_y" in pose
    d = _posed(m, pose)
    for leg in legs:
        assert np.ptp(_sole_heights(m, d, leg)[:, 2]) < 2e-3
