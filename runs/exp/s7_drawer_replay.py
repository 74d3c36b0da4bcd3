"""Session 2026-12-24 (fifth): open_drawer's failed test episodes replayed from their traces (the
same actions on the same seeds; the simulator is deterministic), to say what the episodes that
pull do: the furthest the bottom drawer opened (success needs 7 cm), whether the acting hand ever
held the drawer, and how far the cabinet slid.

    python runs/exp/s7_drawer_replay.py RUN [RUN ...]
"""

from __future__ import annotations

import collections
import sys
from pathlib import Path

import numpy as np

from bimanual._native import Sim

sys.path.insert(0, str(Path(__file__).parent))
from s7_drawer_stages import episodes, stage  # noqa: E402


def action(row: dict) -> np.ndarray:
    return np.concatenate(
        [
            [*row[a]["target"], float(row[a]["gripper_open"]), float(row[a]["ignore_collisions"])]
            for a in ("left", "right")
        ]
    )


def replay(sim: Sim, ep: dict) -> tuple[float, bool, float]:
    sim.reset(ep["seed"], ep["acting_arm"])
    d0 = sim.object_poses()["drawer_bottom"][:3].copy()
    c0 = sim.object_poses()["cabinet"][:3].copy()
    opened, held, slid = 0.0, False, 0.0
    for row in ep["trace"]:
        sim.step(action(row))
        p = sim.object_poses()
        opened = max(opened, float(np.linalg.norm(p["drawer_bottom"][:3] - d0 - (p["cabinet"][:3] - c0))))
        slid = max(slid, float(np.linalg.norm(p["cabinet"][:2] - c0[:2])))
        held |= sim.held_object(ep["acting_arm"]) == "drawer_bottom"
    return opened, held, slid


def main() -> None:
    sim = Sim("open_drawer")
    for run in sys.argv[1:]:
        c: collections.Counter[str] = collections.Counter()
        for ep in episodes(run):
            if ep["success"] or not stage(ep).startswith("pulled"):
                continue
            opened, held, slid = replay(sim, ep)
            kind = (
                ("held the drawer" if held else "never held the drawer")
                + (
                    ", opened >= 7 cm"
                    if opened >= 0.07
                    else f", opened {100 * opened:.0f} cm"
                    if opened >= 0.02
                    else ", opened < 2 cm"
                )
                + (", cabinet slid >= 2 cm" if slid >= 0.02 else "")
            )
            c[kind] += 1
        print(run, sum(c.values()), "pulled-and-failed episodes")
        for k, v in c.most_common():
            print(f"  {v:3d}  {k}")


if __name__ == "__main__":
    main()
