"""Keyframe discovery on recorded demonstrations, per arm: two rules (``KEYFRAME_RULES``).

``"peract"`` (the default, :func:`bimanual_keyframes`): the PerAct heuristic as VoxAct-B uses it.
``"step-end"`` (:func:`step_keyframes`): the last frame of every env step in which the arm moves;
see that function for why our demos allow it.

The PerAct rule: a frame ``i > 0`` of an arm's trajectory is a keyframe when

* its gripper open state differs from frame ``i - 1``, or
* it is the last frame, or
* the arm has *stopped* there: every joint velocity within ``velocity_threshold``
  (0.1 rad/s), the gripper state unchanged over frames ``i-2 .. i+1``, and no stop was
  taken in the previous ``stop_buffer`` frames (4 for the acting arm, 12 for the
  stabilizing arm, as VoxAct-B does).

If the last two keyframes are adjacent frames, the second-to-last is dropped.

Deviation (``require_motion=True``, the default): a stop counts only if the arm moved
(some joint faster than ``velocity_threshold``) since its previous stop. In our
sequential bimanual demos one arm rests for seconds while the other works; without this
rule PerAct's heuristic turns every rest into a keyframe each ``stop_buffer + 1`` frames
(23 keyframes for a 3-step episode), which are no-ops to imitate. ``require_motion=False``
gives PerAct's rule exactly.

Details that follow PerAct's ``keypoint_discovery`` (and are tested):

* the stop test runs on frame 0 too; a stop there is not a keyframe but, like every
  stop, starts the ``stop_buffer`` cool-down (the arm rests at the start of a demo, so
  the first few frames after it cannot be stops);
* a stop needs ``i <= T - 3`` (PerAct rules out the last two frames; the last one is a
  keyframe anyway);
* deviation: PerAct indexes ``demo[i - 2]`` with Python's negative wrap-around at
  ``i = 1`` (reading the last frame); here the window ``i-2 .. i+1`` is clipped at 0.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
from numpy.typing import ArrayLike

ARMS: tuple[str, str] = ("left", "right")
#: Joint speed (rad/s) under which every joint must be for an arm to count as stopped.
STOP_VELOCITY: float = 0.1
#: Frames after a stop in which no further stop is taken, acting arm (PerAct / VoxAct-B).
ACTING_STOP_BUFFER: int = 4
#: Frames after a stop in which no further stop is taken, stabilizing arm (VoxAct-B).
STABILIZING_STOP_BUFFER: int = 12
#: Every n-th frame is also an observation frame ("demo augmentation" start states).
OBSERVATION_EVERY: int = 10
#: The keyframe rules a dataset can be recorded with (the file's ``keyframe_rule`` attribute).
KEYFRAME_RULES: tuple[str, ...] = ("peract", "step-end")
#: The env's outcome of an arm that was already at its target (no motion planned).
ALREADY_THERE: str = "already_there"


def discover_keyframes(
    joint_velocities: ArrayLike,
    gripper_open: ArrayLike,
    *,
    stop_buffer: int = ACTING_STOP_BUFFER,
    velocity_threshold: float = STOP_VELOCITY,
    require_motion: bool = True,
) -> np.ndarray:
    """Keyframes of one arm's trajectory.

    Args:
        joint_velocities: ``(T, J)`` joint velocities (rad/s) at each frame.
        gripper_open: ``(T,)`` gripper open state at each frame (bool or 0/1).
        stop_buffer: a stop is only taken when none was taken in the previous
            ``stop_buffer`` frames.
        velocity_threshold: all ``|joint velocity| <= velocity_threshold`` counts as stopped.
        require_motion: a stop needs motion since the previous stop (see the module doc).

    Returns:
        Strictly increasing frame indices, ``int32`` of shape ``(n,)``, all in ``[1, T-1]``.
    """
    vel = np.asarray(joint_velocities, dtype=np.float64)
    grip = np.asarray(gripper_open).astype(bool)
    if vel.ndim != 2:
        raise ValueError(f"joint_velocities must have shape (T, J), got {vel.shape}")
    if grip.shape != (vel.shape[0],):
        raise ValueError(
            f"gripper_open must have shape ({vel.shape[0]},) to match joint_velocities, got {grip.shape}"
        )
    if stop_buffer < 0:
        raise ValueError(f"stop_buffer must be >= 0, got {stop_buffer}")
    n = vel.shape[0]
    slow = np.all(np.abs(vel) <= velocity_threshold, axis=1)
    keyframes: list[int] = []
    buffer = 0
    # The arm rests at the start of a demo: frame 0 counts as a stop (as in PerAct).
    moved = not require_motion
    for i in range(n):
        lo = max(i - 2, 0)
        moved = moved or not bool(slow[i])
        stopped = (
            buffer <= 0
            and bool(slow[i])
            and (moved or i == 0)
            and i <= n - 3
            and bool(np.all(grip[lo : i + 2] == grip[i]))
        )
        if stopped and require_motion:
            moved = False
        buffer = stop_buffer if stopped else buffer - 1
        if i > 0 and (grip[i] != grip[i - 1] or i == n - 1 or stopped):
            keyframes.append(i)
    if len(keyframes) > 1 and keyframes[-1] - keyframes[-2] == 1:
        keyframes.pop(-2)
    return np.asarray(keyframes, dtype=np.int32)


def stop_buffers(acting_arm: str) -> dict[str, int]:
    """The stop buffer of each arm (``"left"``/``"right"``) given the acting arm."""
    if acting_arm not in ARMS:
        raise ValueError(f"acting_arm must be 'left' or 'right', got {acting_arm!r}")
    return {arm: ACTING_STOP_BUFFER if arm == acting_arm else STABILIZING_STOP_BUFFER for arm in ARMS}


def bimanual_keyframes(
    joint_velocities: ArrayLike,
    gripper_open: ArrayLike,
    acting_arm: str,
    *,
    acting_buffer: int = ACTING_STOP_BUFFER,
    stabilizing_buffer: int = STABILIZING_STOP_BUFFER,
    velocity_threshold: float = STOP_VELOCITY,
    require_motion: bool = True,
) -> dict[str, np.ndarray]:
    """Keyframes of both arms, each with its role's stop buffer.

    Args:
        joint_velocities: ``(T, 2, J)``, left arm first (the recorder's layout).
        gripper_open: ``(T, 2)``, left arm first.
        acting_arm: ``"left"`` or ``"right"``; the other arm is the stabilizing arm.

    Returns:
        ``{"left": (n_l,) int32, "right": (n_r,) int32}``.
    """
    vel = np.asarray(joint_velocities, dtype=np.float64)
    grip = np.asarray(gripper_open)
    if vel.ndim != 3 or vel.shape[1] != 2:
        raise ValueError(f"joint_velocities must have shape (T, 2, J), got {vel.shape}")
    if grip.shape != vel.shape[:2]:
        raise ValueError(f"gripper_open must have shape {vel.shape[:2]}, got {grip.shape}")
    if acting_arm not in ARMS:
        raise ValueError(f"acting_arm must be 'left' or 'right', got {acting_arm!r}")
    out: dict[str, np.ndarray] = {}
    for a, arm in enumerate(ARMS):
        buffer = acting_buffer if arm == acting_arm else stabilizing_buffer
        out[arm] = discover_keyframes(
            vel[:, a],
            grip[:, a],
            stop_buffer=buffer,
            velocity_threshold=velocity_threshold,
            require_motion=require_motion,
        )
    return out


def observation_frames(
    num_frames: int, keyframes: Iterable[ArrayLike], every: int = OBSERVATION_EVERY
) -> np.ndarray:
    """Frames that get camera observations: frame 0, every ``every``-th frame, all keyframes.

    Returns sorted unique ``int32`` frame indices in ``[0, num_frames)``.
    """
    if num_frames <= 0:
        return np.zeros(0, dtype=np.int32)
    if every <= 0:
        raise ValueError(f"every must be > 0, got {every}")
    parts = [np.arange(0, num_frames, every)]
    parts += [np.asarray(k, dtype=np.int64).reshape(-1) for k in keyframes]
    idx = np.unique(np.concatenate(parts))
    if idx.size and (idx[0] < 0 or idx[-1] >= num_frames):
        raise ValueError(f"keyframe indices must lie in [0, {num_frames})")
    return idx.astype(np.int32)


def step_end_frames(keyframe_index: ArrayLike, num_steps: int) -> np.ndarray:
    """Last frame of every env step: ``(num_steps,)`` int32, -1 for a step without frames.

    ``keyframe_index[t]`` is the env step that produced frame ``t`` (-1: the reset).
    """
    kfi = np.asarray(keyframe_index, dtype=np.int64).reshape(-1)
    out = np.full(num_steps, -1, dtype=np.int32)
    for k in range(num_steps):
        hits = np.flatnonzero(kfi == k)
        if hits.size:
            out[k] = hits[-1]
    return out


def step_keyframes(
    keyframe_index: ArrayLike,
    actions: ArrayLike,
    outcomes: dict[str, ArrayLike],
    gripper_open: ArrayLike,
) -> dict[str, np.ndarray]:
    """Keyframes of both arms by the env-step rule: the last frame of every env step in which
    the arm moves, and the last frame.

    Why: PerAct's heuristic finds keyframes in a continuous demo by the arm stopping. Our demos
    are made of env steps, one expert waypoint each, and the env ends a move within its
    tolerance while a joint may still turn faster than the 0.1 rad/s stop speed; where one
    arm makes two moves back to back, the heuristic then misses the first (17 of 99 expert
    moves in 10 open_drawer demos), and a stop inside the stop buffer is missed too. The step
    boundaries are the expert's own keyframes, so the n-th keyframe of an arm is the outcome
    of its n-th move, as the policy's time feature assumes.

    An arm moves in step ``k`` when its gripper state at the step's end differs from the one
    before the step, or when its target (position, orientation, gripper of ``actions``)
    differs from the one of step ``k - 1`` (any target at step 0) and the env did not find it
    already there (``outcomes``). Repeating a target is a hold, also where the env reports it
    not reached (a hand pressing on what it holds).

    Args:
        keyframe_index: ``(T,)`` the env step that produced each frame (-1: the reset frame).
        actions: ``(K, 18)`` the env actions (left arm first, ``_native.ARM_ACTION_DIM`` each).
        outcomes: ``{"left": (K,), "right": (K,)}`` the env's per-arm outcome of each step.
        gripper_open: ``(T, 2)`` gripper open state at each frame, left arm first.

    Returns:
        ``{"left": (n_l,) int32, "right": (n_r,) int32}``, strictly increasing, in ``[1, T-1]``.
    """
    kfi = np.asarray(keyframe_index, dtype=np.int64).reshape(-1)
    act = np.asarray(actions, dtype=np.float64)
    grip = np.asarray(gripper_open).astype(bool)
    n, steps = kfi.shape[0], act.shape[0] if act.ndim == 2 else -1
    if act.ndim != 2 or act.shape[1] % 2 != 0:
        raise ValueError(f"actions must have shape (K, 2 * arm action), got {act.shape}")
    if grip.shape != (n, 2):
        raise ValueError(f"gripper_open must have shape ({n}, 2) to match keyframe_index, got {grip.shape}")
    per_arm = act.shape[1] // 2
    ends = step_end_frames(kfi, steps)
    out: dict[str, np.ndarray] = {}
    for a, arm in enumerate(ARMS):
        outcome = np.asarray(outcomes[arm]).reshape(-1)
        if outcome.shape != (steps,):
            raise ValueError(f"outcomes[{arm!r}] must have shape ({steps},), got {outcome.shape}")
        target = act[:, a * per_arm : a * per_arm + per_arm - 1]  # without ignore_collisions
        frames: set[int] = {n - 1} if n > 1 else set()
        before = 0  # the last frame before step k
        for k in range(steps):
            end = int(ends[k])
            if end < 0:
                continue  # a step too short to record a frame
            new_target = k == 0 or not np.array_equal(target[k], target[k - 1])
            moved = (new_target and str(outcome[k]) != ALREADY_THERE) or grip[end, a] != grip[before, a]
            if moved and end >= 1:
                frames.add(end)
            before = end
        out[arm] = np.asarray(sorted(frames), dtype=np.int32)
    return out


def demo_keyframes(
    rule: str,
    frames: dict[str, np.ndarray],
    actions: ArrayLike,
    reports: dict[str, np.ndarray],
    acting_arm: str,
) -> dict[str, np.ndarray]:
    """Keyframes of a recorded episode by ``rule`` (one of ``KEYFRAME_RULES``), from the
    recorder's frames, the actions and the per-step reports (``"left/outcome"``, ...)."""
    if rule == "peract":
        return bimanual_keyframes(frames["joint_velocities"], frames["gripper_open"], acting_arm)
    if rule == "step-end":
        outcomes = {arm: reports[f"{arm}/outcome"] for arm in ARMS}
        return step_keyframes(frames["keyframe_index"], actions, outcomes, frames["gripper_open"])
    raise ValueError(f"keyframe rule must be one of {KEYFRAME_RULES}, got {rule!r}")
