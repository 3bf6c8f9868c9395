"""Robot-motion exports: GMR's pickle read by GMR's own loader, the BeyondMimic / mjlab CSV."""

import json
import pickle
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pytest

from humotion.errors import ConfigError, InputError
from humotion.motion.robot_motion import RobotMotion
from humotion.motion.rotations import matrix_from_quat
from humotion.retarget.export import (
    GMR_KEYS, csv_sidecar_path, gmr_to_robot_motion, read_gmr_pkl, read_tracking_csv, write_gmr_pkl,
    write_tracking_csv,
)


def gmr_load_robot_motion(motion_file):
    # Line for line GMR's loader: github.com/YanjieZe/GMR, general_motion_retargeting/data_loader.py
    # at commit 4f9e8b7b8b471c9d8b4cb0119f6dca886868b3dd.
    with open(motion_file, "rb") as f:
        motion_data = pickle.load(f)
        motion_fps = motion_data["fps"]
        motion_root_pos = motion_data["root_pos"]
        motion_root_rot = motion_data["root_rot"][:, [3, 0, 1, 2]]  # from xyzw to wxyz
        motion_dof_pos = motion_data["dof_pos"]
        motion_local_body_pos = motion_data["local_body_pos"]
        motion_link_body_list = motion_data["link_body_list"]
    return motion_data, motion_fps, motion_root_pos, motion_root_rot, motion_dof_pos, motion_local_body_pos, motion_link_body_list


def mjlab_load_csv(motion_file):
    # The CSV loading of BeyondMimic's / mjlab's csv_to_npz (MotionLoader._load_motion).
    motion = np.loadtxt(motion_file, delimiter=",")
    base_pos = motion[:, :3]
    base_rot = motion[:, 3:7][:, [3, 0, 1, 2]]  # convert to wxyz
    dof_pos = motion[:, 7:]
    return base_pos, base_rot, dof_pos


@pytest.fixture(scope="module")
def waving(humo20):
    """A humo20 motion that walks, turns about every axis and moves every joint."""
    T = 30
    t = np.linspace(0, 1, T)
    q = np.tile(humo20.posture(), (T, 1))
    q[:, 0], q[:, 1], q[:, 2] = 0.3 * t, -0.1 * t, 0.27 + 0.01 * np.sin(6 * t)
    axis = np.stack([0.4 * np.sin(3 * t), 0.2 + t, np.full(T, 0.1)], axis=1)
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    half = 0.75 * t  # half the turn angle: up to 86 degrees
    q[:, 3:7] = np.c_[np.cos(half), axis * np.sin(half)[:, None]]
    for k, name in enumerate(humo20.joint_names):
        lo, hi = humo20.joint_range(name)
        q[:, 7 + k] = lo + (hi - lo) * (0.5 + 0.4 * np.sin(2 * np.pi * t + k))
    return RobotMotion(q, 30.0, humo20.joint_names, robot="humo20")


def test_gmr_loader_reads_our_pickle(humo20, waving, tmp_path):
    path = write_gmr_pkl(waving, humo20, tmp_path / "wave.pkl")
    data, fps, root_pos, root_rot, dof_pos, local_body_pos, link_body_list = gmr_load_robot_motion(path)
    assert set(data) == set(GMR_KEYS)
    assert fps == 30 and isinstance(fps, int)
    np.testing.assert_array_equal(root_pos, waving.qpos[:, :3])
    np.testing.assert_array_equal(root_rot, waving.qpos[:, 3:7])  # back to wxyz: we wrote xyzw
    np.testing.assert_array_equal(dof_pos, waving.joint_angles)
    assert local_body_pos.dtype == np.float32 and local_body_pos.shape == (30, len(link_body_list), 3)
    assert all(isinstance(n, str) for n in link_body_list)


def test_gmr_bodies_are_the_mjcf_tree_in_document_order(humo20, waving, tmp_path):
    _, _, _, _, _, _, bodies = gmr_load_robot_motion(write_gmr_pkl(waving, humo20, tmp_path / "w.pkl"))
    robot_root = ET.parse(humo20.mjcf).getroot().find("worldbody").find("body")
    assert bodies == [b.get("name") for b in robot_root.iter("body")]


