"""Action encoding of PerAct / VoxAct-B: a keyframe pose <-> discrete classes.

* Translation: the voxel of the crop's ``S^3`` grid the TCP position falls into, by the
  Rust voxeliser's own rule (half-open cells, ``floor((p - min) * S / (max - min))``); a
  position outside the grid has no label (``None``), it is never clipped. Decoded as the
  voxel centre ``min + res * idx + res / 2``.
* Rotation: the quaternion (x, y, z, w) normalised with ``w >= 0``, as extrinsic x-y-z
  Euler angles (scipy's ``"xyz"``) in degrees, each in 72 bins of 5 degrees.
  Deviation from PerAct: angles are rounded to the *nearest* bin centre
  (``round((a + 180) / 5) mod 72``, decoded as ``bin * 5 - 180``) instead of floored, so a
  decoded angle is within 2.5 degrees of the label (PerAct's floor has a -2.5 degree bias and
  up to 5 degrees of error) and the experts' canonical angles decode exactly. A second
  deviation: within half a bin of gimbal lock (pitch +-90 degrees), where the split between
  the first and third angle is undefined, the third is 0 (see ``quaternion_to_bins``).
* Gripper open, ignore_collisions, arm id: two classes each.
"""

from __future__ import annotations

import numpy as np

ROTATION_RESOLUTION_DEG: float = 5.0
ROTATION_BINS: int = int(round(360.0 / ROTATION_RESOLUTION_DEG))  # 72
#: Physical arm ids of the arm-id head (left first, as everywhere in the env).
ARM_IDS: dict[str, int] = {"left": 0, "right": 1}


def normalise_quaternion(q: np.ndarray) -> np.ndarray:
    """Unit quaternion (x, y, z, w) with ``w >= 0`` (``q`` and ``-q`` are the same rotation)."""
    q = np.asarray(q, dtype=np.float64)
    n = np.linalg.norm(q)
    if not np.isfinite(n) or n < 1e-12:
        raise ValueError(f"quaternion {q} has no direction (norm {n})")
    q = q / n
    return -q if q[3] < 0 else q


