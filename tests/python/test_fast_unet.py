"""The ``cpu`` U-Net's fast paths against the reference computations they replace: the stem on
the occupied cells only against the dense k2 s2 convolution, the 1x1x1 convolutions as 1-D ones,
and the dataset's kept grids against fresh builds, bit for bit."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import torch
import torch.nn.functional as F

pytest.importorskip("bimanual_policies")

from bimanual.demos.record import record_dataset  # noqa: E402
from bimanual_policies import model as model_mod  # noqa: E402
from bimanual_policies.config import get_config  # noqa: E402
from bimanual_policies.data import KeyframeDataset  # noqa: E402
from bimanual_policies.language import LearnedWordEncoder  # noqa: E402
from bimanual_policies.model import VoxelUNet, _pointwise, occupied_stem, policy_loss, random_batch  # noqa: E402
from bimanual_policies.saliency import make_saliency  # noqa: E402


@pytest.fixture(scope="module")
def demos(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("demos") / "jar.h5"
    record_dataset(path, "open_jar", 1, seed=31, progress=False)
    return path


def _sparse_grid(batch: int, channels: int, size: int, fraction: float, seed: int) -> torch.Tensor:
    """A grid as the env makes them: a few occupied voxels (last channel 1), all else zero."""
    g = torch.Generator().manual_seed(seed)
    occupied = torch.rand(batch, 1, size, size, size, generator=g) < fraction
    grid = torch.randn(batch, channels, size, size, size, generator=g) * occupied
    grid[:, -1:] = occupied.float()
    return grid


@pytest.mark.parametrize("fraction", [0.0, 0.03, 1.0])
def test_occupied_stem_is_the_dense_convolution(fraction):
    x = _sparse_grid(3, 6, 10, fraction, seed=1)
    w = torch.randn(5, 6, 2, 2, 2, requires_grad=True)
    b = torch.randn(5, requires_grad=True)
    dense = F.conv3d(x, w, b, stride=2)
    ours = occupied_stem(x, x[:, -1] != 0, w, b)  # channels-last
    assert ours.shape == (3, 5, 5, 5, 5)
    assert torch.allclose(ours.permute(0, 4, 1, 2, 3), dense, atol=1e-5)
    g = torch.randn_like(dense)
    gw_dense, gb_dense = torch.autograd.grad((dense * g).sum(), (w, b))
    gw, gb = torch.autograd.grad((ours.permute(0, 4, 1, 2, 3) * g).sum(), (w, b))
    assert torch.allclose(gw, gw_dense, atol=1e-4) and torch.allclose(gb, gb_dense, atol=1e-4)
    # without a bias, and a mask that names a nonzero voxel empty gives a different answer
    assert torch.allclose(
        occupied_stem(x, x[:, -1] != 0, w, None).permute(0, 4, 1, 2, 3), F.conv3d(x, w, None, 2), atol=1e-5
    )
    if 0 < fraction < 1:
        wrong = torch.zeros_like(x[:, -1], dtype=torch.bool)
        assert not torch.allclose(occupied_stem(x, wrong, w, b).permute(0, 4, 1, 2, 3), dense, atol=1e-3)
    with pytest.raises(ValueError, match="kernel"):
        occupied_stem(x, x[:, -1] != 0, torch.zeros(5, 6, 3, 3, 3), None)


def _small_unet(fine: str, **kw):
    """``cpu-small``'s U-Net on a 16^3 grid with fine level ``fine`` (trilinear and the
    concatenated skip for ``conv``, the learned upsampling and the sum otherwise)."""
    return dataclasses.replace(
        get_config("cpu-small").model,
        voxel_size=16,
        unet_fine=fine,
        unet_upsample="trilinear" if fine == "conv" else "learned",
        unet_skip="concat" if fine == "conv" else "add",
        **kw,
    )


def test_pointwise_is_the_1x1x1_convolution():
    conv = torch.nn.Conv3d(7, 4, 1)
    x = torch.randn(2, 7, 5, 6, 3)
    assert torch.allclose(_pointwise(x, conv), conv(x), atol=1e-6)
    with torch.no_grad():  # inference: a matrix product
        assert torch.allclose(_pointwise(x, conv), conv(x), atol=1e-6)
        assert torch.allclose(_pointwise(x[:1], conv), conv(x[:1]), atol=1e-6)
        conv.bias = None
        assert torch.allclose(_pointwise(x, conv), conv(x), atol=1e-6)


@pytest.mark.parametrize("fmt", ["contiguous", "channels_last"])
def test_the_unets_inference_path_is_its_training_path(fmt, monkeypatch):
    """In inference (no gradient, float32, CPU) the U-Net's convolutions call oneDNN directly and
    its 1x1x1 ones are matrix products: the same outputs as with gradients on (PyTorch's own
    dispatch), at batch 1 and 3, for the ``conv`` and the depthwise fine levels."""
    direct = []
    mkldnn = torch.mkldnn_convolution
    monkeypatch.setattr(torch, "mkldnn_convolution", lambda *a: direct.append(1) or mkldnn(*a))
    for fine in ("conv", "depthwise"):
        cfg = _small_unet(fine, unet_memory_format=fmt)
        torch.manual_seed(0)
        net = VoxelUNet(cfg, 10, 8).eval()
        for batch in (1, 3):
            b = random_batch(cfg, 10, 8, batch=batch, seed=6)
            b["voxels"] = _sparse_grid(batch, 10, 16, 0.05, seed=7)
            args = (b["voxels"], b["low_dim"], b["lang"], b["lang_mask"], b["arm"])
            direct.clear()
            ref = net(*args)  # gradients on: PyTorch's dispatch
            assert not direct
            with torch.no_grad():
                fast = net(*args)
            assert direct  # oneDNN called directly
            assert torch.equal(fast.translation.argmax(), ref.translation.argmax())
            for name in ("translation", "rotation", "gripper", "collision"):
                assert torch.allclose(getattr(fast, name), getattr(ref, name), atol=1e-4), (fine, batch, name)


def test_the_fast_unet_options_are_checked():
    small = get_config("cpu-small").model
    with pytest.raises(ValueError, match="unet_upsample 'learned' needs a pointwise fine decoder"):
        dataclasses.replace(small, unet_fine="conv", unet_upsample="learned")
    with pytest.raises(ValueError, match="unet_skip must be one of"):
        dataclasses.replace(small, unet_skip="mul")
    with pytest.raises(ValueError, match="unet_memory_format must be"):
        dataclasses.replace(small, unet_memory_format="nhwc")
    # cpu is cpu-unet's network; only the activations' layout may differ.
    cpu, cpu_unet = get_config("cpu").model, get_config("cpu-unet").model
    assert cpu.unet_memory_format == "auto" and cpu_unet.unet_memory_format == "contiguous"
    assert dataclasses.replace(cpu, unet_memory_format="contiguous") == cpu_unet and cpu.unet_fine == "conv"


@pytest.mark.parametrize("fine", ["conv", "encoder", "pointwise"])
def test_channels_last_activations_are_the_same_step(fine):
    """``unet_memory_format``: channels-last activations change the layout, not the function: one
    training step's outputs, loss and every gradient against the contiguous network's; ``auto``
    is channels-last in float32 and contiguous under bfloat16 autocast."""
    base = _small_unet(fine)
    b = random_batch(base, 10, 8, batch=3, seed=4)
    b["voxels"] = _sparse_grid(3, 10, 16, 0.05, seed=5)
    layouts: dict[str, bool] = {}

    def step(fmt: str, autocast: bool = False):
        torch.manual_seed(0)
        net = VoxelUNet(dataclasses.replace(base, unet_memory_format=fmt), 10, 8)
        net.down1.register_forward_hook(
            lambda m, i, o: layouts.update({fmt: o.is_contiguous(memory_format=torch.channels_last_3d)})
        )
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=autocast):
            out = net(b["voxels"], b["low_dim"], b["lang"], b["lang_mask"], b["arm"], b["translation"])
        loss, _ = policy_loss(out, b)
        loss.backward()
        return out, loss, {n: p.grad for n, p in net.named_parameters()}

    ref_out, ref_loss, ref_grads = step("contiguous")
    for fmt in ("channels_last", "auto"):
        out, loss, grads = step(fmt)
        assert layouts[fmt] and not layouts["contiguous"]
        assert torch.allclose(out.translation, ref_out.translation, atol=1e-4)
        assert torch.allclose(out.rotation, ref_out.rotation, atol=1e-4)
        assert torch.allclose(loss, ref_loss, rtol=1e-5)
        assert grads.keys() == ref_grads.keys()
        for n in grads:
            assert torch.allclose(grads[n], ref_grads[n], rtol=1e-3, atol=1e-5), (fmt, n)
    step("auto", autocast=True)
    assert not layouts["auto"]  # bfloat16 autocast: contiguous (channels-last measured slower)


def _dense_stem(voxels, occupied, weight, bias):
    return F.conv3d(voxels, weight, bias, stride=2).permute(0, 2, 3, 4, 1)


@pytest.mark.parametrize(
    "fine, up, skip",
    [
        ("conv", "trilinear", "concat"),
        ("encoder", "learned", "add"),
        ("pointwise", "learned", "add"),
        ("pointwise", "nearest", "concat"),
        ("depthwise", "learned", "add"),
        ("decoder", "learned", "add"),
    ],
)
def test_the_unet_step_equals_the_dense_reference_on_the_same_grid(monkeypatch, fine, up, skip):
    """One training step's loss and every gradient, with the stem on the occupied cells, against
    the same network with the dense convolution (for ``conv``, ``trilinear``, ``concat``: the
    ``cpu-unet`` network as the code before 2026-12-21 computed it)."""
    cfg = dataclasses.replace(
        get_config("cpu-small").model, voxel_size=16, unet_fine=fine, unet_upsample=up, unet_skip=skip
    )
    b = random_batch(cfg, 10, 8, batch=3, seed=2)
    b["voxels"] = _sparse_grid(3, 10, 16, 0.05, seed=3)

    def step():
        torch.manual_seed(0)
        net = VoxelUNet(cfg, 10, 8)
        out = net(b["voxels"], b["low_dim"], b["lang"], b["lang_mask"], b["arm"], b["translation"])
        loss, _ = policy_loss(out, b)
        loss.backward()
        return out, loss, {n: p.grad for n, p in net.named_parameters()}

    out, loss, grads = step()
    monkeypatch.setattr(model_mod, "occupied_stem", _dense_stem)
    ref_out, ref_loss, ref_grads = step()
    assert torch.allclose(out.translation, ref_out.translation, atol=1e-4)
    assert torch.allclose(loss, ref_loss, rtol=1e-5)
    assert grads.keys() == ref_grads.keys()
    for n in grads:
        assert torch.allclose(grads[n], ref_grads[n], rtol=1e-3, atol=1e-5), n
    assert not any(n.startswith("dec0.") for n in grads) or fine == "conv"  # k3 decoder only in conv
    assert any(n.startswith("enc0.") for n in grads) == (fine in ("conv", "encoder"))


def _dataset(path: Path, **kw) -> KeyframeDataset:
    cfg = get_config("cpu").replace(**kw)
    enc = LearnedWordEncoder.from_instructions(["x"], cfg.model.lang_tokens)
    return KeyframeDataset(path, "acting", cfg, enc, make_saliency(cfg.saliency))


@pytest.mark.parametrize("saliency", ["none", "oracle"])
def test_kept_grids_are_fresh_builds_bit_for_bit_and_empty_voxels_are_zero(demos, saliency):
    kept, fresh = _dataset(demos, saliency=saliency), _dataset(demos, saliency=saliency)
    n = len(kept)
    first = [kept[(i, None)]["voxels"].numpy().copy() for i in range(n)]
    frames = len({(s.demo, s.image) for s in kept.samples})
    assert kept.cached_grids == frames
    for i in range(n):
        again = kept[(i, None)]["voxels"].numpy()
        assert np.array_equal(again.view(np.uint32), first[i].view(np.uint32))
        fresh._grids.clear()  # a build every time
        assert np.array_equal(fresh[(i, None)]["voxels"].numpy().view(np.uint32), first[i].view(np.uint32))
        # The occupied stem's precondition: an empty voxel is zero in every channel.
        empty = first[i][-1] == 0
        assert empty.any() and not first[i][:, empty].any()
    # An augmented grid is built every time and not kept.
    aug = _dataset(demos, augment=True, saliency=saliency)
    aug[(0, 123)]
    assert aug.cached_grids == 0


def test_precision_resolves_and_a_bfloat16_run_records_it(demos, tmp_path, monkeypatch):
    import json

    from bimanual.perception import attention
    from bimanual_policies.train import train, training_dtype

    cpu = torch.device("cpu")
    small = get_config("cpu-small").replace(steps=2, log_every=1, checkpoint_every=2, val_every=0)
    assert training_dtype(small, cpu) == torch.float32
    assert training_dtype(small.replace(precision="bfloat16"), cpu) == torch.bfloat16
    monkeypatch.setattr(attention, "native_bf16_supported", lambda: False)
    assert training_dtype(small.replace(precision="auto"), cpu) == torch.float32  # emulated: slower
    monkeypatch.setattr(attention, "native_bf16_supported", lambda: True)
    assert training_dtype(small.replace(precision="auto"), cpu) == torch.bfloat16
    with pytest.raises(ValueError, match="precision must be"):
        small.replace(precision="float16")
    cfg = small.replace(precision="bfloat16", language="learned")
    metrics = train(cfg, demos, tmp_path / "run", progress=False)
    assert np.isfinite(metrics["train/acting/loss"]) and np.isfinite(metrics["train/stabilizing/loss"])
    run = json.loads((tmp_path / "run" / "run.json").read_text())
    assert run["precision"] == {"config": "bfloat16", "used": "bfloat16"}
    assert get_config("cpu").precision == "auto" and get_config("cpu-unet").precision == "float32"
