"""Held-out probe: does a network re-send its own pose where the label moves on?

For each role of RUN (its chosen checkpoints), every validation sample of VAL_DATA is predicted as
when acting (the heads at the predicted voxel), and sorted by its start frame:
  keyframe-start: the start frame is one of the role's keyframes (the hand has just arrived, or
                  its gripper has just changed in place), the label is the next keyframe;
  approach:       a demo-augmentation frame on the way to the label.
and by whether the label moves the hand (> 2 voxels L-inf from the hand's voxel at the start).
Per group: samples, translation within 1 voxel of the label, and "re-send": the predicted voxel
within 1 voxel of the hand's own voxel while the label is more than 2 away.

    python runs/exp/s16_transition_probe.py RUN VAL_DATA
"""

from __future__ import annotations

import json
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np
import torch

from bimanual_policies import checkpoint as ckpt
from bimanual_policies import labels
from bimanual_policies.config import TrainConfig
from bimanual_policies.data import ROLES, KeyframeDataset, collate
from bimanual_policies.language import encoder_from_state
from bimanual_policies.saliency import make_saliency
from bimanual_policies.train import build_models, forward

ARMS = ("left", "right")


def main(run: Path, val: Path, verbose: bool = False) -> None:
    cfg = TrainConfig.load(run / "config.json")
    language = encoder_from_state(json.loads((run / "language.json").read_text()))
    sal = make_saliency(cfg.saliency, cfg.attention_heads, cfg.dinov2, cfg.attention_input_size, cfg.attention_precision)
    models = build_models(cfg, language.dim)
    steps = ckpt.default_steps(run)
    for role, m in models.items():
        ckpt.load_weights(ckpt.step_dir(run, steps[role]) / f"{role}.safetensors", m)
        m.eval()
    print(f"{run} steps {steps}")
    for role in ROLES:
        ds = KeyframeDataset(val, role, cfg, language, sal, augment=False)
        stats: dict[str, list[int]] = defaultdict(lambda: [0, 0, 0])
        errs: dict[str, list[np.ndarray]] = {}
        label_frames = {(x.demo, x.keyframe) for x in ds.samples}
        for i, s in enumerate(ds.samples):
            if s.stay:
                continue
            item = ds[(i, None)]
            b = collate([item])
            with torch.no_grad():
                out = forward(models[role], b, teacher=False)
            pred = labels.unflat_voxel(int(out.translation[0].reshape(-1).argmax()), ds.size)
            lab = item["translation"].numpy()
            demo = ds.demos[s.demo]
            a = ARMS.index(s.arm)
            hand = labels.voxel_index(demo.frames["tcp_pose"][s.frame, a, :3], demo.bounds, ds.size)
            at_kf = (s.demo, s.frame) in label_frames or s.frame == 0
            start_kind = "keyframe-start" if at_kf else "approach"
            if hand is None:
                moves = "hand outside crop"
                dist_hand = 99
            else:
                moves = "label moves" if np.abs(lab - hand).max() > 2 else "label in place"
                dist_hand = int(np.abs(pred - hand).max())
            errs.setdefault(f"{start_kind:14s} {moves}", []).append(pred - lab)
            if verbose and role == "acting" and moves == "label moves":
                print(f"      demo {s.demo} {s.arm} frame {s.frame}->{s.keyframe} {start_kind}: err {pred - lab} label {lab}")
            g = stats[f"{start_kind:14s} {moves}"]
            g[0] += 1
            g[1] += int(np.abs(pred - lab).max() <= 1)
            g[2] += int(moves == "label moves" and dist_hand <= 1)
        print(f"  {role}:")
        for k in sorted(stats):
            n, ok, resend = stats[k]
            print(f"    {k}: {n} samples, within 1 voxel {ok} ({ok / n:.0%}), re-sends own pose {resend}")
            e = np.array(errs[k])
            linf = np.abs(e).max(1)
            print(
                f"      L-inf error voxels: median {np.median(linf):.0f}, <=3 {np.mean(linf <= 3):.0%};"
                f" mean error xyz {e.mean(0).round(1)}; |err| per axis {np.abs(e).mean(0).round(1)}"
            )


if __name__ == "__main__":
    main(Path(sys.argv[1]), Path(sys.argv[2]), "-v" in sys.argv[3:])
