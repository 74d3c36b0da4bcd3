"""The ``bimanual`` command line. It only parses arguments; the jobs live in their own modules
(``scripted_motion``, ``demos.record`` / ``demos.replay`` / ``demos.merge``, ``viz_observation``),
none of which imports this one.

``bimanual scripted-motion``  a scripted keyframe motion of both arms: prints what
                              happened, writes pictures and a JSON report.
``bimanual demos``            record expert demos into an HDF5 dataset (resumable).
``bimanual replay``           replay a stored demo; "identical" or the first divergence.
``bimanual merge``            join the shards of a dataset recorded with ``demos --shard I/N``.
``bimanual viz``              a picture of the observation: cameras, attention, voxels.

Other packages add commands through the entry-point group ``bimanual.commands`` (each entry
point names a (help, add_arguments, run) triple); this module never imports them by name. The
learning package (``policies/``, ``bimanual_policies``) adds ``train``, ``eval``, ``ablate``,
``qmap``, ``moves``, ``main-job``, ``results`` and ``encoded-demos``.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import asdict
from importlib import metadata

from bimanual.demos.keyframes import KEYFRAME_RULES
from bimanual.scripted_motion import ScriptedMotionConfig, scripted_motion

#: The entry-point group other packages declare their ``bimanual`` commands in.
ENTRY_POINT_GROUP = "bimanual.commands"
#: The commands the learning package declares there: only to say how to get them when it is missing.
LEARNING_COMMANDS = (
    "train",
    "eval",
    "ablate",
    "qmap",
    "moves",
    "main-job",
    "results",
    "encoded-demos",
    "ensemble",
)
#: How to get them.
INSTALL_HINT = "pip install -e policies (or bash scripts/install.sh)"
#: The simulator's own commands.
OWN_COMMANDS = ("scripted-motion", "demos", "merge", "replay", "viz")


def plugin_commands() -> dict[str, tuple]:
    """name -> (help, add_arguments, run) for every loadable entry point of ``bimanual.commands``
    whose name is not one of the simulator's own. One that fails to import is left out with a warning."""
    found: dict[str, tuple] = {}
    for ep in metadata.entry_points(group=ENTRY_POINT_GROUP):
        if ep.name in found or ep.name in OWN_COMMANDS:
            continue
        try:
            help_, add, run = ep.load()
        except (ImportError, AttributeError) as e:  # a package older than its entry points too
            print(
                f"warning: bimanual command {ep.name!r} ({ep.value}) cannot be loaded: {e}", file=sys.stderr
            )
            continue
        found[ep.name] = (help_, add, run)
    order = {name: i for i, name in enumerate(LEARNING_COMMANDS)}
    return dict(sorted(found.items(), key=lambda kv: (order.get(kv[0], len(order)), kv[0])))


def build_parser(plugins: dict[str, tuple] | None = None) -> argparse.ArgumentParser:
    """The whole ``bimanual`` parser: the simulator's commands and ``plugins`` (default: the
    installed entry points)."""
    plugins = plugin_commands() if plugins is None else plugins
    missing = [n for n in LEARNING_COMMANDS if n not in plugins]
    epilog = None
    if missing:
        epilog = (
            f"Not installed: {', '.join(missing)}. They come with the learning package (bimanual_policies): "
            f"{INSTALL_HINT}."
        )
    parser = argparse.ArgumentParser(
        prog="bimanual",
        description=__doc__,
        epilog=epilog,
        formatter_class=argparse.RawDescriptionHelpFormatter,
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
    from bimanual.viz_observation import VizConfig

    p = sub.add_parser("viz", help="picture of the observation: cameras, attention, voxels")
    for f, default in asdict(VizConfig()).items():
        p.add_argument(f"--{f.replace('_', '-')}", dest=f, type=type(default), default=default)
    for name, (help_, add, _) in plugins.items():
        add(sub.add_parser(name, help=help_))
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    plugins = plugin_commands()
    if argv and argv[0] in LEARNING_COMMANDS and argv[0] not in plugins:
        print(
            f"error: 'bimanual {argv[0]}' comes with the learning package (bimanual_policies), which is not "
            f"installed: {INSTALL_HINT}",
            file=sys.stderr,
        )
        return 2
    args = build_parser(plugins).parse_args(argv)
    if args.command in plugins:
        return plugins[args.command][2](args)
    if args.command == "viz":
        from bimanual.viz_observation import VizConfig, viz_command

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
