"""The project's main job at a small, honest scale, with a report.

    bimanual main-job --out outputs/main [--episodes 2]

1. a scripted keyframe motion of both arms (pictures + JSON);
2. expert demonstrations of every task into HDF5 (success rates, wall time), each
   dataset's first demo replayed and checked bit-identical;
3. a picture of the voxel observation with DINOv2 attention. No pretrained weights can be
   downloaded on the development machines, so unless ``--dinov2`` names real weights the
   attention uses the explicit ``random-init`` weights, and the report says so;
4. a short training run of the ``cpu`` policy (both roles) on the open_drawer demos, with its
   loss curves (needs the learning package ``bimanual_policies``; skipped, and said so, without it).

Evaluation of the trained policy joins this job with the evaluation issue.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path


@dataclass
class MainJobConfig:
    out: str = "outputs/main"
    episodes: int = 2
    seed: int = 0
    dinov2: str = "random-init"
    train_steps: int = 150
    train_task: str = "open_drawer"


def main_job(cfg: MainJobConfig) -> Path:
    from bimanual.cli import ScriptedMotionConfig, scripted_motion
    from bimanual.demos.record import DemoRecordingError, record_dataset
    from bimanual.demos.replay import replay_file
    from bimanual.envs import TASKS
    from bimanual.viz_observation import VizConfig, viz_command

    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    lines = ["# Main job report", "", f"config: `{json.dumps(asdict(cfg))}`", ""]

    print("== 1/4 scripted motion")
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

    print(f"== 2/4 expert demonstrations ({cfg.episodes} per task)")
    lines += ["## Expert demonstrations", "", "| task | demos | failed attempts | wall s / demo | replay |"]
    lines += ["|---|---|---|---|---|"]
    for task in TASKS:
        path = out / "demos" / f"{task}_{cfg.episodes}.h5"
        path.parent.mkdir(parents=True, exist_ok=True)
        t0 = time.perf_counter()
        try:
            summary = record_dataset(path, task, cfg.episodes, cfg.seed, progress=False)
        except (DemoRecordingError, ValueError, RuntimeError) as e:
            print(f"{task}: no demos: {e}")
            lines.append(f"| {task} | 0 | - | - | not recorded: {str(e).splitlines()[0]} |")
            continue
        wall = (time.perf_counter() - t0) / max(summary.total, 1)
        replay = replay_file(path, 0).summary() if summary.total else "-"
        print(summary.line())
        lines.append(f"| {task} | {summary.total} | {summary.failed} | {wall:.2f} | {replay} |")
    lines.append("")

    print("== 3/4 observation picture")
    weights = (
        "RANDOM weights (random-init): the attention maps are meaningless"
        if cfg.dinov2 == "random-init"
        else cfg.dinov2
    )
    picture = viz_command(VizConfig(seed=cfg.seed, out=str(out / "observation.png"), dinov2=cfg.dinov2))
    lines += ["## Observation", "", f"DINOv2 weights: {weights}.", "", f"![observation]({picture.name})", ""]
    lines += _train_section(cfg, out)
    report = out / "report.md"
    report.write_text("\n".join(lines))
    print(f"report: {report}")
    return report


def _train_section(cfg: MainJobConfig, out: Path) -> list[str]:
    """Step 4: a short ``cpu`` training run on the job's demos of ``train_task``."""
    print(f"== 4/4 policy training ({cfg.train_steps} steps, config cpu, {cfg.train_task})")
    lines = ["## Policy training", ""]
    try:
        from bimanual_policies.config import get_config
        from bimanual_policies.train import train
    except ImportError:
        return lines + ["Skipped: the learning package is not installed (`pip install -e policies`).", ""]
    data = out / "demos" / f"{cfg.train_task}_{cfg.episodes}.h5"
    if cfg.train_steps <= 0 or not data.exists():
        return lines + [f"Skipped: train_steps {cfg.train_steps}, demos {data} present: {data.exists()}.", ""]
    run = out / "run"
    if run.exists():
        import shutil

        shutil.rmtree(run)
    tcfg = get_config("cpu").replace(
        steps=cfg.train_steps, log_every=10, val_every=0, checkpoint_every=cfg.train_steps, seed=cfg.seed
    )
    t0 = time.perf_counter()
    train(tcfg, data, run, progress=True)
    wall = time.perf_counter() - t0
    import csv

    rows = list(csv.DictReader((run / "log.csv").open()))
    first, last = rows[0], rows[-1]
    lines += [
        f"`cpu` config, {cfg.train_steps} steps of batch {tcfg.batch_size} per role on {cfg.episodes} "
        f"{cfg.train_task} demos, "
        f"no saliency channel, language `{tcfg.language}`; {wall:.0f} s on this machine "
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
    lines += [
        "",
        "![loss](run/loss.png)",
        "",
        "A run this short only shows the pipeline working and the losses falling; success rates need the "
        "evaluation (not part of this job yet) and budgets of an hour or more (README, Results).",
        "",
    ]
    return lines
