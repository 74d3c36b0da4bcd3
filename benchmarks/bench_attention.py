"""Benchmark the DINOv2 attention featuriser against transformers' eager attention output.

Times the last-block CLS attention for a batch of camera images (default: three 128 x 128 RGB
images at a 224 px network input), warm, over several runs in which the rows are interleaved (each
run times every row once, in a rotated order), so that a busy machine slows all rows alike. The
speed-up of a row is the median over runs of (eager time / row time) within the same run. "cpu s"
is the median thread CPU time (meaningful with ``--threads 1``: with more threads only the calling
thread's share is counted):

* transformers ``Dinov2Model(..., output_attentions=True)`` with eager attention on the already
  preprocessed batch (the baseline; its preprocessing is *not* timed);
* transformers ``Dinov2Model`` with SDPA and no attention output (for reference: a full forward);
* ``DinoAttention.raw_attention`` with blocks 0..10 through the transformers layers (the
  featuriser's fallback path, for reference);
* ``DinoAttention.raw_attention`` (preprocessing + blocks 0..10 + last-block CLS q.k);
* ``DinoAttention.__call__`` (the above + min-max, resize to the camera size, mass threshold);
* the same two with ``precision="bfloat16"``.

The weights are random (``random-init``): the timings do not depend on the weight values.

Usage::

    PYTHONPATH=python_env/python python benchmarks/bench_attention.py [--runs 15] [--size 224]
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import platform
import statistics
import time
from collections.abc import Callable

import numpy as np
import torch
import transformers

from bimanual.perception.attention import (
    AttentionConfig,
    DinoAttention,
    random_dinov2_small,
)


def _time_interleaved(
    fns: list[Callable[[], object]], runs: int, warmup: int
) -> tuple[list[list[float]], list[list[float]]]:
    """Wall and thread-CPU seconds per run for every function, the functions interleaved.

    Each run times every function once, in an order rotated from run to run, so that slow phases of
    a busy machine hit all rows alike; compare rows through the per-run ratios.
    """
    for _ in range(warmup):
        for fn in fns:
            fn()
    wall: list[list[float]] = [[] for _ in fns]
    cpu: list[list[float]] = [[] for _ in fns]
    for r in range(runs):
        for j in range(len(fns)):
            i = (j + r) % len(fns)
            start, start_cpu = time.perf_counter(), time.thread_time()
            fns[i]()
            cpu[i].append(time.thread_time() - start_cpu)
            wall[i].append(time.perf_counter() - start)
    return wall, cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=15, help="timed runs per row (median reported)")
    parser.add_argument("--warmup", type=int, default=3, help="untimed warm-up runs per row")
    parser.add_argument("--size", type=int, default=224, help="network input side (multiple of 14)")
    parser.add_argument("--cameras", type=int, default=3, help="images per batch")
    parser.add_argument("--resolution", type=int, default=128, help="camera image side in pixels")
    parser.add_argument("--threads", type=int, default=0, help="torch threads (0: torch default)")
    parser.add_argument(
        "--no-baseline",
        action="store_true",
        help="skip the transformers rows (eager attentions need ~2 GB per layer at 1036 px)",
    )
    args = parser.parse_args()
    if args.threads > 0:
        torch.set_num_threads(args.threads)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")

    rng = np.random.default_rng(0)
    images = rng.integers(0, 256, size=(args.cameras, args.resolution, args.resolution, 3), dtype=np.uint8)
    config = AttentionConfig(source="random-init", heads=(0,), input_size=args.size)
    ours = DinoAttention(config)
    ours_bf16 = DinoAttention(dataclasses.replace(config, precision="bfloat16"))
    pixels = ours.preprocess(images)
    grid = args.size // 14

    rows: list[tuple[str, Callable[[], object]]] = []
    agreement = ""
    if not args.no_baseline:
        eager = random_dinov2_small(seed=config.seed)
        eager.set_attn_implementation("eager")
        sdpa = random_dinov2_small(seed=config.seed)

        def eager_attention() -> torch.Tensor:
            with torch.inference_mode():
                return eager(pixel_values=pixels, output_attentions=True).attentions[-1]

        def sdpa_forward() -> torch.Tensor:
            with torch.inference_mode():
                return sdpa(pixel_values=pixels).last_hidden_state

        ref = eager_attention()[:, :, 0, 1:].reshape(args.cameras, 6, grid, grid)
        diff32 = float((ours.raw_attention(images) - ref).abs().max())
        diff16 = float((ours_bf16.raw_attention(images) - ref).abs().max())
        agreement = (
            f"max |ours - eager| raw attention: float32 {diff32:.2e}, "
            f"bfloat16 {diff16:.2e} (attention max {float(ref.amax()):.2e})"
        )
        rows += [
            ("transformers eager, output_attentions=True", eager_attention),
            ("transformers sdpa forward (no attentions)", sdpa_forward),
        ]
    # the same featuriser with blocks 0..10 through the transformers layers (its fallback path)
    layers = DinoAttention(config)
    layers._fused = None
    rows += [
        ("ours raw_attention, float32, transformers layers", lambda: layers.raw_attention(images)),
        ("ours raw_attention, float32", lambda: ours.raw_attention(images)),
        ("ours __call__ (maps), float32", lambda: ours(images)),
        ("ours raw_attention, bfloat16 trunk", lambda: ours_bf16.raw_attention(images)),
        ("ours __call__ (maps), bfloat16 trunk", lambda: ours_bf16(images)),
    ]
    wall, cpu = _time_interleaved([fn for _, fn in rows], args.runs, args.warmup)
    results = [
        (name, statistics.median(w), min(w), statistics.median(c), w)
        for (name, _), w, c in zip(rows, wall, cpu, strict=True)
    ]

    print(
        f"DINOv2 ViT-S/14 attention, RANDOM-INIT weights; {args.cameras} x "
        f"{args.resolution}x{args.resolution} uint8 images at {args.size} px "
        f"({grid}x{grid} patches); median of {args.runs} warm runs ({args.warmup} warm-up)"
    )
    print(
        f"torch {torch.__version__}, transformers {transformers.__version__}, "
        f"{torch.get_num_threads()} threads, {platform.processor() or platform.machine()}"
    )
    base = None if args.no_baseline else results[0][4]
    print(
        f"{'':50s} {'median s':>9s} {'min s':>8s} {'cpu s':>8s} {'speed-up':>9s}"
        "   (speed-up: median over runs of eager / row, same run)"
    )
    speedups = []
    for name, median, best, cpu_median, samples in results:
        speed = None if base is None else statistics.median(b / x for b, x in zip(base, samples, strict=True))
        speedups.append(speed)
        shown = f"{speed:8.2f}x" if speed is not None else f"{'-':>9s}"
        print(f"{name:50s} {median:9.4f} {best:8.4f} {cpu_median:8.4f} {shown}")
    if agreement:
        print(agreement)
    for (name, median, *_), speed in list(zip(results, speedups, strict=True))[-4:]:
        ok_time = "met" if median <= 0.2 else "NOT met"
        ok_speed = "n/a" if speed is None else ("met" if speed >= 1.5 else "NOT met")
        print(f"targets (<= 0.2 s / >= 1.5x) for {name}: {ok_time} / {ok_speed}")


if __name__ == "__main__":
    main()
