"""Tests of recording scripted episodes and replaying them bit-identically
(bimanual.demos.record / bimanual.demos.replay).

The frames come from Rust's recorder (``Sim.set_record_every`` / ``take_frames``, and
``Sim.current_frame`` for the state right after the reset).
"""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np

from bimanual import _native
from bimanual.cli import main as cli_main
from bimanual.demos import replay as replay_mod
from bimanual.demos.dataset import FRAME_FIELDS, DatasetWriter, DemoDataset
from bimanual.demos.keyframes import bimanual_keyframes
from bimanual.demos.record import action_sequence_policy, canonical_frames, make_env, record_episode
from bimanual.demos.replay import first_frame_divergence, first_report_divergence, replay_demo

TOP_DOWN = (1.0, 0.0, 0.0, 0.0)  # xyzw: the hand pointing straight down
# (left xyz, left gripper open, right xyz, right gripper open)
PLAN = [
    ((0.45, 0.20, 0.25), True, (0.45, -0.20, 0.25), True),
    ((0.45, 0.20, 0.15), False, (0.45, -0.20, 0.15), False),
    ((0.50, 0.15, 0.35), True, (0.50, -0.15, 0.35), True),
]


def scripted_actions() -> np.ndarray:
    """The keyframe actions of a small scripted "expert": both hands down, close, up, open."""
    rows = [np.r_[lp, TOP_DOWN, float(lo), 0.0, rp, TOP_DOWN, float(ro), 0.0] for lp, lo, rp, ro in PLAN]
    return np.asarray(rows, dtype=np.float32)


# -- divergence search on synthetic frames ----------------------------------------------------


def _frames(t: int = 20, seed: int = 0) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    out = {}
    for key, (dtype, tail) in FRAME_FIELDS.items():
        out[key] = rng.normal(size=(t, *tail)).astype(dtype)
    return out


def test_first_frame_divergence() -> None:
    a = _frames()
    assert first_frame_divergence(a, {k: v.copy() for k, v in a.items()}) is None
    b = {k: v.copy() for k, v in a.items()}
    b["joint_positions"][7, 1, 3] = np.nextafter(b["joint_positions"][7, 1, 3], np.inf)
    b["tcp_pose"][12, 0, 0] += 1.0
    d = first_frame_divergence(a, b)
    assert (d.kind, d.index, d.field, d.arm) == ("frame", 7, "joint_positions", "right")
    assert d.recorded == a["joint_positions"][7, 1].tolist()
    b["time"][7] += 1.0  # same frame: the earlier field in FRAME_FIELDS order is reported
    d = first_frame_divergence(a, b)
    assert (d.index, d.field, d.arm) == (7, "time", None)
    assert "frame 7, field time" in d.describe()
    # NaN equals NaN; a missing tail frame is a divergence after the common frames.
    a["joint_velocities"][3, 0, 0] = np.nan
    c = {k: v[:15].copy() for k, v in a.items()}
    d = first_frame_divergence(a, c)
    assert (d.index, d.field, d.recorded, d.replayed) == (15, "num_frames", 20, 15)


def test_first_report_divergence() -> None:
    rep = {
        "left/outcome": np.array(["reached", "reached"], dtype=object),
        "success": np.array([False, True]),
    }
    other = {"left/outcome": np.array(["reached", "unreachable"], dtype=object), "success": rep["success"]}
    full_keys = dict.fromkeys(replay_mod.REPORT_FIELDS, None)
    a = {k: rep.get(k, np.zeros(2)) for k in full_keys}
    b = {k: other.get(k, np.zeros(2)) for k in full_keys}
    assert first_report_divergence(a, a) is None
    d = first_report_divergence(a, b)
    assert (d.kind, d.index, d.field, d.arm) == ("step", 1, "reports/left/outcome", "left")


# -- the native frame recorder ----------------------------------------------------------------


def test_native_recorder_frames(tmp_path: Path, monkeypatch, capsys) -> None:
    env = make_env("open_jar")
    every = 12
    record_episode(env, 1, policy=action_sequence_policy(scripted_actions()), record_every=every)
    demo = record_episode(env, 0, policy=action_sequence_policy(scripted_actions()), record_every=every)
    # Frame 0 is Rust's own frame of the state right after the reset.
    env.reset(seed=0)
    start = canonical_frames(env.unwrapped.sim.current_frame())
    for key in FRAME_FIELDS:
        assert np.array_equal(start[key][0], demo.frames[key][0]), key
    env.close()
    k = len(PLAN)
    assert demo.acting_arm == "left"  # even seed: the env's default
    assert demo.reports["left/outcome"].tolist() == ["reached"] * k
    assert np.array_equal(demo.actions, scripted_actions())
    expected_kf = bimanual_keyframes(demo.frames["joint_velocities"], demo.frames["gripper_open"], "left")
    for arm in ("left", "right"):
        assert np.array_equal(demo.keyframes[arm], expected_kf[arm])
    assert not demo.success and "stopped after 3 steps" in demo.extra_attrs["failure_reason"]
    f = demo.frames
    t, k = demo.num_frames, demo.num_steps
    assert k == len(PLAN) and t > 10 * k
    for key, (dtype, tail) in FRAME_FIELDS.items():
        assert f[key].dtype == dtype and f[key].shape == (t, *tail), key
    assert f["keyframe_index"][0] == -1 and f["keyframe_index"][-1] == k - 1
    assert np.all(np.diff(f["keyframe_index"]) >= 0)
    dt = np.diff(f["time"][1:])
    assert np.allclose(dt, every * _native.PHYSICS_DT)
    assert f["gripper_open"][0].all() and not f["gripper_open"].all()
    # Closing and reopening both grippers are keyframes of both arms.
    for a, arm in enumerate(("left", "right")):
        changes = np.flatnonzero(f["gripper_open"][1:, a] != f["gripper_open"][:-1, a]) + 1
        assert set(changes.tolist()) <= set(demo.keyframes[arm].tolist()) | {t - 2}
        assert demo.keyframes[arm][-1] == t - 1

    path = tmp_path / "native.h5"
    with DatasetWriter(path) as w:
        w.append(demo)
    assert cli_main(["replay", str(path), "--demo", "0"]) == 0
    assert "identical" in capsys.readouterr().out
    with DemoDataset(path) as ds:
        stored = ds[0]
    # Another action diverges (from the step it is used on).
    stored.actions = stored.actions.copy()
    stored.actions[1, 2] += 0.02
    result = replay_demo(stored)
    assert not result.identical and result.divergence.index >= 2
    # The CLI on a tampered file names the first divergent frame and field.
    with h5py.File(path, "r+") as f:
        jp = f["data/demo_0/frames/joint_positions"]
        row = jp[2]
        row[1, 4] += 1e-9
        jp[2] = row
    assert cli_main(["replay", str(path), "--demo", "0"]) == 1
    out = capsys.readouterr().out
    assert "diverged; first divergence at frame 2, field joint_positions (right arm)" in out
    assert cli_main(["replay", str(path), "--demo", "5"]) == 2
    assert "out of range" in capsys.readouterr().out
