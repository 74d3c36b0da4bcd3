"""``TrainConfig.start_noise``: an arm's first keyframe that only moves its hand a few cm from its
start pose, gripper unchanged (the experts' start-noise move), is not a call with ``drop``."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("bimanual_policies")

from bimanual.demos.dataset import DemoDataset  # noqa: E402
from bimanual.demos.record import record_dataset  # noqa: E402
from bimanual_policies.config import get_config  # noqa: E402
from bimanual_policies.data import START_NOISE_RADIUS, KeyframeDataset, start_noise_keyframe  # noqa: E402
from bimanual_policies.language import LearnedWordEncoder  # noqa: E402
from bimanual_policies.saliency import make_saliency  # noqa: E402


def _frames(offset: float, close_at: int | None = None) -> dict:
    tcp = np.zeros((20, 2, 7))
    tcp[:, :, 6] = 1.0
    tcp[5:, 0, 0] = offset  # arm 0 has moved by ``offset`` from frame 5 on
    grip = np.ones((20, 2), bool)
    if close_at is not None:
        grip[close_at:, 0] = False
    return {"tcp_pose": tcp, "gripper_open": grip}


def test_the_start_noise_keyframe_is_a_short_first_move_with_the_gripper_unchanged():
    assert start_noise_keyframe([5, 12], _frames(0.02), 0) == 5
    assert start_noise_keyframe([5, 12], _frames(START_NOISE_RADIUS * 2), 0) is None  # a real move
    assert start_noise_keyframe([5, 12], _frames(0.02, close_at=3), 0) is None  # the gripper changed
    assert start_noise_keyframe([], _frames(0.02), 0) is None
    assert start_noise_keyframe([5], _frames(0.02), 1) == 5  # arm 1 never left its start pose


def test_dropping_the_start_noise_removes_a_call_from_the_demos(tmp_path):
    path = tmp_path / "drawer.h5"
    record_dataset(path, "open_drawer", 1, seed=20, progress=False)
    with DemoDataset(path) as ds:
        lang = LearnedWordEncoder.from_instructions([d.instruction for d in ds], 16)
        demo = next(iter(ds))
        keyframes = {arm: [int(k) for k in demo.keyframes[arm]] for arm in ("left", "right")}
        frames = demo.frames
    noisy = [
        arm for a, arm in enumerate(("left", "right")) if start_noise_keyframe(keyframes[arm], frames, a)
    ]
    assert noisy, "the expert's demo has a start-noise keyframe"
    cfg = get_config("cpu-small")
    sets = {
        m: {
            r: KeyframeDataset(path, r, cfg.replace(start_noise=m), lang, make_saliency("none"))
            for r in ("acting", "stabilizing")
        }
        for m in ("keep", "drop")
    }
    for role in ("acting", "stabilizing"):
        keep, drop = sets["keep"][role], sets["drop"][role]
        arm = keep.samples[0].arm
        calls = {m: max(s.keyframe_number for s in sets[m][role].samples) for m in ("keep", "drop")}
        if arm in noisy:
            assert any("start noise" in m for m in drop.dropped)
            assert calls["drop"] == calls["keep"] - 1  # one call fewer
            first = [s for s in drop.samples if s.frame == 0][0]
            assert first.keyframe != keyframes[arm][0]  # frame 0 is labelled with the next keyframe
        else:
            assert not any("start noise" in m for m in drop.dropped)
    with pytest.raises(ValueError, match="start_noise"):
        cfg.replace(start_noise="sometimes")
