"""Experiments: train, select checkpoints, test and export each saliency setting of a task.

``bimanual ablate --task open_jar --heads 0 1 3 5 --dinov2 SOURCE [--saliency oracle]`` runs, for
every setting, with the same data, seeds and budget:

1. **train** the ``cpu`` (or ``--config``) networks of both roles into ``WORK/TASK/SETTING/seedK``
   (K the training seed; skipped when the run is complete with the same config, resumed when it
   is partial);
2. **select checkpoints** as the seed paper and VoxAct-B: on validation episodes (seed 43) sweep
   the acting checkpoints with the last stabilizing one, then the stabilizing checkpoints with
   the best acting one; ties go to the later checkpoint. Everything is written to
   ``selection.json``;
3. **export** the chosen weights in float16 (no optimiser state) with the run's config, logs and
   loss curves into ``OUT/TASK/SETTING/seedK`` (a few MB, meant to be committed; with ``--out
   results/CONFIG/DEMOS`` that is the canonical layout that ``bimanual results`` tabulates);
4. **test** the exported run on each test seed (``--test-seeds``, default 88; 25 episodes each)
   with ``bimanual eval``'s protocol, so the reported number is what the committed weights score.

The table (``OUT/TASK/ablation.md``) and a bar plot with the 95 % Wilson intervals
(``ablation.png``) compare the settings beside the seed paper's numbers.

Settings: ``none`` (0 heads: VoxAct-B's 10 channels), ``dinov2_hK`` (the first K DINOv2 heads
from ``--dinov2``: a Hugging Face id, a local checkpoint, or the explicitly named
``random-init`` control, folder ``random-init_hK``) and ``oracle`` (ground-truth task-object masks
in the saliency channel: an upper bound, labelled as such everywhere).
"""

from __future__ import annotations

import argparse
import json
import logging
import shutil
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bimanual_policies import checkpoint as ckpt
from bimanual_policies.config import (
    CONFIGS,
    TrainConfig,
    add_training_switches,
    get_config,
    training_switch_changes,
)
from bimanual_policies.paper import OPEN_JAR_HEADS, TABLE1

logger = logging.getLogger(__name__)

VAL_SEED = 43
TEST_SEED = 88


@dataclass(frozen=True)
class Setting:
    """One column of the ablation: a saliency source and its number of channels."""

    saliency: str  # none | dinov2 | oracle
    heads: int = 0
    dinov2: str = ""

    @property
    def name(self) -> str:
        if self.saliency == "dinov2":
            src = "random-init" if self.dinov2 == "random-init" else "dinov2"
            return f"{src}_h{self.heads}"
        return self.saliency

    @property
    def label(self) -> str:
        if self.saliency == "none":
            return "no attention (VoxAct-B, 10 channels)"
        if self.saliency == "oracle":
            return "ORACLE saliency (ground-truth task-object mask; an upper bound)"
        src = "RANDOM-INIT DINOv2 (control)" if self.dinov2 == "random-init" else f"DINOv2 {self.dinov2}"
        return f"{src}, {self.heads} head{'s' if self.heads != 1 else ''}"

    def config(self, base: TrainConfig) -> TrainConfig:
        if self.saliency == "dinov2":
            return base.replace(
                saliency="dinov2", attention_heads=tuple(range(self.heads)), dinov2=self.dinov2
            )
        return base.replace(saliency=self.saliency, attention_heads=())


def settings_from(heads: list[int], dinov2: str | None, oracle: bool) -> list[Setting]:
    """``--heads 0 1 3 5 --dinov2 SRC --saliency oracle`` -> none, SRC_h1, SRC_h3, SRC_h5, oracle."""
    out: list[Setting] = []
    for k in heads:
        if k < 0 or k > 6:
            raise ValueError(f"--heads takes head counts 0..6 (DINOv2 ViT-S/14 has 6), got {k}")
        if k == 0:
            out.append(Setting("none"))
        else:
            if not dinov2:
                raise ValueError(
                    "--heads with a count above 0 needs --dinov2 (a Hugging Face id, a local checkpoint, "
                    "or random-init for the control)"
                )
            out.append(Setting("dinov2", k, dinov2))
    if oracle:
        out.append(Setting("oracle"))
    if not out:
        raise ValueError("nothing to run: give --heads and/or --saliency oracle")
    if len({s.name for s in out}) != len(out):
        raise ValueError(f"settings repeat: {[s.name for s in out]}")
    return out


