"""Rig BVH: rotation-driven, rigid bones, read back by humotion and imported by Blender."""

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import humotion
from humotion.errors import InputError
from humotion.motion.bvh import read_bvh
from humotion.motion.bvh_rig import BVH_NAMES, SOCKET_NAMES, kabsch, swing, write_rig_bvh
from humotion.motion.canonical import CANONICAL, CANONICAL_INDEX, JOINT_MAPS
from humotion.motion.io import load_motion
from humotion.motion.motion import Motion

J = CANONICAL.num_joints
RIG_JOINTS = J + len(SOCKET_NAMES)  # the hips' and shoulders' sockets


def rigid_motion(frames=60, fps=30.0, seed=0, spin_turns=0.0) -> Motion:
    """A motion with rigid bones: forward kinematics of smooth random joint rotations on the
    canonical skeleton with randomly scaled bones, its root walking and turning ``spin_turns``."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 1, frames)[:, None]
    rotvec = rng.normal(size=(1, J, 3)) * 0.8 * np.sin(2 * np.pi * t)[:, :, None] + rng.normal(size=(1, J, 3)) * 0.3
    rotvec[:, 0] = 0.0
    local = Rotation.from_rotvec(rotvec.reshape(-1, 3)).as_matrix().reshape(frames, J, 3, 3)
    local[:, 0] = Rotation.from_rotvec(np.c_[np.zeros((frames, 2)), 2 * np.pi * spin_turns * t]).as_matrix()
    offsets = CANONICAL.offsets.astype(np.float64) * rng.uniform(0.8, 1.2, size=(J, 1))
    world, pos = np.zeros_like(local), np.zeros((frames, J, 3))
    for j, p in enumerate(CANONICAL.parents):
        if p < 0:
            world[:, j], pos[:, j] = local[:, j], np.array([0, 0, 0.95]) + t * [0.5, 0.2, 0]
        else:
            world[:, j] = world[:, p] @ local[:, j]
            pos[:, j] = pos[:, p] + world[:, p] @ offsets[j]
    return Motion(pos, fps, CANONICAL, source="constructed")


def _errors(a: Motion, b: Motion) -> np.ndarray:
    return np.linalg.norm(a.positions.astype(np.float64) - b.positions, axis=-1)


def _preorder(j=0) -> list[str]:
    return [CANONICAL.names[j]] + [n for c in CANONICAL.children(j) for n in _preorder(c)]


def _hierarchy(path: Path) -> list[tuple[str, list[str]]]:
    """(joint name, channels) per joint of a BVH file, in file order."""
    out, name = [], None
    for line in path.read_text().splitlines():
        tokens = line.split()
        if tokens and tokens[0] in ("ROOT", "JOINT"):
            name = tokens[1]
        elif tokens and tokens[0] == "CHANNELS":
            out.append((name, tokens[2:]))
        elif tokens and tokens[0] == "MOTION":
            break
    return out


def test_rigid_motion_reads_back_within_a_micrometre(tmp_path):
    m = rigid_motion(spin_turns=1.5)
    path = write_rig_bvh(m, tmp_path / "rig.bvh")
    back = humotion.load_motion(path)
    mapped = back.mask.all(axis=0)
    assert mapped[[CANONICAL_INDEX[n] for n in JOINT_MAPS["generic"]]].all()
    assert _errors(back, m)[:, mapped].max() < 1e-5  # 0.01 mm (the 1e-6 m text precision)
    assert back.fps == 30.0 and back.num_frames == m.num_frames
    raw = read_bvh(path)  # the hands by their own names, whatever the generic map names
    for joint in ("l_hand", "r_hand"):
        assert np.abs(raw.joint(BVH_NAMES[joint]) - m.joint(joint)).max() < 1e-5


def test_hands_read_back_or_are_missing_never_wrong(tmp_path):
    back = load_motion(write_rig_bvh(rigid_motion(), tmp_path / "rig.bvh"))
    m = rigid_motion()
    for joint in ("l_hand", "r_hand"):
        j = CANONICAL_INDEX[joint]
        known = back.mask[:, j]
        assert known.all() or not known.any()
        assert _errors(back, m)[known, j].max(initial=0.0) < 1e-5


def test_only_the_root_translates_and_every_joint_rotates(tmp_path):
    path = write_rig_bvh(rigid_motion(), tmp_path / "rig.bvh")
    joints = _hierarchy(path)
    assert [n for n, _ in joints if n not in SOCKET_NAMES.values()] == [BVH_NAMES[n] for n in _preorder()]
    rotations = ["Zrotation", "Xrotation", "Yrotation"]
    assert joints[0] == (BVH_NAMES["pelvis"], ["Xposition", "Yposition", "Zposition", *rotations])
    assert all(channels == rotations for _, channels in joints[1:])


def test_a_spinning_root_has_no_360_degree_jumps(tmp_path):
    path = write_rig_bvh(rigid_motion(frames=90, spin_turns=2.0), tmp_path / "spin.bvh")
    lines = path.read_text().splitlines()
    table = np.loadtxt(lines[lines.index("MOTION") + 3:])
    assert np.abs(np.diff(table[:, 3:], axis=0)).max() < 90.0
    assert np.ptp(table[:, 3:6], axis=0).max() > 700.0  # the yaw keeps winding up


def test_stretching_bones_move_only_the_joints_they_touch(tmp_path):
    m = rigid_motion()
    wrist, hand = CANONICAL_INDEX["l_wrist"], CANONICAL_INDEX["l_hand"]
    stretch = 0.02 * np.sin(np.linspace(0, 6, m.num_frames))[:, None]  # +-2 cm along the forearm
    forearm = m.positions[:, wrist] - m.positions[:, CANONICAL_INDEX["l_elbow"]]
    pos = m.positions.copy()
    pos[:, [wrist, hand]] += (stretch * forearm / np.linalg.norm(forearm, axis=-1, keepdims=True))[:, None]
    stretched = Motion(pos, m.fps, CANONICAL)
    raw = read_bvh(write_rig_bvh(stretched, tmp_path / "s.bvh"))
    err = np.linalg.norm(raw.positions[:, [raw.skeleton.index(BVH_NAMES[n]) for n in CANONICAL.names]] - pos, axis=-1)
    deviation = np.abs(stretch[:, 0] - np.median(stretch))
    others = [j for j in range(J) if j not in (wrist, hand)]
    assert err[:, others].max() < 1e-5
    assert (err[:, wrist] <= deviation + 1e-5).all()
    assert (err[:, hand] <= deviation + 1e-5).all()  # aimed from the rig's wrist: no pile-up


def test_joints_missing_everywhere_are_left_out_partly_missing_is_an_error(tmp_path):
    m = rigid_motion()
    mask = m.mask.copy()
    mask[:, [CANONICAL_INDEX["l_hand"], CANONICAL_INDEX["r_hand"]]] = False
    pos = m.positions.copy()
    pos[~mask] = 0.0
    path = write_rig_bvh(Motion(pos, m.fps, CANONICAL, mask=mask), tmp_path / "nohands.bvh")
    names = [n for n, _ in _hierarchy(path)]
    assert len(names) == RIG_JOINTS - 2 and BVH_NAMES["l_hand"] not in names and BVH_NAMES["r_hand"] not in names
    back = load_motion(path)
    assert not back.mask[:, CANONICAL_INDEX["l_hand"]].any()  # never invented

    mask[5, CANONICAL_INDEX["l_elbow"]] = False
    pos[~mask] = 0.0
    with pytest.raises(InputError, match="missing in 1 of 60 frames") as e:
        write_rig_bvh(Motion(pos, m.fps, CANONICAL, mask=mask), tmp_path / "gap.bvh")
    assert e.value.field == "l_elbow" and not (tmp_path / "gap.bvh").exists()


def test_kabsch_and_swing_are_proper_rotations():
    rng = np.random.default_rng(1)
    R = Rotation.random(5, random_state=2).as_matrix()
    rest = rng.normal(size=(3, 3))
    np.testing.assert_allclose(kabsch(rest, np.einsum("tij,cj->tci", R, rest)), R, atol=1e-9)
    a = np.array([[1.0, 0, 0], [0, 0, 1], [0, 1, 0]])
    b = np.array([[0.0, 1, 0], [0, 0, -2], [0, 1, 0]])  # 90 degrees, opposite, the same
    S = swing(a, b)
    np.testing.assert_allclose(np.einsum("tij,tj->ti", S, a), b / np.linalg.norm(b, axis=1, keepdims=True), atol=1e-9)
    np.testing.assert_allclose(np.linalg.det(S), 1.0)
    np.testing.assert_allclose(S[2], np.eye(3), atol=1e-12)


def test_the_cli_reads_an_exported_rig_back(tmp_path, capsys):
    from humotion.pipeline.cli import main

    path = write_rig_bvh(rigid_motion(), tmp_path / "rig.bvh")
    assert main(["inspect", str(path)]) == 0
    out = capsys.readouterr().out
    assert "frames 60 at 30 fps" in out and "joints 21" in out


@pytest.mark.parametrize("clip", ["bandai-namco-1/data/dataset-1_bow_happy_001.bvh", "cmu/test/jumping/jumping_1.txt"])
def test_a_real_clip_reads_back_within_its_bone_length_changes(shared_data, tmp_path, clip):
    m = load_motion(shared_data / clip)
    back = load_motion(write_rig_bvh(m, tmp_path / "bow.bvh"))
    known = m.mask.all(axis=0) & back.mask.all(axis=0)
    stretch = np.ptp(CANONICAL.bone_lengths(m.positions), axis=0)  # Bandai: the clavicles move the shoulders
    err = _errors(back, m)
    for j in np.flatnonzero(known):
        chain, k = 0.0, j
        while k > 0:
            chain, k = chain + stretch[k], CANONICAL.parents[k]
        assert err[:, j].max() <= chain + 1e-4, CANONICAL.names[j]


# -- Blender -------------------------------------------------------------------------------
_BLENDER_SCRIPT = r'''
import builtins, json, sys
import bpy
import io_anim_bvh.import_bvh as import_bvh
# Debian's Blender 3.4 importer opens files with mode 'rU', which Python 3.11 removed.
import_bvh.open = lambda path, mode="r", *a, **k: builtins.open(path, mode.replace("U", ""), *a, **k)
bvh, out = sys.argv[sys.argv.index("--") + 1:]
bpy.ops.import_anim.bvh(filepath=bvh, rotate_mode="NATIVE", use_fps_scale=False)
arm = bpy.context.object
action = arm.animation_data.action
frames = []
for f in range(int(action.frame_range[0]), int(action.frame_range[1]) + 1):
    bpy.context.scene.frame_set(f)
    mw = arm.matrix_world
    frames.append({b.name: [list(mw @ b.head), list(mw @ b.tail)] for b in arm.pose.bones})
json.dump({"curves": [fc.data_path for fc in action.fcurves], "frames": frames,
           "parents": {b.name: b.parent.name if b.parent else None for b in arm.pose.bones}}, open(out, "w"))
'''


@pytest.fixture(scope="module")
def blender_import(tmp_path_factory):
    blender = shutil.which("blender")
    if blender is None:
        pytest.skip("Debian's blender is not installed (apt-get install -y blender)")
    tmp = tmp_path_factory.mktemp("blender")
    m = rigid_motion(frames=40, spin_turns=0.5)
    write_rig_bvh(m, tmp / "rig.bvh")
    (tmp / "import.py").write_text(_BLENDER_SCRIPT)
    subprocess.run([blender, "-b", "--factory-startup", "--python-exit-code", "1", "--python", str(tmp / "import.py"),
                    "--", str(tmp / "rig.bvh"), str(tmp / "out.json")], check=True, capture_output=True, timeout=300)
    return m, json.loads((tmp / "out.json").read_text())


def test_blender_imports_rotation_curves_and_moves_only_the_root(blender_import):
    _, result = blender_import
    curves = result["curves"]
    rotation = [c for c in curves if c.endswith("rotation_euler")]
    location = [c for c in curves if c.endswith("location")]
    assert len(rotation) == 3 * RIG_JOINTS
    assert location and all(f'"{BVH_NAMES["pelvis"]}"' in c for c in location)


def test_blender_bones_keep_their_lengths_and_stay_attached(blender_import):
    _, result = blender_import
    frames, parents = result["frames"], result["parents"]
    head = {b: np.array([f[b][0] for f in frames]) for b in parents}
    tail = {b: np.array([f[b][1] for f in frames]) for b in parents}
    for bone, parent in parents.items():
        assert np.ptp(np.linalg.norm(tail[bone] - head[bone], axis=1)) < 1e-5, bone
        if parent:  # where the joint sits in its parent bone's frame does not change
            assert np.ptp(np.linalg.norm(head[bone] - tail[parent], axis=1)) < 1e-5, bone
            assert np.ptp(np.linalg.norm(head[bone] - head[parent], axis=1)) < 1e-5, bone


def test_blender_puts_the_joints_where_the_motion_has_them(blender_import):
    m, result = blender_import
    # Blender's default BVH axes (forward -Z, up Y) turn our (x, y, z) into (y, -x, z).
    ours_to_blender = np.array([[0, 1, 0], [-1, 0, 0], [0, 0, 1]], float)
    for joint, name in BVH_NAMES.items():
        heads = np.array([f[name][0] for f in result["frames"]])
        expected = m.joint(joint) @ ours_to_blender.T
        assert np.abs(heads - expected).max() < 1e-3, joint
