"""Session 2026-12-24 (sixth): how well the offset head places a target within its voxel on
held-out demos, per axis: the mean |predicted - label| offset (voxel units, teacher-forced at the
label's voxel) against sending the arm to the voxel's centre (|label|), per role; and for the
stabilizing hand's closed-gripper moves (open_drawer: the rest on the cabinet top) the z error alone.

    python runs/exp/s8_offset_axes.py RUN [STEP] [DATA]
"""

import sys

import numpy as np
import torch

from bimanual_policies.data import ROLES, KeyframeDataset
from bimanual_policies.policy import BimanualPolicy
from bimanual_policies.saliency import make_saliency
from bimanual_policies.train import forward

run = sys.argv[1]
step = int(sys.argv[2]) if len(sys.argv) > 2 else None
data = sys.argv[3] if len(sys.argv) > 3 else "data/open_drawer_val5.h5"
policy = BimanualPolicy.load(run, step)
cfg = policy.cfg
assert cfg.model.translation_offset, "not a run with the offset head"
sal = make_saliency(
    cfg.saliency, cfg.attention_heads, cfg.dinov2, cfg.attention_input_size, cfg.attention_precision
)
for role in ROLES:
    ds = KeyframeDataset(data, role, cfg, policy.language, sal, augment=False)
    pred, lab, closed = [], [], []
    with torch.no_grad():
        for i in range(len(ds)):
            if ds.samples[i].stay:
                continue
            b = {k: v[None] for k, v in ds[i].items()}
            out = forward(policy.models[role], b, teacher=True)
            pred.append(out.offset[0].numpy())
            lab.append(b["offset"][0].numpy())
            closed.append(int(b["gripper"][0]) == 0)
    p, y, c = np.array(pred), np.array(lab), np.array(closed)
    err, zero = np.abs(p - y).mean(0), np.abs(y).mean(0)
    print(f"{role}: {len(p)} moves; |error| x y z {np.round(err, 3)}, the centre's {np.round(zero, 3)}")
    if c.any():
        print(
            f"  closed-gripper moves ({c.sum()}): z |error| {np.abs(p[c, 2] - y[c, 2]).mean():.3f}"
            f" against the centre's {np.abs(y[c, 2]).mean():.3f}"
        )
