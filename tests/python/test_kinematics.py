"""bimanual.kinematics: FK / IK through the Python API."""

from __future__ import annotations

import numpy as np
import pytest

from bimanual import kinematics as K


def test_fk_of_zero_configuration():
    pos, quat = K.fk(np.zeros(7))
    # Flange at (0.088, 0, 0.926), hand pointing down, TCP 0.1034 below it.
    np.testing.assert_allclose(pos, [0.088, 0.0, 0.926 - 0.1034], atol=1e-9)
    assert quat.shape == (4,)
    assert np.isclose(np.linalg.norm(quat), 1.0)


def test_ik_round_trips_random_configurations():
    rng = np.random.default_rng(0)
    for i in range(50):
        q = rng.uniform(K.JOINT_LOWER, K.JOINT_UPPER)
        pos, quat = K.fk(q)
        sol = K.ik(pos, quat, K.HOME_Q, seed=i)
        assert np.all(sol >= K.JOINT_LOWER) and np.all(sol <= K.JOINT_UPPER)
        p2, q2 = K.fk(sol)
        assert np.linalg.norm(p2 - pos) < 1e-3
        assert 2 * np.arccos(min(1.0, abs(float(q2 @ quat)))) < np.radians(0.5)


def test_unreachable_pose_raises_ik_error():
    with pytest.raises(K.IKError, match="beyond the arm's reach"):
        K.ik([2.0, 0.0, 0.5], [1.0, 0.0, 0.0, 0.0])
    assert issubclass(K.IKError, ValueError)


def test_bad_inputs():
    with pytest.raises(ValueError, match=r"q must have shape \(7,\)"):
        K.fk(np.zeros(6))
    with pytest.raises(ValueError, match="finite"):
        K.fk(np.full(7, np.nan))
    with pytest.raises(ValueError, match="zero norm"):
        K.ik([0.4, 0.0, 0.3], [0.0, 0.0, 0.0, 0.0])
