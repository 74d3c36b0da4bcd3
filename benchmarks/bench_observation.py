"""Cost of one observation, stage by stage, and of env.step with and without attention;
the Rust voxeliser against a PyTorch scatter-mean on the same points, in the same run.

    python benchmarks/bench_observation.py [--repeats 20] [--dinov2 random-init]

Attention uses the weights named by --dinov2 (random-init by default: the timing is the
same as for the pretrained weights, the maps are not).
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

import gymnasium as gym
import numpy as np
import torch

import bimanual  # noqa: F401


def timed(fn: Callable[[], object], repeats: int) -> float:
    fn()  # warm-up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


_GRID: dict[int, torch.Tensor] = {}


def _grid_positions(size: int) -> torch.Tensor:
    """(size^3, 3) normalised voxel indices, built once per size (not timed after the warm-up)."""
    if size not in _GRID:
        axes = [torch.arange(size)] * 3
        _GRID[size] = torch.stack(torch.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3) / size
    return _GRID[size]


def _inside_and_flat_index(points, feats, lo, hi, size):
    """The points inside the bounds, their features and flat voxel indices (shared by both refs)."""
    p = torch.from_numpy(points)
    f = torch.from_numpy(feats)
    lo_t, hi_t = torch.tensor(lo), torch.tensor(hi)
    inside = ((p >= lo_t) & (p < hi_t)).all(dim=1)
    p, f = p[inside], f[inside]
    idx = ((p - lo_t) * (size / (hi_t - lo_t))).floor().long().clamp_(0, size - 1)
    return p, f, (idx[:, 0] * size + idx[:, 1]) * size + idx[:, 2]


def torch_scatter_mean(points, feats, lo, hi, size):
    """A fair PyTorch reference: index_add_ sums and counts, then divide (the grid-position
    table is built once, not timed)."""
    p, f, flat = _inside_and_flat_index(points, feats, lo, hi, size)
    data = torch.cat([f, p, torch.ones(len(p), 1)], dim=1)
    sums = torch.zeros(size**3, data.shape[1]).index_add_(0, flat, data)
    count = sums[:, -1:]
    occ = count > 0
    means = torch.where(occ, sums[:, :-1] / count.clamp(min=1), torch.zeros(()))
    grid = _grid_positions(size)
    out = torch.cat([means, grid * occ, occ.float()], dim=1)
    return out.T.reshape(-1, size, size, size)


def torch_scatter_reduce_mean(points, feats, lo, hi, size):
    """PyTorch's own scatter-mean op: ``scatter_reduce(reduce="mean")`` per voxel."""
    p, f, flat = _inside_and_flat_index(points, feats, lo, hi, size)
    data = torch.cat([f, p], dim=1)
    index = flat[:, None].expand(-1, data.shape[1])
    means = torch.zeros(size**3, data.shape[1]).scatter_reduce_(0, index, data, "mean", include_self=False)
    occ = torch.zeros(size**3, 1).index_fill_(0, flat, 1.0)
    out = torch.cat([means, _grid_positions(size) * occ, occ], dim=1)
    return out.T.reshape(-1, size, size, size)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--dinov2", default="random-init")
    parser.add_argument("--task", default="BimanualOpenJar-v0")
    args = parser.parse_args()
    r = args.repeats
    torch.set_num_threads(torch.get_num_threads())

    env = gym.make(args.task, dinov2=args.dinov2, attention_heads=(0,)).unwrapped
    env.reset(seed=0)
    sim = env.sim
    rows: list[tuple[str, float]] = []
    rows.append(("render 3 cameras 128x128 (+ back-projection, in Rust)", timed(sim.render_cameras, r)))
    images = sim.render_cameras()
    rows.append(
        ("attention, 3 images at 224 px (DINOv2 ViT-S/14)", timed(lambda: env.featuriser(images["rgb"]), r))
    )
    att = env.featuriser(images["rgb"])
    rows.append(("voxelise all points, 50^3, k=1 (Rust)", timed(lambda: sim.voxelize(50, True, att), r)))

    clouds = sim.point_clouds()
    points = np.concatenate([c["points"] for c in clouds])
    rgb = np.concatenate([c["rgb"] for c in clouds])
    att_pts = np.concatenate([att[i].reshape(1, -1)[:, c["pixel"]].T for i, c in enumerate(clouds)])
    feats = np.concatenate([rgb, att_pts], axis=1).astype(np.float32)
    _, bounds = sim.voxelize(50, True, att)
    torch_t = timed(lambda: torch_scatter_mean(points, feats, bounds[0], bounds[1], 50), r)
    rows.append((f"voxelise, PyTorch index_add_ scatter-mean ({len(points)} points)", torch_t))
    reduce_t = timed(lambda: torch_scatter_reduce_mean(points, feats, bounds[0], bounds[1], 50), r)
    rows.append(("voxelise, PyTorch scatter_reduce(mean)", reduce_t))
    ours = torch.from_numpy(sim.voxelize(50, True, att)[0])
    for ref in (torch_scatter_mean, torch_scatter_reduce_mean):
        got = ref(points, feats, bounds[0], bounds[1], 50)
        assert torch.allclose(got, ours, atol=1e-5), f"{ref.__name__} disagrees with the Rust voxeliser"

    def step_time(e) -> float:
        _, info = e.reset(seed=0)
        hold = np.concatenate([np.r_[info["ee_pose"][a], 1, 0] for a in ("left", "right")]).astype(np.float32)
        return timed(lambda: e.step(hold), max(3, r // 4))

    rows.append(("env.step (no motion) + observation, 1 head", step_time(env)))
    rgb_only = gym.make(args.task, attention_heads=()).unwrapped
    rows.append(("env.step (no motion) + observation, no attention", step_time(rgb_only)))

    print(
        f"{len(points)} points from 3 cameras; torch threads {torch.get_num_threads()}; weights {args.dinov2}"
    )
    print("| stage | median |\n|---|---|")
    for name, t in rows:
        print(f"| {name} | {t * 1e3:.2f} ms |")
    vox = dict(rows)["voxelise all points, 50^3, k=1 (Rust)"]
    print(
        f"Rust voxeliser speed-up: {reduce_t / vox:.1f}x over PyTorch's scatter_reduce(mean), "
        f"{torch_t / vox:.1f}x over a hand-written index_add_ scatter-mean"
    )


if __name__ == "__main__":
    main()
