"""The project's main job at a small, honest scale, with a report.

    bimanual main-job --out outputs/main [--episodes 2]

1. a scripted keyframe motion of both arms (pictures + JSON);
2. expert demonstrations of every task into HDF5 (success rates, wall time), each
   dataset's first demo replayed and checked bit-identical;
3. a picture of the voxel observation with DINOv2 attention. No pretrained weights can be
   downloaded on the development machines, so unless ``--dinov2`` names real weights the
   attention uses the explicit ``random-init`` weights, and the report says so.

Training and evaluation of the policy join this job when the policy lands.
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


def main_job(cfg: MainJobConfig) -> Path:
    from bimanual.cli import ScriptedMotionConfig, scripted_motion
    from bimanual.demos.record import DemoRecordingError, record_dataset
    from bimanual.demos.replay import replay_file
    from bimanual.envs import TASKS
    from bimanual.viz_observation import VizConfig, viz_command

    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    lines = ["# Main job report", "", f"config: `{json.dumps(asdict(cfg))}`", ""]

    print("== 1/3 scripted motion")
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

    print(f"== 2/3 expert demonstrations ({cfg.episodes} per task)")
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

    print("== 3/3 observation picture")
    weights = (
        "RANDOM weights (random-init): the attention maps are meaningless"
        if cfg.dinov2 == "random-init"
        else cfg.dinov2
    )
    picture = viz_command(VizConfig(seed=cfg.seed, out=str(out / "observation.png"), dinov2=cfg.dinov2))
    lines += ["## Observation", "", f"DINOv2 weights: {weights}.", "", f"![observation]({picture.name})", ""]
    lines += ["Training and evaluation of the policy are not part of this job yet.", ""]
    report = out / "report.md"
    report.write_text("\n".join(lines))
    print(f"report: {report}")
    return report