# -- the steps of one setting --------------------------------------------------------------


def _same_config(run: Path, cfg: TrainConfig) -> bool:
    """Whether ``run`` was trained with every field of ``cfg`` (the name is only a label: a run
    of a config since renamed, ``cpu-unet`` -> ``cpu``, is the same training)."""
    if not (run / "config.json").is_file():
        return False
    as_json = lambda c: {**json.loads(json.dumps(c.to_dict())), "name": None}  # noqa: E731  (tuples -> lists)
    return as_json(TrainConfig.load(run / "config.json")) == as_json(cfg)


def train_setting(
    cfg: TrainConfig,
    data: str,
    val_data: str | None,
    run: Path,
    *,
    workers: int | None = None,
    progress: bool = True,
) -> None:
    """Trains ``cfg`` into ``run``; a complete run with the same config is kept, a partial one
    resumed, a run with another config is an error (nothing is overwritten)."""
    from bimanual_policies.train import train

    if run.exists():
        if not _same_config(run, cfg):
            raise FileExistsError(f"{run} holds a run with another config; move it or use another --work")
        if cfg.steps in ckpt.list_checkpoints(run):
            logger.info("%s: complete, not retrained", run)
            return
        train(cfg, data, run, val_data=val_data, resume=True, workers=workers, progress=progress)
        return
    train(cfg, data, run, val_data=val_data, workers=workers, progress=progress)


def _rate(summary: dict[str, Any]) -> float:
    return summary["successes"] / max(summary["episodes"], 1)


def select_checkpoints(
    run: Path,
    task: str,
    *,
    episodes: int = 25,
    seed: int = VAL_SEED,
    workers: int = 1,
    candidates: list[int] | None = None,
    progress: bool = True,
) -> dict[str, Any]:
    """The paper's two sweeps on validation episodes; writes and returns ``selection.json``."""
    from bimanual_policies.evaluate import evaluate

    steps = candidates or ckpt.list_checkpoints(run)
    if not steps:
        raise FileNotFoundError(f"{run} has no checkpoints to select from")
    last = steps[-1]
    sweeps: dict[str, list[dict[str, Any]]] = {"acting": [], "stabilizing": []}
    cache: dict[tuple[int, int], dict[str, Any]] = {}

    def score(a: int, s: int) -> dict[str, Any]:
        if (a, s) not in cache:
            summ = evaluate(
                run,
                task,
                episodes=episodes,
                seed=seed,
                workers=workers,
                out=run / "selection" / f"acting{a}_stabilizing{s}",
                acting_step=a,
                stabilizing_step=s,
                progress=progress,
            )
            cache[(a, s)] = summ
        return cache[(a, s)]

    def best(entries: list[dict[str, Any]], key: str) -> int:
        # Highest success; ties go to the later (longer trained) checkpoint.
        return max(entries, key=lambda e: (e["success_rate"], e[key]))[key]

    for a in steps:
        summ = score(a, last)
        sweeps["acting"].append(
            {
                "acting": a,
                "stabilizing": last,
                "successes": summ["successes"],
                "episodes": summ["episodes"],
                "success_rate": _rate(summ),
            }
        )
    best_a = best(sweeps["acting"], "acting")
    for s in steps:
        summ = score(best_a, s)
        sweeps["stabilizing"].append(
            {
                "acting": best_a,
                "stabilizing": s,
                "successes": summ["successes"],
                "episodes": summ["episodes"],
                "success_rate": _rate(summ),
            }
        )
    best_s = best(sweeps["stabilizing"], "stabilizing")
    chosen = {"acting": best_a, "stabilizing": best_s}
    sel = {
        "chosen": chosen,
        "validation": {"seed": seed, "episodes": episodes, "task": task},
        "rule": "acting sweep with the last stabilizing checkpoint, then stabilizing sweep with the best "
        "acting one; ties to the later checkpoint",
        "sweeps": sweeps,
        "validation_success_rate": _rate(cache[(best_a, best_s)]),
    }
    (run / "selection.json").write_text(json.dumps(sel, indent=2) + "\n")
    return sel


