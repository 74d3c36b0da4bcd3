"""``TrainConfig.label_pose``: a ``commanded`` label is the target of the expert's action of the
keyframe's step, an ``achieved`` one the hand's pose at the keyframe; on open_drawer the two
differ where the stabilizing hand presses on the cabinet top."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("bimanual_policies")

from bimanual import _native  # noqa: E402
from bimanual.demos.dataset import DemoDataset  # noqa: E402
from bimanual.demos.record import record_dataset  # noqa: E402
from bimanual_policies import labels  # noqa: E402
from bimanual_policies.config import get_config  # noqa: E402
from bimanual_policies.data import ARMS, KeyframeDataset  # noqa: E402
from bimanual_policies.language import LearnedWordEncoder  # noqa: E402
from bimanual_policies.saliency import make_saliency  # noqa: E402


def test_commanded_labels_are_the_experts_targets(tmp_path):
    path = tmp_path / "drawer.h5"
    record_dataset(path, "open_drawer", 1, seed=20, progress=False)
    with DemoDataset(path) as ds:
        lang = LearnedWordEncoder.from_instructions([d.instruction for d in ds], 16)
    n = int(_native.ARM_ACTION_DIM)
    cfgs = {p: get_config("cpu-small").replace(label_pose=p) for p in ("achieved", "commanded")}
    sets = {p: KeyframeDataset(path, "stabilizing", c, lang, make_saliency("none")) for p, c in cfgs.items()}
    assert sets["achieved"].samples == sets["commanded"].samples
    demo = sets["commanded"].demos[0]
    gap = 0.0
    for s in sets["commanded"].samples:
        a = ARMS.index(s.arm)
        step = int(demo.frames["keyframe_index"][s.keyframe])
        got = sets["commanded"].label(s)
        np.testing.assert_allclose(got["position"], demo.actions[step, a * n : a * n + 3])
        np.testing.assert_allclose(
            got["quaternion"], labels.normalise_quaternion(demo.actions[step, a * n + 3 : a * n + 7])
        )
        ach = sets["achieved"].label(s)
        np.testing.assert_allclose(ach["position"], demo.frames["tcp_pose"][s.keyframe, a, :3])
        assert got["gripper"] == ach["gripper"] and got["collision"] == ach["collision"]
        gap = max(gap, ach["position"][2] - got["position"][2])
    assert gap > 0.004  # the press: the expert sends the hand below where the top stops it
    with pytest.raises(ValueError, match="label_pose"):
        get_config("cpu").replace(label_pose="wished")


def test_label_pose_roles_limit_commanded_labels_to_some_roles(tmp_path):
    """``label_pose_roles=("stabilizing",)``: the stabilizing network's labels are the expert's
    targets, the acting network's stay where the hand got to (the pull the drawer stopped)."""
    path = tmp_path / "drawer.h5"
    record_dataset(path, "open_drawer", 1, seed=21, progress=False)
    with DemoDataset(path) as ds:
        lang = LearnedWordEncoder.from_instructions([d.instruction for d in ds], 16)
    base = get_config("cpu-small")
    cfg = base.replace(label_pose="commanded", label_pose_roles=("stabilizing",))
    for role, same_as in (("stabilizing", "commanded"), ("acting", "achieved")):
        got = KeyframeDataset(path, role, cfg, lang, make_saliency("none"))
        ref = KeyframeDataset(path, role, base.replace(label_pose=same_as), lang, make_saliency("none"))
        assert got.samples == ref.samples
        for s in got.samples:
            np.testing.assert_array_equal(got.label(s)["position"], ref.label(s)["position"])
    none = make_saliency("none")
    acting = KeyframeDataset(path, "acting", base.replace(label_pose="commanded"), lang, none)
    ours = KeyframeDataset(path, "acting", cfg, lang, none)
    assert any(  # the acting hand's pull: commanded past where the drawer stopped it
        not np.allclose(acting.label(s)["position"], ours.label(s)["position"]) for s in ours.samples
    )
    assert cfg.from_dict(cfg.to_dict()).label_pose_roles == ("stabilizing",)
    with pytest.raises(ValueError, match="label_pose_roles"):
        base.replace(label_pose_roles=("pulling",))


def test_local_mean_decoding():
    """``decode="local-mean"``: a sharp Q-map decodes to the arg-max voxel's centre, a flat block
    to the block's centre (the same voxel's, inside the grid), a tie of two neighbours halfway."""
    from bimanual_policies.policy import BimanualPolicy

    s = 10
    bounds = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]])
    idx = np.array([4, 5, 6])
    centre = labels.voxel_centre(idx, bounds, s)
    q = np.full((s, s, s), -50.0)
    q[4, 5, 6] = 50.0
    np.testing.assert_allclose(BimanualPolicy._local_mean(q, idx, bounds, s), centre, atol=1e-9)
    np.testing.assert_allclose(BimanualPolicy._local_mean(np.zeros((s, s, s)), idx, bounds, s), centre)
    q[5, 5, 6] = 50.0
    np.testing.assert_allclose(
        BimanualPolicy._local_mean(q, idx, bounds, s), centre + [0.05, 0, 0], atol=1e-9
    )
    corner = np.array([0, 0, 0])  # clipped at the faces: the mean of the 2^3 centres there
    np.testing.assert_allclose(BimanualPolicy._local_mean(np.zeros((s, s, s)), corner, bounds, s), [0.1] * 3)
