"""Tests of the DINOv2 attention featuriser (bimanual.perception.attention)."""

from __future__ import annotations

import copy
import json
import logging

import numpy as np
import pytest
import torch
import torch.nn.functional as F
from safetensors.torch import save_file
from transformers import Dinov2Config, Dinov2Model, Dinov2WithRegistersConfig, Dinov2WithRegistersModel

from bimanual.perception.attention import (
    IMAGENET_MEAN,
    IMAGENET_STD,
    AttentionConfig,
    DinoAttention,
    DinoWeightsNotFoundError,
    attention_mass_threshold,
    hf_to_official_state_dict,
    minmax_normalise,
    official_to_hf_state_dict,
    random_dinov2_small,
    save_random_init,
)

SIZE = 56  # 4 x 4 patches: fast, still exercises the position-embedding interpolation from 37 x 37


def _images(n: int = 2, h: int = 32, w: int = 40, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.integers(0, 256, size=(n, h, w, 3), dtype=np.uint8)


def _official_vits14_keys() -> set[str]:
    """Key names of the official torch-hub dinov2_vits14 state dict, written out independently."""
    keys = {
        "cls_token",
        "pos_embed",
        "mask_token",
        "patch_embed.proj.weight",
        "patch_embed.proj.bias",
    }
    keys |= {"norm.weight", "norm.bias"}
    per_block = [
        "norm1.weight", "norm1.bias", "attn.qkv.weight", "attn.qkv.bias",
        "attn.proj.weight", "attn.proj.bias", "ls1.gamma", "norm2.weight", "norm2.bias",
        "mlp.fc1.weight", "mlp.fc1.bias", "mlp.fc2.weight", "mlp.fc2.bias", "ls2.gamma",
    ]  # fmt: skip
    keys |= {f"blocks.{i}.{name}" for i in range(12) for name in per_block}
    return keys


@pytest.fixture(scope="module")
def peaked_model() -> torch.nn.Module:
    """Random dinov2-small whose last block has sharpened queries, so attention is far from uniform."""
    model = random_dinov2_small(seed=3)
    with torch.no_grad():
        model.encoder.layer[-1].attention.q_proj.weight.mul_(40.0)
    return model


def _dense_random_model(seed: int) -> torch.nn.Module:
    """Random dinov2-small with *every* parameter non-trivial (random_dinov2_small leaves biases 0,
    LayerNorms 1 / 0 and layer scales 1, which would hide a mishandled bias, affine or scale), and a
    sharpened last-block query so that the maps are peaked."""
    model = random_dinov2_small(seed=seed)
    gen = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for name, param in model.named_parameters():
            noise = torch.randn(param.shape, generator=gen)
            if name.endswith("lambda1"):  # layer scale in [0.1, 1]
                param.copy_(0.1 + 0.9 * torch.rand(param.shape, generator=gen))
            elif name.endswith("bias"):
                param.copy_(0.05 * noise)
            elif param.ndim == 1:  # LayerNorm weights
                param.copy_(1.0 + 0.1 * noise)
        model.encoder.layer[-1].attention.q_proj.weight.mul_(8.0)
    return model


@pytest.fixture(scope="module")
def dense_model() -> torch.nn.Module:
    return _dense_random_model(seed=7)


@pytest.fixture(scope="module")
def featuriser() -> DinoAttention:
    return DinoAttention(AttentionConfig(source="random-init", heads=(0,), input_size=SIZE))


def _eager_cls_attention(model: torch.nn.Module, pixels: torch.Tensor, registers: int = 0) -> torch.Tensor:
    previous = model.config._attn_implementation
    model.set_attn_implementation("eager")
    try:
        with torch.inference_mode():
            out = model(pixel_values=pixels, output_attentions=True)
    finally:
        model.set_attn_implementation(previous)
    last = out.attentions[-1]  # (N, heads, tokens, tokens)
    grid = pixels.shape[-1] // 14
    return last[:, :, 0, 1 + registers :].reshape(pixels.shape[0], -1, grid, grid)


# ---------------------------------------------------------------------------------------------- weights


def test_random_init_logs_warning_every_time(caplog: pytest.LogCaptureFixture) -> None:
    with caplog.at_level(logging.WARNING, logger="bimanual.perception.attention"):
        DinoAttention(AttentionConfig(source="random-init", input_size=SIZE))
        DinoAttention.from_source("random-init", input_size=SIZE)
    warnings = [
        r for r in caplog.records if r.levelno == logging.WARNING and "RANDOM WEIGHTS" in r.getMessage()
    ]
    assert len(warnings) == 2


def test_random_init_is_deterministic_in_seed(featuriser: DinoAttention) -> None:
    imgs = _images()
    rng_state = torch.random.get_rng_state()
    again = DinoAttention(AttentionConfig(source="random-init", input_size=SIZE, seed=0))
    other = DinoAttention(AttentionConfig(source="random-init", input_size=SIZE, seed=1))
    np.testing.assert_array_equal(featuriser(imgs), again(imgs))
    assert torch.equal(torch.random.get_rng_state(), rng_state)  # the global RNG is left alone
    assert not np.allclose(featuriser.raw_attention(imgs).numpy(), other.raw_attention(imgs).numpy())


def test_hf_dir_and_official_pth_round_trip(tmp_path, featuriser: DinoAttention) -> None:
    imgs = _images(3)
    expected = featuriser(imgs)
    expected_raw = featuriser.raw_attention(imgs)

    hf_dir = save_random_init(tmp_path / "hf", fmt="hf", seed=0)
    pth = save_random_init(tmp_path / "dinov2_vits14_pretrain.pth", fmt="official", seed=0)

    official = torch.load(pth, weights_only=True)
    assert set(official) == _official_vits14_keys()
    assert official["blocks.0.attn.qkv.weight"].shape == (3 * 384, 384)
    assert official["pos_embed"].shape == (1, 37 * 37 + 1, 384)

    for source in (str(hf_dir), str(pth)):
        loaded = DinoAttention(AttentionConfig(source=source, input_size=SIZE))
        np.testing.assert_array_equal(loaded(imgs), expected)
        torch.testing.assert_close(loaded.raw_attention(imgs), expected_raw, rtol=0, atol=0)


def test_hub_layout_dir_with_legacy_names_loads(tmp_path, featuriser: DinoAttention) -> None:
    """The hub's facebook/dinov2-small holds convert_dinov2_to_hf.py names (attention.attention.query...)."""
    model = random_dinov2_small(seed=0)
    official = hf_to_official_state_dict(model.state_dict())
    legacy = official_to_hf_state_dict(official, legacy_names=True)
    assert "encoder.layer.0.attention.attention.query.weight" in legacy
    assert "encoder.layer.11.attention.output.dense.bias" in legacy
    assert "encoder.layer.5.layer_scale1.lambda1" in legacy
    assert "embeddings.patch_embeddings.projection.weight" in legacy
    directory = tmp_path / "hub_layout"
    directory.mkdir()
    save_file({k: v.contiguous() for k, v in legacy.items()}, directory / "model.safetensors")
    (directory / "config.json").write_text(json.dumps(model.config.to_dict()))
    imgs = _images()
    loaded = DinoAttention(AttentionConfig(source=str(directory), input_size=SIZE))
    np.testing.assert_array_equal(loaded(imgs), featuriser(imgs))


def test_official_conversion_round_trip_is_exact() -> None:
    model = random_dinov2_small(seed=0)
    sd = model.state_dict()
    back = official_to_hf_state_dict(hf_to_official_state_dict(sd))
    assert set(back) == set(sd)
    for key, value in sd.items():
        assert torch.equal(back[key], value), key


def test_missing_path_raises_with_instructions(tmp_path) -> None:
    for source in (
        str(tmp_path / "nope" / "dinov2_vits14_pretrain.pth"),
        str(tmp_path / "no_such_dir"),
    ):
        with pytest.raises(DinoWeightsNotFoundError) as info:
            DinoAttention(AttentionConfig(source=source))
        message = str(info.value)
        assert "dinov2_vits14_pretrain.pth" in message and "random-init" in message
        assert "download facebook/dinov2-small" in message
        assert isinstance(info.value, FileNotFoundError)
        assert isinstance(info.value, RuntimeError)


def test_directory_without_config_raises(tmp_path) -> None:
    with pytest.raises(DinoWeightsNotFoundError, match="config.json"):
        DinoAttention(AttentionConfig(source=str(tmp_path)))


def test_offline_hf_id_with_empty_cache_raises(tmp_path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    empty = tmp_path / "hf_cache"
    empty.mkdir()
    monkeypatch.setenv("HF_HUB_CACHE", str(empty))
    monkeypatch.setenv("HF_HOME", str(empty))
    with pytest.raises(DinoWeightsNotFoundError) as info:
        DinoAttention(AttentionConfig(source="facebook/dinov2-small", cache_dir=str(empty)))
    message = str(info.value)
    assert "hf download facebook/dinov2-small" in message
    assert "huggingface-cli download facebook/dinov2-small" in message
    assert "https://dl.fbaipublicfiles.com/dinov2/dinov2_vits14/dinov2_vits14_pretrain.pth" in message
    assert 'source="random-init"' in message


# ------------------------------------------------------------------------------ agreement with transformers


def test_raw_attention_matches_transformers_eager(
    peaked_model: torch.nn.Module,
) -> None:
    f = DinoAttention.from_model(peaked_model, AttentionConfig(source="random-init", input_size=112))
    torch.manual_seed(0)
    pixels = torch.randn(3, 3, 112, 112)
    ours = f.attention_from_pixels(pixels)
    ref = _eager_cls_attention(peaked_model, pixels)
    assert ours.shape == (3, 6, 8, 8)
    assert float(ref.amax()) > 0.05  # the maps are peaked, so the comparison means something
    # the maps peak near 1 and the last-block logits are scaled up 40x, which amplifies float32
    # rounding (transformers' own SDPA forward is ~2e-6 off its eager one here)
    torch.testing.assert_close(ours, ref, atol=1e-5, rtol=0)


def _reference_pixels(imgs: np.ndarray, size: int) -> torch.Tensor:
    """The documented preprocessing, written out: /255, antialiased bilinear resize, ImageNet norm."""
    x = torch.from_numpy(imgs).float().div(255).permute(0, 3, 1, 2)
    x = F.interpolate(x, size=(size, size), mode="bilinear", align_corners=False, antialias=True)
    return (x - torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1)) / torch.tensor(IMAGENET_STD).view(1, 3, 1, 1)


def test_float32_maps_match_eager_to_1e6_at_224(dense_model: torch.nn.Module) -> None:
    """The benchmarked setting (3 camera images, 224 px input), every parameter non-trivial: the raw
    maps (preprocessing included) match transformers' eager attention to 1e-6 absolute."""
    f = DinoAttention.from_model(dense_model, AttentionConfig(input_size=224))
    assert f._fused is not None  # the packed trunk is what is tested here
    imgs = _images(3, 128, 128, seed=4)
    ours = f.raw_attention(imgs)
    ref = _eager_cls_attention(dense_model, _reference_pixels(imgs, 224))
    assert ours.dtype == torch.float32 and ours.shape == (3, 6, 16, 16)
    assert float(ref.amax()) > 0.05
    torch.testing.assert_close(ours, ref, atol=1e-6, rtol=0)
    torch.testing.assert_close(f.preprocess(imgs), _reference_pixels(imgs, 224), atol=1e-6, rtol=0)


def test_packed_trunk_matches_transformers_layers(dense_model: torch.nn.Module) -> None:
    f = DinoAttention.from_model(dense_model, AttentionConfig(input_size=SIZE))
    fallback = DinoAttention.from_model(dense_model, AttentionConfig(input_size=SIZE))
    fallback._fused = None  # blocks 0..10 through the transformers layers
    pixels = torch.randn(2, 3, SIZE, SIZE, generator=torch.Generator().manual_seed(1))
    with torch.inference_mode():
        hidden = dense_model.embeddings(pixels)
        for layer in dense_model.encoder.layer[:-1]:
            hidden = layer(hidden, None)
        assert f._fused is not None
        tokens = f._fused.embed(pixels)
        torch.testing.assert_close(tokens, dense_model.embeddings(pixels), atol=1e-6, rtol=1e-6)
        packed = f._fused(tokens)
        assert packed.data_ptr() != tokens.data_ptr()  # overwrite=False leaves the input alone
        torch.testing.assert_close(tokens, dense_model.embeddings(pixels), atol=1e-6, rtol=1e-6)
    torch.testing.assert_close(packed, hidden, atol=1e-5, rtol=1e-5)
    # maps up to ~0.4 here: float32 reordering noise is a few 1e-7 (the 224 px test above is the 1e-6 one)
    torch.testing.assert_close(
        f.attention_from_pixels(pixels), fallback.attention_from_pixels(pixels), atol=2e-6, rtol=0
    )
    # repeated calls reuse the buffers and give the same result
    torch.testing.assert_close(
        f.attention_from_pixels(pixels), f.attention_from_pixels(pixels), atol=0, rtol=0
    )


def test_unsupported_block_layout_falls_back_to_transformers_layers() -> None:
    config = Dinov2Config(
        hidden_size=128, num_hidden_layers=3, num_attention_heads=2, mlp_ratio=4, patch_size=14,
        image_size=56, use_swiglu_ffn=True,
    )  # fmt: skip
    torch.manual_seed(0)
    model = Dinov2Model(config).eval()
    with torch.no_grad():
        model.encoder.layer[-1].attention.q_proj.weight.mul_(20.0)
    f = DinoAttention.from_model(model, AttentionConfig(heads=(0, 1), input_size=SIZE))
    assert f._fused is None
    pixels = torch.randn(2, 3, SIZE, SIZE)
    torch.testing.assert_close(
        f.attention_from_pixels(pixels), _eager_cls_attention(model, pixels), atol=1e-6, rtol=0
    )


def test_weights_changed_after_construction_are_seen(dense_model: torch.nn.Module) -> None:
    model = copy.deepcopy(dense_model)
    f = DinoAttention.from_model(model, AttentionConfig(input_size=SIZE))
    imgs = _images(2, 40, 40)
    before = f.raw_attention(imgs)
    with torch.no_grad():  # in place, as load_state_dict does
        model.encoder.layer[4].mlp.fc1.weight.mul_(1.5)
        model.embeddings.position_embeddings.mul_(3.0)
    changed = f.raw_attention(imgs)
    assert not torch.allclose(changed, before)
    torch.testing.assert_close(
        changed,
        DinoAttention.from_model(model, AttentionConfig(input_size=SIZE)).raw_attention(imgs),
        atol=0,
        rtol=0,
    )
    model.encoder.layer[2].attention.v_proj.weight = torch.nn.Parameter(torch.zeros(384, 384))  # replaced
    replaced = f.raw_attention(imgs)
    ref = _eager_cls_attention(model, f.preprocess(imgs))
    torch.testing.assert_close(replaced, ref, atol=2e-6, rtol=0)
    assert not torch.allclose(replaced, changed)


def test_float_images_are_not_modified(featuriser: DinoAttention) -> None:
    imgs = np.random.default_rng(0).uniform(-5e-4, 1 + 5e-4, size=(2, 20, 24, 3)).astype(np.float32)
    copy_of = imgs.copy()
    featuriser(imgs)
    featuriser.raw_attention(imgs)
    np.testing.assert_array_equal(imgs, copy_of)


def test_raw_attention_preprocessing(peaked_model: torch.nn.Module) -> None:
    f = DinoAttention.from_model(peaked_model, AttentionConfig(input_size=SIZE))
    imgs = _images(2, 70, 90)
    x = torch.from_numpy(imgs).float().div(255).permute(0, 3, 1, 2)
    x = F.interpolate(x, size=(SIZE, SIZE), mode="bilinear", align_corners=False, antialias=True)
    x = (x - torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1)) / torch.tensor(IMAGENET_STD).view(1, 3, 1, 1)
    torch.testing.assert_close(
        f.raw_attention(imgs), _eager_cls_attention(peaked_model, x), atol=1e-5, rtol=0
    )
    # float input in [0, 1] is equivalent to uint8
    torch.testing.assert_close(f.raw_attention(imgs.astype(np.float32) / 255), f.raw_attention(imgs))


