"""The seed paper's numbers ("Large Pre-Trained Models for Bimanual Manipulation in 3D"), the one
copy every table of this package reads: success rates (%) on the test episodes of seed 88."""

from __future__ import annotations

#: Table 1, per demos (10, 100) and column: VoxAct-B, and VoxAct-B + DINOv2 attention (one head).
TABLE1: dict[int, dict[str, dict[str, float]]] = {
    10: {
        "voxact_b": {
            "open_jar": 40.0,
            "open_drawer": 73.6,
            "put_item_in_drawer": 39.2,
            "hand_over_item": 19.2,
        },
        "attention": {
            "open_jar": 55.8,
            "open_drawer": 81.6,
            "put_item_in_drawer": 51.2,
            "hand_over_item": 20.8,
        },
    },
    100: {
        "voxact_b": {
            "open_jar": 59.2,
            "open_drawer": 72.8,
            "put_item_in_drawer": 49.6,
            "hand_over_item": 14.4,
        },
        "attention": {
            "open_jar": 60.4,
            "open_drawer": 87.2,
            "put_item_in_drawer": 55.2,
            "hand_over_item": 22.4,
        },
    },
}

#: Table 2, open_jar with 10 demos per number of DINOv2 attention heads. Its 0-head entry is 40.8
#: where Table 1 gives VoxAct-B 40.0 (the paper's own two runs).
OPEN_JAR_HEADS: dict[int, float] = {0: 40.8, 1: 55.8, 3: 64.4, 5: 69.8}
