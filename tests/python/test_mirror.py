"""Mirror augmentation (``TrainConfig.mirror``): a mirrored grid is the grid of the mirrored points,
a mirrored draw swaps the arms everywhere they appear, validation sets never mirror, open_jar
refuses it, and the rotation loss leaves mirrored draws out."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

pytest.importorskip("bimanual_policies")

from bimanual import _native  # noqa: E402
from bimanual.demos.dataset import DemoDataset  # noqa: E402
from bimanual.demos.record import record_dataset  # noqa: E402
from bimanual_policies import labels  # noqa: E402
from bimanual_policies.config import get_config  # noqa: E402
from bimanual_policies.data import (  # noqa: E402
    KeyframeDataset,
    collate,
    mirror_grid,
    mirror_instruction,
    mirror_low_dim,
)
from bimanual_policies.language import LearnedWordEncoder  # noqa: E402
from bimanual_policies.model import policy_loss, random_batch  # noqa: E402
from bimanual_policies.saliency import make_saliency  # noqa: E402


@pytest.mark.parametrize("k", [0, 1])
def test_a_mirrored_grid_is_the_grid_of_the_mirrored_points(k):
    rng = np.random.default_rng(3)
    size = 20
    bounds = np.array([[0.1, 0.05, 0.0], [0.9, 0.85, 0.8]], np.float32)
    pts = rng.uniform(bounds[0], bounds[1], (3000, 3)).astype(np.float32)
    rgb = rng.uniform(0, 1, (3000, 3)).astype(np.float32)
    att = rng.uniform(0, 1, (3000, k)).astype(np.float32) if k else None
    grid = _native.voxelize(pts, rgb, bounds, size, attention=att)
    flip = np.array([1, -1, 1], np.float32)
    m_bounds = np.stack([bounds[1] * flip, bounds[0] * flip]).astype(np.float32)
    m_bounds = np.stack([m_bounds.min(0), m_bounds.max(0)])
    want = _native.voxelize(pts * flip, rgb, m_bounds, size, attention=att)
    got = mirror_grid(grid, k)
    np.testing.assert_array_equal(got, want)  # the same bits
    assert (got[_native.voxel_channels(k)["occupancy"]] == want[_native.voxel_channels(k)["occupancy"]]).all()
    np.testing.assert_array_equal(mirror_grid(got, k), grid)  # a reflection twice is none


def test_instruction_and_proprio_swap_the_arms():
    text = "hold the drawer with left hand and open the bottom drawer with right hand"
    assert (
        mirror_instruction(text)
        == "hold the drawer with right hand and open the bottom drawer with left hand"
    )
    assert mirror_instruction(mirror_instruction(text)) == text
    fields = list(_native.LOW_DIM_FIELDS)
    low = np.arange(len(fields), dtype=np.float32)
    out = mirror_low_dim(low)
    for i, name in enumerate(fields):
        other = name.replace("left_", "@").replace("right_", "left_").replace("@", "right_")
        assert out[fields.index(other)] == low[i]
    assert out[fields.index("time")] == low[fields.index("time")]


@pytest.fixture(scope="module")
def drawer(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("mirror") / "drawer.h5"
    record_dataset(path, "open_drawer", 2, seed=20, progress=False)
    return path


def _encoder(path: Path, n: int) -> LearnedWordEncoder:
    with DemoDataset(path) as ds:
        return LearnedWordEncoder.from_instructions([d.instruction for d in ds], n)


def test_a_mirrored_draw(drawer):
    cfg = get_config("cpu-small").replace(augment=False, mirror=True)
    lang = _encoder(drawer, cfg.model.lang_tokens)
    ds = KeyframeDataset(drawer, "stabilizing", cfg, lang, make_saliency("none"))
    i = next(j for j, s in enumerate(ds.samples) if not s.stay)
    seeds = range(200)
    on = [s for s in seeds if ds.mirrored(s)]
    off = [s for s in seeds if not ds.mirrored(s)]
    assert 60 < len(on) < 140  # about half
    plain, mirrored = ds[(i, off[0])], ds[(i, on[0])]
    assert not plain["mirrored"] and mirrored["mirrored"]
    k = cfg.saliency_channels
    np.testing.assert_array_equal(mirrored["voxels"].numpy(), mirror_grid(plain["voxels"].numpy(), k))
    s = cfg.model.voxel_size
    want = plain["translation"].numpy().copy()
    want[1] = s - 1 - want[1]
    np.testing.assert_array_equal(mirrored["translation"].numpy(), want)
    assert int(mirrored["translation_flat"]) == labels.flat_voxel(want, s)
    assert int(mirrored["arm"]) == 1 - int(plain["arm"])
    np.testing.assert_array_equal(mirrored["low_dim"].numpy(), mirror_low_dim(plain["low_dim"].numpy()))
    demo = ds.demos[ds.samples[i].demo]
    want_lang, _ = lang.encode(mirror_instruction(demo.instruction))
    np.testing.assert_array_equal(mirrored["lang"].numpy(), want_lang)
    for key in ("gripper", "collision", "rotation"):  # not reflected (rotation: left out of the loss)
        assert torch.equal(mirrored[key], plain[key])
    # A validation set never mirrors, whatever the seed.
    val = KeyframeDataset(drawer, "stabilizing", cfg, lang, make_saliency("none"), augment=False)
    assert not any(val.mirrored(s) for s in on)
    assert not val[(i, on[0])]["mirrored"]


def test_mirror_roles_mirror_only_their_roles(drawer):
    cfg = get_config("cpu-small").replace(augment=False, mirror=True, mirror_roles=("acting",))
    lang = _encoder(drawer, cfg.model.lang_tokens)
    acting = KeyframeDataset(drawer, "acting", cfg, lang, make_saliency("none"))
    stab = KeyframeDataset(drawer, "stabilizing", cfg, lang, make_saliency("none"))
    seeds = range(100)
    assert 20 < sum(acting.mirrored(s) for s in seeds) < 80
    assert not any(stab.mirrored(s) for s in seeds)
    i = next(j for j, s in enumerate(stab.samples) if not s.stay)
    assert not any(bool(stab[(i, s)]["mirrored"]) for s in range(8))  # the flag still batches
    assert cfg.replace().mirror_roles == ("acting",)  # a tuple through the config's round trip
    from bimanual_policies.config import TrainConfig

    assert TrainConfig.from_dict(cfg.to_dict()).mirror_roles == ("acting",)
    with pytest.raises(ValueError, match="mirror_roles"):
        cfg.replace(mirror_roles=("both",))


def test_open_jar_refuses_mirroring(tmp_path):
    path = tmp_path / "jar.h5"
    record_dataset(path, "open_jar", 1, seed=20, progress=False)
    cfg = get_config("cpu-small").replace(mirror=True)
    with pytest.raises(ValueError, match="not for open_jar"):
        KeyframeDataset(path, "acting", cfg, _encoder(path, cfg.model.lang_tokens), make_saliency("none"))


def test_the_rotation_loss_leaves_mirrored_draws_out():
    cfg = get_config("cpu-small").model
    from bimanual_policies.model import build_model
    from bimanual_policies.train import forward

    torch.manual_seed(0)
    model = build_model(cfg, 10, 32)
    batch = random_batch(cfg, 10, 32, batch=4, seed=1)
    batch["mirrored"] = torch.tensor([True, False, True, False])
    with torch.no_grad():
        out = forward(model, batch)
        _, terms = policy_loss(out, batch)
        changed = dict(batch, rotation=batch["rotation"].clone())
        changed["rotation"][[0, 2]] = (changed["rotation"][[0, 2]] + 7) % cfg.rotation_bins
        _, terms2 = policy_loss(out, changed)
        assert torch.equal(terms["rotation"], terms2["rotation"])
        changed["rotation"][1] = (changed["rotation"][1] + 7) % cfg.rotation_bins
        assert not torch.equal(terms["rotation"], policy_loss(out, changed)[1]["rotation"])
        # No draw mirrored: the plain PerAct sum.
        plain = dict(batch, mirrored=torch.zeros(4, dtype=torch.bool))
        del batch["mirrored"]
        torch.testing.assert_close(policy_loss(out, plain)[0], policy_loss(out, batch)[0])


def test_collate_keeps_the_flag(drawer):
    cfg = get_config("cpu-small").replace(augment=False, mirror=True)
    ds = KeyframeDataset(
        drawer, "acting", cfg, _encoder(drawer, cfg.model.lang_tokens), make_saliency("none")
    )
    b = collate([ds[(0, s)] for s in range(4)])
    assert b["mirrored"].dtype == torch.bool and b["mirrored"].shape == (4,)


def test_a_mirrored_rotation_label_is_the_reflected_grasp_either_way_round():
    from scipy.spatial.transform import Rotation

    from bimanual_policies.data import mirror_rotation_bins

    rng = np.random.default_rng(5)
    m = np.diag([1.0, -1.0, 1.0])
    for _ in range(20):
        q = Rotation.random(random_state=rng).as_quat()  # (x, y, z, w)
        a, b = (labels.quaternion_to_matrix(labels.bins_to_quaternion(x)) for x in mirror_rotation_bins(q))
        r = labels.quaternion_to_matrix(q)
        for got in (a, b):
            assert np.linalg.det(got) == pytest.approx(1.0, abs=1e-6)  # a rotation, not a reflection
            # the approach axis is the reflected one (to the 5-degree bins), the finger axis the
            # reflected one's line
            assert got[:, 2] @ (m @ r[:, 2]) > np.cos(np.radians(9))
            assert abs(got[:, 1] @ (m @ r[:, 1])) > np.cos(np.radians(9))
        assert a[:, 0] @ b[:, 0] < -np.cos(np.radians(9))  # the two: half a turn apart about z
    # a reflection twice is none: the reflected label of the reflected label is the label's bin
    q = Rotation.from_euler("xyz", [180, 0, 30], degrees=True).as_quat()
    back = labels.bins_to_quaternion(
        mirror_rotation_bins(labels.bins_to_quaternion(mirror_rotation_bins(q)[0]))[0]
    )
    np.testing.assert_array_equal(labels.quaternion_to_bins(back), labels.quaternion_to_bins(q))


def test_either_way_round_the_loss_takes_the_nearer_label(drawer):
    from bimanual_policies.model import build_model
    from bimanual_policies.train import forward

    cfg = get_config("cpu-small").replace(augment=False, mirror=True, mirror_rotation="either")
    lang = _encoder(drawer, cfg.model.lang_tokens)
    ds = KeyframeDataset(drawer, "acting", cfg, lang, make_saliency("none"))
    i = next(j for j, s in enumerate(ds.samples) if not s.stay)
    on = next(s for s in range(100) if ds.mirrored(s))
    off = next(s for s in range(100) if not ds.mirrored(s))
    plain, mirrored = ds[(i, off)], ds[(i, on)]
    assert torch.equal(plain["rotation_alt"], plain["rotation"])  # not mirrored: one label
    from bimanual_policies.data import mirror_rotation_bins

    quat = labels.bins_to_quaternion(plain["rotation"].numpy())
    want = mirror_rotation_bins(ds.label(ds.samples[i])["quaternion"])
    np.testing.assert_array_equal(mirrored["rotation"].numpy(), want[0])
    np.testing.assert_array_equal(mirrored["rotation_alt"].numpy(), want[1])
    assert quat.shape == (4,)
    batch = collate([plain, mirrored])
    torch.manual_seed(0)
    model = build_model(cfg.model, int(plain["voxels"].shape[0]), lang.dim)
    with torch.no_grad():
        out = forward(model, batch)
        _, terms = policy_loss(out, batch)
        ce = [
            torch.nn.functional.cross_entropy(
                out.rotation.reshape(6, -1), batch[k].reshape(-1), reduction="none"
            )
            .reshape(2, 3)
            .sum(1)
            for k in ("rotation", "rotation_alt")
        ]
        assert float(terms["rotation"]) == pytest.approx(float(torch.minimum(*ce).mean()), rel=1e-5)
        assert float(ce[0][1]) != pytest.approx(float(ce[1][1]))  # the mirrored draw: two labels
    with pytest.raises(ValueError, match="mirror_rotation"):
        cfg.replace(mirror_rotation="flip")
