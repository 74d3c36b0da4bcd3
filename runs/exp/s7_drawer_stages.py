"""Session 2026-12-24 (fifth): where open_drawer's test episodes first go wrong, from the traces
alone (the acting hand: a move in front of the handle, open; a move that closes there; a pull
back, fingers closed, at least 6 cm towards the robots). Each failed episode gets the first stage
it did not finish and how it ended (a refused move, or the 25 steps used).

    python runs/exp/s7_drawer_stages.py RUN [RUN ...]
"""

from __future__ import annotations

import collections
import json
import sys
from pathlib import Path

PULLED = 0.06  # m towards the robots (-x) after the grasp, with the fingers closed


def stage(ep: dict) -> str:
    if ep["success"]:
        return "success"
    acting = ep["acting_arm"]
    end = "timeout" if ep["outcome"] == "timeout" else (ep.get("failure_reason") or "")[:40]
    grasp_x = None
    pulled = False
    for st in ep["trace"]:
        a = st[acting]
        if a["outcome"] == "already_there":
            continue
        x = a["target"][0]
        if not a["gripper_open"] and grasp_x is None:
            grasp_x = x
        elif grasp_x is not None and not a["gripper_open"] and x < grasp_x - PULLED:
            pulled = True
        elif grasp_x is not None and a["gripper_open"]:
            grasp_x = None  # let go: a new grasp may follow
    if pulled:
        where = "pulled >= 6 cm, not open or not held"
    elif grasp_x is not None or any(not st[acting]["gripper_open"] for st in ep["trace"]):
        where = "closed, no 6 cm pull"
    else:
        where = "acting hand never closes"
    return f"{where} ({end})"


def episodes(run: str | Path):
    """The test episodes of RUN's ``eval_open_drawer_seedN`` folders (not the renamed old tests)."""
    for f in sorted(Path(run).glob("eval_open_drawer_seed*/episodes.jsonl")):
        if f.parent.name.removeprefix("eval_open_drawer_seed").isdigit():
            for line in f.open():
                yield json.loads(line)


def main() -> None:
    for run in sys.argv[1:]:
        c: collections.Counter[str] = collections.Counter()
        for ep in episodes(run):
            c[stage(ep)] += 1
        by_stage: collections.Counter[str] = collections.Counter()
        for k, v in c.items():
            by_stage[k.split(" (")[0]] += v
        print(run, sum(c.values()), "episodes:", ", ".join(f"{k} {v}" for k, v in by_stage.most_common()))
        for k, v in c.most_common():
            print(f"  {v:3d}  {k}")


if __name__ == "__main__":
    main()