def test_gmr_local_body_positions_are_the_world_ones_seen_from_the_root(humo20, waving, tmp_path):
    _, _, root_pos, root_rot, _, local, bodies = gmr_load_robot_motion(write_gmr_pkl(waving, humo20, tmp_path / "w.pkl"))
    data = mujoco.MjData(humo20.model)
    ids = [humo20.model.body(n).id for n in bodies]
    R = matrix_from_quat(root_rot)
    for t in (0, 11, 29):
        data.qpos[:] = waving.qpos[t]
        mujoco.mj_kinematics(humo20.model, data)
        world = root_pos[t] + local[t].astype(np.float64) @ R[t].T
        np.testing.assert_allclose(world, data.xpos[ids], atol=1e-6)
    np.testing.assert_allclose(local[:, 0], 0.0, atol=1e-7)  # the root body at the origin


def test_gmr_pickle_reads_back(humo20, waving, tmp_path):
    back = gmr_to_robot_motion(read_gmr_pkl(write_gmr_pkl(waving, humo20, tmp_path / "w.pkl")))
    np.testing.assert_array_equal(back.qpos, waving.qpos)
    assert back.fps == 30.0


def test_gmr_export_refuses_another_robots_motion(humo20, waving, tmp_path):
    other = RobotMotion(waving.qpos[:, :-1], 30.0, waving.joint_names[:-1], robot="x")
    with pytest.raises(ConfigError, match="not robot humo20's"):
        write_gmr_pkl(other, humo20, tmp_path / "x.pkl")
    assert not (tmp_path / "x.pkl").exists()


class _Boom:
    def __reduce__(self):
        return (print, ("this pickle ran code",))


def test_a_pickle_that_would_run_code_is_refused(tmp_path, capsys):
    path = tmp_path / "evil.pkl"
    path.write_bytes(pickle.dumps({"fps": _Boom()}))
    with pytest.raises(InputError, match="refusing to load"):
        read_gmr_pkl(path)
    assert "ran code" not in capsys.readouterr().out


def test_a_pickle_without_gmr_fields_is_refused(tmp_path):
    path = tmp_path / "partial.pkl"
    path.write_bytes(pickle.dumps({"fps": 30, "root_pos": np.zeros((3, 3))}))
    with pytest.raises(InputError) as e:
        read_gmr_pkl(path)
    assert e.value.field == "root_rot"


def test_csv_is_headerless_xyzw_and_reads_as_mjlab_does(waving, tmp_path):
    csv, sidecar = write_tracking_csv(waving, tmp_path / "wave.csv")
    assert sidecar == csv_sidecar_path(csv) == tmp_path / "wave.joints.json"
    first = csv.read_text().splitlines()[0].split(",")
    assert len(first) == 7 + len(waving.joint_names) and float(first[0]) == pytest.approx(0.0)
    base_pos, base_rot, dof_pos = mjlab_load_csv(csv)
    np.testing.assert_allclose(base_pos, waving.qpos[:, :3], atol=1e-9)
    np.testing.assert_allclose(base_rot, waving.qpos[:, 3:7], atol=1e-9)
    np.testing.assert_allclose(dof_pos, waving.joint_angles, atol=1e-8)
    meta = json.loads(sidecar.read_text())
    assert meta["fps"] == 30 and meta["joint_names"] == list(waving.joint_names) and meta["quaternion"] == "xyzw"
    assert meta["columns"][3:7] == ["root_qx", "root_qy", "root_qz", "root_qw"]


def test_csv_reads_back(waving, tmp_path):
    back = read_tracking_csv(write_tracking_csv(waving, tmp_path / "wave.csv")[0])
    np.testing.assert_allclose(back.qpos, waving.qpos, atol=1e-8)
    assert back.joint_names == waving.joint_names and back.fps == 30.0 and back.robot == "humo20"


def test_csv_without_its_sidecar_is_a_clear_error(waving, tmp_path):
    csv, sidecar = write_tracking_csv(waving, tmp_path / "wave.csv")
    sidecar.unlink()
    with pytest.raises(InputError, match="needs its sidecar wave.joints.json"):
        read_tracking_csv(csv)


def test_formats_without_a_floating_base_are_refused(tmp_path):
    fixed = RobotMotion(np.zeros((4, 2)), 25.0, ("a", "b"), has_free_joint=False)
    with pytest.raises(InputError, match="floating base"):
        write_tracking_csv(fixed, tmp_path / "f.csv")
    assert not (tmp_path / "f.csv").exists()