_EXPORTED_FILES = ("config.json", "run.json", "language.json", "log.csv", "loss.png", "selection.json")


def export_run(run: Path, out: Path) -> Path:
    """The selected pair in float16 with the run's JSON, log and plot: a folder ``bimanual eval
    --run`` takes, small enough to commit. An existing export is replaced."""
    sel = json.loads((run / "selection.json").read_text())
    tmp = out.with_name(f".{out.name}.tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    for name in _EXPORTED_FILES:
        if (run / name).is_file():
            shutil.copyfile(run / name, tmp / name)
    ckpt.export_weights(run, {k: int(v) for k, v in sel["chosen"].items()}, tmp)
    (tmp / "EXPORT.md").write_text(
        f"Exported from `{run}`: the checkpoints chosen on validation episodes (`selection.json`), "
        "weights cast to float16 without optimiser state. Evaluate with\n"
        f"`bimanual eval --run {out} --task TASK --seed 88`.\n"
    )
    if out.exists():
        shutil.rmtree(out)
    tmp.rename(out)
    return out


def _tested(
    exported: Path, task: str, cfg: TrainConfig, test_episodes: int, seed: int
) -> dict[str, Any] | None:
    """The summary of the exported pair's test on ``seed`` with these settings, else None."""
    sel_path = exported / "selection.json"
    summ_path = exported / f"eval_{task}_seed{seed}" / "summary.json"
    if not (sel_path.is_file() and summ_path.is_file() and _same_config(exported, cfg)):
        return None
    sel, summ = json.loads(sel_path.read_text()), json.loads(summ_path.read_text())
    same = (
        summ.get("checkpoints") == sel["chosen"]
        and summ.get("episodes") == test_episodes
        and summ.get("steps") == cfg.steps
    )
    return summ if same else None


def _finished(
    exported: Path,
    task: str,
    cfg: TrainConfig,
    val_episodes: int,
    test_episodes: int,
    test_seeds: list[int] | tuple[int, ...] = (TEST_SEED,),
) -> dict[str, Any] | None:
    """The test summary (pooled over ``test_seeds``) of a setting already selected, exported and
    tested with these settings (so a rerun of ``bimanual ablate`` resumes where it stopped), else
    None. Read from the exported folder alone (the export copies the run's ``selection.json``
    beside what was tested): a clone that has ``results/`` but not the training runs reuses the
    finished settings instead of retraining."""
    from bimanual_policies.evaluate import pool_summaries

    sel_path = exported / "selection.json"
    if not sel_path.is_file():
        return None
    sel = json.loads(sel_path.read_text())
    if sel["validation"] != {"seed": VAL_SEED, "episodes": val_episodes, "task": task}:
        return None
    summaries = [_tested(exported, task, cfg, test_episodes, seed) for seed in test_seeds]
    if any(x is None for x in summaries):
        return None
    return summaries[0] if len(summaries) == 1 else pool_summaries(summaries)  # type: ignore[arg-type]


def run_setting(
    task: str,
    setting: Setting,
    base: TrainConfig,
    data: str,
    val_data: str | None,
    work: Path,
    out: Path,
    *,
    val_episodes: int = 25,
    test_episodes: int = 25,
    test_seeds: list[int] | tuple[int, ...] = (TEST_SEED,),
    workers: int = 1,
    progress: bool = True,
) -> dict[str, Any]:
    """Train, select, export and test one setting; returns its test summary (pooled over the
    test seeds, plus the setting)."""
    from bimanual_policies.evaluate import evaluate

    cfg = setting.config(base)
    leaf = Path(task, setting.name, f"seed{cfg.seed}")
    run, target = work / leaf, out / leaf
    seeds = list(test_seeds)
    done = _finished(target, task, cfg, val_episodes, test_episodes, seeds)
    if done is not None:
        logger.info("%s: trained, selected and tested before, not repeated", target)
        return done
    if not (target / "selection.json").is_file() or not _same_config(target, cfg):
        train_setting(cfg, data, val_data, run, progress=progress)
        select_checkpoints(run, task, episodes=val_episodes, workers=workers, progress=progress)
        export_run(run, target)
    for seed in seeds:  # each test seed once (a rerun tests only the seeds still missing)
        if _tested(target, task, cfg, test_episodes, seed) is not None:
            continue
        summ = evaluate(target, task, episodes=test_episodes, seed=seed, workers=workers, progress=progress)
        summ.update(setting=setting.name, label=setting.label, steps=cfg.steps, config=cfg.name)
        (target / f"eval_{task}_seed{seed}" / "summary.json").write_text(json.dumps(summ, indent=2) + "\n")
    done = _finished(target, task, cfg, val_episodes, test_episodes, seeds)
    if done is None:
        raise RuntimeError(f"{target}: the selection changed while it was tested; run again")
    return done


# -- the table and the plot -----------------------------------------------------------------


def paper_number(task: str, s: Setting, ablation: bool = False) -> float | None:
    if s.saliency == "none":
        return OPEN_JAR_HEADS[0] if ablation and task == "open_jar" else TABLE1[10]["voxact_b"].get(task)
    if s.saliency == "dinov2" and s.dinov2 != "random-init":
        if task == "open_jar":
            return OPEN_JAR_HEADS.get(s.heads)
        return TABLE1[10]["attention"].get(task) if s.heads == 1 else None
    return None


def table(task: str, rows: list[tuple[Setting, dict[str, Any]]]) -> str:
    lines = [
        f"| {task}: setting | success (test seed {TEST_SEED}) | 95 % Wilson "
        "| checkpoints (acting, stabilizing) | seed paper |",
        "|---|---|---|---|---|",
    ]
    for s, summ in rows:
        lo, hi = summ["wilson95"]
        p = paper_number(task, s, ablation=True)
        ck = summ["checkpoints"]
        lines.append(
            f"| {s.label} | {summ['successes']}/{summ['episodes']} = {100 * summ['success_rate']:.0f} % "
            f"| {100 * lo:.0f}-{100 * hi:.0f} % | {ck['acting']}, {ck['stabilizing']} "
            f"| {'' if p is None else f'{p:.1f} %'} |"
        )
    return "\n".join(lines) + "\n"


def bar_plot(task: str, rows: list[tuple[Setting, dict[str, Any]]], path: Path) -> None:
    from matplotlib.figure import Figure  # the object API: no pyplot, no global backend

    names = [s.name for s, _ in rows]
    rates = [100 * summ["success_rate"] for _, summ in rows]
    err = [
        [100 * (summ["success_rate"] - summ["wilson95"][0]) for _, summ in rows],
        [100 * (summ["wilson95"][1] - summ["success_rate"]) for _, summ in rows],
    ]
    fig = Figure(figsize=(1.6 * len(rows) + 2, 3.6))
    ax = fig.subplots()
    x = range(len(rows))
    ax.bar(x, rates, yerr=err, capsize=4, color="#4C72B0", label="ours (95 % Wilson)")
    paper = [paper_number(task, s, ablation=True) for s, _ in rows]
    for i, p in enumerate(paper):
        if p is not None:
            ax.plot(
                [i - 0.4, i + 0.4],
                [p, p],
                color="#C44E52",
                lw=2,
                label="seed paper" if i == paper.index(p) else None,
            )
    ax.set_xticks(list(x), names, rotation=15)
    ax.set_ylim(0, 100)
    ax.set_ylabel("success (%)")
    steps = rows[0][1].get("steps")
    ax.set_title(f"{task}: {rows[0][1].get('config')} config, {steps} steps, test seed {TEST_SEED}")
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


# -- the command ----------------------------------------------------------------------------


def add_ablate_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--task", required=True)
    p.add_argument("--data", required=True, help="training demos (HDF5)")
    p.add_argument("--val-data", default=None, help="held-out demos for the validation loss")
    p.add_argument("--heads", type=int, nargs="*", default=[0], help="DINOv2 head counts; 0 = no attention")
    p.add_argument("--dinov2", default=None, help="DINOv2 weights: HF id, local path, or random-init")
    p.add_argument(
        "--saliency", action="append", choices=("oracle",), default=[], help="add the oracle setting"
    )
    p.add_argument("--config", default="cpu", choices=sorted(CONFIGS))
    p.add_argument("--steps", type=int, default=None, help="optimiser steps per setting (default: config's)")
    p.add_argument("--checkpoint-every", type=int, default=None)
    p.add_argument("--val-every", type=int, default=None, help="steps between validation-loss passes")
    p.add_argument("--seed", type=int, default=0, help="training seed (the same for every setting)")
    p.add_argument("--val-episodes", type=int, default=25, help="validation episodes per checkpoint pair")
    p.add_argument("--episodes", type=int, default=25, help="test episodes per test seed")
    p.add_argument(
        "--test-seeds",
        type=int,
        nargs="+",
        default=[TEST_SEED],
        help=f"test seeds (default {TEST_SEED}, the paper's; 88 89 90 91: 100 episodes)",
    )
    p.add_argument("--workers", type=int, default=2, help="evaluation processes")
    p.add_argument("--work", default="runs/ablate", help="training runs (with full checkpoints)")
    p.add_argument(
        "--out",
        default="results",
        help="exported runs (OUT/TASK/SETTING/seedK), table and plot; results/CONFIG/DEMOS is the layout "
        "that `bimanual results` tabulates",
    )
    add_training_switches(p)
    p.add_argument("--no-progress", action="store_true")


def ablate_command(args: argparse.Namespace) -> int:
    from bimanual.demos.dataset import DatasetError

    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    try:
        settings = settings_from(args.heads, args.dinov2, "oracle" in args.saliency)
        changes: dict[str, Any] = {"seed": args.seed}
        if args.steps is not None:
            changes["steps"] = args.steps
        for name in ("checkpoint_every", "val_every"):
            if getattr(args, name) is not None:
                changes[name] = getattr(args, name)
        changes.update(training_switch_changes(args))
        base = get_config(args.config).replace(**changes)
        out, work = Path(args.out), Path(args.work)
        rows = []
        for s in settings:
            print(f"== {args.task}: {s.label}", flush=True)
            summ = run_setting(
                args.task,
                s,
                base,
                args.data,
                args.val_data,
                work,
                out,
                val_episodes=args.val_episodes,
                test_episodes=args.episodes,
                test_seeds=args.test_seeds,
                workers=args.workers,
                progress=not args.no_progress,
            )
            lo, hi = summ["wilson95"]
            print(f"   {summ['successes']}/{summ['episodes']} ({100 * lo:.0f}-{100 * hi:.0f} %)", flush=True)
            rows.append((s, summ))
    except (DatasetError, ValueError, FileExistsError, FileNotFoundError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    md = out / args.task / "ablation.md"
    md.write_text(table(args.task, rows))
    bar_plot(args.task, rows, out / args.task / "ablation.png")
    print(md.read_text())
    print(f"table {md}, plot {md.with_suffix('.png')}")
    return 0


# -- how an episode ended ----------------------------------------------------------------


_FAILURES = (
    ("goal collides", "goal configuration collides"),
    ("IK failed", "inverse kinematics failed"),
    ("outside workspace", "outside the workspace"),
    ("no path", "planning_failed"),
    ("not reached", "not_reached"),
    ("25 steps used", "not solved within"),
)


def failure_category(reason: str) -> str:
    for name, needle in _FAILURES:
        if needle in reason:
            return name
    return reason.split(":")[0] if reason else "success"
