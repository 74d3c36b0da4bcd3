"""Command line of the learning package. Each command is a ``Command`` (help, add_arguments, run),
declared in ``policies/pyproject.toml`` under ``[project.entry-points."bimanual.commands"]``; the
simulator's ``bimanual`` command finds them there (``bimanual train`` is this ``TRAIN``) without
importing this package by name. ``bimanual-policies`` (``main`` below) runs the same commands.

bimanual train --data data/open_drawer_10.h5 --config cpu --steps 3000 --out runs/drawer
torchrun --standalone --nproc-per-node 2 -m bimanual_policies.cli train ...  (DDP: gloo on CPU, nccl on GPU)
"""

from __future__ import annotations

import argparse
import logging
import sys
import typing
from collections.abc import Callable
from dataclasses import asdict, fields
from typing import NamedTuple

from bimanual_policies.ablate import ablate_command, add_ablate_arguments
from bimanual_policies.config import CONFIGS, add_training_switches, get_config, training_switch_changes
from bimanual_policies.encoded import add_encoded_demos_arguments, encoded_demos_command
from bimanual_policies.moves import add_moves_arguments, moves_command
from bimanual_policies.qmap import add_qmap_arguments, qmap_command
from bimanual_policies.results import add_results_arguments, results_command


def add_train_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--data", required=True, help="demo dataset (HDF5, format 2) to train on")
    p.add_argument("--val-data", default=None, help="held-out demos for the validation loss")
    p.add_argument("--config", default="cpu", choices=sorted(CONFIGS), help="named config (default cpu)")
    p.add_argument("--out", required=True, help="run folder (runs/NAME)")
    p.add_argument("--steps", type=int, default=None, help="optimiser steps (default: the config's)")
    p.add_argument("--batch-size", type=int, default=None)
    p.add_argument("--lr", type=float, default=None)
    p.add_argument("--optimizer", choices=("lamb", "adamw"), default=None)
    p.add_argument("--checkpoint-every", type=int, default=None)
    p.add_argument("--val-every", type=int, default=None)
    p.add_argument("--log-every", type=int, default=None)
    p.add_argument("--seed", type=int, default=None)
    p.add_argument("--language", default=None, help="minilm (default), learned, or clip:/path/RN50.pt")
    p.add_argument(
        "--saliency",
        choices=("none", "dinov2", "oracle"),
        default=None,
        help="saliency channel: none, dinov2 (needs --attention-heads and --dinov2) or oracle (ground truth)",
    )
    p.add_argument(
        "--attention-heads",
        type=int,
        nargs="*",
        default=None,
        help="DINOv2 heads (implies --saliency dinov2)",
    )
    p.add_argument(
        "--dinov2", default=None, help="DINOv2 weights: HF id, local path, or random-init (a control)"
    )
    add_training_switches(p)
    p.add_argument("--resume", action="store_true", help="continue the run in --out from its last checkpoint")
    p.add_argument("--device", default="cpu", help="cpu or cuda")
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        help="data-loader processes (0: in the training process; default 0 without augmentation, whose "
        "grids are built once and kept, else 1)",
    )
    p.add_argument("--no-progress", action="store_true")


def config_from_args(args: argparse.Namespace):
    cfg = get_config(args.config)
    changes = {}
    for name in (
        "steps",
        "batch_size",
        "lr",
        "optimizer",
        "checkpoint_every",
        "val_every",
        "log_every",
        "seed",
        "language",
        "dinov2",
    ):
        v = getattr(args, name)
        if v is not None:
            changes[name] = v
    if args.attention_heads is not None:
        changes["attention_heads"] = tuple(args.attention_heads)
        changes.setdefault("saliency", "dinov2" if args.attention_heads else "none")
    if args.saliency is not None:
        changes["saliency"] = args.saliency
        if args.saliency != "dinov2":
            changes["attention_heads"] = ()
    changes.update(training_switch_changes(args))
    return cfg.replace(**changes)


