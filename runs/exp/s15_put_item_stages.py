"""Session 2026-12-25 (thirteenth): where put_item_in_drawer's episodes first go wrong, read from
traces that record what each hand holds and where the objects are after every step (evaluate.py's
trace since this session). Unlike ``s6_put_item_stages.py`` (targets only), the acting hand's own
start-noise move (its first call in every demo, a few cm from home) does not count as leaving early.

    python runs/exp/s15_put_item_stages.py EVAL_DIR_OR_RUN [...]
"""

from __future__ import annotations

import collections
import json
import sys
from pathlib import Path

import numpy as np

OPEN = 0.10  # the drawer counts as open once pulled this far (m; the expert pulls 0.17 x scale)
NOISE = 0.04  # an acting move this close to its home pose is its start-noise move (m)
STAGES = [
    "success",
    "stabilizing hand never holds the handle",
    "acting hand leaves before the drawer is open",
    "holds the handle, the drawer is not opened 10 cm",
    "drawer open, the acting hand never moves",
    "acting hand never holds the item",
    "holds the item, never lets go",
    "lets go of the item outside the drawer",
]


def opening(step: dict, first: dict) -> float:
    d = np.subtract(step["objects"]["drawer_top"][:2], first["objects"]["drawer_top"][:2])
    c = np.subtract(step["objects"]["cabinet"][:2], first["objects"]["cabinet"][:2])
    return float(np.linalg.norm(d - c))


def stage(ep: dict) -> str:
    if ep["success"]:
        return "success"
    acting = ep["acting_arm"]
    stab = "right" if acting == "left" else "left"
    trace = ep["trace"]
    home = (
        np.array(trace[0][acting]["target"][:3]) if trace[0][acting]["outcome"] == "already_there" else None
    )
    opened_at = next((i for i, st in enumerate(trace) if opening(st, trace[0]) >= OPEN), None)
    for i, st in enumerate(trace):
        a = st[acting]
        if a["outcome"] == "already_there":
            continue
        if (
            home is not None
            and np.linalg.norm(np.array(a["target"][:3]) - home) < NOISE
            and a["gripper_open"]
        ):
            continue  # the start-noise move
        if opened_at is None or i < opened_at:
            break  # the acting hand's first real move, before the drawer is open
        break
    else:
        i = None
    held_handle = any(st[stab]["held"] == "drawer_top" for st in trace)
    if not held_handle and (i is None or opened_at is None or i >= opened_at):
        return "stabilizing hand never holds the handle"
    if i is not None and (opened_at is None or i < opened_at):
        return "acting hand leaves before the drawer is open"
    if opened_at is None:
        return "holds the handle, the drawer is not opened 10 cm"
    if i is None:
        return "drawer open, the acting hand never moves"
    held = [st[acting]["held"] == "item" for st in trace]
    if not any(held):
        return "acting hand never holds the item"
    if held[-1]:
        return "holds the item, never lets go"
    return "lets go of the item outside the drawer"


def eval_dirs(arg: str) -> list[Path]:
    p = Path(arg)
    if (p / "episodes.jsonl").exists():
        return [p]
    return sorted(d for d in p.glob("eval_put_item_in_drawer_seed*") if d.name.rsplit("seed", 1)[1].isdigit())


def main() -> None:
    total: collections.Counter = collections.Counter()
    n = 0
    for arg in sys.argv[1:]:
        c: collections.Counter = collections.Counter()
        for d in eval_dirs(arg):
            for line in (d / "episodes.jsonl").open():
                ep = json.loads(line)
                if "objects" not in ep["trace"][0]:
                    sys.exit(f"{d}: its trace has no object positions (evaluated before this session)")
                c[stage(ep)] += 1
        k = sum(c.values())
        n += k
        total.update(c)
        print(f"{arg}: {k} episodes; " + ", ".join(f"{s}: {c[s]}" for s in STAGES if c[s]))
    print(f"all: {n} episodes")
    for s in STAGES:
        print(f"  {s}: {total[s]}")


if __name__ == "__main__":
    main()
