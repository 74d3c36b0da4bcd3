"""Why a policy fails: its translation Q-map against the expert's next keyframe, on held-out demos.

    bimanual qmap --run results/open_drawer/none --data data/open_drawer_val5.h5 --out qmap.png

For each role, a few un-augmented start frames of the held-out demos: the scene's occupied voxels
(grey) seen from above and from the side, the network's translation distribution (softmax of the
Q-map, max over the hidden axis) in colour, the expert's next keyframe voxel (a white cross) and the
argmax (a red circle). It also prints, over every held-out sample, how far the argmax lies from
the expert's voxel (median and the share within 3 voxels), the rotation error (degrees), and how
often the gripper and the collision flag are right: the numbers that say which head limits the success rate.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np
import torch

from bimanual_policies import labels
from bimanual_policies.data import ROLES, KeyframeDataset
from bimanual_policies.model import predicts_stay
from bimanual_policies.policy import BimanualPolicy
from bimanual_policies.saliency import make_saliency
from bimanual_policies.train import forward


def held_out_accuracy(policy: BimanualPolicy, data: str | Path) -> tuple[dict[str, Any], dict[str, list]]:
    """Per role: translation error (voxels) and head accuracies of the policy's checkpoints on every
    un-augmented sample of ``data``; also the per-sample arrays the figure draws."""
    cfg = policy.cfg
    language = policy.language
    sal = make_saliency(
        cfg.saliency, cfg.attention_heads, cfg.dinov2, cfg.attention_input_size, cfg.attention_precision
    )
    stats: dict[str, Any] = {}
    shown: dict[str, list] = {}
    for role in ROLES:
        ds = KeyframeDataset(data, role, cfg, language, sal, augment=False)
        err, rot, rot_deg, grasp_deg, grip, coll, items, per_sample = [], [], [], [], [], [], [], []
        stays: list[tuple[bool, bool]] = []  # (label, predicted) with the stay class
        with torch.no_grad():
            for i in range(len(ds)):
                b = {k: v[None] for k, v in ds[i].items()}
                out = forward(policy.models[role], b, teacher=False)
                q = out.translation[0]
                s = q.shape[-1]
                arg = np.unravel_index(int(q.reshape(-1).argmax()), (s, s, s))
                smp = ds.samples[i]
                pred_stay = bool(predicts_stay(out)[0])
                row = {
                    "seed": ds.demos[smp.demo].seed,
                    "acting_arm": ds.demos[smp.demo].acting_arm,
                    "frame": smp.frame,
                    "keyframe_number": smp.keyframe_number,
                }
                if "stay" in b:
                    stays.append((smp.stay, pred_stay))
                    row.update(stay_label=smp.stay, stay_predicted=pred_stay)
                if smp.stay:  # a hold: no voxel or pose to compare; only whether it stays
                    err.append(0.0 if pred_stay else float(s))
                    per_sample.append({**row, "translation_error_voxels": err[-1]})
                    continue
                label = b["translation"][0].numpy()
                err.append(float(s) if pred_stay else float(np.abs(np.asarray(arg) - label).max()))
                pred_bins = out.rotation[0].argmax(-1).numpy()
                rot.append(bool((pred_bins == b["rotation"][0].numpy()).all()))
                pred_q = labels.bins_to_quaternion(pred_bins)
                label_q = labels.bins_to_quaternion(b["rotation"][0].numpy())
                rot_deg.append(labels.rotation_angle_between(pred_q, label_q))
                grasp_deg.append(labels.grasp_angle_between(pred_q, label_q))
                grip.append(bool(out.gripper[0].argmax() == b["gripper"][0]))
                coll.append(bool(out.collision[0].argmax() == b["collision"][0]))
                prob = torch.softmax(q.reshape(-1), 0).reshape(q.shape).numpy()
                items.append((b["voxels"][0, -1].numpy() > 0, prob, label, np.asarray(arg)))
                per_sample.append(
                    {
                        **row,
                        "label_voxel": [int(v) for v in label],
                        "argmax_voxel": [int(v) for v in arg],
                        "translation_error_voxels": err[-1],
                        "rotation_error_deg": round(float(rot_deg[-1]), 2),
                        "rotation_error_up_to_flip_deg": round(float(grasp_deg[-1]), 2),
                        "label_rotation_bins": [int(v) for v in b["rotation"][0].numpy()],
                        "predicted_rotation_bins": [int(v) for v in pred_bins],
                        "gripper_correct": grip[-1],
                        "collision_correct": coll[-1],
                        "q_max": float(prob.max()),
                    }
                )
        e = np.asarray(err)
        # The episode's first call (the start frame): every test episode begins there, and a
        # wrong first move ends it, while the median is dominated by the many holding samples.
        first = np.asarray([x["translation_error_voxels"] for x in per_sample if x["frame"] == 0])
        stats[role] = {
            "samples": len(e),
            "translation_error_median_voxels": float(np.median(e)),
            "translation_within_3_voxels": float((e <= 3).mean()),
            "rotation_all_bins": float(np.mean(rot)),
            "rotation_error_median_deg": float(np.median(rot_deg)),
            "rotation_within_10_deg": float((np.asarray(rot_deg) <= 10).mean()),
            # the same, counting the gripper turned 180 deg about its approach axis (fingers
            # swapped) as the same grasp: the experts pick one of the two by reachability
            "rotation_up_to_flip_error_median_deg": float(np.median(grasp_deg)),
            "rotation_up_to_flip_within_10_deg": float((np.asarray(grasp_deg) <= 10).mean()),
            "gripper": float(np.mean(grip)),
            "collision": float(np.mean(coll)),
            "start_frame_samples": len(first),
            "start_frame_translation_error_median_voxels": float(np.median(first)) if len(first) else None,
            "start_frame_translation_within_3_voxels": float((first <= 3).mean()) if len(first) else None,
            "per_sample": per_sample,
        }
        if stays:  # the stay class: how often it is predicted exactly where the labels have it
            st = np.asarray(stays)
            stats[role].update(
                stay_samples=int(st[:, 0].sum()),
                stay_accuracy=float((st[:, 0] == st[:, 1]).mean()),
                stay_recall=float(st[st[:, 0], 1].mean()) if st[:, 0].any() else None,
                stay_false_alarms=int((~st[:, 0] & st[:, 1]).sum()),
            )
        shown[role] = items
    return stats, shown


def qmap_figure(shown: dict[str, list], title: str, per_role: int = 4):
    from matplotlib.figure import Figure  # the object API: no pyplot, no global backend

    fig = Figure(figsize=(3.0 * per_role, 6.2 * len(ROLES)))
    axes = fig.subplots(2 * len(ROLES), per_role, squeeze=False)
    for r, role in enumerate(ROLES):
        items = shown[role]
        pick = np.linspace(0, len(items) - 1, min(per_role, len(items))).astype(int) if items else []
        for c in range(per_role):
            for v, (axis, name) in enumerate(((2, "top (x-y)"), (1, "side (x-z)"))):
                ax = axes[2 * r + v, c]
                ax.set_xticks([])
                ax.set_yticks([])
                if c >= len(pick):
                    ax.axis("off")
                    continue
                occ, prob, label, arg = items[pick[c]]
                keep = [i for i in range(3) if i != axis]
                ax.imshow(occ.max(axis=axis).T, origin="lower", cmap="Greys", alpha=0.35)
                p = prob.max(axis=axis).T
                ax.imshow(np.ma.masked_less(p, p.max() * 0.02), origin="lower", cmap="magma", alpha=0.85)
                ax.plot(*label[keep], "wx", ms=10, mew=2.5)
                ax.plot(*arg[keep], "o", mfc="none", mec="red", ms=10, mew=2)
                err = int(np.abs(arg - label).max())
                ax.set_title(f"{role} #{pick[c]} {name}\nerror {err} voxels", fontsize=8)
    fig.suptitle(title + "\nwhite x: expert keyframe voxel, red o: argmax, colour: softmax(Q)", fontsize=9)
    fig.tight_layout()
    return fig


def add_qmap_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--run", required=True, help="training run or exported results folder")
    p.add_argument("--data", required=True, help="held-out demos (HDF5)")
    p.add_argument("--out", required=True, help="PNG to write (the numbers go beside it as JSON)")
    p.add_argument("--per-role", type=int, default=4, help="samples drawn per role")


def qmap_command(args: argparse.Namespace) -> int:
    try:
        policy = BimanualPolicy.load(args.run)
        stats, shown = held_out_accuracy(policy, args.data)
    except (ValueError, FileNotFoundError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    title = f"{args.run} on {Path(args.data).name} (saliency {policy.cfg.saliency}, steps {policy.steps})"
    qmap_figure(shown, title, args.per_role).savefig(out, dpi=90)
    out.with_suffix(".json").write_text(json.dumps(stats, indent=2) + "\n")
    for role, s in stats.items():
        print(
            f"{role}: {s['samples']} held-out samples, translation error median "
            f"{s['translation_error_median_voxels']:.1f} voxels, within 3 voxels "
            f"{100 * s['translation_within_3_voxels']:.0f} %, rotation error median "
            f"{s['rotation_error_median_deg']:.0f} deg "
            f"(within 10 deg {100 * s['rotation_within_10_deg']:.0f} %; up to the fingers' flip "
            f"{s['rotation_up_to_flip_error_median_deg']:.0f} deg, "
            f"{100 * s['rotation_up_to_flip_within_10_deg']:.0f} %), "
            f"gripper {100 * s['gripper']:.0f} %, collision {100 * s['collision']:.0f} %"
        )
        if s["start_frame_samples"]:
            print(
                f"  {role} at the start frame (the episode's first call): {s['start_frame_samples']} "
                f"samples, translation error median {s['start_frame_translation_error_median_voxels']:.1f} "
                f"voxels, within 3 voxels {100 * s['start_frame_translation_within_3_voxels']:.0f} %"
            )
        if "stay_samples" in s:
            recall = "-" if s["stay_recall"] is None else f"{100 * s['stay_recall']:.0f} %"
            print(
                f"  {role} stay class: {s['stay_samples']} hold samples, predicted at {recall} of them, "
                f"{s['stay_false_alarms']} false stays; right at {100 * s['stay_accuracy']:.0f} % of samples"
            )
    print(f"figure {out}")
    return 0