def test_register_tokens_are_skipped() -> None:
    config = Dinov2WithRegistersConfig(
        hidden_size=128, num_hidden_layers=3, num_attention_heads=2, mlp_ratio=4, patch_size=14,
        image_size=56, num_register_tokens=4,
    )  # fmt: skip
    torch.manual_seed(0)
    model = Dinov2WithRegistersModel(config).eval()
    with torch.no_grad():
        model.embeddings.register_tokens.normal_(0, 1.0)
        model.encoder.layer[-1].attention.q_proj.weight.mul_(20.0)
    f = DinoAttention.from_model(model, AttentionConfig(heads=(0, 1), input_size=SIZE))
    assert f.num_register_tokens == 4
    pixels = torch.randn(2, 3, SIZE, SIZE)
    assert f._fused is not None
    torch.testing.assert_close(
        f.attention_from_pixels(pixels), _eager_cls_attention(model, pixels, registers=4), atol=1e-6, rtol=0
    )
    with pytest.raises(ValueError, match="out of range"):
        DinoAttention.from_model(model, AttentionConfig(heads=(2,), input_size=SIZE))


def test_full_pipeline_matches_documented_composition(
    peaked_model: torch.nn.Module,
) -> None:
    f = DinoAttention.from_model(peaked_model, AttentionConfig(heads=(4, 1), input_size=SIZE, threshold=0.6))
    imgs = _images(2, 48, 64)
    raw = f.raw_attention(imgs)[:, [4, 1]]
    lo = raw.amin(dim=(-2, -1), keepdim=True)
    hi = raw.amax(dim=(-2, -1), keepdim=True)
    resized = F.interpolate((raw - lo) / (hi - lo), size=(48, 64), mode="bilinear", align_corners=False)
    expected = attention_mass_threshold(resized.clamp(0, 1), 0.6).numpy()
    out = f(imgs)
    assert out.shape == (2, 2, 48, 64) and out.dtype == np.float32
    np.testing.assert_allclose(out, expected, atol=1e-6)
    # the threshold removed something but kept at least 60% of each map's mass, at full value
    unthresholded = resized.clamp(0, 1).numpy()
    kept = out.sum(axis=(-2, -1)) / unthresholded.sum(axis=(-2, -1))
    assert np.all(kept >= 0.6 - 1e-6) and np.all(kept < 1.0)
    nonzero = out > 0
    np.testing.assert_array_equal(out[nonzero], unthresholded[nonzero])


