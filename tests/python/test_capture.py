"""Camera capture during recording: images at chosen frames, deterministic, aligned."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

import bimanual  # noqa: F401
from bimanual.demos.record import action_sequence_policy, run_episode

DOWN = np.array([1.0, 0.0, 0.0, 0.0])


def _actions(info):
    right = info["ee_pose"]["right"]
    return [
        np.r_[0.45, 0.2, 0.25, DOWN, 1, 0, right, 1, 0],
        np.r_[0.45, 0.2, 0.25, DOWN, 1, 0, 0.45, -0.2, 0.2, DOWN, 0, 0],
    ]


def test_capture_images_at_requested_frames_are_deterministic():
    env = gym.make("BimanualOpenJar-v0", obs_mode="state", image_size=48)
    _, info = env.reset(seed=0)
    start_images = env.unwrapped.sim.render_cameras()
    acts = _actions(info)
    wanted = [0, 5, 20, 40]
    a = run_episode(env, 0, action_sequence_policy(acts), record_every=12, capture=wanted)
    b = run_episode(env, 0, action_sequence_policy(acts), record_every=12, capture=wanted)
    assert a.frames["time"].shape[0] > 40
    for cam in ("front", "wrist_left", "wrist_right"):
        assert a.obs[cam]["frame_index"].tolist() == wanted
        assert a.obs[cam]["rgb"].shape == (4, 48, 48, 3)
        for key in ("rgb", "depth", "segmentation"):
            np.testing.assert_array_equal(a.obs[cam][key], b.obs[cam][key])
    np.testing.assert_array_equal(a.obs["front"]["rgb"][0], start_images["rgb"][0])
    # The right arm moves between frames 20 and 40: its wrist view changes, the front view too.
    assert not np.array_equal(a.obs["front"]["rgb"][2], a.obs["front"]["rgb"][3])
