"""Expert demonstrations end to end: record with images, read back, replay bit-identically."""

from __future__ import annotations

import numpy as np
import pytest

from bimanual.demos.dataset import DemoDataset
from bimanual.demos.record import record_dataset
from bimanual.demos.replay import replay_file


@pytest.mark.parametrize("task", ["open_jar", "open_drawer", "put_item_in_drawer", "hand_over_item"])
def test_expert_demo_records_and_replays_identically(tmp_path, task):
    path = tmp_path / f"{task}.h5"
    summary = record_dataset(path, task, 2, seed=0, progress=False)
    assert summary.total == 2
    with DemoDataset(path) as ds:
        assert len(ds) == 2
        arms = {ds[i].acting_arm for i in range(2)}
        assert arms == {"left", "right"}  # consecutive seeds alternate the acting arm
        demo = ds[0]
        assert demo.success
        for cam in ("front", "wrist_left", "wrist_right"):
            obs = demo.obs[cam]
            frames = obs["frame_index"]
            assert frames[0] == 0 and np.all(np.diff(frames) > 0)
            for arm in ("left", "right"):
                assert set(demo.keyframes[arm].tolist()) <= set(frames.tolist())
            assert obs["rgb"].shape[1:] == (128, 128, 3)
    result = replay_file(path, 1)
    assert result.identical, result.summary()
