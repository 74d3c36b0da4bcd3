"""Replaying a stored demo from its seed and actions, and checking it is bit-identical.

The replay runs the same loop as recording (:func:`bimanual.demos.record.run_episode`)
in a fresh env made with the demo's env kwargs, sends the stored float32 actions, and
compares every recorded frame exactly (``==`` on the float arrays, NaN equal to NaN),
then the per-step reports and the success flag.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from bimanual.demos.dataset import ARMS, FRAME_FIELDS, REPORT_FIELDS, DatasetError, Demo, DemoDataset
from bimanual.demos.record import (
    action_sequence_policy,
    make_env,
    run_episode,
)


@dataclass
class Divergence:
    """The first difference between a recorded and a replayed episode."""

    #: ``"frame"`` (a per-frame field), ``"step"`` (a per-step report) or ``"episode"``.
    kind: str
    #: Frame index (kind "frame") or step index (kind "step"); None for "episode".
    index: int | None
    #: Field name, e.g. ``"joint_positions"`` or ``"reports/left/outcome"``.
    field: str
    #: Arm whose part of the field differs first (None when not per arm).
    arm: str | None
    recorded: Any
    replayed: Any

    def describe(self) -> str:
        """A one-line description."""
        where = f"{self.kind} {self.index}" if self.index is not None else "episode"
        arm = f" ({self.arm} arm)" if self.arm else ""
        return (
            f"first divergence at {where}, field {self.field}{arm}: "
            f"recorded {self.recorded!r}, replayed {self.replayed!r}"
        )


@dataclass
class ReplayResult:
    """The result of replaying one demo."""

    demo: str
    task: str
    seed: int
    num_frames: int
    num_steps: int
    divergence: Divergence | None

    @property
    def identical(self) -> bool:
        """True when every frame, report and the success flag matched exactly."""
        return self.divergence is None

    def summary(self) -> str:
        """One line: ``identical`` or the first divergent frame and field."""
        head = f"{self.demo or 'demo'} (task {self.task}, seed {self.seed})"
        if self.divergence is None:
            return f"{head}: identical ({self.num_frames} frames, {self.num_steps} steps)"
        return f"{head}: diverged; {self.divergence.describe()}"


def _mismatch_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Boolean (n,) of rows where ``a`` and ``b`` differ (same shape); NaN equals NaN."""
    if a.dtype.kind == "O" or b.dtype.kind == "O":
        neq = np.asarray([x != y for x, y in zip(a.tolist(), b.tolist(), strict=True)], bool)
        return neq.reshape(a.shape[0], -1).any(axis=1) if neq.size else np.zeros(0, bool)
    neq = a != b
    if a.dtype.kind == "f" and b.dtype.kind == "f":
        neq &= ~(np.isnan(a) & np.isnan(b))
    return neq.reshape(a.shape[0], -1).any(axis=1)


def _value(x: np.ndarray) -> Any:
    return x.tolist() if isinstance(x, np.ndarray) else x


def first_frame_divergence(
    recorded: dict[str, np.ndarray], replayed: dict[str, np.ndarray]
) -> Divergence | None:
    """The earliest frame at which any field differs (fields in :data:`FRAME_FIELDS` order).

    Frames of the common length are compared first; if they agree but the lengths
    differ, the divergence is the first frame that only one of them has.
    """
    t_rec = int(recorded["time"].shape[0])
    t_rep = int(replayed["time"].shape[0])
    n = min(t_rec, t_rep)
    best: Divergence | None = None
    for key in FRAME_FIELDS:
        a = np.asarray(recorded[key])[:n]
        b = np.asarray(replayed[key])[:n]
        if a.shape != b.shape:
            return Divergence("frame", 0, key, None, a.shape, b.shape)
        rows = np.flatnonzero(_mismatch_rows(a, b))
        if rows.size == 0:
            continue
        i = int(rows[0])
        if best is not None and best.index is not None and i >= best.index:
            continue
        arm = None
        if a.ndim >= 2 and a.shape[1] == len(ARMS):
            per_arm = _mismatch_rows(a[i], b[i])
            arm = ARMS[int(np.flatnonzero(per_arm)[0])]
            best = Divergence(
                "frame", i, key, arm, _value(a[i][ARMS.index(arm)]), _value(b[i][ARMS.index(arm)])
            )
        else:
            best = Divergence("frame", i, key, None, _value(a[i]), _value(b[i]))
    if best is None and t_rec != t_rep:
        best = Divergence("frame", n, "num_frames", None, t_rec, t_rep)
    return best


def first_report_divergence(
    recorded: dict[str, np.ndarray], replayed: dict[str, np.ndarray]
) -> Divergence | None:
    """The earliest step whose report differs (fields in :data:`REPORT_FIELDS` order)."""
    k_rec = int(np.shape(recorded["success"])[0])
    k_rep = int(np.shape(replayed["success"])[0])
    n = min(k_rec, k_rep)
    best: Divergence | None = None
    for key in REPORT_FIELDS:
        a = np.asarray(recorded[key])[:n]
        b = np.asarray(replayed[key])[:n]
        rows = np.flatnonzero(_mismatch_rows(a, b))
        if rows.size and (best is None or best.index is None or rows[0] < best.index):
            i = int(rows[0])
            arm = key.split("/")[0] if "/" in key else None
            best = Divergence("step", i, f"reports/{key}", arm, _value(a[i]), _value(b[i]))
    if best is None and k_rec != k_rep:
        best = Divergence("step", n, "num_steps", None, k_rec, k_rep)
    return best


def replay_demo(demo: Demo, env: gym.Env | None = None) -> ReplayResult:
    """Replays ``demo`` (in ``env``, or a fresh env with the demo's env kwargs)."""
    own_env = env is None
    if env is None:
        env = make_env(demo.task, demo.env_kwargs)
    try:
        acting_option = str(demo.extra_attrs.get("acting_arm_option", "") or "") or None
        run = run_episode(
            env,
            demo.seed,
            action_sequence_policy(demo.actions),
            record_every=demo.record_every,
            acting_arm=acting_option,
            max_steps=max(demo.num_steps, 1),
        )
    finally:
        if own_env:
            env.close()
    div = first_frame_divergence(demo.frames, run.frames)
    if div is None:
        div = first_report_divergence(demo.reports, run.reports)
    if div is None and run.actions.shape[0] != demo.num_steps:
        div = Divergence("episode", None, "num_steps", None, demo.num_steps, run.actions.shape[0])
    if div is None and run.success != demo.success:
        div = Divergence("episode", None, "success", None, demo.success, run.success)
    return ReplayResult(
        demo=demo.name,
        task=demo.task,
        seed=demo.seed,
        num_frames=demo.num_frames,
        num_steps=demo.num_steps,
        divergence=div,
    )


def replay_file(path: str | os.PathLike[str], demo: int | str = 0) -> ReplayResult:
    """Replays demo ``demo`` (index or ``demo_<i>``) of the dataset at ``path``."""
    with DemoDataset(path) as ds:
        d = ds.demo(demo)
    return replay_demo(d)


def replay_command(args: Any) -> int:
    """``bimanual replay``: exit status 0 when identical, 1 when diverged, 2 on errors."""
    try:
        result = replay_file(args.path, args.demo)
    except (DatasetError, FileNotFoundError, IndexError) as e:
        print(f"error: {e}")
        return 2
    print(result.summary())
    return 0 if result.identical else 1
