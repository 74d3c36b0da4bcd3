"""The U-Net's offset head (``ModelConfig.translation_offset``): where in its voxel a target lies,
labelled from the demos, learned, and used when acting."""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch

pytest.importorskip("bimanual_policies")

from bimanual.demos.record import record_dataset  # noqa: E402
from bimanual_policies import labels  # noqa: E402
from bimanual_policies.config import ModelConfig, TrainConfig, get_config  # noqa: E402
from bimanual_policies.data import KeyframeDataset, collate  # noqa: E402
from bimanual_policies.language import LearnedWordEncoder  # noqa: E402
from bimanual_policies.model import (  # noqa: E402
    VoxelUNet,
    accuracy,
    build_model,
    policy_loss,
    random_batch,
)
from bimanual_policies.policy import BimanualPolicy  # noqa: E402
from bimanual_policies.saliency import make_saliency  # noqa: E402
from bimanual_policies.train import forward, make_optimizer, train  # noqa: E402

OFFSET = {"model": {"translation_offset": True}}


@pytest.fixture(scope="module")
def demos(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("demos") / "drawer.h5"
    record_dataset(path, "open_drawer", 2, seed=20, progress=False)
    return path


def _dataset(path: Path, cfg: TrainConfig, role: str = "stabilizing") -> KeyframeDataset:
    from bimanual.demos.dataset import DemoDataset

    with DemoDataset(path) as ds:
        lang = LearnedWordEncoder.from_instructions([d.instruction for d in ds], cfg.model.lang_tokens)
    return KeyframeDataset(path, role, cfg, lang, make_saliency(cfg.saliency))


def _position(item: dict, bounds: np.ndarray, size: int) -> np.ndarray:
    """Where the label sends the arm: its voxel's centre plus the offset."""
    res = (bounds[1] - bounds[0]) / size
    centre = labels.voxel_centre(item["translation"].numpy(), bounds, size)
    return centre + item["offset"].numpy().astype(np.float64) * res


def test_voxel_offset_gives_the_position_back():
    bounds = np.array([[0.1, -0.4, 0.0], [0.9, 0.4, 0.8]])
    rng = np.random.default_rng(0)
    for p in rng.uniform(bounds[0], bounds[1], (200, 3)):
        idx = labels.voxel_index(p, bounds, 50)
        off = labels.voxel_offset(p, idx, bounds, 50)
        assert off.dtype == np.float32 and np.all(np.abs(off) <= 0.5)
        back = labels.voxel_centre(idx, bounds, 50) + off * (bounds[1] - bounds[0]) / 50
        assert np.allclose(back, p, atol=1e-6)


def test_offset_labels_are_the_label_pose_within_its_voxel(demos):
    cfg = get_config("cpu-small").replace(**OFFSET)
    d = _dataset(demos, cfg)
    assert len(d) > 0
    for i in range(len(d)):
        item, s = d[(i, None)], d.samples[i]
        demo = d.demos[s.demo]
        bounds = demo.bounds.astype(np.float64)
        want = d.label(s)["position"]
        assert np.allclose(_position(item, bounds, d.size), want, atol=1e-5)
    # Augmented draws: the offset follows the moved label.
    aug = _dataset(demos, cfg.replace(augment=True))
    for i in range(min(len(aug), 6)):
        item, s = aug[(i, 1000 + i)], aug.samples[i]
        m = aug.augmentation(i, 1000 + i)
        want = aug.label(s)["position"]
        if m is not None:
            want = m[:3, :3] @ want + m[:3, 3]
        bounds = aug.demos[s.demo].bounds.astype(np.float64)
        assert np.allclose(_position(item, bounds, aug.size), want, atol=1e-5)
    # Without the option the batch has no offset (older runs' batches are unchanged).
    assert "offset" not in _dataset(demos, get_config("cpu-small"))[(0, None)]


def test_mirrored_offsets_reflect_y_about_the_grid_centre(demos):
    cfg = get_config("cpu-small").replace(mirror=True, augment=False, **OFFSET)
    d = _dataset(demos, cfg)
    seen = 0
    for seed in range(40):
        if not d.mirrored(seed):
            continue
        item, s = d[(0, seed)], d.samples[0]
        bounds = d.demos[s.demo].bounds.astype(np.float64)
        p = d.label(s)["position"].copy()
        p[1] = bounds[0][1] + bounds[1][1] - p[1]  # reflected about the grid's centre plane
        assert np.allclose(_position(item, bounds, d.size), p, atol=1e-5)
        seen += 1
    assert seen > 0


def test_offset_head_loss_metrics_and_config():
    with pytest.raises(ValueError, match="translation_offset needs the unet"):
        ModelConfig(architecture="patch", translation_offset=True)
    cfg = get_config("cpu-small").replace(**OFFSET)
    assert TrainConfig.from_dict(cfg.to_dict()) == cfg
    old = cfg.to_dict()
    del old["model"]["translation_offset"]  # a run from before the option: loaded as what it did
    assert not TrainConfig.from_dict(old).model.translation_offset
    from bimanual_policies.cli import add_train_arguments, config_from_args

    p = argparse.ArgumentParser()
    add_train_arguments(p)
    on = config_from_args(p.parse_args(["--data", "d.h5", "--out", "r", "--translation-offset"]))
    assert on.model.translation_offset

    m = cfg.model
    net = VoxelUNet(m, 10, 16)
    b = random_batch(m, 10, 16, batch=4, seed=1)
    out = forward(net, b)
    assert out.offset is not None and out.offset.shape == (4, 3) and out.offset.abs().max() < 0.5
    loss, terms = policy_loss(out, b)
    off = torch.nn.functional.smooth_l1_loss(out.offset, b["offset"], beta=0.1, reduction="none")
    want = off.sum(1).mean()
    assert torch.allclose(terms["offset"], want)
    assert torch.allclose(loss, sum(terms.values()))
    loss.backward()
    # The offset: a place in the voxel the heads read, so a perfect offset leaves only the voxel's error.
    exact = dataclasses.replace(out, offset=b["offset"])
    exact = dataclasses.replace(exact, translation=torch.full_like(out.translation, -1e3))
    for k, (x, y, z) in enumerate(b["translation"].tolist()):
        exact.translation[k, x, y, z] = 0.0
    assert accuracy(exact, b)["trans_err_fine_vox"] < 1e-6
    assert accuracy(dataclasses.replace(exact, offset=torch.zeros(4, 3)), b)["trans_err_fine_vox"] > 0.1
    with pytest.raises(ValueError, match="no offset labels"):
        policy_loss(out, {k: v for k, v in b.items() if k != "offset"})
    # Without the head nothing changes: no term, no metric.
    plain = build_model(get_config("cpu-small").model, 10, 16)
    b0 = random_batch(get_config("cpu-small").model, 10, 16, batch=4, seed=1)
    o0 = forward(plain, b0)
    assert o0.offset is None and "offset" not in policy_loss(o0, b0)[1]
    assert "trans_err_fine_vox" not in accuracy(o0, b0)


def test_the_offset_head_reads_where_the_points_lie_around_the_voxel(demos):
    from bimanual import _native

    m = get_config("cpu-small").replace(**OFFSET).model
    net = VoxelUNet(m, 10, 16)
    s = m.voxel_size
    ch = _native.voxel_channels(0)
    bounds = torch.tensor([[[0.2, -0.4, 0.0], [1.0, 0.4, 0.8]]])
    res = 0.8 / s
    grid = torch.zeros(1, 10, s, s, s)
    at = torch.tensor([[7, 9, 11]])
    # one point cloud voxel above the target's, its points 0.3 voxel above that voxel's centre
    grid[0, ch["occupancy"], 7, 9, 12] = 1.0
    grid[0, ch["xyz"] : ch["xyz"] + 3, 7, 9, 12] = bounds[0, 0] + res * (torch.tensor([7, 9, 12]) + 0.5)
    grid[0, ch["xyz"] + 2, 7, 9, 12] += 0.3 * res
    local = net._local_geometry(grid, at, bounds).reshape(27, 4)
    k = [(0, 0, 1) == (i, j, kk) for i in (-1, 0, 1) for j in (-1, 0, 1) for kk in (-1, 0, 1)].index(True)
    assert torch.allclose(local[k], torch.tensor([0.0, 0.0, 1.3, 1.0]), atol=1e-4)
    assert local[[i for i in range(27) if i != k]].abs().sum() == 0
    with pytest.raises(ValueError, match="needs the crop"):
        net(
            grid,
            torch.zeros(1, 7),
            torch.zeros(1, m.lang_tokens, 16),
            torch.ones(1, m.lang_tokens, dtype=torch.bool),
            torch.zeros(1, dtype=torch.long),
        )
    # A mirrored draw's crop is mirrored with its grid: the same points, y negated, the block flipped in y.
    cfg = get_config("cpu-small").replace(mirror=True, augment=False, **OFFSET)
    d = _dataset(demos, cfg)
    seed = next(k for k in range(40) if d.mirrored(k))
    near = 0
    for i in range(len(d)):
        plain, mirrored = d[(i, None)], d[(i, seed)]
        a = net._local_geometry(plain["voxels"][None], plain["translation"][None], plain["bounds"][None])
        b = net._local_geometry(
            mirrored["voxels"][None], mirrored["translation"][None], mirrored["bounds"][None]
        )
        a, b = a.reshape(3, 3, 3, 4), b.reshape(3, 3, 3, 4).flip(1)
        b[..., 1] *= -1
        assert torch.allclose(a, b, atol=1e-4)
        near += int(a[..., 3].sum() > 0)
    assert near > 0  # some labels lie next to points (a grasp, the hand on the top)


def test_the_offset_head_fits_the_labels_and_the_policy_goes_there(demos, tmp_path):
    cfg = get_config("cpu-small").replace(optimizer="adamw", lr=2e-3, **OFFSET)
    d = _dataset(demos, cfg)
    batch = collate([d[(i, None)] for i in range(4)])
    torch.manual_seed(0)
    model = build_model(d.cfg.role_model("stabilizing"), 10, d.language.dim)
    opt = make_optimizer(cfg, model.parameters())
    first = None
    for _ in range(300):
        opt.zero_grad()
        loss, terms = policy_loss(forward(model, batch), batch)
        first = terms["offset"].item() if first is None else first
        if terms["offset"].item() < 0.1 * first:
            break
        loss.backward()
        opt.step()
    assert terms["offset"].item() < 0.1 * first, (first, terms["offset"].item())

    run = tmp_path / "run"
    train(
        cfg.replace(steps=2, log_every=1, checkpoint_every=2, val_every=0, language="learned"),
        demos,
        run,
        progress=False,
    )
    policy = BimanualPolicy.load(run)
    assert policy.cfg.model.translation_offset
    env = gym.make("BimanualOpenDrawer-v0", attention_heads=(), voxel_size=cfg.model.voxel_size)
    obs, info = env.reset(seed=5)
    p = policy.predict(obs, info, "stabilizing", 0)
    bounds = np.asarray(info["voxel_bounds"], dtype=np.float64)
    centre = labels.voxel_centre(p.voxel, bounds, cfg.model.voxel_size)
    res = (bounds[1] - bounds[0]) / cfg.model.voxel_size
    assert np.all(np.abs(p.position - centre) <= 0.5 * res + 1e-9)
    assert not np.allclose(p.position, centre)  # sent within the voxel, not to its centre
    assert labels.voxel_index(p.position, bounds, cfg.model.voxel_size) is not None
    env.close()
