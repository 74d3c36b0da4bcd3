"""Session 2026-12-24 (fourth): open_drawer, 10 demos, `cpu-arrivals-arm-ema` at training seed 0,
trained 1,000 steps (results/) and 3,000 steps with and without PerAct's SE(3) augmentation
(runs/exp/s6/). Per checkpoint: held-out translation within 3 voxels (both roles) and the
validation success of the selection's acting sweep (seed 43); the chosen pair's test success.
Validation figures only choose; test figures are printed beside them.

    python runs/exp/s6_budget.py   # prints a markdown table, draws docs/figures/budget_augment.png
"""

from __future__ import annotations

import csv
from pathlib import Path

from matplotlib.figure import Figure

from bimanual_policies.results import budget_curve, scan

ROOT = Path(__file__).resolve().parents[2]
SERIES = [
    ("1,000 steps, no augmentation", ROOT / "results", "cpu-arrivals-arm-ema"),
    ("3,000 steps, no augmentation", ROOT / "runs/exp/s6", "drawer-3000"),
    ("3,000 steps, SE(3) augmentation", ROOT / "runs/exp/s6", "drawer-3000-aug"),
]


def main() -> None:
    fig = Figure(figsize=(7.0, 4.2), dpi=110)
    ax = fig.add_subplot()
    print(
        "| run | step | held-out acting within 3 voxels | acting rotation within 10 deg "
        "| stabilizing within 3 voxels | validation success |"
    )
    print("|---|---|---|---|---|---|")
    tests = []
    for label, root, config in SERIES:
        runs = [
            r
            for r in scan(root)
            if (r.config, r.demos, r.task, r.setting, r.seed) == (config, 10, "open_drawer", "none", 0)
        ]
        if not runs:
            continue
        run = runs[0]
        pts = budget_curve(run)
        with (run.path / "log.csv").open() as f:
            rot = {int(r["step"]): r["val/acting/rot_within10"] for r in csv.DictReader(f)}
        for p in pts:
            a = "—" if p.acting_within3 is None else f"{100 * p.acting_within3:.0f} %"
            s = "—" if p.stabilizing_within3 is None else f"{100 * p.stabilizing_within3:.0f} %"
            v = "—" if p.validation is None else f"{p.validation[0]}/{p.validation[1]}"
            r = f"{100 * float(rot[p.step]):.0f} %" if rot.get(p.step) else "—"
            print(f"| {label} | {p.step} | {a} | {r} | {s} | {v} |")
        held = [(p.step, p.acting_within3) for p in pts if p.acting_within3 is not None]
        (line,) = ax.plot(*zip(*held, strict=True), marker=".", label=f"{label}: held-out acting within 3")
        val = [(p.step, p.validation[0] / p.validation[1]) for p in pts if p.validation]
        if val:
            kw = dict(ls="--", marker="x", color=line.get_color())
            ax.plot(*zip(*val, strict=True), **kw, label=f"{label}: validation")
        tests.append(
            f"{label}: chosen {run.chosen}, validation {run.validation}, test {run.successes}/{run.episodes}"
        )
    ax.set_xlabel("training step (batch 8 per role)")
    ax.set_ylabel("fraction")
    ax.set_ylim(0, 1)
    ax.set_title("open_drawer, 10 demos, cpu-arrivals-arm-ema, seed 0")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=6)
    fig.tight_layout()
    out = ROOT / "docs/figures/budget_augment.png"
    fig.savefig(out)
    print()
    print("\n".join(tests))
    print(f"{out}: drawn")


if __name__ == "__main__":
    main()
