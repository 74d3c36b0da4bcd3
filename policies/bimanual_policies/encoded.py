"""Expert demos through the policies' action encoding: ``bimanual encoded-demos``.

A policy can only send a hand to the centre of a voxel of the episode's crop (1.6 cm at 50^3 over
0.8 m) with its rotation in 5-degree Euler bins, while the scripted expert sends it anywhere. So
after a right move the scene a policy sees is up to half a voxel off every state its demos show:
a cube gripped 8 mm off its centre, say, where every demo grips it centred. The networks, trained
on 10 demos, read such a state as an earlier stage (hand_over_item: the giving hand, having
gripped the cube at a voxel centre, re-sends its grasp pose instead of lifting, in every
validation episode; with the expert's own grasp pose, the same network lifts).

Recorded with ``expert_through_encoding``, every moving arm's target goes through that encoding
first (``quantize_action``, what ``bimanual eval --run expert-quantized`` measures as the
encoding's ceiling): the demos then show the states that right moves of a policy reach. A
deviation from PerAct / VoxAct-B, whose demos come from the unquantized expert; the file says so
(its ``expert`` attribute is ``encoded-<voxels>``) and so does every run trained on it
(``run.json``, ``demo_expert``).
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from typing import Any

import numpy as np

from bimanual import _native
from bimanual_policies import labels

ARMS: tuple[str, ...] = tuple(_native.ARMS)
_ARM_ACTION = int(_native.ARM_ACTION_DIM)


def expert_name(voxel_size: int) -> str:
    """The ``expert`` attribute of demos recorded through the encoding at ``voxel_size``."""
    return f"encoded-{int(voxel_size)}"


def quantize_action(action: np.ndarray, info: dict[str, Any], voxel_size: int) -> np.ndarray:
    """``action`` (18,) with each arm whose target is not its current pose put through the label
    encoding: the centre of its voxel of ``info["voxel_bounds"]`` at ``voxel_size`` and the
    rotation's nearest Euler bins. A held arm (target = its pose) and a target outside the crop
    (no voxel to label) keep their position; the gripper and collision entries are unchanged."""
    out = np.array(action, dtype=np.float64)
    if out.shape != (len(ARMS) * _ARM_ACTION,):
        raise ValueError(f"action has shape {out.shape}, expected ({len(ARMS) * _ARM_ACTION},)")
    bounds = np.asarray(info["voxel_bounds"], dtype=np.float64)
    for k, arm in enumerate(ARMS):
        part = out[k * _ARM_ACTION : (k + 1) * _ARM_ACTION]
        here = np.asarray(info["ee_pose"][arm], dtype=np.float64)
        held = (
            np.allclose(part[:3], here[:3], atol=1e-6)
            and labels.rotation_angle_between(part[3:7], here[3:7]) < 1e-3
        )
        if held:
            continue
        idx = labels.voxel_index(part[:3], bounds, voxel_size)
        if idx is not None:
            part[:3] = labels.voxel_centre(idx, bounds, voxel_size)
        part[3:7] = labels.bins_to_quaternion(labels.quaternion_to_bins(part[3:7]))
    return out.astype(np.float32)


def crop_bounds(env) -> np.ndarray:
    """(2, 3) the episode's crop (``Sim.crop()``: the centre and half-width the voxel
    observation and the demo file use), also where the env builds no voxels."""
    centre, half_width = env.unwrapped.sim.crop()
    c = np.asarray(centre, dtype=np.float64)
    return np.stack([c - float(half_width), c + float(half_width)])


def expert_through_encoding(voxel_size: int = 50) -> Callable[[Any], np.ndarray | None]:
    """A recording policy (``bimanual.demos.record_dataset``'s ``policy``): the scripted expert's
    next action through ``quantize_action``; None when the expert has no further step."""
    if voxel_size <= 0:
        raise ValueError(f"voxel_size must be positive, got {voxel_size}")

    def policy(env) -> np.ndarray | None:
        u = env.unwrapped
        a = u.expert_action()
        if a is None:
            return None
        info = u.current_info()
        info["voxel_bounds"] = crop_bounds(env)
        return quantize_action(a, info, voxel_size)

    return policy


def add_encoded_demos_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--task", required=True)
    p.add_argument("--episodes", type=int, default=10)
    p.add_argument("--seed", type=int, default=0, help="first seed (failed seeds are skipped)")
    p.add_argument("--out", required=True, help="dataset file; an existing one made the same way is resumed")
    p.add_argument("--voxel-size", type=int, default=50, help="the encoding's grid (default 50)")
    p.add_argument("--record-every", type=int, default=12, help="physics steps per frame")
    p.add_argument("--max-consecutive-failures", type=int, default=10)
    p.add_argument("--commit-every", type=int, default=10, help="demos per atomic commit")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument(
        "--shard", default=None, help="I/N: record shard I of N of the dataset (seeds seed+I, seed+I+N, ...)"
    )


def encoded_demos_command(args: argparse.Namespace) -> int:
    """``bimanual encoded-demos``: ``bimanual demos`` with the expert's targets through the encoding."""
    from bimanual.demos.record import demos_command

    return demos_command(
        args, policy=expert_through_encoding(args.voxel_size), expert=expert_name(args.voxel_size)
    )
