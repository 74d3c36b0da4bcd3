"""Session 2026-12-24 (fifth): a counterfactual test of open_drawer's press diagnosis. Each test
episode that pulled the drawer 6 cm and failed (`s7_drawer_stages.py`) is replayed from its trace
with the stabilizing hand's closed-gripper targets lowered by DZ (the acting hand's targets and
everything else unchanged; open loop, so the acting hand does not react), and the share that then
succeed is printed; the successful episodes are replayed the same way as a control.

    python runs/exp/s7_drawer_press.py DZ_CM RUN [RUN ...]
"""

from __future__ import annotations

import collections
import copy
import sys
from pathlib import Path

from bimanual._native import Sim

sys.path.insert(0, str(Path(__file__).parent))
from s7_drawer_replay import action  # noqa: E402
from s7_drawer_stages import episodes, stage  # noqa: E402


def replay(sim: Sim, ep: dict, dz: float) -> bool:
    stab = "right" if ep["acting_arm"] == "left" else "left"
    sim.reset(ep["seed"], ep["acting_arm"])
    for row in ep["trace"]:
        row = copy.deepcopy(row)
        if not row[stab]["gripper_open"]:
            row[stab]["target"][2] -= dz
        sim.step(action(row))
        if sim.success:
            return True
    return False


def main() -> None:
    dz = float(sys.argv[1]) / 100
    sim = Sim("open_drawer")
    for run in sys.argv[2:]:
        c: collections.Counter[str] = collections.Counter()
        for ep in episodes(run):
            kind = "success" if ep["success"] else stage(ep).split(" (")[0]
            if kind not in ("success", "pulled >= 6 cm, not open or not held"):
                continue
            c[(kind, replay(sim, ep, dz))] += 1
        print(run, f"stabilizing closed-hand targets {100 * dz:+.1f} cm lower:")
        for kind in ("pulled >= 6 cm, not open or not held", "success"):
            n = c[(kind, True)] + c[(kind, False)]
            print(f"  {kind}: {c[(kind, True)]}/{n} succeed")


if __name__ == "__main__":
    main()