def test_bfloat16_precision_is_close(peaked_model: torch.nn.Module) -> None:
    imgs = _images(2)
    f32 = DinoAttention.from_model(peaked_model, AttentionConfig(input_size=SIZE))
    bf16 = DinoAttention.from_model(peaked_model, AttentionConfig(input_size=SIZE, precision="bfloat16"))
    assert bf16._fused is not None and bf16._fused.dtype == torch.bfloat16
    a, b = f32.raw_attention(imgs), bf16.raw_attention(imgs)
    assert b.dtype == torch.float32
    assert float((a - b).abs().max()) < 0.1 * float(a.amax())
    out = bf16(imgs)
    assert out.min() >= 0.0 and out.max() <= 1.0
    assert float(np.abs(out - f32(imgs)).mean()) < 0.02


# ------------------------------------------------------------------------------------------- threshold


def test_mass_threshold_hand_made_map() -> None:
    m = torch.tensor([[1.0, 0.5], [0.25, 0.25]])  # total 2.0; 60% = 1.2 -> keep 1.0 + 0.5 = 1.5
    torch.testing.assert_close(attention_mass_threshold(m, 0.6), torch.tensor([[1.0, 0.5], [0.0, 0.0]]))
    # exactly reaching the target stops there: 1.0 / 2.0 = 50%
    torch.testing.assert_close(attention_mass_threshold(m, 0.5), torch.tensor([[1.0, 0.0], [0.0, 0.0]]))
    torch.testing.assert_close(attention_mass_threshold(m, 1.0), m)
    assert attention_mass_threshold(m, None) is m


