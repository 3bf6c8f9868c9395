"""Quaternion <-> matrix conversions agree with scipy, including half turns and the identity."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from humotion.motion.rotations import (
    axis_rotation,
    expmap_to_matrix,
    matrix_from_quat,
    quat_from_matrix,
)


def test_quat_from_matrix_matches_scipy_with_w_non_negative():
    R = Rotation.random(500, random_state=0)
    ref = R.as_quat()[:, [3, 0, 1, 2]]
    ref *= np.where(ref[:, :1] < 0, -1.0, 1.0)
    q = quat_from_matrix(R.as_matrix())
    np.testing.assert_allclose(q, ref, atol=1e-12)
    assert (q[:, 0] >= 0).all()


def test_round_trip_through_every_largest_component():
    # identity (w largest) and half turns about x, y, z (x, y, z largest)
    vecs = [[0, 0, 0], [np.pi, 0, 0], [0, np.pi, 0], [0, 0, np.pi], [2.0, -1.0, 0.5]]
    M = Rotation.from_rotvec(vecs).as_matrix()
    np.testing.assert_allclose(matrix_from_quat(quat_from_matrix(M)), M, atol=1e-12)
    np.testing.assert_allclose(matrix_from_quat(np.array([[2.0, 0, 0, 0]])), [np.eye(3)], atol=1e-12)  # normalised


def test_axis_rotation_is_the_right_handed_turn_about_that_axis():
    a = np.array([0.0, 0.3, -2.0, np.pi])
    c, s = np.cos(a), np.sin(a)
    Rz = axis_rotation("Z", a)
    assert Rz.shape == (4, 3, 3)
    np.testing.assert_allclose(Rz[:, :2, :2], np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2), atol=1e-12)
    Rx, Ry = axis_rotation("X", a), axis_rotation("Y", a)
    np.testing.assert_allclose(Rx[:, 1, 2], -s, atol=1e-12)  # y -> z for a positive turn about x
    np.testing.assert_allclose(Ry[:, 0, 2], s, atol=1e-12)  # z -> x for a positive turn about y
    with pytest.raises(ValueError, match="X, Y or Z"):
        axis_rotation("x", a)


def test_expmap_to_matrix_turns_about_the_vector_by_its_length():
    r = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.5], [1.0, -2.0, 0.5]])
    R = expmap_to_matrix(r)
    assert R.shape == (3, 3, 3)
    np.testing.assert_allclose(R[0], np.eye(3), atol=1e-12)
    np.testing.assert_allclose(R[1], axis_rotation("Z", np.array([0.5]))[0], atol=1e-12)
    np.testing.assert_allclose(R[2] @ r[2], r[2], atol=1e-12)  # the axis is fixed
    theta = np.linalg.norm(r[2])
    np.testing.assert_allclose(np.trace(R[2]), 1 + 2 * np.cos(theta), atol=1e-12)
