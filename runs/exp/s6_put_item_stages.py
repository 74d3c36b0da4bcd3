"""Session 2026-12-24 (fourth): where put_item_in_drawer's test episodes first go wrong, from the
traces (the stabilizing hand opens the drawer: a move in front of the handle, open; a move onto it
that closes; a pull back with the fingers closed; then the acting hand's moves).

    python runs/exp/s6_put_item_stages.py RUN [RUN ...]
"""

from __future__ import annotations

import collections
import json
import sys
from pathlib import Path


def stages(ep: dict) -> str:
    if ep["success"]:
        return "success"
    acting = ep["acting_arm"]
    stab = "right" if acting == "left" else "left"
    moves = [(st[stab], st[acting]) for st in ep["trace"]]
    grasp_x = None
    pulled = False
    repeats = 0
    acting_moved = False
    last = None
    for s, a in moves:
        if a["outcome"] not in ("already_there",):
            acting_moved = True
            if not pulled:
                return "acting hand moves before the drawer is open"
        if s["outcome"] == "already_there":
            continue
        x = s["target"][0]
        if not s["gripper_open"] and grasp_x is None:
            grasp_x = x
        elif grasp_x is not None and not s["gripper_open"] and x < grasp_x - 0.06:
            pulled = True
        elif grasp_x is not None and not pulled and last is not None and abs(x - last) < 0.01:
            repeats += 1
        last = x
    if grasp_x is None:
        return "stabilizing hand never closes at the handle"
    if not pulled:
        return "closes at the handle, never pulls" + (" (re-sends the grasp)" if repeats else "")
    if not acting_moved:
        return "pulls, the acting hand never moves"
    return "pulls, then the acting hand fails"


def main() -> None:
    for run in sys.argv[1:]:
        c = collections.Counter()
        for f in sorted(Path(run).glob("eval_put_item_in_drawer_seed*/episodes.jsonl")):
            if not f.parent.name.removeprefix("eval_put_item_in_drawer_seed").isdigit():
                continue
            for line in f.open():
                c[stages(json.loads(line))] += 1
        print(run, sum(c.values()), "episodes")
        for k, v in c.most_common():
            print(f"  {v:3d}  {k}")


if __name__ == "__main__":
    main()
