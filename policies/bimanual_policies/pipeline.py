"""The project's main job at a small, honest scale, with a report: demos -> train -> evaluate.
It lives in the learning package (which builds on the simulator, never the other way round);
``bimanual main-job`` reaches it through the ``bimanual.commands`` entry points.

    bimanual main-job --out outputs/main        # ~4 min on 2 CPU cores with native bfloat16

The budget (``train_demos``, ``train_steps``, ``checkpoints``) follows the CPU, ``BUDGETS``: a CPU
without native bfloat16 trains ~8x slower, and gets a smaller one.

1. a scripted keyframe motion of both arms (pictures + JSON);
2. expert demonstrations: ``train_demos`` of ``train_task`` (training data) and ``episodes`` of
   every other task into HDF5 (success rates, wall time), each dataset's first demo replayed and
   checked bit-identical;
3. a picture of the voxel observation with DINOv2 attention. No pretrained weights can be
   downloaded on the development machines, so unless ``--dinov2`` names real weights the
   attention uses the explicit ``random-init`` weights, and the report says so;
4. training of the ``cpu`` policy (both roles, no saliency channel) on the ``train_task`` demos,
   with its loss curves, and the checkpoint selection of the results (``bimanual ablate``): the
   paper's two sweeps over the ``checkpoints`` saved, on ``val_episodes`` validation episodes
   (seed 43, never a test seed);
5. evaluation of the selected pair with the reference protocol (``eval_episodes`` on the test
   seed 88, Wilson interval) beside the scripted expert on the same episodes, the committed full
   runs of the task for comparison, and one episode's front camera frames.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path


@dataclass(frozen=True)
class Budget:
    """How much the main job trains: demos recorded, training steps, checkpoints swept."""

    train_demos: int
    train_steps: int
    checkpoints: int


#: The main job's budget by how the CPU trains (``MainJobConfig.budget``; open_jar, the `cpu` config):
#:
#: - ``bfloat16`` (AMX or AVX-512 BF16): 100 demos and 500 steps, 2 checkpoints swept; ~4 min of job
#:   on a 2-core EPYC with AVX-512 BF16, and 21/25 on the test episodes (2026-12-24);
#: - ``float32`` (no native bfloat16, e.g. AVX2 only): a training step there takes 2.1 s against
#:   0.26 s (2026-12-25), so the job above would take ~27 min. 30 demos and 200 steps, and the one
#:   checkpoint: on validation episodes (seed 43, 20 a run), 30 demos at 200 steps reached 27/60
#:   over three training seeds (6/20 trained in float32), 100 demos 6/20, and the step-100
#:   checkpoint 1/20, so an earlier checkpoint has nothing to offer
#:   (`runs/exp/s13_mainjob_budget*.log`, docs/results.md).
BUDGETS: dict[str, Budget] = {
    "bfloat16": Budget(train_demos=100, train_steps=500, checkpoints=2),
    "float32": Budget(train_demos=30, train_steps=200, checkpoints=1),
}


def auto_budget() -> str:
    """The budget the `cpu` config's training precision calls for on this machine's CPU."""
    import torch

    from bimanual_policies.config import get_config
    from bimanual_policies.train import training_dtype

    dtype = training_dtype(get_config("cpu"), torch.device("cpu"))
    return "bfloat16" if dtype == torch.bfloat16 else "float32"


@dataclass
class MainJobConfig:
    out: str = "outputs/main"
    episodes: int = 2
    seed: int = 0
    dinov2: str = "random-init"
    #: open_jar: the task the committed runs solve most often (docs/results.md).
    train_task: str = "open_jar"
    #: ``auto``: by the CPU (``auto_budget``), else a key of ``BUDGETS``. ``train_demos``,
    #: ``train_steps`` and ``checkpoints`` left at None take the budget's.
    budget: str = "auto"
    train_demos: int | None = None
    train_steps: int | None = None
    #: Checkpoints saved (evenly over ``train_steps``) and swept on validation episodes.
    checkpoints: int | None = None
    val_episodes: int = 10
    eval_episodes: int = 25
    eval_workers: int = 2

    def resolved(self) -> MainJobConfig:
        """This config with the budget named and its None fields filled from it."""
        name = auto_budget() if self.budget == "auto" else self.budget
        if name not in BUDGETS:
            raise ValueError(f"budget must be 'auto' or one of {sorted(BUDGETS)}, got {self.budget!r}")
        b = BUDGETS[name]
        out = replace(
            self,
            budget=name,
            train_demos=b.train_demos if self.train_demos is None else self.train_demos,
            train_steps=b.train_steps if self.train_steps is None else self.train_steps,
            checkpoints=b.checkpoints if self.checkpoints is None else self.checkpoints,
        )
        assert out.train_steps is not None and out.checkpoints is not None
        if out.train_steps > 0 and (out.checkpoints < 1 or out.train_steps % out.checkpoints):
            raise ValueError(
                f"checkpoints must be >= 1 and divide train_steps, "
                f"got {out.checkpoints} and {out.train_steps}"
            )
        return out


def main_job(cfg: MainJobConfig) -> Path:
    from bimanual.demos.record import DemoRecordingError, record_dataset
    from bimanual.demos.replay import replay_file
    from bimanual.envs import TASKS
    from bimanual.scripted_motion import ScriptedMotionConfig, scripted_motion
    from bimanual.viz_observation import VizConfig, viz_command

    asked = cfg.budget
    cfg = cfg.resolved()
    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    why = (
        "chosen by this CPU: it trains in bfloat16 natively"
        if cfg.budget == "bfloat16"
        else "chosen by this CPU: it has no native bfloat16, so training runs in float32, ~8x slower, "
        "and the job trains less to stay near 12 minutes"
    )
    lines = ["# Main job report", "", f"config: `{json.dumps(asdict(cfg))}`", ""]
    lines += [
        f"Budget `{cfg.budget}` ({why if asked == 'auto' else 'as asked'}): {cfg.train_demos} demos, "
        f"{cfg.train_steps} training steps, {cfg.checkpoints} checkpoint(s) swept.",
        "",
    ]
    print(
        f"budget {cfg.budget}: {cfg.train_demos} demos, {cfg.train_steps} steps, "
        f"{cfg.checkpoints} checkpoint(s)"
    )

    print("== 1/5 scripted motion")
    motion = scripted_motion(ScriptedMotionConfig(seed=cfg.seed, out=str(out / "scripted_motion")))
    reached = sum(r["outcome"] in ("reached", "already_there") for r in motion["keyframes"])
    lines += [
        "## Scripted motion",
        "",
        f"{reached}/{len(motion['keyframes'])} arm moves reached their targets; "
        f"{motion['physics_steps']} physics steps ({motion['sim_time_s']:.2f} s simulated).",
        "",
        "![end](scripted_motion/end.png)",
        "",
    ]

    print(
        f"== 2/5 expert demonstrations ({cfg.train_demos} of {cfg.train_task}, {cfg.episodes} of the others)"
    )
    lines += ["## Expert demonstrations", "", "| task | demos | failed attempts | wall s / demo | replay |"]
    lines += ["|---|---|---|---|---|"]
    for task in TASKS:
        n = cfg.train_demos if task == cfg.train_task else cfg.episodes
        path = _demos_path(cfg, out, task)
        path.parent.mkdir(parents=True, exist_ok=True)
        t0 = time.perf_counter()
        try:
            summary = record_dataset(path, task, n, cfg.seed, progress=False)
        except (DemoRecordingError, ValueError, RuntimeError) as e:
            print(f"{task}: no demos: {e}")
            lines.append(f"| {task} | 0 | - | - | not recorded: {str(e).splitlines()[0]} |")
            continue
        wall = (time.perf_counter() - t0) / max(summary.total, 1)
        replay = replay_file(path, 0).summary() if summary.total else "-"
        print(summary.line())
        lines.append(f"| {task} | {summary.total} | {summary.failed} | {wall:.2f} | {replay} |")
    lines.append("")

    print("== 3/5 observation picture")
    weights = (
        "RANDOM weights (random-init): the attention maps are meaningless"
        if cfg.dinov2 == "random-init"
        else cfg.dinov2
    )
    picture = viz_command(VizConfig(seed=cfg.seed, out=str(out / "observation.png"), dinov2=cfg.dinov2))
    lines += ["## Observation", "", f"DINOv2 weights: {weights}.", "", f"![observation]({picture.name})", ""]
    lines += _train_section(cfg, out)
    lines += _eval_section(cfg, out)
    report = out / "report.md"
    report.write_text("\n".join(lines))
    print(f"report: {report}")
    return report


def _demos_path(cfg: MainJobConfig, out: Path, task: str) -> Path:
    n = cfg.train_demos if task == cfg.train_task else cfg.episodes
    return out / "demos" / f"{task}_{n}.h5"


def _train_section(cfg: MainJobConfig, out: Path) -> list[str]:
    """Step 4: ``cpu`` training on the job's demos of ``train_task``."""
    print(f"== 4/5 policy training ({cfg.train_steps} steps, config cpu, {cfg.train_task})")
    from bimanual_policies.config import get_config
    from bimanual_policies.train import train

    lines = ["## Policy training", ""]
    data = _demos_path(cfg, out, cfg.train_task)
    if cfg.train_steps <= 0 or not data.exists():
        return lines + [f"Skipped: train_steps {cfg.train_steps}, demos {data} present: {data.exists()}.", ""]
    run = out / "run"
    if run.exists():
        import shutil

        shutil.rmtree(run)
    tcfg = get_config("cpu").replace(
        steps=cfg.train_steps,
        log_every=max(1, min(20, cfg.train_steps // 10)),
        val_every=0,
        checkpoint_every=cfg.train_steps // cfg.checkpoints,
        seed=cfg.seed,
    )
    t0 = time.perf_counter()
    train(tcfg, data, run, progress=True)
    wall = time.perf_counter() - t0
    import csv

    rows = list(csv.DictReader((run / "log.csv").open()))
    first, last = rows[0], rows[-1]
    precision = json.loads((run / "run.json").read_text())["precision"]["used"]
    lines += [
        f"`cpu` config (architecture `{tcfg.model.architecture}`), {cfg.train_steps} steps of batch "
        f"{tcfg.batch_size} per role on {cfg.train_demos} "
        f"{cfg.train_task} demos, no saliency channel, language `{tcfg.language}`, seed {cfg.seed}, "
        f"SE(3) augmentation {'on' if tcfg.augment else 'off'}, keyframe-balanced sampling "
        f"{'on' if tcfg.balance_keyframes else 'off'}, arm input {'on' if tcfg.model.arm_input else 'off'}; "
        f"in {precision}; {wall:.0f} s on this machine "
        f"({float(last['samples_per_s']):.1f} samples/s at the end).",
        "",
        f"| role | loss at step {first['step']} | loss at step {last['step']} | "
        "translation within 3 voxels (train) |",
        "|---|---|---|---|",
    ]
    for role in ("acting", "stabilizing"):
        lines.append(
            f"| {role} | {float(first[f'train/{role}/loss']):.2f} | "
            f"{float(last[f'train/{role}/loss']):.2f} | {float(last[f'train/{role}/trans_within3']):.2f} |"
        )
    lines += ["", "![loss](run/loss.png)", ""]
    lines += _selection_section(cfg, run)
    return lines


def _selection_section(cfg: MainJobConfig, run: Path) -> list[str]:
    """The checkpoint pair, chosen as the results are (``ablate.select_checkpoints``) on
    validation episodes: seed 43, never a test seed."""
    from bimanual_policies.ablate import VAL_SEED, select_checkpoints

    print(f"== 4/5 checkpoint selection ({cfg.val_episodes} validation episodes per pair, seed {VAL_SEED})")
    t0 = time.perf_counter()
    sel = select_checkpoints(
        run, cfg.train_task, episodes=cfg.val_episodes, seed=VAL_SEED, workers=cfg.eval_workers, progress=True
    )
    wall = time.perf_counter() - t0
    pairs = {
        (e["acting"], e["stabilizing"]): e
        for sweep in ("acting", "stabilizing")
        for e in sel["sweeps"][sweep]
    }
    rows = [f"| {a} | {s} | {e['successes']}/{e['episodes']} |" for (a, s), e in pairs.items()]
    chosen = sel["chosen"]
    return [
        "### Checkpoint selection",
        "",
        (
            f"As the results' runs (`bimanual ablate`): the acting checkpoints with the last stabilizing "
            f"one, then the stabilizing ones with the best acting one, on {cfg.val_episodes} validation "
            f"episodes (seed {VAL_SEED}; the test seed is never used to choose); {wall:.0f} s."
            if len(pairs) > 1
            else f"One checkpoint per role (the budget's), so nothing to choose: its success on "
            f"{cfg.val_episodes} validation episodes (seed {VAL_SEED}); {wall:.0f} s."
        ),
        "",
        "| acting step | stabilizing step | validation success |",
        "|---|---|---|",
        *rows,
        "",
        f"Chosen: acting {chosen['acting']}, stabilizing {chosen['stabilizing']}.",
        "",
    ]


def _committed(task: str) -> list[str]:
    """The committed full runs of ``task`` (results/, every number of demos, no saliency), for
    comparison."""
    from bimanual_policies.results import ResultsError, cells, fmt_rate, scan

    root = Path(__file__).resolve().parents[2] / "results"
    try:
        found = [c for c in cells(scan(root)) if c.task == task and c.setting == "none"]
    except (ResultsError, OSError):
        found = []
    found = [c for c in found if c.episodes]
    if not found:
        return [f"No committed full run of {task} was found under {root} to compare with.", ""]
    lines = [
        "The committed full runs of this task (`results/`, no saliency, 1,000 steps; `docs/results.md`):",
        "",
    ]
    lines += [
        "| config | demos | training seeds | test episodes | success (95 % Wilson) |",
        "|---|---|---|---|---|",
    ]
    for c in sorted(found, key=lambda c: (c.demos, c.config)):
        lines.append(
            f"| {c.config} | {c.demos} | {len(c.tested)} "
            f"| {c.episodes} (seeds {', '.join(map(str, c.test_seeds))}) "
            f"| {fmt_rate(c.successes, c.episodes)} |"
        )
    return lines + [""]


def _eval_section(cfg: MainJobConfig, out: Path) -> list[str]:
    """Step 5: the trained run and the expert on the same test episodes; one episode's frames."""
    run = out / "run"
    if not (run / "config.json").is_file():
        return []
    from bimanual_policies.evaluate import EXPERT, evaluate

    print(f"== 5/5 evaluation ({cfg.eval_episodes} episodes of {cfg.train_task}, seed 88)")
    rows = []
    for name, who in (
        ("trained `cpu` policy (no saliency), selected pair", run),
        ("scripted expert", EXPERT),
    ):
        s = evaluate(
            who,
            cfg.train_task,
            episodes=cfg.eval_episodes,
            seed=88,
            workers=cfg.eval_workers,
            out=out / ("eval_policy" if who == run else "eval_expert"),
            progress=True,
        )
        lo, hi = s["wilson95"]
        rows.append(
            f"| {name} | {s['successes']}/{s['episodes']} = {100 * s['success_rate']:.0f} % "
            f"| {100 * lo:.0f}-{100 * hi:.0f} % | {s['wall_s']:.0f} s |"
        )
    lines = [
        "## Evaluation",
        "",
        f"The reference protocol: {cfg.eval_episodes} test episodes (seed 88; the first half left-acting), "
        "at most 25 steps, even steps the stabilizing network, odd steps the acting one; a failed move ends "
        "the episode. Per-episode results: `eval_policy/episodes.jsonl`.",
        "",
        "| who | success | 95 % Wilson | wall |",
        "|---|---|---|---|",
        *rows,
        "",
    ]
    strip = _episode_strip(run, cfg.train_task, out)
    if strip is not None:
        lines += ["One test episode of the trained policy (front camera, one frame per step):", ""]
        lines += [f"![episode]({strip.relative_to(out).as_posix()})", ""]
    lines += _committed(cfg.train_task)
    lines += [
        f"This run trained {cfg.train_steps} steps on {cfg.train_demos} demos, on this machine; the "
        "committed runs train more steps and are tested on more episodes (the README's results table and "
        "`docs/results.md` have the commands). At 25 episodes an interval is about +-19 points wide, so "
        "a difference smaller than that is not a difference.",
        "",
    ]
    return lines


def _episode_strip(run: Path, task: str, out: Path) -> Path | None:
    """Test episode 0's front-camera frames side by side in one PNG."""
    from matplotlib.figure import Figure

    from bimanual_policies.evaluate import episode_frames

    res, frames = episode_frames(run, task, seed=88, episode=0)
    n = len(frames)
    if n == 0:
        return None
    cols = min(n, 9)
    fig = Figure(figsize=(1.9 * cols, 2.2 * ((n + cols - 1) // cols)))
    axes = fig.subplots((n + cols - 1) // cols, cols, squeeze=False)
    for i, ax in enumerate(axes.flat):
        ax.axis("off")
        if i < n:
            ax.imshow(frames[i])
            ax.set_title("reset" if i == 0 else f"step {i}", fontsize=8)
    fig.suptitle(f"{task}, test episode 0 ({res.acting_arm} arm acting): {res.outcome}", fontsize=9)
    fig.tight_layout()
    path = out / "episode.png"
    fig.savefig(path, dpi=90)
    return path
