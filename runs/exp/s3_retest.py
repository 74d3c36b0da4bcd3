"""Re-test every run in results/ whose test folders were made with the old hold rule (the held arm
sent its measured pose; summary.json without "hold": "commanded"): each old folder is kept as
eval_TASK_seedN_hold-current (which `bimanual results` does not count) and the run is tested again
on the same seeds with the same chosen checkpoints, under hold=commanded. Setting `none` only (the
README's cells); the ORACLE and RANDOM-INIT controls keep their tests, which the tables mark."""

import json
import subprocess
import sys
from pathlib import Path

from bimanual_policies.results import scan

root = Path("results")
for run in scan(root):
    if run.setting != "none":  # the controls keep their tests, marked with their hold rule
        continue
    old = [t for t in run.tests if json.loads((t.path / "summary.json").read_text()).get("hold") != "commanded"]
    if not old:
        continue
    seeds = [t.seed for t in old]
    for t in old:
        t.path.rename(t.path.with_name(t.path.name + "_hold-current"))
    pooled = run.path / f"eval_{run.task}_pooled_{min(seeds)}-{max(seeds)}"
    if pooled.is_dir():
        pooled.rename(pooled.with_name(pooled.name + "_hold-current"))
    cmd = ["bimanual", "eval", "--run", str(run.path), "--task", run.task, "--episodes", "25", "--workers", "2",
           "--no-progress", "--hold", "commanded"]
    cmd += ["--seeds", *map(str, seeds)] if len(seeds) > 1 else ["--seed", str(seeds[0])]
    print("+", " ".join(cmd), flush=True)
    rc = subprocess.call(cmd)
    if rc:
        sys.exit(rc)
    if (run.path / f"moves_{run.task}.md").is_file() and 88 in seeds:
        subprocess.call(["bimanual", "moves", "--run", str(run.path), "--task", run.task, "--seeds", "88",
                         "--workers", "2", "--no-progress"])
