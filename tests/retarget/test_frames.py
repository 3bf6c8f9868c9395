"""Frames: a y-up, backwards model is detected and turned z-up, +x forward in one place."""

import mujoco
import numpy as np
import pytest

from humotion.errors import ConfigError
from humotion.retarget.frames import apply_frame, detect_frame, frame_from_axes, snap_axis, standing_pose


def _axes(forward, left, up) -> np.ndarray:
    """(3, 3) model <- standard (x forward, y left, z up): columns are the model's forward, left, up."""
    return np.array([forward, left, up], float).T


# A model's frame: "zup" is humotion's own; "yup": up +y, forward +z, left +x (a y-up model);
# "xup": up +x, forward +y, left +z (neither y-up nor z-up, no axis where it belongs).
AXES = {"zup": _axes((1, 0, 0), (0, 1, 0), (0, 0, 1)),
        "yup": _axes((0, 0, 1), (1, 0, 0), (0, 1, 0)),
        "xup": _axes((0, 1, 0), (0, 0, 1), (1, 0, 0))}


def humanoid_xml(axes="zup", splay=0.0, motors=False, names="bones", free=True) -> str:
    """A small humanoid MJCF: capsule limbs, box feet (toes ahead of the ankle), a sphere head.

    ``axes`` picks the model frame (AXES), ``splay`` (rad) spreads the legs sideways in the zero
    pose, ``motors`` adds motor actuators, ``names`` "bones" (femur, tibia, ...) or "plain" (b0..).
    """
    M = AXES[axes]
    count = iter(range(1000))

    def v(*p):
        return " ".join(f"{x:.4f}" for x in M @ np.array(p, float))

    def nm(bone):
        return bone if names == "bones" else f"b{next(count)}"

    def capsule(a, b, r):
        return f'<geom type="capsule" fromto="{v(*a)} {v(*b)}" size="{r}"/>'

    def box(c, half):
        h = np.abs(M @ np.array(half, float))
        return f'<geom type="box" pos="{v(*c)}" size="{h[0]:.4f} {h[1]:.4f} {h[2]:.4f}"/>'

    def hinge(name, axis):
        return f'<joint name="{name}" axis="{v(*axis)}" range="-2 2"/>'

    def leg(s, side):
        dy = 0.6 * np.sin(splay) * side
        dz = 0.6 * np.cos(splay) - 0.6
        return (f'<body name="{nm(s + "femur")}" pos="{v(0, 0.1 * side, -0.1)}">'
                f'{hinge(s + "hip_x", (1, 0, 0))}{hinge(s + "hip_y", (0, 1, 0))}'
                f'{capsule((0, 0, 0), (0, dy * 0.5, -0.3 - dz * 0.5), 0.05)}'
                f'<body name="{nm(s + "tibia")}" pos="{v(0, dy * 0.5, -0.3 - dz * 0.5)}">{hinge(s + "knee", (0, 1, 0))}'
                f'{capsule((0, 0, 0), (0, dy * 0.5, -0.3 - dz * 0.5), 0.04)}'
                f'<body name="{nm(s + "foot")}" pos="{v(0, dy * 0.5, -0.3 - dz * 0.5)}">'
                f'{hinge(s + "ankle_y", (0, 1, 0))}{hinge(s + "ankle_x", (1, 0, 0))}'
                f'{box((0.05, 0, -0.05), (0.1, 0.04, 0.015))}</body></body></body>')

    def arm(s, side):
        return (f'<body name="{nm(s + "humerus")}" pos="{v(0, 0.2 * side, 0.45)}">'
                f'{hinge(s + "sho_x", (1, 0, 0))}{hinge(s + "sho_y", (0, 1, 0))}'
                f'{capsule((0, 0, 0), (0, 0.25 * side, 0), 0.035)}'
                f'<body name="{nm(s + "radius")}" pos="{v(0, 0.25 * side, 0)}">{hinge(s + "elbow", (0, 0, 1))}'
                f'{capsule((0, 0, 0), (0, 0.22 * side, 0), 0.03)}'
                f'<geom type="sphere" pos="{v(0, 0.25 * side, 0)}" size="0.04"/></body></body>')

    root_joint = '<freejoint name="root"/>' if free else ""
    acts = ""
    if motors:
        joints = [f"{s}{j}" for s in ("l", "r") for j in ("hip_x", "hip_y", "knee", "ankle_y", "ankle_x",
                                                            "sho_x", "sho_y", "elbow")]
        acts = "<actuator>" + "".join(f'<motor joint="{j}" gear="50" ctrlrange="-1 1"/>' for j in joints) + "</actuator>"
    return (f'<mujoco model="bot"><compiler angle="radian"/><worldbody><body name="{nm("hips")}" pos="{v(0, 0, 0.98)}">{root_joint}'
            f'{capsule((0, -0.1, 0), (0, 0.1, 0), 0.06)}{leg("l", 1)}{leg("r", -1)}'
            f'<body name="{nm("spine")}" pos="{v(0, 0, 0.1)}">{hinge("spine_y", (0, 1, 0))}'
            f'{capsule((0, 0, 0.05), (0, 0, 0.4), 0.1)}{arm("l", 1)}{arm("r", -1)}'
            f'<body name="{nm("skull")}" pos="{v(0, 0, 0.5)}">{hinge("neck", (0, 0, 1))}'
            f'<geom type="sphere" pos="{v(0, 0, 0.1)}" size="0.09"/></body></body></body></worldbody>{acts}</mujoco>')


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


def test_standing_pose_brings_splayed_legs_under_the_hips():
    m = mujoco.MjModel.from_xml_string(humanoid_xml("zup", splay=0.3))
    ids = lambda *n: [m.body(x).id for x in n]
    legs = [(*ids(f"{s}femur", f"{s}tibia", f"{s}foot"), np.array([0, 0, 1.0])) for s in "lr"]
    pose = standing_pose(m, legs, np.array([0, 0, 1.0]))
    assert pose, "a splayed zero pose must get a reference pose"
    d = mujoco.MjData(m)
    for j, a in pose.items():
        d.qpos[m.joint(j).qposadr[0]] = a
    mujoco.mj_kinematics(m, d)
    for s in "lr":
        hip, foot = d.xpos[m.body(f"{s}femur").id], d.xpos[m.body(f"{s}foot").id]
        assert abs(hip[1] - foot[1]) < 0.01
    straight = mujoco.MjModel.from_xml_string(humanoid_xml("zup"))
    legs = [(*[straight.body(x).id for x in (f"{s}femur", f"{s}tibia", f"{s}foot")], np.array([0, 0, 1.0]))
            for s in "lr"]
    assert standing_pose(straight, legs, np.array([0, 0, 1.0])) == {}
