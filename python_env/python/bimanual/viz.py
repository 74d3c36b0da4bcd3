"""Pictures of the scene, drawn with matplotlib from the simulator's state.

A diagram, not a rendering: the arms as skeletons (link frames from the
simulator's forward kinematics) over the table and the objects' positions, in 3-D
and from the top, used by ``bimanual scripted-motion``. The camera images are in
``bimanual.viz_observation``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bimanual import _native

ARM_COLORS = {"left": "#1f77b4", "right": "#d62728"}


def _figure(sim: _native.Sim, title: str | None = None):
    from matplotlib.figure import Figure  # the object API: no pyplot state, no global backend

    fig = Figure(figsize=(10, 5), dpi=80)
    ax3 = fig.add_subplot(1, 2, 1, projection="3d")
    ax2 = fig.add_subplot(1, 2, 2)
    lo, hi = np.array(_native.WORKSPACE_MIN), np.array(_native.WORKSPACE_MAX)
    xs = [lo[0], hi[0], hi[0], lo[0], lo[0]]
    ys = [lo[1], lo[1], hi[1], hi[1], lo[1]]
    ax3.plot(xs, ys, [0] * 5, color="0.5")
    ax2.fill(xs, ys, color="0.9", zorder=0)
    for arm, color in ARM_COLORS.items():
        p = sim.link_positions(arm)
        chain = p[:9]
        ax3.plot(chain[:, 0], chain[:, 1], chain[:, 2], "-o", color=color, ms=3, lw=3, label=arm)
        ax3.plot(p[9:, 0], p[9:, 1], p[9:, 2], "s", color="k", ms=3)
        ax2.plot(chain[:, 0], chain[:, 1], "-o", color=color, ms=3, lw=3, label=arm)
        held = sim.held_object(arm)
        tcp = sim.tcp_pose(arm)
        ax2.annotate(f"{arm} TCP" + (f" holds {held}" if held else ""), tcp[:2], fontsize=8)
    for name, pose in sim.object_poses().items():
        ax3.scatter(*pose[:3], color="g", s=30)
        ax2.scatter(*pose[:2], color="g", s=30)
        ax2.annotate(name, pose[:2], fontsize=8, color="g")
    ax3.set_xlim(lo[0], hi[0])
    ax3.set_ylim(lo[1], hi[1])
    ax3.set_zlim(0, 1.0)
    ax3.set_box_aspect((hi[0] - lo[0], hi[1] - lo[1], 1.0))
    ax3.view_init(elev=25, azim=200)
    ax3.set_xlabel("x (m)")
    ax3.set_ylabel("y (m)")
    ax3.set_zlabel("z (m)")
    ax2.set_aspect("equal")
    ax2.set_xlabel("x (m)")
    ax2.set_ylabel("y (m)")
    ax2.set_title("top view")
    ax2.legend(loc="upper right", fontsize=8)
    fig.suptitle(title or f"{sim.task}: {sim.instruction}", fontsize=9)
    fig.tight_layout()
    return fig


def save_figure(fig, path: str | Path) -> Path:
    """Writes a matplotlib figure as PNG (creating the folder) and returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    return path


def save_scene(sim: _native.Sim, path: str | Path, title: str | None = None) -> Path:
    """Writes a PNG of the scene and returns its path."""
    return save_figure(_figure(sim, title), path)