def train_command(args: argparse.Namespace) -> int:
    from bimanual.demos.dataset import DatasetError
    from bimanual_policies.train import train

    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    try:
        cfg = config_from_args(args)
        metrics = train(
            cfg,
            args.data,
            args.out,
            val_data=args.val_data,
            resume=args.resume,
            device=args.device,
            workers=args.workers,
            progress=not args.no_progress,
        )
    except (DatasetError, ValueError, FileExistsError, FileNotFoundError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    keys = [k for k in metrics if k.endswith("/loss")]
    print("done: " + ", ".join(f"{k} {metrics[k]:.3f}" for k in keys) + f"; run in {args.out}")
    return 0


def add_eval_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--run",
        required=True,
        help="training run folder; 'expert' (the scripted expert) or 'expert-quantized' (the expert "
        "through the action encoding: voxel centres and 5-degree bins, the discretisation's ceiling)",
    )
    p.add_argument("--task", required=True, help="task name or gymnasium id")
    p.add_argument("--episodes", type=int, default=25)
    seeds = p.add_mutually_exclusive_group()
    seeds.add_argument("--seed", type=int, default=88, help="88: the reference's test seed, 43: validation")
    seeds.add_argument(
        "--seeds",
        type=int,
        nargs="+",
        default=None,
        help="several seeds (e.g. 88 89 90 91: 100 test episodes), each kept, pooled into one interval",
    )
    p.add_argument(
        "--workers", type=int, default=1, help="episode processes (the result does not depend on it)"
    )
    p.add_argument("--step", type=int, default=None, help="checkpoint of both roles (default: the last)")
    p.add_argument("--acting-step", type=int, default=None)
    p.add_argument("--stabilizing-step", type=int, default=None)
    p.add_argument("--video", action="store_true", help="an MP4 of the front camera per episode")
    p.add_argument("--out", default=None, help="output folder (default: RUN/eval_TASK_seedSEED)")
    p.add_argument(
        "--expert-steps",
        type=int,
        default=0,
        help="diagnostic, not the protocol: the scripted expert takes the first K env steps, the policy the "
        "rest",
    )
    p.add_argument(
        "--hold",
        choices=("commanded", "current"),
        default=None,
        help="what the arm that does not move is sent: its last target (commanded, the experts' rule) or "
        "its measured pose (current); default: bimanual_policies.policy.HOLD_DEFAULT",
    )
    p.add_argument(
        "--decode",
        choices=("argmax", "local-mean"),
        default=None,
        help="where in the arg-max voxel a move goes: its centre (argmax, PerAct) or the softmax-weighted "
        "mean of the 3^3 centres around it (local-mean); default: bimanual_policies.policy.DECODE_DEFAULT",
    )
    p.add_argument(
        "--idle-limit",
        type=int,
        default=None,
        metavar="K",
        help="after K steps in a row with both arms held, a predicted stay moves to the Q-map's arg-max "
        "voxel instead (a deadlock breaker); default: bimanual_policies.policy.IDLE_LIMIT_DEFAULT (never)",
    )
    p.add_argument(
        "--hold-tolerance",
        type=int,
        default=0,
        metavar="VOXELS",
        help="with hold keyframes, a prediction this many voxels (per axis) from the arm's own, with its "
        "rotation bins and gripper, holds too; default: bimanual_policies.policy.HOLD_TOLERANCE_DEFAULT (0)",
    )
    p.add_argument("--no-progress", action="store_true")


