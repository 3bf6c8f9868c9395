"""Quaternion <-> matrix conversions agree with scipy, including half turns and the identity."""

import numpy as np
from scipy.spatial.transform import Rotation

from humotion.motion.rotations import matrix_from_quat, quat_from_matrix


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
