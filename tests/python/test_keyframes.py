"""Tests of the keyframe rules (bimanual.demos.keyframes): PerAct's heuristic and the env-step rule, on
synthetic trajectories."""

from __future__ import annotations

import numpy as np
import pytest

from bimanual.demos.keyframes import (
    ACTING_STOP_BUFFER,
    KEYFRAME_RULES,
    STABILIZING_STOP_BUFFER,
    bimanual_keyframes,
    demo_keyframes,
    discover_keyframes,
    observation_frames,
    step_end_frames,
    step_keyframes,
    stop_buffers,
)

MOVING = 0.5  # rad/s, clearly above the 0.1 rad/s stop threshold


def trajectory(
    n: int, rest: list[range] = (), toggles: list[int] = (), start_open: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """(T, 7) velocities (moving except in ``rest`` ranges) and (T,) gripper states that flip
    at each frame in ``toggles``."""
    vel = np.full((n, 7), MOVING)
    vel[:, 3] *= -1.0  # a negative joint speed must count by magnitude
    for r in rest:
        vel[list(r)] = 0.01
    grip = np.full(n, start_open)
    for t in toggles:
        grip[t:] = ~grip[t]
    return vel, grip


def kf(vel: np.ndarray, grip: np.ndarray, buffer: int = ACTING_STOP_BUFFER) -> list[int]:
    # PerAct's exact rule (every rest frame can be a stop).
    return discover_keyframes(vel, grip, stop_buffer=buffer, require_motion=False).tolist()


def test_constants_follow_voxactb() -> None:
    assert ACTING_STOP_BUFFER == 4 and STABILIZING_STOP_BUFFER == 12
    assert stop_buffers("left") == {"left": 4, "right": 12}
    assert stop_buffers("right") == {"left": 12, "right": 4}


def test_gripper_changes_and_last_frame() -> None:
    vel, grip = trajectory(30, toggles=[10, 20])
    out = discover_keyframes(vel, grip)
    assert out.dtype == np.int32
    assert out.tolist() == [10, 20, 29]


def test_frame_zero_is_never_a_keyframe() -> None:
    # At rest throughout with no buffer: every frame but the last two could be a stop, yet
    # frame 0 is not a keyframe.
    vel, grip = trajectory(10, rest=[range(10)])
    assert kf(vel, grip, 0) == [1, 2, 3, 4, 5, 6, 7, 9]


def test_stops_with_acting_and_stabilizing_buffers() -> None:
    vel, grip = trajectory(40, rest=[range(15, 26)])
    # Acting arm: a stop at 15, then none in the next 4 frames: 20, 25.
    assert kf(vel, grip, ACTING_STOP_BUFFER) == [15, 20, 25, 39]
    # Stabilizing arm: after 15 the next stop could be at 28, but the arm moves again.
    assert kf(vel, grip, STABILIZING_STOP_BUFFER) == [15, 39]
    vel2, grip2 = trajectory(50, rest=[range(15, 35)])
    assert kf(vel2, grip2, STABILIZING_STOP_BUFFER) == [15, 28, 49]


def test_stop_buffer_zero_takes_every_rest_frame() -> None:
    vel, grip = trajectory(20, rest=[range(5, 8)])
    assert kf(vel, grip, 0) == [5, 6, 7, 19]


def test_initial_rest_starts_the_buffer() -> None:
    # The arm rests at the start: frame 0 takes a stop (not a keyframe), so frames 1..4
    # cannot be stops; frame 5 can.
    vel, grip = trajectory(20, rest=[range(0, 4)])
    assert kf(vel, grip) == [19]
    vel, grip = trajectory(20, rest=[range(0, 6)])
    assert kf(vel, grip) == [5, 19]


def test_velocity_threshold_is_inclusive() -> None:
    vel, grip = trajectory(20)
    vel[8] = 0.1
    assert kf(vel, grip) == [8, 19]
    vel[8] = np.nextafter(0.1, 1.0)
    assert kf(vel, grip) == [19]
    vel[8] = 0.0
    vel[8, 6] = -0.2  # one joint too fast is enough
    assert kf(vel, grip) == [19]


def test_no_stop_next_to_a_gripper_change() -> None:
    # A rest frame needs the gripper state unchanged over i-2 .. i+1.
    for rest_frame, expected in [(9, [10, 29]), (10, [10, 29]), (11, [10, 29]), (12, [10, 12, 29])]:
        vel, grip = trajectory(30, rest=[range(rest_frame, rest_frame + 1)], toggles=[10])
        assert kf(vel, grip) == expected, rest_frame


def test_no_stop_in_the_last_two_frames() -> None:
    vel, grip = trajectory(20, rest=[range(18, 20)])
    assert kf(vel, grip) == [19]
    vel, grip = trajectory(20, rest=[range(17, 18)])
    assert kf(vel, grip) == [17, 19]


def test_adjacent_last_two_keyframes_drop_the_second_to_last() -> None:
    vel, grip = trajectory(20, toggles=[5, 18])
    assert kf(vel, grip) == [5, 19]  # 18 (gripper change) is adjacent to 19 (last)
    vel, grip = trajectory(20, toggles=[5, 17])
    assert kf(vel, grip) == [5, 17, 19]
    # Only the final pair is looked at.
    vel, grip = trajectory(20, toggles=[5, 6])
    assert kf(vel, grip) == [5, 6, 19]


def test_short_trajectories() -> None:
    assert kf(np.zeros((0, 7)), np.zeros(0, bool)) == []
    assert kf(np.zeros((1, 7)), np.ones(1, bool)) == []
    assert kf(np.zeros((2, 7)), np.ones(2, bool)) == [1]
    assert kf(np.zeros((3, 7)), np.array([1, 0, 0], bool)) == [2]  # [1, 2] adjacent


def test_bimanual_uses_the_role_buffer() -> None:
    vel, grip = trajectory(50, rest=[range(15, 35)])
    vel2 = np.stack([vel, vel], axis=1)  # (T, 2, 7)
    grip2 = np.stack([grip, grip], axis=1)
    left = bimanual_keyframes(vel2, grip2, "left", require_motion=False)
    assert left["left"].tolist() == [15, 20, 25, 30, 49]
    assert left["right"].tolist() == [15, 28, 49]
    right = bimanual_keyframes(vel2, grip2, "right", require_motion=False)
    assert right["right"].tolist() == left["left"].tolist()
    assert right["left"].tolist() == left["right"].tolist()


def test_bimanual_arms_are_independent() -> None:
    vel_l, grip_l = trajectory(30, toggles=[7])
    vel_r, grip_r = trajectory(30, toggles=[12, 20])
    out = bimanual_keyframes(np.stack([vel_l, vel_r], axis=1), np.stack([grip_l, grip_r], axis=1), "right")
    assert out["left"].tolist() == [7, 29]
    assert out["right"].tolist() == [12, 20, 29]


def test_bad_input() -> None:
    with pytest.raises(ValueError, match="shape"):
        discover_keyframes(np.zeros(5), np.zeros(5, bool))
    with pytest.raises(ValueError, match="gripper_open"):
        discover_keyframes(np.zeros((5, 7)), np.zeros(4, bool))
    with pytest.raises(ValueError, match="stop_buffer"):
        discover_keyframes(np.zeros((5, 7)), np.zeros(5, bool), stop_buffer=-1)
    with pytest.raises(ValueError, match="acting_arm"):
        bimanual_keyframes(np.zeros((5, 2, 7)), np.zeros((5, 2), bool), "middle")
    with pytest.raises(ValueError, match="shape"):
        bimanual_keyframes(np.zeros((5, 7)), np.zeros((5, 2), bool), "left")


def test_observation_frames() -> None:
    out = observation_frames(25, [np.array([3, 10]), [24]])
    assert out.dtype == np.int32
    assert out.tolist() == [0, 3, 10, 20, 24]
    assert observation_frames(0, []).tolist() == []
    with pytest.raises(ValueError):
        observation_frames(5, [[7]])


def test_step_end_frames() -> None:
    kfi = np.array([-1, 0, 0, 0, 1, 1, 3], np.int32)
    assert step_end_frames(kfi, 4).tolist() == [3, 5, -1, 6]


def test_long_rests_give_one_stop_by_default() -> None:
    """A resting arm (the other arm works) yields one keyframe per rest, not one per buffer."""
    speed = np.r_[np.zeros(10), np.ones(10), np.zeros(60), np.ones(10), np.zeros(10)]
    vel = np.repeat(speed[:, None], 7, axis=1)
    grip = np.ones(len(speed), bool)
    default = discover_keyframes(vel, grip, stop_buffer=4)
    peract = discover_keyframes(vel, grip, stop_buffer=4, require_motion=False)
    assert default.tolist() == [20, 90, 99]
    assert len(peract) > 10


# -- the env-step rule ---------------------------------------------------------------------------


def _step_episode() -> tuple[np.ndarray, np.ndarray, dict, np.ndarray]:
    """Six env steps; step 2 is too short to record a frame."""
    kfi = np.array([-1, 0, 0, 0, 1, 1, 3, 3, 3, 4, 4, 5, 5, 5])
    targets = {  # per step: (left target, left outcome), (right target, right outcome)
        0: ((1.0, "reached"), (5.0, "already_there")),  # left moves; right is where it is sent
        1: ((1.0, "not_reached"), (6.0, "reached")),  # left repeats (presses): a hold; right moves
        2: ((1.0, "already_there"), (6.0, "already_there")),  # no frames
        3: ((1.1, "already_there"), (6.0, "reached")),  # left: a new target it is at; right re-reaches
        4: ((1.1, "already_there"), (6.0, "already_there")),  # left's gripper closes
        5: ((2.0, "reached"), (6.0, "already_there")),  # left moves (to the last frame)
    }
    actions = np.zeros((6, 18), np.float32)
    outcomes: dict[str, list[str]] = {"left": [], "right": []}
    for k, ((lt, lo), (rt, ro)) in targets.items():
        actions[k, 0], actions[k, 9] = lt, rt
        actions[k, 8] = actions[k, 17] = k % 2  # ignore_collisions changes are not moves
        outcomes["left"].append(lo)
        outcomes["right"].append(ro)
    grip = np.ones((14, 2), bool)
    grip[10:, 0] = False
    return kfi, actions, outcomes, grip


def test_step_rule_takes_the_end_of_every_step_an_arm_moves_in() -> None:
    kfi, actions, outcomes, grip = _step_episode()
    assert step_end_frames(kfi, 6).tolist() == [3, 5, -1, 8, 10, 13]
    out = step_keyframes(kfi, actions, outcomes, grip)
    assert out["left"].dtype == np.int32
    # left: its move (3), the gripper change (10), its last move (13); the pressed repeat and the
    # new target it is already at are holds
    assert out["left"].tolist() == [3, 10, 13]
    # right: the move of step 1 and the last frame; re-reaching the same target is a hold
    assert out["right"].tolist() == [5, 13]
    frames = {"keyframe_index": kfi, "gripper_open": grip}
    reports = {f"{arm}/outcome": np.array(v) for arm, v in outcomes.items()}
    assert {
        k: v.tolist() for k, v in demo_keyframes("step-end", frames, actions, reports, "left").items()
    } == {k: v.tolist() for k, v in out.items()}
    assert set(KEYFRAME_RULES) == {"peract", "step-end"}


def test_step_rule_bad_input_is_named() -> None:
    kfi, actions, outcomes, grip = _step_episode()
    with pytest.raises(ValueError, match="keyframe rule"):
        demo_keyframes("stops", {}, actions, {}, "left")
    with pytest.raises(ValueError, match="gripper_open"):
        step_keyframes(kfi, actions, outcomes, grip[:-1])
    with pytest.raises(ValueError, match="outcomes"):
        step_keyframes(kfi, actions, {**outcomes, "left": outcomes["left"][:-1]}, grip)
    with pytest.raises(ValueError, match="actions"):
        step_keyframes(kfi, actions[:, :17], outcomes, grip)
