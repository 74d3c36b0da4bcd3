"""Per-move closed-loop accuracy (``bimanual moves``): moves found in traces, stages compared with
the expert's moves of the same episode, the stage where a failed episode first went wrong."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("bimanual_policies")

from bimanual_policies.moves import arm_moves, compare, home_poses, moves_report  # noqa: E402

TASK = "open_drawer"
HOME = home_poses(TASK)


def _call(pose, gripper=True, outcome="reached"):
    return {"target": list(pose), "gripper_open": gripper, "ignore_collisions": False, "outcome": outcome}


def _hold(arm):
    return _call(HOME[arm], outcome="already_there")


def _pose(x, y, z):
    return [x, y, z, *HOME["left"][3:7]]


def _episode(moves_left, moves_right, success, seed=1):
    """Alternating steps: the right (stabilizing) arm on even steps, the left (acting) on odd."""
    trace = []
    for a, b in zip(moves_right, moves_left, strict=True):
        trace.append({"left": _hold("left"), "right": b_or(a, "right")})
        trace.append({"left": b_or(b, "left"), "right": _hold("right")})
    return {"episode": 0, "seed": seed, "acting_arm": "left", "success": success, "trace": trace}


def b_or(call, arm):
    return call if call is not None else _hold(arm)


def test_arm_moves_skip_holds_resent_poses_and_a_settling_call_at_home():
    settle = _call([*(HOME["left"][:3] + 0.005), *HOME["left"][3:7]])
    trace = [
        {"left": settle, "right": _hold("right")},
        {"left": _call(_pose(0.3, 0.1, 0.2)), "right": _hold("right")},
        {"left": _call(_pose(0.305, 0.1, 0.2)), "right": _hold("right")},  # re-sent within 2 cm
        {"left": _call(_pose(0.305, 0.1, 0.2), gripper=False), "right": _hold("right")},  # gripper closes
    ]
    moves = arm_moves(trace, "left", HOME["left"])
    assert [m.step for m in moves] == [1, 3] and not moves[1].gripper_open
    assert arm_moves(trace, "right", HOME["right"]) == []


def test_stages_and_the_first_wrong_move():
    expert = _episode(
        [_call(_pose(0.3, 0.1, 0.2)), _call(_pose(0.3, 0.1, 0.2), False)],
        [_call(_pose(0.5, -0.1, 0.3)), None],
        True,
    )
    right_then_wrong = _episode(
        [_call(_pose(0.31, 0.1, 0.2)), _call(_pose(0.45, 0.1, 0.2), False)],  # 15 cm off: wrong
        [_call(_pose(0.5, -0.1, 0.3)), None],
        False,
    )
    res = compare([right_then_wrong], [expert], TASK, voxels=3, degrees=15)
    stages = {s["stage"]: (s["reached"], s["correct"]) for s in res["stages"]}
    assert stages == {"stabilizing 1": (1, 1), "acting 1": (1, 1), "acting 2": (1, 0)}
    assert res["first_wrong"] == {"acting 2": 1}
    assert res["per_episode"][0]["first_wrong"] == {"step": 3, "stage": "acting 2"}
    assert [s["stage"] for s in res["stages"]] == ["stabilizing 1", "acting 1", "acting 2"]
    # a failed episode whose moves all match the expert's
    res = compare([{**expert, "success": False}], [expert], TASK, voxels=3, degrees=15)
    assert res["first_wrong"] == {"all moves right": 1}
    with pytest.raises(ValueError, match="same seeds"):
        compare([expert], [{**expert, "seed": 2}], TASK, 3, 15)


def test_moves_report_runs_the_expert_on_the_same_episodes(tmp_path):
    from bimanual_policies.evaluate import EXPERT, evaluate

    run = tmp_path / "run"
    evaluate(EXPERT, TASK, episodes=2, seed=88, out=run / f"eval_{TASK}_seed88", progress=False)
    res = moves_report(run, TASK, [88], workers=1, progress=False)
    # The expert against itself: every move right.
    assert res["stages"] and all(s["accuracy"] == 1.0 for s in res["stages"])
    assert json.loads((run / f"moves_{TASK}.json").read_text())["episodes"] == 2
    assert (run / f"moves_{TASK}.png").stat().st_size > 5000 and "| acting 1 |" in (
        run / f"moves_{TASK}.md"
    ).read_text()
    with pytest.raises(FileNotFoundError, match="evaluate first"):
        moves_report(run, TASK, [89], workers=1, progress=False)
    assert np.isfinite(res["tolerance"]["metres"])