def quaternion_to_matrix(q: np.ndarray) -> np.ndarray:
    x, y, z, w = normalise_quaternion(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def matrix_to_quaternion(m: np.ndarray) -> np.ndarray:
    """Rotation matrix -> unit quaternion (x, y, z, w), ``w >= 0`` (Shepperd's method)."""
    m = np.asarray(m, dtype=np.float64)
    tr = np.trace(m)
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = [0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s]
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = [(m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s]
    else:
        s = 2.0 * np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = [(m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s, (m[1, 0] - m[0, 1]) / s]
    return normalise_quaternion(np.asarray(q))


def quaternion_to_euler(q: np.ndarray) -> np.ndarray:
    """Extrinsic x-y-z Euler angles (degrees) of ``q``: ``R = Rz(c) Ry(b) Rx(a)``;
    a, c in (-180, 180], b in [-90, 90]."""
    m = quaternion_to_matrix(q)
    b = np.arcsin(np.clip(-m[2, 0], -1.0, 1.0))
    if abs(m[2, 0]) < 1.0 - 1e-9:
        a = np.arctan2(m[2, 1], m[2, 2])
        c = np.arctan2(m[1, 0], m[0, 0])
    else:  # gimbal lock: only a - c (or a + c) is defined; put it all in a
        a = np.arctan2(-m[1, 2], m[1, 1])
        c = 0.0
    return np.degrees([a, b, c])


def euler_to_quaternion(euler_deg: np.ndarray) -> np.ndarray:
    a, b, c = np.radians(np.asarray(euler_deg, dtype=np.float64))
    rx = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    ry = np.array([[np.cos(b), 0, np.sin(b)], [0, 1, 0], [-np.sin(b), 0, np.cos(b)]])
    rz = np.array([[np.cos(c), -np.sin(c), 0], [np.sin(c), np.cos(c), 0], [0, 0, 1]])
    return matrix_to_quaternion(rz @ ry @ rx)


#: The pitch classes of gimbal lock (b = -90 and +90 degrees) and the class of c = 0.
LOCK_PITCH_BINS: tuple[int, int] = (
    int(round(90.0 / ROTATION_RESOLUTION_DEG)),
    int(round(270.0 / ROTATION_RESOLUTION_DEG)),
)
ZERO_BIN: int = int(round(180.0 / ROTATION_RESOLUTION_DEG))


def quaternion_to_bins(q: np.ndarray) -> np.ndarray:
    """(3,) int64 rotation classes in ``[0, 72)``.

    A pose whose pitch falls in the +-90 degree class (within half a bin of gimbal lock) gets
    the canonical split ``(a + c or a - c, +-90, 0)``. There only that sum (or difference) is
    defined, and for a pose a hair off the lock the Euler decomposition splits it between a and
    c by the float noise of the recorded pose. The experts' side grasps lie exactly there (the
    open_jar body grasp, the hand-over), so the same grasp got labels like (7, 54, 2) and
    (47, 54, 42): no network can learn that. The canonical split decodes to within the pose's
    distance from the lock plus rounding (under 4 degrees). Everywhere else the classes are
    the plain rounded angles, as before."""
    e = quaternion_to_euler(q)
    bins = (np.round((e + 180.0) / ROTATION_RESOLUTION_DEG).astype(np.int64)) % ROTATION_BINS
    if int(bins[1]) in LOCK_PITCH_BINS:
        m = quaternion_to_matrix(q)
        # With b = -90, R = Ry(-90) Rx(a + c); with b = +90, R = Ry(90) Rx(a - c): this angle.
        a = np.degrees(np.arctan2(-m[1, 2], m[1, 1]))
        bins[0] = int(np.round((a + 180.0) / ROTATION_RESOLUTION_DEG)) % ROTATION_BINS
        bins[2] = ZERO_BIN
    return bins


def bins_to_quaternion(bins: np.ndarray) -> np.ndarray:
    bins = np.asarray(bins, dtype=np.int64)
    if bins.shape != (3,) or np.any(bins < 0) or np.any(bins >= ROTATION_BINS):
        raise ValueError(f"rotation bins must be 3 ints in [0, {ROTATION_BINS}), got {bins}")
    return euler_to_quaternion(bins * ROTATION_RESOLUTION_DEG - 180.0)


def rotation_angle_between(q1: np.ndarray, q2: np.ndarray) -> float:
    """Angle (degrees) of the rotation taking ``q1`` to ``q2``."""
    d = abs(float(np.dot(normalise_quaternion(q1), normalise_quaternion(q2))))
    return float(np.degrees(2.0 * np.arccos(min(1.0, d))))


def gripper_flipped(q: np.ndarray) -> np.ndarray:
    """``q`` turned 180 degrees about the hand's own z axis (its approach axis): the same grasp
    with the two fingers swapped, for a parallel gripper (whether the arm can reach both is
    another matter; the label keeps the one the expert chose)."""
    x, y, z, w = normalise_quaternion(q)
    # q * (0, 0, 1, 0)
    return normalise_quaternion(np.array([y, -x, w, -z]))


def grasp_angle_between(q1: np.ndarray, q2: np.ndarray) -> float:
    """``rotation_angle_between`` up to the gripper's 180-degree symmetry about its approach axis."""
    return min(rotation_angle_between(q1, q2), rotation_angle_between(q1, gripper_flipped(q2)))


def voxel_index(position: np.ndarray, bounds: np.ndarray, size: int) -> np.ndarray | None:
    """The voxel ``(ix, iy, iz)`` holding ``position`` in the grid over ``bounds`` (2, 3),
    by the Rust voxeliser's rule, or ``None`` if it lies outside (``min <= p < max``)."""
    p = np.asarray(position, dtype=np.float32).astype(np.float64)
    lo = np.asarray(bounds[0], dtype=np.float32).astype(np.float64)
    hi = np.asarray(bounds[1], dtype=np.float32).astype(np.float64)
    if not np.all(np.isfinite(p)) or np.any(p < lo) or np.any(p >= hi):
        return None
    idx = np.floor((p - lo) * (size / (hi - lo))).astype(np.int64)
    return np.minimum(idx, size - 1)


def voxel_centre(index: np.ndarray, bounds: np.ndarray, size: int) -> np.ndarray:
    """World position of the centre of voxel ``index``: ``min + res * idx + res / 2``."""
    lo = np.asarray(bounds[0], dtype=np.float64)
    hi = np.asarray(bounds[1], dtype=np.float64)
    res = (hi - lo) / size
    return lo + res * np.asarray(index, dtype=np.float64) + res / 2.0


def voxel_offset(position: np.ndarray, index: np.ndarray, bounds: np.ndarray, size: int) -> np.ndarray:
    """(3,) float32: where ``position`` lies in voxel ``index``, from its centre, in voxel units
    (within [-0.5, 0.5]; ``voxel_centre(index) + offset * res`` gives ``position`` back)."""
    lo = np.asarray(bounds[0], dtype=np.float64)
    res = (np.asarray(bounds[1], dtype=np.float64) - lo) / size
    off = (np.asarray(position, dtype=np.float64) - voxel_centre(index, bounds, size)) / res
    return np.clip(off, -0.5, 0.5).astype(np.float32)


def flat_voxel(index: np.ndarray, size: int) -> int:
    """Row-major flat index ``(ix * S + iy) * S + iz``, the voxel grid's own layout."""
    ix, iy, iz = (int(v) for v in index)
    return (ix * size + iy) * size + iz


def unflat_voxel(flat: int, size: int) -> np.ndarray:
    return np.array([flat // (size * size), (flat // size) % size, flat % size], dtype=np.int64)
