"""One source of truth: the constants Python uses are the ones Rust exports (``_native``), and
no hand-written copies of them are left in the Python code."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

import bimanual
from bimanual import _native
from bimanual.demos import dataset
from bimanual.envs import ACTION_DIM, ARMS, CAMERAS, LOW_DIM_FIELDS

ROOT = Path(__file__).resolve().parents[2]


def test_python_reads_rusts_constants():
    assert ARMS == dataset.ARMS == tuple(_native.ARMS) == ("left", "right")
    assert CAMERAS == dataset.CAMERAS == tuple(_native.CAMERAS)
    assert ACTION_DIM == dataset.ACTION_DIM == len(ARMS) * _native.ARM_ACTION_DIM
    assert LOW_DIM_FIELDS == tuple(_native.LOW_DIM_FIELDS) and LOW_DIM_FIELDS[-1] == "time"
    assert list(dataset.FRAME_FIELDS) == [name for name, _, _ in _native.FRAME_FIELDS]
    assert set(_native.CROP_HALF_WIDTH) == {t for t, _ in _native.TASKS}
    assert set(_native.CHIRAL_TASKS) <= set(_native.CROP_HALF_WIDTH)
    for k in (0, 1, 5):
        ch = _native.voxel_channels(k)
        assert ch["total"] == _native.VOXEL_BASE_CHANNELS + k and ch["occupancy"] == ch["total"] - 1
        assert ch["xyz"] == ch["attention"] + k


def test_the_env_follows_the_exported_layouts():
    import gymnasium as gym

    env = gym.make("BimanualOpenJar-v0", attention_heads=(), voxel_size=16)
    obs, info = env.reset(seed=1)
    assert obs["low_dim"].shape == (len(LOW_DIM_FIELDS),)
    assert obs["voxels"].shape[0] == _native.voxel_channels(0)["total"]
    assert env.action_space.shape == (ACTION_DIM,)
    lo, hi = np.asarray(info["voxel_bounds"])
    assert np.allclose(hi - lo, 2 * _native.CROP_HALF_WIDTH["open_jar"], atol=1e-6)
    sim = env.unwrapped.sim
    frame = sim.current_frame()
    for name, dtype, shape in _native.FRAME_FIELDS:
        assert frame[name].shape == (1, *shape) and frame[name].dtype == np.dtype(dtype), name
    g = LOW_DIM_FIELDS.index("left_gripper_open")
    assert obs["low_dim"][g] == float(sim.gripper_open("left"))
    env.close()
    assert bimanual.TASKS and len(_native.TASKS) == 4


def test_no_hand_written_copies_in_python():
    patterns = {
        r"\(\s*\"front\",\s*\"wrist_left\"": "the camera list",
        r"\b10 \+ (len\(|cfg\.|self\.)": "the channel count 10 + k",
        r"shape=\(7,\)|\(18,\)\s*:": "low_dim / action sizes",
        r"low\[3 \* ": "a low_dim index",
    }
    hits = []
    for folder in ("python_env/python", "policies"):
        for p in (ROOT / folder).rglob("*.py"):
            for i, line in enumerate(p.read_text().splitlines(), 1):
                code = line.split("#", 1)[0]
                for pat, what in patterns.items():
                    if re.search(pat, code):
                        hits.append(f"{p.relative_to(ROOT)}:{i}: {what}")
    assert not hits, hits
