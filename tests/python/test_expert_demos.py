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


def test_step_end_keyframes_are_the_ends_of_the_experts_moves(tmp_path):
    import h5py

    from bimanual.demos.dataset import DatasetError
    from bimanual.demos.keyframes import step_end_frames

    path = tmp_path / "drawer_steps.h5"
    record_dataset(path, "open_drawer", 1, seed=5, progress=False, keyframe_rule="step-end")
    with DemoDataset(path) as ds:
        assert ds.attrs["keyframe_rule"] == "step-end"
        demo = ds[0]
    ends = step_end_frames(demo.frames["keyframe_index"], demo.num_steps)
    frames = set(demo.obs["front"]["frame_index"].tolist())
    for a, arm in enumerate(("left", "right")):
        kfs = demo.keyframes[arm].tolist()
        assert set(kfs) <= frames  # every keyframe has its images
        assert kfs[-1] == demo.num_frames - 1
        target = demo.actions[:, 9 * a : 9 * a + 8]
        for k in kfs[:-1]:
            step = int(demo.frames["keyframe_index"][k])
            assert k == ends[step]  # a step's last frame ...
            new = step == 0 or not np.array_equal(target[step], target[step - 1])
            grip = demo.frames["gripper_open"][:, a]
            assert new or grip[k] != grip[ends[step - 1]]  # ... of a step the arm moves in
            # where the step's action sent the arm (within the env's move tolerance)
            assert (
                np.linalg.norm(demo.frames["tcp_pose"][k, a, :3] - demo.actions[step, 9 * a : 9 * a + 3])
                < 0.02
            )
    # a file of one rule is not resumed with the other
    with pytest.raises(DatasetError, match="keyframe_rule"):
        record_dataset(path, "open_drawer", 2, seed=5, progress=False)
    # a file from before the attribute was recorded with PerAct's rule, and resumes as such
    old = tmp_path / "old.h5"
    record_dataset(old, "open_drawer", 1, seed=5, progress=False, images=False)
    with h5py.File(old, "r+") as f:
        del f["data"].attrs["keyframe_rule"]
    with DemoDataset(old) as ds:
        assert ds.attrs["keyframe_rule"] == "peract"
    assert record_dataset(old, "open_drawer", 1, seed=5, progress=False, images=False).total == 1
