"""Session 2026-12-24 (sixth): open_drawer's test episodes by the stage where they end
(`s7_drawer_stages.stage`), pooled over training seeds 0-2, per configuration, as a stacked bar.

    python runs/exp/s8_stage_figure.py OUT.png LABEL=RUN_PREFIX [LABEL=RUN_PREFIX ...]
    # RUN_PREFIX/seed0, seed1, seed2 are read
"""

import collections
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

sys.path.insert(0, str(Path(__file__).parent))
from s7_drawer_stages import episodes, stage  # noqa: E402

STAGES = [
    "success",
    "acting hand never closes",
    "closed, no 6 cm pull",
    "pulled >= 6 cm, not open or not held",
]


def main() -> None:
    out, specs = Path(sys.argv[1]), [a.split("=", 1) for a in sys.argv[2:]]
    rows = []
    for label, prefix in specs:
        c: collections.Counter[str] = collections.Counter()
        for k in range(3):
            for ep in episodes(f"{prefix}/seed{k}"):
                c[stage(ep).split(" (")[0]] += 1
        rows.append((label, c))
        print(label, sum(c.values()), {s: c[s] for s in STAGES})
    fig, ax = plt.subplots(figsize=(7.0, 1.0 + 0.5 * len(rows)))
    colors = ["#4c9a5a", "#c9a227", "#d9822b", "#b5443a"]
    for i, (_label, c) in enumerate(rows):
        left = 0
        for s, col in zip(STAGES, colors, strict=True):
            ax.barh(i, c[s], left=left, color=col, label=s if i == 0 else None)
            if c[s]:
                ax.text(left + c[s] / 2, i, str(c[s]), ha="center", va="center", fontsize=8, color="white")
            left += c[s]
    ax.set_yticks(range(len(rows)), [r[0] for r in rows], fontsize=8)
    ax.invert_yaxis()
    ax.set_xlabel("test episodes (seeds 88-91, 3 training seeds)")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.set_title("open_drawer: where the episodes end", fontsize=9)
    fig.savefig(out, dpi=130, bbox_inches="tight")


if __name__ == "__main__":
    main()