def eval_command(args: argparse.Namespace) -> int:
    from bimanual_policies.evaluate import evaluate, evaluate_seeds

    try:
        many = args.seeds is not None
        s = (evaluate_seeds if many else evaluate)(
            args.run,
            args.task,
            *([args.seeds] if many else []),
            **({} if many else {"seed": args.seed}),
            episodes=args.episodes,
            workers=args.workers,
            video=args.video,
            out=args.out,
            step=args.step,
            acting_step=args.acting_step,
            stabilizing_step=args.stabilizing_step,
            progress=not args.no_progress,
            expert_steps=args.expert_steps,
            hold=args.hold,
            decode=args.decode,
            idle_limit=args.idle_limit,
            hold_tolerance=args.hold_tolerance,
        )
    except (ValueError, FileNotFoundError, RuntimeError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    lo, hi = s["wilson95"]
    if s["expert_steps"]:
        print(f"DIAGNOSTIC: the scripted expert took the first {s['expert_steps']} steps of every episode")
    for row in s.get("per_seed", []):
        rlo, rhi = row["wilson95"]
        print(
            f"  seed {row['seed']}: {row['successes']}/{row['episodes']} ({100 * rlo:.1f}-{100 * rhi:.1f} %)"
        )
    seeds = ", ".join(map(str, s["seeds"])) if "seeds" in s else s["seed"]
    print(
        f"{s['task']}: success {s['successes']}/{s['episodes']} = {100 * s['success_rate']:.1f} % "
        f"(95 % Wilson interval {100 * lo:.1f}-{100 * hi:.1f} %), seed {seeds}, "
        f"checkpoints {s['checkpoints']}, "
        f"saliency {s['saliency']}; {s['wall_s']:.0f} s"
    )
    return 0


def add_main_job_arguments(p: argparse.ArgumentParser) -> None:
    from bimanual_policies.pipeline import MainJobConfig

    hints = typing.get_type_hints(MainJobConfig)
    for f, default in asdict(MainJobConfig()).items():
        kind = next(t for t in typing.get_args(hints[f]) or (hints[f],) if t is not type(None))
        p.add_argument(f"--{f}", type=kind, default=default)


def main_job_command(args: argparse.Namespace) -> int:
    from bimanual_policies.pipeline import MainJobConfig, main_job

    main_job(MainJobConfig(**{f.name: getattr(args, f.name) for f in fields(MainJobConfig)}))
    return 0


def add_ensemble_arguments(p: argparse.ArgumentParser) -> None:
    which = p.add_mutually_exclusive_group(required=True)
    which.add_argument("--runs", nargs="+", help="two or more training runs of one config (seeds differ)")
    which.add_argument(
        "--acting",
        nargs="+",
        help="a composed policy: the runs whose acting networks it takes (with --stabilizing; the "
        "two roles' runs may differ in config, not in what the policy reads for both)",
    )
    p.add_argument(
        "--stabilizing", nargs="+", help="with --acting: the runs whose stabilizing networks it takes"
    )
    p.add_argument(
        "--out", required=True, help="the ensemble's run folder (new); evaluate it with `bimanual eval`"
    )
    p.add_argument(
        "--checkpoints",
        type=int,
        nargs="+",
        default=None,
        help="one run's checkpoints at these steps as the members (a snapshot ensemble; default: each "
        "run's chosen checkpoints)",
    )


def ensemble_command(args: argparse.Namespace) -> int:
    from bimanual_policies.ensemble import compose, make_ensemble

    try:
        if args.acting is not None:
            if not args.stabilizing:
                raise ValueError("--acting needs --stabilizing: the runs of the other role")
            if args.checkpoints is not None:
                raise ValueError("--checkpoints makes a snapshot ensemble of one run; not with --acting")
            info = compose(args.acting, args.stabilizing, args.out)
        else:
            if args.stabilizing is not None:
                raise ValueError("--stabilizing goes with --acting (a composed policy), not --runs")
            info = make_ensemble(args.runs, args.out, args.checkpoints)
    except (ValueError, FileNotFoundError, FileExistsError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    for m in info["members"]:
        print(f"  {m['run']} (seed {m['seed']}): checkpoints {m['steps']}")
    kind = "composed policy" if args.acting is not None else f"ensemble of {len(info['members'])} runs"
    print(f"{kind} written to {args.out}")
    return 0


class Command(NamedTuple):
    """One command: what an entry point of the ``bimanual.commands`` group points at."""

    help: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]


TRAIN = Command("train the acting and stabilizing policy networks", add_train_arguments, train_command)
EVAL = Command("evaluate a trained run with the reference protocol", add_eval_arguments, eval_command)
ABLATE = Command("train, select, test and export each saliency setting", add_ablate_arguments, ablate_command)
QMAP = Command("a run's translation Q-map against the expert's keyframes", add_qmap_arguments, qmap_command)
MAIN_JOB = Command(
    "the main job: motion, demos, replay, observation, training, evaluation, report",
    add_main_job_arguments,
    main_job_command,
)
MOVES = Command(
    "per-move closed-loop accuracy of an evaluated run against the expert",
    add_moves_arguments,
    moves_command,
)
RESULTS = Command(
    "the README's results table and docs/results.md's tables, generated from results/",
    add_results_arguments,
    results_command,
)
ENCODED_DEMOS = Command(
    "record expert demos with every target through the policies' action encoding (voxel centres, bins)",
    add_encoded_demos_arguments,
    encoded_demos_command,
)
ENSEMBLE = Command(
    "several training runs as one policy: one config's seeds averaged, or each role from its own runs",
    add_ensemble_arguments,
    ensemble_command,
)

#: name -> Command: what ``bimanual`` finds through the entry points (policies/pyproject.toml).
COMMANDS = {
    "train": TRAIN,
    "eval": EVAL,
    "ablate": ABLATE,
    "qmap": QMAP,
    "main-job": MAIN_JOB,
    "results": RESULTS,
    "moves": MOVES,
    "encoded-demos": ENCODED_DEMOS,
    "ensemble": ENSEMBLE,
}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="bimanual-policies")
    sub = ap.add_subparsers(dest="command", required=True)
    for name, (help_, add, _) in COMMANDS.items():
        add(sub.add_parser(name, help=help_))
    args = ap.parse_args(argv)
    return COMMANDS[args.command][2](args)


if __name__ == "__main__":
    sys.exit(main())
