"""Per-move closed-loop accuracy: which move of a task the policy gets wrong.

An episode needs every one of its moves right, so a success rate alone does not say what to fix.
This compares, episode by episode, the moves of an evaluated run (``eval_TASK_seedN/
episodes.jsonl``, the traces ``bimanual eval`` writes) with the scripted expert's moves in the
same episode (the same env seed, run through the same evaluation loop):

* a **move** of an arm is a call whose target differs from the arm's previous target (its home
  pose at first) by more than 2 cm, 5 degrees or the gripper state, so a hold
  ("already_there"), a re-sent pose or the expert's settling call at home is not one;
* the policy's k-th move of the acting (stabilizing) arm is compared with the expert's k-th move
  of that arm: **correct** when its position is within ``voxels`` voxels of the task's grid
  (L-inf), its rotation within ``degrees`` (up to the gripper's 180-degree symmetry) and its
  gripper state the same;
* a **stage** is (role, k); per stage: how many episodes reached it, how many of those moves were
  correct, and for each failed episode the stage where it first went wrong (in the order the
  moves were made), or "all moves right" when it failed anyway.

    bimanual moves --run results/cpu/10/open_drawer/none/seed0 --task open_drawer --seeds 88

The expert's episodes are evaluated once per seed into ``RUN/eval_TASK_seedN/expert/``.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from bimanual_policies import labels

#: A call counts as a move when it changes the arm's target by more than this (metres, degrees).
MOVE_EPS_M, MOVE_EPS_DEG = 0.02, 5.0


@dataclass
class Move:
    step: int
    position: np.ndarray
    quaternion: np.ndarray
    gripper_open: bool
    outcome: str


def arm_moves(trace: list[dict[str, Any]], arm: str, home: np.ndarray) -> list[Move]:
    """The moves of ``arm`` in an episode's trace (see the module docstring); ``home`` (7,) the
    arm's TCP pose at reset, its gripper open."""
    moves: list[Move] = []
    last = Move(-1, home[:3], labels.normalise_quaternion(home[3:7]), True, "home")
    for step, row in enumerate(trace):
        part = row[arm]
        if part["outcome"] == "already_there":
            continue
        t = np.asarray(part["target"], dtype=np.float64)
        q = labels.normalise_quaternion(t[3:7])
        m = Move(step, t[:3], q, bool(part["gripper_open"]), part["outcome"])
        if (
            np.linalg.norm(m.position - last.position) > MOVE_EPS_M
            or labels.rotation_angle_between(m.quaternion, last.quaternion) > MOVE_EPS_DEG
            or m.gripper_open != last.gripper_open
        ):
            moves.append(m)
        last = m
    return moves


def home_poses(task: str) -> dict[str, np.ndarray]:
    """Each arm's TCP pose (7,) at reset (the same in every episode: the arms start at home)."""
    import gymnasium as gym

    import bimanual  # noqa: F401  (registers the envs)
    from bimanual import _native
    from bimanual.envs import TASKS

    env = gym.make(TASKS.get(task, task), obs_mode="state")
    obs, _ = env.reset(seed=0)
    env.close()
    poses = np.asarray(obs["tcp_poses"], dtype=np.float64).reshape(len(_native.ARMS), 7)
    return {arm: poses[a] for a, arm in enumerate(_native.ARMS)}


def correct(policy: Move, expert: Move, tol_m: float, degrees: float) -> bool:
    return bool(
        np.max(np.abs(policy.position - expert.position)) <= tol_m
        and labels.grasp_angle_between(policy.quaternion, expert.quaternion) <= degrees
        and policy.gripper_open == expert.gripper_open
    )


def _roles(acting_arm: str) -> dict[str, str]:
    other = "right" if acting_arm == "left" else "left"
    return {"acting": acting_arm, "stabilizing": other}


def compare(
    policy_eps: list[dict[str, Any]],
    expert_eps: list[dict[str, Any]],
    task: str,
    voxels: float,
    degrees: float,
) -> dict[str, Any]:
    """Per-stage accuracy and first-wrong stages of ``policy_eps`` against ``expert_eps`` (the
    same episodes, in order)."""
    from bimanual import _native

    if [e["seed"] for e in policy_eps] != [e["seed"] for e in expert_eps]:
        raise ValueError("the policy's and the expert's episodes are not the same seeds")
    half = float(_native.CROP_HALF_WIDTH[task])
    home = home_poses(task)
    tol = voxels * 2 * half / 50  # the voxel of the task's 50^3 crop
    reached: Counter = Counter()
    right: Counter = Counter()
    first_wrong: Counter = Counter()
    episodes = []
    for p, x in zip(policy_eps, expert_eps, strict=True):
        made = []  # (step, stage, correct)
        for role, arm in _roles(p["acting_arm"]).items():
            ours, ref = arm_moves(p["trace"], arm, home[arm]), arm_moves(x["trace"], arm, home[arm])
            for k, m in enumerate(ours):
                stage = f"{role} {k + 1}"
                if k >= len(ref):
                    made.append((m.step, f"{role} extra", False))
                    continue
                ok = correct(m, ref[k], tol, degrees)
                reached[stage] += 1
                right[stage] += ok
                made.append((m.step, stage, ok))
        made.sort()
        wrong = next(((s, st) for s, st, ok in made if not ok), None)
        if not p["success"]:
            first_wrong[wrong[1] if wrong else "all moves right"] += 1
        episodes.append(
            {
                "episode": p["episode"],
                "success": p["success"],
                "failure_reason": p.get("failure_reason", ""),
                "first_wrong": None if wrong is None else {"step": wrong[0], "stage": wrong[1]},
                "moves": [{"step": s, "stage": st, "correct": ok} for s, st, ok in made],
            }
        )

    def order(stage: str) -> tuple[int, int]:
        role, k = stage.split(" ")
        return (0 if role == "stabilizing" else 1, int(k) if k.isdigit() else 99)

    stages = sorted(reached, key=lambda s: (int(s.split(" ")[1]), order(s)))
    return {
        "task": task,
        "tolerance": {"voxels": voxels, "metres": tol, "degrees": degrees},
        "episodes": len(policy_eps),
        "successes": sum(e["success"] for e in policy_eps),
        "stages": [
            {"stage": s, "reached": reached[s], "correct": right[s], "accuracy": right[s] / reached[s]}
            for s in stages
        ],
        "first_wrong": dict(first_wrong.most_common()),
        "per_episode": episodes,
    }


