"""The observation as a picture: every camera's RGB, depth, segmentation and attention
overlay, and the occupied voxels in 3-D coloured by RGB and by attention.

    bimanual viz --task open_jar --seed 0 --out outputs/viz.png [--dinov2 random-init]
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bimanual import _native


@dataclass
class VizConfig:
    task: str = "open_jar"
    seed: int = 0
    out: str = "outputs/viz/observation.png"
    dinov2: str = "facebook/dinov2-small"
    head: int = 0
    image_size: int = 128
    voxel_size: int = 50


def _channels(voxels: np.ndarray) -> dict[str, int]:
    """The grid's channel offsets (Rust's layout) from its channel count."""
    return _native.voxel_channels(voxels.shape[0] - _native.VOXEL_BASE_CHANNELS)


def _voxel_scatter(ax, voxels: np.ndarray, colors: np.ndarray, title: str, max_points: int = 6000) -> None:
    occ = voxels[_channels(voxels)["occupancy"]] > 0
    idx = np.argwhere(occ)
    if len(idx) > max_points:  # keep the plot light: a deterministic subsample
        idx = idx[np.linspace(0, len(idx) - 1, max_points).astype(int)]
    c = colors[:, idx[:, 0], idx[:, 1], idx[:, 2]].T
    ax.scatter(idx[:, 0], idx[:, 1], idx[:, 2], c=np.clip(c, 0, 1), s=3, marker="s", depthshade=False)
    size = voxels.shape[-1]
    ax.set_xlim(0, size)
    ax.set_ylim(0, size)
    ax.set_zlim(0, size)
    ax.view_init(elev=30, azim=200)
    ax.set_title(title, fontsize=9)
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_zticks([])


def observation_figure(env, title: str | None = None):
    """A matplotlib figure of the env's current observation (env: an unwrapped BimanualEnv)."""
    from matplotlib import colormaps
    from matplotlib.figure import Figure  # the object API: no pyplot state, no global backend

    images = env.sim.render_cameras()
    attention = env.attention_maps() if env.featuriser is not None else None
    voxels, bounds = env.sim.voxelize(env.voxel_size, env.crop, attention)
    names = images["names"]
    n_seg = max(len(env.sim.segment_names()), 2)
    fig = Figure(figsize=(13, 9), dpi=80)
    grid = fig.add_gridspec(4, 4, height_ratios=[1, 1, 1, 1.6])
    for c, name in enumerate(names):
        cells = [
            ("rgb", images["rgb"][c], {}),
            ("depth (m)", images["depth"][c], {"cmap": "viridis"}),
            ("segmentation", images["segmentation"][c], {"cmap": "tab20", "vmin": 0, "vmax": n_seg}),
        ]
        for j, (label, img, kw) in enumerate(cells):
            ax = fig.add_subplot(grid[c, j])
            ax.imshow(img, **kw)
            ax.set_title(f"{name} {label}", fontsize=8)
            ax.axis("off")
        ax = fig.add_subplot(grid[c, 3])
        ax.imshow(images["rgb"][c])
        if attention is not None:
            ax.imshow(attention[c, 0], cmap="jet", alpha=0.5, vmin=0, vmax=1)
            ax.set_title(f"{name} attention head {env.attention_heads[0]}", fontsize=8)
        else:
            ax.set_title(f"{name} (no attention heads)", fontsize=8)
        ax.axis("off")
    k = len(env.attention_heads)
    ch = _channels(voxels)
    rgb = voxels[ch["rgb"] : ch["rgb"] + 3]
    ax = fig.add_subplot(grid[3, 0:2], projection="3d")
    _voxel_scatter(ax, voxels, rgb, f"voxels by RGB ({int(voxels[ch['occupancy']].sum())} occupied)")
    ax = fig.add_subplot(grid[3, 2:4], projection="3d")
    if k:
        att = voxels[ch["attention"]]
        _voxel_scatter(
            ax, voxels, colormaps["jet"](att)[..., :3].transpose(3, 0, 1, 2), "voxels by attention"
        )
    else:
        _voxel_scatter(ax, voxels, rgb * 0 + 0.5, "voxels (no attention)")
    lo, hi = bounds
    fig.suptitle(
        (title or f"{env.task}: {env.sim.instruction}")
        + f"\nvoxel bounds [{lo[0]:.2f} {lo[1]:.2f} {lo[2]:.2f}] .. [{hi[0]:.2f} {hi[1]:.2f} {hi[2]:.2f}] m",
        fontsize=9,
    )
    fig.tight_layout()
    return fig


def save_observation(env, path: str | Path, title: str | None = None) -> Path:
    """Writes a PNG of the env's current observation and returns its path."""
    from bimanual.viz import save_figure

    return save_figure(observation_figure(env, title), path)


def viz_command(cfg: VizConfig) -> Path:
    import gymnasium as gym

    from bimanual.envs import TASKS

    env = gym.make(
        TASKS.get(cfg.task, cfg.task),
        dinov2=cfg.dinov2,
        attention_heads=(cfg.head,),
        image_size=cfg.image_size,
        voxel_size=cfg.voxel_size,
    ).unwrapped
    env.reset(seed=cfg.seed)
    path = save_observation(env, cfg.out)
    print(f"wrote {path}")
    return path
