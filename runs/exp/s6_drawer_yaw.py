"""Session 2026-12-24 (fourth): open_drawer's acting hand, on the 5 held-out demos (seeds
43000-43004): the rotation its network predicts (heads at the predicted voxel, as when acting)
against the label, for the handle moves (every sample whose label is not the first move to the
rest pose above the cabinet). Prints per demo the label's and the predicted yaws, and the share
of samples within 10 degrees.

    python runs/exp/s6_drawer_yaw.py RUN ACTING_STEP [VAL_DATA]
"""

from __future__ import annotations

import sys

import numpy as np
import torch

from bimanual_policies import labels
from bimanual_policies.data import KeyframeDataset, collate
from bimanual_policies.policy import BimanualPolicy
from bimanual_policies.saliency import make_saliency
from bimanual_policies.train import forward


def main() -> None:
    run, step = sys.argv[1], int(sys.argv[2])
    val = sys.argv[3] if len(sys.argv) > 3 else "data/open_drawer_val5.h5"
    torch.set_num_threads(1)
    policy = BimanualPolicy.load(run, acting_step=step)
    ds = KeyframeDataset(val, "acting", policy.cfg, policy.language, make_saliency(policy.cfg.saliency))
    net = policy.models["acting"].eval()
    per_demo: dict[int, list[tuple[float, float, float]]] = {}
    for i, s in enumerate(ds.samples):
        b = collate([ds[(i, None)]])
        with torch.no_grad():
            out = forward(net, b, teacher=False)
        qp = labels.bins_to_quaternion(out.rotation.argmax(-1)[0].numpy())
        ql = labels.bins_to_quaternion(b["rotation"][0].numpy())
        el = labels.quaternion_to_euler(ql)
        if abs(abs(el[0]) - 180) < 1:  # the first move: to the rest pose above the cabinet
            continue
        ep = labels.quaternion_to_euler(qp)
        per_demo.setdefault(s.demo, []).append((el[2], ep[2], labels.grasp_angle_between(qp, ql)))
    within, n = 0, 0
    for d, rows in sorted(per_demo.items()):
        errs = np.array([r[2] for r in rows])
        within, n = within + int((errs <= 10).sum()), n + len(errs)
        preds = sorted({round(r[1]) for r in rows})
        med = np.median(errs)
        print(f"demo {d}: label yaw {round(rows[0][0])}, predicted yaws {preds}, median error {med:.0f} deg")
    print(f"{run} acting step {step}: {within}/{n} handle-move samples within 10 deg")


if __name__ == "__main__":
    main()