def table(res: dict[str, Any]) -> str:
    tol = res["tolerance"]
    lines = [
        f"{res['task']}: {res['successes']}/{res['episodes']} episodes succeeded. A move is right within "
        f"{tol['voxels']:g} voxels ({100 * tol['metres']:.1f} cm), {tol['degrees']:g} degrees and the same "
        "gripper state as the expert's move of that stage in the same episode.",
        "",
        "| stage (role, its k-th move) | episodes that made it | right | accuracy "
        "| failed episodes that first "
        "went wrong here |",
        "|---|---|---|---|---|",
    ]
    for s in res["stages"]:
        lines.append(
            f"| {s['stage']} | {s['reached']} | {s['correct']} | {100 * s['accuracy']:.0f} % "
            f"| {res['first_wrong'].get(s['stage'], 0)} |"
        )
    rest = {k: v for k, v in res["first_wrong"].items() if k not in {s["stage"] for s in res["stages"]}}
    for k, v in rest.items():
        lines.append(f"| {k} | | | | {v} |")
    return "\n".join(lines) + "\n"


def plot(res: dict[str, Any], path: Path) -> None:
    from matplotlib.figure import Figure

    st = res["stages"]
    fig = Figure(figsize=(max(5.0, 0.7 * len(st) + 2), 3.6))
    ax = fig.subplots()
    x = np.arange(len(st))
    ax.bar(x - 0.2, [100 * s["accuracy"] for s in st], 0.4, label="moves right (%)", color="#4C72B0")
    n_fail = max(1, res["episodes"] - res["successes"])
    ax.bar(
        x + 0.2,
        [100 * res["first_wrong"].get(s["stage"], 0) / n_fail for s in st],
        0.4,
        label="failed episodes first wrong here (%)",
        color="#C44E52",
    )
    ax.set_xticks(list(x), [s["stage"] for s in st], rotation=30, fontsize=8)
    ax.set_ylim(0, 100)
    ax.set_title(
        f"{res['task']}: per-move accuracy in closed loop ({res['successes']}/{res['episodes']} succeeded)"
    )
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def moves_report(
    run: str | Path,
    task: str,
    seeds: list[int],
    *,
    voxels: float = 3.0,
    degrees: float = 15.0,
    workers: int = 2,
    progress: bool = True,
) -> dict[str, Any]:
    """:func:`compare` over the run's evaluated test episodes of ``seeds``, the expert run on the
    same episodes; writes ``RUN/moves_TASK.{json,md,png}``."""
    from bimanual_policies.evaluate import EXPERT, evaluate

    run = Path(run)
    ours, ref = [], []
    for seed in seeds:
        folder = run / f"eval_{task}_seed{seed}"
        path = folder / "episodes.jsonl"
        if not path.is_file():
            raise FileNotFoundError(
                f"{path} is missing: evaluate first (bimanual eval --run {run} --seed {seed})"
            )
        eps = [json.loads(line) for line in path.open()]
        expert_path = folder / "expert" / "episodes.jsonl"
        if not expert_path.is_file() or sum(1 for _ in expert_path.open()) != len(eps):
            evaluate(
                EXPERT,
                task,
                episodes=len(eps),
                seed=seed,
                workers=workers,
                out=folder / "expert",
                progress=progress,
            )
        ours += eps
        ref += [json.loads(line) for line in expert_path.open()]
    res = compare(ours, ref, task, voxels, degrees)
    res["run"], res["seeds"] = str(run), seeds
    (run / f"moves_{task}.json").write_text(json.dumps(res, indent=2) + "\n")
    (run / f"moves_{task}.md").write_text(table(res))
    plot(res, run / f"moves_{task}.png")
    return res


def add_moves_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--run", required=True, help="an evaluated run (its eval_TASK_seedN folders)")
    p.add_argument("--task", required=True)
    p.add_argument("--seeds", type=int, nargs="+", default=[88], help="test seeds already evaluated")
    p.add_argument("--voxels", type=float, default=3.0, help="position tolerance, voxels of the task's grid")
    p.add_argument("--degrees", type=float, default=15.0, help="rotation tolerance")
    p.add_argument("--workers", type=int, default=2, help="processes for the expert's episodes")
    p.add_argument("--no-progress", action="store_true")


def moves_command(args: argparse.Namespace) -> int:
    try:
        res = moves_report(
            args.run,
            args.task,
            args.seeds,
            voxels=args.voxels,
            degrees=args.degrees,
            workers=args.workers,
            progress=not args.no_progress,
        )
    except (FileNotFoundError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(table(res))
    print(f"written {Path(args.run) / f'moves_{args.task}.md'} (.json, .png)")
    return 0
