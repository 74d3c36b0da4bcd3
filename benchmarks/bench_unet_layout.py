"""The ``cpu`` U-Net's training step (one role, forward + backward + AdamW, random sparse input as
the env's grids: ~3 % of the voxels occupied) in each activation layout and precision, the
variants alternating step by step in one process, so a machine whose speed drifts affects them
alike (a benchmark, not a test). ``ModelConfig.unet_memory_format`` ``auto`` takes channels-last
in float32 and contiguous under bfloat16 autocast from these figures.

    python benchmarks/bench_unet_layout.py [--steps 30] [--batch 8]
    ONEDNN_MAX_CPU_ISA=AVX2 ATEN_CPU_CAPABILITY=avx2 python benchmarks/bench_unet_layout.py --float32-only
        # as on an AVX2-only CPU (an emulation: oneDNN's and ATen's kernels capped at AVX2)
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import time

import torch

from bimanual import _native
from bimanual_policies.config import get_config
from bimanual_policies.model import build_model, policy_loss, random_batch
from bimanual_policies.train import _float32, forward


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", default="cpu")
    ap.add_argument("--steps", type=int, default=30, help="timed steps per variant")
    ap.add_argument("--batch", type=int, default=8)
    ap.add_argument("--float32-only", action="store_true", help="leave out the bfloat16 variants")
    args = ap.parse_args()
    channels = _native.VOXEL_BASE_CHANNELS
    dtypes = [torch.float32] if args.float32_only else [torch.float32, torch.bfloat16]
    variants = {}
    for dtype in dtypes:
        for fmt in ("contiguous", "channels_last"):
            torch.manual_seed(0)
            cfg = dataclasses.replace(get_config(args.config).model, unet_memory_format=fmt)
            net = build_model(cfg, channels, 64)
            b = random_batch(cfg, channels, 64, batch=args.batch)
            g = torch.Generator().manual_seed(1)
            occupied = torch.rand(args.batch, *b["voxels"].shape[2:], generator=g) < 0.03
            b["voxels"] = b["voxels"] * occupied[:, None]
            b["voxels"][:, net.occupancy] = occupied.float()
            label = f"{str(dtype).removeprefix('torch.')}, {fmt}"
            variants[label] = (net, b, torch.optim.AdamW(net.parameters(), 1e-3), dtype, [])

    def step(net, b, opt, dtype) -> None:
        opt.zero_grad(set_to_none=True)
        with torch.autocast("cpu", dtype=dtype, enabled=dtype != torch.float32):
            out = forward(net, b)
        loss, _ = policy_loss(_float32(out), b)
        loss.backward()
        opt.step()

    for net, b, opt, dtype, _ in variants.values():  # warm-up: oneDNN's primitives built once
        step(net, b, opt, dtype)
        step(net, b, opt, dtype)
    for _ in range(args.steps):
        for net, b, opt, dtype, times in variants.values():
            t = time.perf_counter()
            step(net, b, opt, dtype)
            times.append(time.perf_counter() - t)
    isa = os.environ.get("ONEDNN_MAX_CPU_ISA", "native")
    print(f"{args.config}, batch {args.batch}, {args.steps} steps each, alternating; oneDNN ISA: {isa}")
    for label, (*_, times) in variants.items():
        med = statistics.median(times)
        print(f"  {label:<26} {1000 * med:7.1f} ms a step  {args.batch / med:6.1f} samples/s per role")


if __name__ == "__main__":
    main()
