"""One line per run folder under the given roots: validation of the chosen pair, test per seed, pooled."""
import json
import sys
from pathlib import Path

from bimanual_policies.evaluate import wilson_interval

for root in sys.argv[1:]:
    for sel in sorted(Path(root).rglob("selection.json")):
        run = sel.parent
        d = json.loads(sel.read_text())
        pair = (d["chosen"]["acting"], d["chosen"]["stabilizing"])
        val = next((r["successes"] for k in d["sweeps"] for r in d["sweeps"][k]
                    if (r["acting"], r["stabilizing"]) == pair), None)
        tests = {}
        for s in (88, 89, 90, 91):
            f = next(iter(run.glob(f"eval_*_seed{s}/summary.json")), None)
            if f:
                tests[s] = json.loads(f.read_text())["successes"]
        k, n = sum(tests.values()), 25 * len(tests)
        lo, hi = wilson_interval(k, n) if n else (0, 0)
        print(f"{run}: pair {pair}, validation {val}/10, test {tests}, pooled {k}/{n} ({100*lo:.0f}-{100*hi:.0f} %)")
