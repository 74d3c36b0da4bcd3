"""Demos through the policies' action encoding (``bimanual encoded-demos``): every moving arm's
target is a voxel centre of the episode's crop with its rotation on the 5-degree bins, the file
says who recorded it, and a file of one expert is never resumed by the other."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("bimanual_policies")

from bimanual import _native  # noqa: E402
from bimanual.demos.dataset import DatasetError, DemoDataset  # noqa: E402
from bimanual.demos.record import record_dataset  # noqa: E402
from bimanual_policies import labels  # noqa: E402
from bimanual_policies.cli import main as policies_main  # noqa: E402
from bimanual_policies.config import get_config  # noqa: E402
from bimanual_policies.data import ARMS, KeyframeDataset  # noqa: E402
from bimanual_policies.encoded import expert_name, expert_through_encoding, quantize_action  # noqa: E402
from bimanual_policies.language import LearnedWordEncoder  # noqa: E402
from bimanual_policies.saliency import make_saliency  # noqa: E402

N = int(_native.ARM_ACTION_DIM)
BOUNDS = np.array([[0.0, -0.4, -0.1], [0.8, 0.4, 0.7]])


def _info(left_pose, right_pose):
    poses = {"left": np.asarray(left_pose), "right": np.asarray(right_pose)}
    return {"voxel_bounds": BOUNDS, "ee_pose": poses}


def test_a_moving_target_goes_to_its_voxel_centre_and_bins_a_held_one_stays():
    here = [0.30, 0.10, 0.30, 1.0, 0.0, 0.0, 0.0]
    target = [0.4071, -0.1213, 0.0299, 0.0, 0.7071, 0.7071, 0.03]
    action = np.array([*here, 1.0, 1.0, *target, 0.0, 0.0], np.float32)
    out = quantize_action(action, _info(here, [0.5, -0.3, 0.5, 1, 0, 0, 0]), 50)
    assert np.array_equal(out[:N], action[:N])  # the left arm is sent its own pose: held
    moved = out[N : 2 * N]
    idx = labels.voxel_index(np.asarray(target[:3]), BOUNDS, 50)
    assert np.allclose(moved[:3], labels.voxel_centre(idx, BOUNDS, 50), atol=1e-6)
    assert np.abs(moved[:3] - np.asarray(target[:3])).max() <= 0.8 / 50 / 2 + 1e-6  # within half a voxel
    bins = labels.quaternion_to_bins(np.asarray(target[3:7]))
    assert np.array_equal(labels.quaternion_to_bins(moved[3:7]), bins)
    assert np.allclose(labels.quaternion_to_bins(labels.bins_to_quaternion(bins)), bins)
    assert moved[7] == 0.0 and moved[8] == 0.0  # gripper and collision entries as sent
    # a target outside the crop keeps its position (there is no voxel to label it with)
    far = action.copy()
    far[N : N + 3] = [0.4, 0.0, 0.9]
    assert np.allclose(quantize_action(far, _info(here, here), 50)[N : N + 3], [0.4, 0.0, 0.9])
    with pytest.raises(ValueError, match="shape"):
        quantize_action(action[:9], _info(here, here), 50)
    with pytest.raises(ValueError, match="voxel_size"):
        expert_through_encoding(0)


def test_encoded_demos_move_on_voxel_centres_and_say_so(tmp_path):
    path = tmp_path / "handover_encoded.h5"
    assert policies_main(
        ["encoded-demos", "--task", "hand_over_item", "--episodes", "1", "--seed", "11", "--out", str(path),
         "--no-progress"]
    ) == 0  # fmt: skip
    with DemoDataset(path) as ds:
        assert ds.attrs["expert"] == expert_name(50) == "encoded-50"
        demo = ds[0]
        instructions = [d.instruction for d in ds]
        assert demo.success
    c, hw = np.asarray(demo.crop_centre, np.float64), float(demo.crop_half_width)
    bounds = np.stack([c - hw, c + hw])
    centred = 0
    for a in demo.actions:
        for k in range(len(ARMS)):
            p = a[k * N : k * N + 3].astype(np.float64)
            idx = labels.voxel_index(p, bounds, 50)
            if idx is not None and np.allclose(p, labels.voxel_centre(idx, bounds, 50), atol=1e-5):
                centred += 1
    assert centred >= len(demo.actions)  # at least one arm's target per step is a voxel centre
    # the training data knows who recorded the demos (run.json's demo_expert)
    cfg = get_config("cpu-small")
    lang = LearnedWordEncoder.from_instructions(instructions, cfg.model.lang_tokens)
    assert KeyframeDataset(path, "acting", cfg, lang, make_saliency("none")).demo_expert == "encoded-50"
    # the scripted expert does not append to it, nor the encoding to a scripted file
    with pytest.raises(DatasetError, match="expert"):
        record_dataset(path, "hand_over_item", 2, 11, progress=False)
    plain = tmp_path / "handover.h5"
    record_dataset(plain, "hand_over_item", 1, 11, progress=False, images=False)
    with DemoDataset(plain) as ds:
        assert "expert" not in ds.attrs
    # a config that trains on encoded demos (cpu-encoded) refuses the scripted expert's
    assert get_config("cpu-encoded").demo_expert == "encoded-50"
    wants = cfg.replace(demo_expert="encoded-50")
    with pytest.raises(DatasetError, match="encoded-demos"):
        KeyframeDataset(plain, "acting", wants, lang, make_saliency("none"))
    assert KeyframeDataset(path, "acting", wants, lang, make_saliency("none")).demo_expert == "encoded-50"
    with pytest.raises(DatasetError, match="expert"):
        record_dataset(
            plain, "hand_over_item", 2, 11, progress=False, images=False,
            policy=expert_through_encoding(50), expert=expert_name(50),
        )  # fmt: skip
