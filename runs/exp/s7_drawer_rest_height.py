"""Session 2026-12-24 (fifth): open_drawer's stabilizing rest height in closed loop. For every
successful test episode and every one that pulled 6 cm and failed (`s7_drawer_stages.py`), the
stabilizing hand's last closed-gripper target z minus the TCP z where the scripted expert's hand
rests in the same episode (cm); a fifth of the successes are also replayed from their traces to
check that a replay reproduces the episode.

    python runs/exp/s7_drawer_rest_height.py RUN [RUN ...]   # also draws docs/figures/drawer_rest_height.png
"""

import collections
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from s7_drawer_replay import action  # noqa: E402
from s7_drawer_stages import episodes, stage  # noqa: E402

from bimanual._native import Sim  # noqa: E402

FIGURE = Path("docs/figures/drawer_rest_height.png")


def rest_heights(sim: Sim, run: str) -> tuple[list[float], list[float], collections.Counter]:
    """(successes' heights, pulled-and-failed heights, replay check) for one run, cm."""
    ok: list[float] = []
    bad: list[float] = []
    chk: collections.Counter = collections.Counter()
    for i, ep in enumerate(episodes(run)):
        if ep["success"] and i % 5 == 0:  # a replay reproduces the episode?
            sim.reset(ep["seed"], ep["acting_arm"])
            for row in ep["trace"]:
                sim.step(action(row))
                if sim.success:
                    break
            chk[sim.success] += 1
        if not (ep["success"] or stage(ep).startswith("pulled")):
            continue
        stab = "right" if ep["acting_arm"] == "left" else "left"
        sim.reset(ep["seed"], ep["acting_arm"])
        while (a := sim.expert_action()) is not None:
            sim.step(a)
            if sim.success:
                break
        expert_z = sim.tcp_pose(stab)[2]
        # the policy's stabilizing moves with the gripper closed (not holds)
        pz = [
            r[stab]["target"][2]
            for r in ep["trace"]
            if r[stab]["outcome"] != "already_there" and not r[stab]["gripper_open"]
        ]
        if pz:
            (ok if ep["success"] else bad).append(100 * (pz[-1] - expert_z))
    return ok, bad, chk


def main() -> None:
    sim = Sim("open_drawer")
    all_ok: list[float] = []
    all_bad: list[float] = []
    for run in sys.argv[1:]:
        ok, bad, chk = rest_heights(sim, run)
        all_ok += ok
        all_bad += bad
        print(run, "replayed successes that succeed again:", dict(chk))
        for name, d in (("success", ok), ("pulled, failed", bad)):
            q = np.percentile(d, [25, 50, 75])
            print(
                f"  {name}: {len(d)} episodes, last closed stabilizing target z less the expert's "
                f"resting TCP z: median {q[1]:+.1f} cm (quartiles {q[0]:+.1f}, {q[2]:+.1f})"
            )
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.2))
    bins = np.arange(-3.0, 4.01, 0.4)
    ax.hist(np.clip(all_ok, -3, 4), bins=bins, alpha=0.6, label=f"successes ({len(all_ok)})")
    ax.hist(np.clip(all_bad, -3, 4), bins=bins, alpha=0.6, label=f"pulled, failed ({len(all_bad)})")
    ax.axvline(0, color="k", lw=0.8)
    ax.set_xlabel("stabilizing rest target z less the expert's resting TCP z (cm; clipped to [-3, 4])")
    ax.set_ylabel("episodes")
    ax.set_title(f"open_drawer, {len(sys.argv) - 1} runs: the rest's height (voxel: 1.6 cm)", fontsize=10)
    ax.legend(fontsize=8)
    fig.tight_layout()
    FIGURE.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(FIGURE, dpi=110)
    print("wrote", FIGURE)


if __name__ == "__main__":
    main()