def test_mass_threshold_ties_batches_and_zeros() -> None:
    ties = torch.tensor([[0.5, 0.5], [0.5, 0.5]])  # any single pixel holds 25%: all tie -> all kept
    torch.testing.assert_close(attention_mass_threshold(ties, 0.6), ties)
    batch = torch.stack([torch.tensor([[1.0, 0.5], [0.3, 0.2]]), torch.tensor([[0.0, 0.1], [0.9, 0.0]])])[
        None
    ]
    out = attention_mass_threshold(batch, 0.6)
    assert out.shape == (1, 2, 2, 2)
    torch.testing.assert_close(out[0, 1], torch.tensor([[0.0, 0.0], [0.9, 0.0]]))
    zeros = torch.zeros(3, 4, 4)
    torch.testing.assert_close(attention_mass_threshold(zeros, 0.6), zeros)
    for bad in (0.0, -0.1, 1.5, float("nan")):
        with pytest.raises(ValueError):
            attention_mass_threshold(zeros, bad)


def test_minmax_normalise() -> None:
    m = torch.tensor([[[2.0, 4.0], [3.0, 6.0]], [[1.0, 1.0], [1.0, 1.0]]])
    out = minmax_normalise(m)
    torch.testing.assert_close(out[0], torch.tensor([[0.0, 0.5], [0.25, 1.0]]))
    torch.testing.assert_close(out[1], torch.zeros(2, 2))  # constant map -> zeros


