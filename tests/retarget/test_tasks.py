"""StackedFrameTask: errors, Jacobians and one mink solve that moves towards the targets."""

import mink
import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from humotion.retarget.ik import SOLVER
from humotion.retarget.limits import ik_model
from humotion.retarget.tasks import StackedFrameTask, rotation_log


def test_rotation_log_matches_scipy():
    rng = np.random.default_rng(0)
    vecs = rng.normal(size=(50, 3)) * rng.uniform(0, 3.0, size=(50, 1))
    vecs = np.concatenate([vecs, np.zeros((1, 3)), [[1e-9, 0, 0]]])
    R = Rotation.from_rotvec(vecs).as_matrix()
    np.testing.assert_allclose(rotation_log(R), Rotation.from_matrix(R).as_rotvec(), atol=1e-7)


def _task(humo20):
    m = ik_model(humo20)
    frames = [("l_hand", "site"), ("body_link", "body"), ("r_foot", "site")]
    hinges = [j for j in range(m.njnt) if m.jnt_type[j] != mujoco.mjtJoint.mjJNT_FREE]
    task = StackedFrameTask(m, frames, humo20.posture(), 0.0, m.jnt_dofadr[hinges], m.jnt_qposadr[hinges])
    return m, task


def test_errors_vanish_at_the_current_pose_and_jacobians_match_finite_differences(humo20):
    m, task = _task(humo20)
    conf = mink.Configuration(m, humo20.posture())
    pos, rot = task.frame_poses(conf.data)
    task.pos_target[:], task.rot_target[:] = pos, rot
    task.cost[:] = 1.0
    np.testing.assert_allclose(task.errors(conf.data), 0.0, atol=1e-9)
    J = task._jacobians(conf.data).copy().reshape(-1, m.nv)
    v = np.random.default_rng(1).normal(size=m.nv) * 1e-6
    q2 = conf.q.copy()
    mujoco.mj_integratePos(m, q2, v, 1.0)
    d2 = mujoco.MjData(m)
    d2.qpos[:] = q2
    mujoco.mj_kinematics(m, d2)
    np.testing.assert_allclose(task.errors(d2).reshape(-1), J @ v, atol=1e-9)


def test_one_solve_moves_the_hand_to_a_nearby_target(humo20):
    m, task = _task(humo20)
    conf = mink.Configuration(m, humo20.posture())
    pos, rot = task.frame_poses(conf.data)
    task.pos_target[:], task.rot_target[:] = pos, rot
    task.cost[0, :3] = 1.0
    task.cost[1:] = 10.0
    task.pos_target[0] += [0.01, 0.0, 0.0]
    before = np.linalg.norm(task.errors(conf.data)[0, :3])
    v = mink.solve_ik(conf, [task], 1 / 30, SOLVER, damping=1e-6, limits=[mink.ConfigurationLimit(m)])
    conf.integrate_inplace(v, 1 / 30)
    assert np.linalg.norm(task.errors(conf.data)[0, :3]) < 0.1 * before
