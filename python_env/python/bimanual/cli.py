"""The ``bimanual`` command line.

``bimanual scripted-motion``  a scripted keyframe motion of both arms: prints what
                              happened, writes pictures and a JSON report.
``bimanual demos``            record expert demos into an HDF5 dataset (resumable).
``bimanual replay``           replay a stored demo; "identical" or the first divergence.
``bimanual train``            train the acting/stabilizing policy (needs the learning package,
                              ``pip install -e policies``: ``bimanual_policies``).
``bimanual eval``             evaluate a trained run (reference protocol, Wilson interval).
``bimanual ablate``           train, select, test and export each saliency setting of a task
                              (the attention-head ablation), with a table and a bar plot.
``bimanual qmap``             a run's translation Q-map against the expert's keyframes.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

#: The commands that the learning package (``bimanual_policies``) provides.
LEARNING_COMMANDS = ("train", "eval", "ablate", "qmap")


@dataclass
class ScriptedMotionConfig:
    task: str = "open_jar"
    seed: int = 0
    out: str = "outputs/scripted_motion"


def _top_down(yaw: float = 0.0) -> np.ndarray:
    """Quaternion (xyzw) of a hand pointing straight down, rotated by ``yaw`` about z."""
    # Rx(pi) followed by a yaw about the world z axis.
    return np.array([np.cos(yaw / 2), -np.sin(yaw / 2), 0.0, 0.0])


def scripted_motion(cfg: ScriptedMotionConfig) -> dict:
    import gymnasium as gym

    import bimanual  # noqa: F401  (registers the envs)
    from bimanual.envs import TASKS
    from bimanual.viz import save_scene

    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    env = gym.make(TASKS.get(cfg.task, cfg.task), obs_mode="state").unwrapped
    obs, info = env.reset(seed=cfg.seed)
    save_scene(env.sim, out / "start.png", title="start")
    q = _top_down()
    # (left target, left gripper open, right target, right gripper open)
    plan = [
        ((0.45, 0.20, 0.25), True, tuple(info["ee_pose"]["right"][:3]), True),
        ((0.45, 0.20, 0.25), True, (0.45, -0.20, 0.25), True),
        # Hands 24 cm apart: each hand is 20 cm long across its fingers.
        ((0.40, 0.12, 0.15), False, (0.40, -0.12, 0.15), False),
        ((0.55, 0.15, 0.40), True, (0.55, -0.15, 0.40), True),
        (tuple(info["ee_pose"]["left"][:3]), True, tuple(info["ee_pose"]["right"][:3]), True),
    ]
    rows = []
    print(f"task {env.task}, seed {cfg.seed}: {info['instruction']}")
    print(f"{'step':>4} {'arm':>5} {'target (m)':>24} {'outcome':>15} {'err mm':>7} {'wall ms':>8}")
    for k, (lp, lo, rp, ro) in enumerate(plan):
        action = np.concatenate(
            [
                np.r_[lp, q if k < 4 else info["ee_pose"]["left"][3:], float(lo), 0.0],
                np.r_[rp, q if k < 4 else info["ee_pose"]["right"][3:], float(ro), 0.0],
            ]
        ).astype(np.float32)
        t0 = time.perf_counter()
        obs, reward, terminated, truncated, step_info = env.step(action)
        wall = (time.perf_counter() - t0) * 1e3
        for arm, target in (("left", lp), ("right", rp)):
            move = step_info["move"][arm]
            rows.append({"step": k, "arm": arm, "target": list(target), **move, "wall_ms": wall})
            print(
                f"{k:>4} {arm:>5} {np.array2string(np.asarray(target), precision=3):>24} "
                f"{move['outcome']:>15} {move['position_error'] * 1e3:7.2f} {wall:8.1f}"
            )
        if terminated or truncated:
            print(f"episode ended: {step_info['failure']}")
            break
        if k == 2:
            save_scene(env.sim, out / "reach.png", title="both hands down, grippers closed")
    save_scene(env.sim, out / "end.png", title="end")
    report = {
        "config": asdict(cfg),
        "keyframes": rows,
        "physics_steps": env.sim.physics_steps,
        "sim_time_s": env.sim.time,
    }
    (out / "report.json").write_text(json.dumps(report, indent=2))
    reached = sum(r["outcome"] in ("reached", "already_there") for r in rows)
    print(
        f"{reached}/{len(rows)} arm moves reached their targets; "
        f"{env.sim.physics_steps} physics steps ({env.sim.time:.2f} s simulated)"
    )
    print(f"pictures and report in {out}/")
    return report


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="bimanual", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("scripted-motion", help="scripted keyframe motion of both arms")
    for f, default in asdict(ScriptedMotionConfig()).items():
        p.add_argument(f"--{f}", type=type(default), default=default)
    p = sub.add_parser("demos", help="record expert demonstrations into an HDF5 dataset")
    p.add_argument("--task", default="open_jar")
    p.add_argument("--episodes", type=int, default=10)
    p.add_argument("--seed", type=int, default=0, help="first seed (failed seeds are skipped)")
    p.add_argument("--out", required=True, help="dataset file; an existing one is resumed")
    p.add_argument("--record-every", type=int, default=12, help="physics steps per frame")
    p.add_argument("--max-consecutive-failures", type=int, default=10)
    p.add_argument("--commit-every", type=int, default=10, help="demos per atomic commit")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-images", action="store_true", help="store no camera images")
    p = sub.add_parser("replay", help="replay a stored demo and check it is bit-identical")
    p.add_argument("path", help="dataset file")
    p.add_argument("--demo", type=int, default=0, help="demo index")
    from bimanual.pipeline import MainJobConfig
    from bimanual.viz_observation import VizConfig

    p = sub.add_parser("main-job", help="the main job: motion, demos, replay, observation, report")
    for f, default in asdict(MainJobConfig()).items():
        p.add_argument(f"--{f}", type=type(default), default=default)

    p = sub.add_parser("viz", help="picture of the observation: cameras, attention, voxels")
    for f, default in asdict(VizConfig()).items():
        p.add_argument(f"--{f.replace('_', '-')}", dest=f, type=type(default), default=default)
    try:  # the learning package's commands (train, eval, ablate), when it is installed
        from bimanual_policies.cli import COMMANDS as learning
    except ImportError:
        learning = {}
        for name in LEARNING_COMMANDS:
            sub.add_parser(name, help="needs the learning package (pip install -e policies)").add_argument(
                "rest", nargs=argparse.REMAINDER
            )
    for name, (help_, add, _) in learning.items():
        add(sub.add_parser(name, help=help_))
    args = parser.parse_args(argv)
    if args.command in LEARNING_COMMANDS:
        if not learning:
            print(
                f"error: 'bimanual {args.command}' needs the learning package: pip install -e policies "
                "(or bash scripts/install.sh)",
                file=sys.stderr,
            )
            return 2
        return learning[args.command][2](args)
    if args.command == "main-job":
        from bimanual.pipeline import main_job

        main_job(MainJobConfig(**{k: v for k, v in vars(args).items() if k != "command"}))
        return 0
    if args.command == "viz":
        from bimanual.viz_observation import viz_command

        viz_command(VizConfig(**{k: v for k, v in vars(args).items() if k != "command"}))
        return 0
    if args.command == "demos":
        from bimanual.demos.record import demos_command

        return demos_command(args)
    if args.command == "replay":
        from bimanual.demos.replay import replay_command

        return replay_command(args)
    if args.command == "scripted-motion":
        cfg = ScriptedMotionConfig(**{k: v for k, v in vars(args).items() if k != "command"})
        scripted_motion(cfg)
    return 0


if __name__ == "__main__":
    sys.exit(main())
