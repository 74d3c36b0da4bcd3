"""Kinematics of one Franka Panda in its base frame (f64, from the project's URDF).

The tool centre point (TCP) is the hand frame moved 0.1034 m along its z axis.
Quaternions are (x, y, z, w).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from bimanual import _native
from bimanual._native import IKError

HOME_Q = np.array(_native.HOME_Q)
JOINT_LOWER = np.array(_native.JOINT_LOWER)
JOINT_UPPER = np.array(_native.JOINT_UPPER)

__all__ = ["HOME_Q", "JOINT_LOWER", "JOINT_UPPER", "IKError", "fk", "ik"]


def _vec(x: ArrayLike, n: int, name: str) -> np.ndarray:
    a = np.ascontiguousarray(x, dtype=np.float64)
    if a.shape != (n,):
        raise ValueError(f"{name} must have shape ({n},), got {a.shape}")
    return a


def fk(q: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """TCP pose for joint positions ``q`` (7,): (position (3,), quaternion xyzw (4,))."""
    return _native.fk(_vec(q, 7, "q"))


def ik(
    position: ArrayLike, quaternion: ArrayLike, q_seed: ArrayLike = HOME_Q, *, seed: int = 0
) -> np.ndarray:
    """Joint positions (7,) that put the TCP at ``position`` / ``quaternion`` (base frame).

    Damped least squares within the joint limits, from ``q_seed`` first and then from
    random restarts (deterministic for ``seed``); accurate to 0.1 mm / 0.06 degrees.
    Raises :class:`IKError` (a ``ValueError``) when no configuration reaches the pose.
    """
    return _native.ik(
        _vec(position, 3, "position"),
        _vec(quaternion, 4, "quaternion"),
        _vec(q_seed, 7, "q_seed"),
        seed=seed,
    )