def test_threshold_none_disables(peaked_model: torch.nn.Module) -> None:
    f = DinoAttention.from_model(peaked_model, AttentionConfig(input_size=SIZE, threshold=None))
    out = f(_images(1, 28, 28))
    assert (out > 0).mean() > 0.9  # only the minimum patch region is 0 after min-max


# --------------------------------------------------------------------------------------- heads / shapes


@pytest.mark.parametrize("heads", [(0,), (1, 3, 5), (0, 1, 2, 3, 4), (5, 4, 3, 2, 1, 0)])
def test_head_selection_shapes_and_range(peaked_model: torch.nn.Module, heads: tuple[int, ...]) -> None:
    f = DinoAttention.from_model(peaked_model, AttentionConfig(heads=heads, input_size=SIZE))
    imgs = _images(3, 128, 128)
    out = f(imgs)
    assert out.shape == (3, len(heads), 128, 128)
    assert out.dtype == np.float32
    assert out.min() >= 0.0 and out.max() <= 1.0
    assert f.raw_attention(imgs).shape == (3, 6, SIZE // 14, SIZE // 14)
    # channel order follows `heads`
    single = DinoAttention.from_model(peaked_model, AttentionConfig(heads=(heads[-1],), input_size=SIZE))
    np.testing.assert_array_equal(out[:, -1:], single(imgs))


@pytest.mark.parametrize("heads", [(), (6,), (-1,), (0, 0), (True,), (1.0,), 0, "0"])
def test_bad_heads_raise(heads: object) -> None:
    with pytest.raises(ValueError):
        AttentionConfig(source="random-init", heads=heads)  # type: ignore[arg-type]


@pytest.mark.parametrize("size", [0, 13, 100, 225, -14, 14.0])
def test_bad_input_size_raises(size: object) -> None:
    with pytest.raises(ValueError, match="input_size"):
        AttentionConfig(source="random-init", input_size=size)  # type: ignore[arg-type]


@pytest.mark.parametrize("threshold", [0.0, 1.01, -0.5, float("inf")])
def test_bad_threshold_raises(threshold: float) -> None:
    with pytest.raises(ValueError, match="threshold"):
        AttentionConfig(source="random-init", threshold=threshold)


def test_bad_precision_raises() -> None:
    with pytest.raises(ValueError, match="precision"):
        AttentionConfig(precision="float16")  # type: ignore[arg-type]


# ------------------------------------------------------------------------------------------ bad inputs


@pytest.mark.parametrize(
    ("images", "match"),
    [
        (np.zeros((32, 32, 3), np.uint8), "shape"),
        (np.zeros((1, 1, 32, 32, 3), np.uint8), "shape"),
        (np.zeros((2, 32, 32, 4), np.uint8), "channels"),
        (np.zeros((2, 3, 32, 32), np.uint8), "channels"),
        (np.zeros((0, 32, 32, 3), np.uint8), "empty"),
        (np.zeros((1, 0, 32, 3), np.uint8), "zero"),
        (np.full((1, 16, 16, 3), np.nan, np.float32), "NaN"),
        (np.full((1, 16, 16, 3), 255.0, np.float32), r"\[0, 1\]"),
        (np.zeros((1, 16, 16, 3), np.int64), "dtype"),
        ([[[[0, 0, 0]]]], "dtype"),  # array-likes are converted with np.asarray
    ],
)
def test_bad_images_raise(featuriser: DinoAttention, images: object, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        featuriser(images)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=match):
        featuriser.raw_attention(images)  # type: ignore[arg-type]
