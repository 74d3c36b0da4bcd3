"""The ``bimanual`` command line. It only parses arguments; the jobs live in their own modules
(``scripted_motion``, ``pipeline``, ``demos.record`` / ``demos.replay``, ``viz_observation`` and
the learning package's commands), none of which imports this one.

``bimanual scripted-motion``  a scripted keyframe motion of both arms: prints what
                              happened, writes pictures and a JSON report.
``bimanual demos``            record expert demos into an HDF5 dataset (resumable).
``bimanual replay``           replay a stored demo; "identical" or the first divergence.
``bimanual merge``            join the shards of a dataset recorded with ``demos --shard I/N``.
``bimanual train``            train the acting/stabilizing policy (needs the learning package,
                              ``pip install -e policies``: ``bimanual_policies``).
``bimanual eval``             evaluate a trained run (reference protocol, Wilson interval).
``bimanual ablate``           train, select, test and export each saliency setting of a task
                              (the attention-head ablation), with a table and a bar plot.
``bimanual qmap``             a run's translation Q-map against the expert's keyframes.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import asdict

from bimanual.demos.keyframes import KEYFRAME_RULES
from bimanual.scripted_motion import ScriptedMotionConfig, scripted_motion

#: The commands that the learning package (``bimanual_policies``) provides.
LEARNING_COMMANDS = ("train", "eval", "ablate", "qmap")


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
    p.add_argument(
        "--shard", default=None, help="I/N: record shard I of N of the dataset (seeds seed+I, seed+I+N, ...)"
    )
    p.add_argument(
        "--keyframes",
        choices=KEYFRAME_RULES,
        default="peract",
        help="keyframe rule: PerAct's stop heuristic, or the last frame of each env step an arm moves in",
    )
    p = sub.add_parser("merge", help="join the shards of a dataset recorded with --shard I/N")
    p.add_argument("out", help="the merged dataset (a new file)")
    p.add_argument("shards", nargs="+", help="the shard files")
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
    if args.command == "merge":
        from bimanual.demos.merge import merge_command

        return merge_command(args)
    if args.command == "replay":
        from bimanual.demos.replay import replay_command

        return replay_command(args)
    if args.command == "scripted-motion":
        cfg = ScriptedMotionConfig(**{k: v for k, v in vars(args).items() if k != "command"})
        scripted_motion(cfg)
    return 0


if __name__ == "__main__":
    sys.exit(main())
