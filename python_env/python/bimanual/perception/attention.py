"""DINOv2 ViT-S/14 attention featuriser (seed paper, section 4).

For every camera image the featuriser returns the last transformer block's
CLS -> patch self-attention for a chosen subset of the six heads, each map
min-max normalised to [0, 1], bilinearly resized to the camera resolution and
passed through the paper's soft threshold of 0.6.

Threshold reading (the one this module implements)
---------------------------------------------------
The paper's "soft threshold of 0.6" is read as DINO v1's attention-*mass*
threshold (Caron et al. 2021 threshold their attention maps "to keep 60% of the
mass"), applied softly: for each resized map (per image, per head) the pixels
are ranked by value, and the smallest set of highest-valued pixels whose values
sum to at least ``threshold`` times the map's total is **kept at its full
value**; every other pixel is set to 0.  Ties at the cut-off value are all kept.
"Soft" means the kept pixels keep their continuous values instead of being
binarised into a mask as in DINO v1.  ``threshold=None`` disables the step.
See :func:`attention_mass_threshold`.

Weights
-------
``AttentionConfig.source`` is one of

* a Hugging Face model id (default ``facebook/dinov2-small``); the HF cache,
  ``cache_dir``, ``HF_HUB_OFFLINE`` / ``TRANSFORMERS_OFFLINE`` and
  ``local_files_only`` are honoured;
* a local official DINOv2 checkpoint (``dinov2_vits14_pretrain.pth``, the
  torch-hub state dict), converted to Hugging Face names as transformers'
  ``convert_dinov2_to_hf.py`` does (see :func:`official_to_hf_state_dict`);
* a local Hugging Face directory (``save_pretrained`` output);
* the explicit string ``"random-init"``: random weights, for tests and offline
  smoke runs only; a WARNING is logged every time such a featuriser is built.

Missing weights raise :class:`DinoWeightsNotFoundError`, whose message says how
to obtain them.  There is never a silent fallback to random weights.

Speed
-----
Only the last block's CLS attention row is needed. Blocks 0..10 run through
:class:`~bimanual.perception.fused_vit.FusedTrunk`: the transformers blocks' own kernels
(SDPA attention) with one fused q/k/v matmul, no layout copies, an in-place residual stream
(the layer scales and the value bias folded into the projections, the key bias dropped: exact in
real arithmetic), reused intermediate buffers and a cached position embedding (models of another
block layout fall back to the transformers layers). For block 11 only ``norm1`` and the CLS query are
evaluated; the key projection is folded into the query (``u_h = W_k,h^T q_h``, see
``DinoAttention._cls_attention``), so ``softmax(q_cls k^T / sqrt(d))`` costs one small
matrix-vector product per image instead of a key matmul over all tokens. The value path, output
projection and MLP of the last block are never computed. All cameras of a call go through the
network as one batch. Everything is float32 and matches transformers' eager attention to float32
rounding (a few 1e-9 on random-init maps, ~3e-7 on peaked ones; tested to 1e-6 at 224 px).
``precision="bfloat16"`` runs blocks 0..10 in bfloat16 (several times faster on CPUs with AMX /
AVX-512-BF16); the last block's q/k and softmax always run in float32.
"""

from __future__ import annotations

import copy
import logging
import math
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import torch
import torch.nn.functional as F
from transformers import (
    AutoConfig,
    Dinov2Config,
    Dinov2Model,
    Dinov2WithRegistersConfig,
    Dinov2WithRegistersModel,
)

from bimanual.perception.fused_vit import FusedTrunk

__all__ = [
    "IMAGENET_MEAN",
    "IMAGENET_STD",
    "OFFICIAL_VITS14_URL",
    "RANDOM_INIT",
    "shared_featuriser",
    "native_bf16_supported",
    "resolve_precision",
    "AttentionConfig",
    "DinoAttention",
    "DinoWeightsNotFoundError",
    "attention_mass_threshold",
    "dinov2_small_config",
    "hf_to_official_state_dict",
    "load_dinov2",
    "minmax_normalise",
    "official_to_hf_state_dict",
    "random_dinov2_small",
    "save_random_init",
]

logger = logging.getLogger(__name__)

RANDOM_INIT = "random-init"
"""The explicit ``source`` value that selects random weights."""

DEFAULT_SOURCE = "facebook/dinov2-small"
OFFICIAL_VITS14_URL = "https://dl.fbaipublicfiles.com/dinov2/dinov2_vits14/dinov2_vits14_pretrain.pth"
IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)

Precision = Literal["float32", "bfloat16"]
DinoModel = Dinov2Model | Dinov2WithRegistersModel

_HEAD_DIM = 64  # every official DINOv2 size (S/B/L/g) uses 64-dimensional heads
_CHECKPOINT_SUFFIXES = (".pth", ".pt", ".bin", ".safetensors")
_HF_MODEL_CLASSES: dict[str, type[DinoModel]] = {
    "dinov2": Dinov2Model,
    "dinov2_with_registers": Dinov2WithRegistersModel,
}
# Legacy HF names (what convert_dinov2_to_hf.py writes, and what the hub checkpoints hold)
# -> the names of transformers >= 5's attention module, which uses q/k/v/o_proj.
_LEGACY_TO_CURRENT_HF = (
    ("attention.attention.query.", "attention.q_proj."),
    ("attention.attention.key.", "attention.k_proj."),
    ("attention.attention.value.", "attention.v_proj."),
    ("attention.output.dense.", "attention.o_proj."),
)


class DinoWeightsNotFoundError(FileNotFoundError, RuntimeError):
    """The requested DINOv2 weights are not available locally.

    Subclass of both :class:`FileNotFoundError` (hence :class:`OSError`) and :class:`RuntimeError`,
    so either can be caught. The message always says how to obtain the weights.
    """


def _how_to_get_weights(source: str) -> str:
    return (
        f"DINOv2 weights {source!r} are not available on this machine. To get them, either\n"
        f"  (1) on a machine with internet run `hf download {DEFAULT_SOURCE}` (older huggingface_hub: "
        f"`huggingface-cli download {DEFAULT_SOURCE}`) and copy the Hugging Face cache "
        "(~/.cache/huggingface/hub, or $HF_HOME / $HF_HUB_CACHE) here, or pass the model directory "
        "as source / cache_dir; or\n"
        f"  (2) download the official checkpoint {OFFICIAL_VITS14_URL} and pass its path "
        "(…/dinov2_vits14_pretrain.pth) as source; or\n"
        f'  (3) for tests and offline smoke runs only, pass source="{RANDOM_INIT}" explicitly '
        "(random weights: the maps are then meaningless)."
    )


@dataclass(frozen=True)
class AttentionConfig:
    """Settings of a :class:`DinoAttention` featuriser.

    Attributes:
        source: Hugging Face model id, local HF directory, path to an official ``.pth`` checkpoint,
            or ``"random-init"`` (random weights, logged as a WARNING).
        heads: Heads of the last block whose maps are returned, in this order (unique ints; ViT-S has
            heads 0..5). The paper's main result uses ``(0,)``.
        input_size: Side of the square network input in pixels; a multiple of the patch size 14.
            224 (16 x 16 patches) is the CPU default; the paper uses 1036 (74 x 74 patches).
        threshold: Fraction of attention mass kept by :func:`attention_mass_threshold`, in (0, 1];
            ``None`` disables thresholding.
        seed: Seed of the random weights when ``source == "random-init"``.
        precision: ``"float32"`` (matches transformers' eager attention to ~1e-6) or ``"bfloat16"``
            (blocks 0..10 in bfloat16; faster on CPUs with AMX / AVX-512-BF16, maps differ slightly).
        cache_dir: Hugging Face cache directory (``None``: the HF default, honouring $HF_HOME etc.).
        local_files_only: Never touch the network; also implied by ``HF_HUB_OFFLINE=1`` or
            ``TRANSFORMERS_OFFLINE=1``.
    """

    source: str = DEFAULT_SOURCE
    heads: tuple[int, ...] = (0,)
    input_size: int = 224
    threshold: float | None = 0.6
    seed: int = 0
    precision: Precision = "float32"
    cache_dir: str | None = None
    local_files_only: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.source, (str, os.PathLike)) or not str(self.source):
            raise ValueError(f"source must be a non-empty string or path, got {self.source!r}")
        object.__setattr__(self, "source", str(self.source))
        object.__setattr__(self, "heads", _validate_heads(self.heads))
        if isinstance(self.input_size, bool) or not isinstance(self.input_size, (int, np.integer)):
            raise ValueError(f"input_size must be an int, got {self.input_size!r}")  # noqa: TRY004 (API: ValueError)
        if self.input_size <= 0 or self.input_size % 14 != 0:
            raise ValueError(
                f"input_size must be a positive multiple of the patch size 14, got {self.input_size}"
            )
        object.__setattr__(self, "input_size", int(self.input_size))
        if self.threshold is not None:
            _validate_threshold(self.threshold)
            object.__setattr__(self, "threshold", float(self.threshold))
        if self.precision not in ("float32", "bfloat16"):
            raise ValueError(f"precision must be 'float32' or 'bfloat16', got {self.precision!r}")


def _validate_heads(heads: Sequence[int], num_heads: int = 6) -> tuple[int, ...]:
    if isinstance(heads, (int, np.integer)) and not isinstance(heads, bool):
        msg = f"heads must be a sequence such as (0,), got the bare int {heads!r}"
        raise ValueError(msg)  # noqa: TRY004 (the API contract is ValueError)
    try:
        items = tuple(heads)
    except TypeError:
        raise ValueError(f"heads must be a sequence of ints, got {heads!r}") from None
    if not items:
        raise ValueError("heads must name at least one head")
    for h in items:
        if isinstance(h, bool) or not isinstance(h, (int, np.integer)):
            raise ValueError(f"heads must be ints, got {h!r} in {heads!r}")  # noqa: TRY004 (API: ValueError)
        if not 0 <= h < num_heads:
            raise ValueError(f"head index {h} out of range 0..{num_heads - 1}")
    if len(set(items)) != len(items):
        raise ValueError(f"heads must be unique, got {heads!r}")
    return tuple(int(h) for h in items)


def _validate_threshold(threshold: float) -> None:
    if isinstance(threshold, bool) or not isinstance(threshold, (int, float, np.floating, np.integer)):
        msg = f"threshold must be a float in (0, 1] or None, got {threshold!r}"
        raise ValueError(msg)  # noqa: TRY004 (the API contract is ValueError)
    if not (math.isfinite(float(threshold)) and 0.0 < float(threshold) <= 1.0):
        raise ValueError(f"threshold must be in (0, 1] or None, got {threshold!r}")


# --------------------------------------------------------------------------------------------------
# Map post-processing
# --------------------------------------------------------------------------------------------------


def minmax_normalise(maps: torch.Tensor, eps: float = 1e-12) -> torch.Tensor:
    """Min-max normalise each map (over its last two dims) to [0, 1].

    A constant map (max - min <= ``eps``) becomes all zeros.
    """
    lo = maps.amin(dim=(-2, -1), keepdim=True)
    hi = maps.amax(dim=(-2, -1), keepdim=True)
    span = hi - lo
    return torch.where(span > eps, (maps - lo) / span.clamp_min(eps), torch.zeros_like(maps))


def attention_mass_threshold(maps: torch.Tensor, fraction: float | None = 0.6) -> torch.Tensor:
    """Soft attention-mass threshold (DINO v1 style), per map over the last two dims.

    The values of each map (non-negative) are treated as attention mass. The pixels are sorted by value
    in decreasing order and the shortest prefix whose cumulative sum reaches ``fraction`` of the map's
    total mass is kept *at its full value*; all other pixels are set to 0. Every pixel equal to the
    cut-off value is kept, so ties never split. ``fraction=1`` keeps every pixel, ``None`` returns the
    maps unchanged, and an all-zero map stays all zero.

    Example: values ``[1.0, 0.5, 0.3, 0.2]`` (total 2.0) with ``fraction=0.6`` need mass >= 1.2, so
    ``1.0`` and ``0.5`` are kept and the result is ``[1.0, 0.5, 0.0, 0.0]``.

    Args:
        maps: Tensor ``(..., H, W)`` of non-negative values.
        fraction: Fraction of the mass to keep, in (0, 1], or ``None`` to disable.

    Returns:
        A tensor of the same shape and dtype.
    """
    if fraction is None:
        return maps
    _validate_threshold(fraction)
    if maps.ndim < 2:
        raise ValueError(f"maps must have at least 2 dims (..., H, W), got shape {tuple(maps.shape)}")
    if maps.numel() == 0:
        return maps
    flat = maps.reshape(-1, maps.shape[-2] * maps.shape[-1])
    if bool((flat < 0).any()):
        raise ValueError("attention_mass_threshold expects non-negative maps")
    ordered, _ = torch.sort(flat.double(), dim=1, descending=True)
    cumulative = torch.cumsum(ordered, dim=1)
    target = float(fraction) * cumulative[:, -1:]
    # number of leading values whose cumulative mass is still below the target = index of the cut-off
    cut = (cumulative < target).sum(dim=1, keepdim=True).clamp_max(flat.shape[1] - 1)
    cutoff = ordered.gather(1, cut).to(flat.dtype)
    kept = torch.where(flat >= cutoff, flat, torch.zeros_like(flat))
    return kept.reshape(maps.shape)


# --------------------------------------------------------------------------------------------------
# Checkpoint conversion (official torch-hub DINOv2 <-> Hugging Face)
# --------------------------------------------------------------------------------------------------


def _uses_legacy_hf_names(model: torch.nn.Module) -> bool:
    return any(".attention.attention.query." in k for k in model.state_dict())


def official_to_hf_state_dict(
    official: Mapping[str, torch.Tensor], *, legacy_names: bool = False
) -> dict[str, torch.Tensor]:
    """Rename an official DINOv2 state dict (``dinov2_vits14_pretrain.pth``) to Hugging Face names.

    Follows transformers' ``convert_dinov2_to_hf.py``: ``blocks.i`` -> ``encoder.layer.i``, ``attn.qkv``
    split (in that order) into query / key / value, ``attn.proj`` -> attention output, ``ls1/ls2.gamma``
    -> ``layer_scale1/2.lambda1``, ``norm1/norm2`` and ``mlp.fc1/fc2`` kept, ``patch_embed.proj`` ->
    ``embeddings.patch_embeddings.projection``, ``cls_token`` / ``mask_token`` / ``register_tokens`` /
    ``pos_embed`` -> ``embeddings.*``, final ``norm`` -> ``layernorm``.

    Args:
        official: The official state dict.
        legacy_names: If True, emit the names written by ``convert_dinov2_to_hf.py`` and stored in the
            hub checkpoints (``attention.attention.query``, ``attention.output.dense``); otherwise the
            names of the installed transformers (>= 5: ``attention.q_proj`` ... ``attention.o_proj``).

    Raises:
        ValueError: Unknown or missing keys, or an unsupported variant (SwiGLU / ViT-g).
    """
    sd = dict(official)
    if any(".mlp.w12." in k for k in sd):
        raise ValueError("SwiGLU (ViT-g) official checkpoints are not supported; use ViT-S/14")
    out: dict[str, torch.Tensor] = {}
    simple = {
        "cls_token": "embeddings.cls_token",
        "mask_token": "embeddings.mask_token",
        "register_tokens": "embeddings.register_tokens",
        "pos_embed": "embeddings.position_embeddings",
        "patch_embed.proj.weight": "embeddings.patch_embeddings.projection.weight",
        "patch_embed.proj.bias": "embeddings.patch_embeddings.projection.bias",
        "norm.weight": "layernorm.weight",
        "norm.bias": "layernorm.bias",
    }
    block_renames = {
        "norm1.weight": "norm1.weight",
        "norm1.bias": "norm1.bias",
        "norm2.weight": "norm2.weight",
        "norm2.bias": "norm2.bias",
        "mlp.fc1.weight": "mlp.fc1.weight",
        "mlp.fc1.bias": "mlp.fc1.bias",
        "mlp.fc2.weight": "mlp.fc2.weight",
        "mlp.fc2.bias": "mlp.fc2.bias",
        "ls1.gamma": "layer_scale1.lambda1",
        "ls2.gamma": "layer_scale2.lambda1",
        "attn.proj.weight": "attention.output.dense.weight",
        "attn.proj.bias": "attention.output.dense.bias",
    }
    block_re = re.compile(r"^blocks\.(\d+)\.(.+)$")
    for key, value in sd.items():
        if key in simple:
            out[simple[key]] = value
            continue
        m = block_re.match(key)
        if m is None:
            raise ValueError(f"unexpected key {key!r} in official DINOv2 checkpoint")
        i, rest = m.group(1), m.group(2)
        prefix = f"encoder.layer.{i}."
        if rest in ("attn.qkv.weight", "attn.qkv.bias"):
            kind = rest.rsplit(".", 1)[1]
            if value.shape[0] % 3 != 0:
                raise ValueError(f"{key} has shape {tuple(value.shape)}, not divisible into q/k/v")
            hidden = value.shape[0] // 3
            for j, name in enumerate(("query", "key", "value")):
                out[f"{prefix}attention.attention.{name}.{kind}"] = value[j * hidden : (j + 1) * hidden]
        elif rest in block_renames:
            out[prefix + block_renames[rest]] = value
        else:
            raise ValueError(f"unexpected key {key!r} in official DINOv2 checkpoint")
    for required in ("cls_token", "pos_embed", "patch_embed.proj.weight"):
        if required not in sd:
            raise ValueError(f"official DINOv2 checkpoint lacks {required!r}")
    if legacy_names:
        return out
    renamed: dict[str, torch.Tensor] = {}
    for key, value in out.items():
        for old, new in _LEGACY_TO_CURRENT_HF:
            key = key.replace(old, new)
        renamed[key] = value
    return renamed


def hf_to_official_state_dict(
    hf: Mapping[str, torch.Tensor],
) -> dict[str, torch.Tensor]:
    """Inverse of :func:`official_to_hf_state_dict`: HF (legacy or current names) -> official names.

    Used to write official-format checkpoints (``blocks.i.attn.qkv`` etc.) for tests.
    """
    current: dict[str, torch.Tensor] = {}
    for key, value in hf.items():
        for old, new in _LEGACY_TO_CURRENT_HF:
            key = key.replace(old, new)
        current[key] = value
    simple = {
        "embeddings.cls_token": "cls_token",
        "embeddings.mask_token": "mask_token",
        "embeddings.register_tokens": "register_tokens",
        "embeddings.position_embeddings": "pos_embed",
        "embeddings.patch_embeddings.projection.weight": "patch_embed.proj.weight",
        "embeddings.patch_embeddings.projection.bias": "patch_embed.proj.bias",
        "layernorm.weight": "norm.weight",
        "layernorm.bias": "norm.bias",
    }
    block_renames = {
        "norm1.weight": "norm1.weight",
        "norm1.bias": "norm1.bias",
        "norm2.weight": "norm2.weight",
        "norm2.bias": "norm2.bias",
        "mlp.fc1.weight": "mlp.fc1.weight",
        "mlp.fc1.bias": "mlp.fc1.bias",
        "mlp.fc2.weight": "mlp.fc2.weight",
        "mlp.fc2.bias": "mlp.fc2.bias",
        "layer_scale1.lambda1": "ls1.gamma",
        "layer_scale2.lambda1": "ls2.gamma",
        "attention.o_proj.weight": "attn.proj.weight",
        "attention.o_proj.bias": "attn.proj.bias",
    }
    layer_re = re.compile(r"^encoder\.layer\.(\d+)\.(.+)$")
    out: dict[str, torch.Tensor] = {}
    qkv: dict[tuple[str, str], dict[str, torch.Tensor]] = {}
    for key, value in current.items():
        if key in simple:
            out[simple[key]] = value.clone()
            continue
        m = layer_re.match(key)
        if m is None:
            raise ValueError(f"unexpected key {key!r} in Hugging Face DINOv2 state dict")
        i, rest = m.group(1), m.group(2)
        pm = re.match(r"^attention\.([qkv])_proj\.(weight|bias)$", rest)
        if pm is not None:
            qkv.setdefault((i, pm.group(2)), {})[pm.group(1)] = value
        elif rest in block_renames:
            out[f"blocks.{i}.{block_renames[rest]}"] = value.clone()
        else:
            raise ValueError(f"unexpected key {key!r} in Hugging Face DINOv2 state dict")
    for (i, kind), parts in qkv.items():
        if set(parts) != {"q", "k", "v"}:
            raise ValueError(f"layer {i} lacks some of query/key/value {kind}")
        out[f"blocks.{i}.attn.qkv.{kind}"] = torch.cat([parts["q"], parts["k"], parts["v"]], dim=0)
    return out


def _config_from_official(
    sd: Mapping[str, torch.Tensor],
) -> Dinov2Config | Dinov2WithRegistersConfig:
    """Infer the architecture of an official checkpoint from its tensor shapes."""
    try:
        hidden = int(sd["cls_token"].shape[-1])
        patch = int(sd["patch_embed.proj.weight"].shape[-1])
        num_pos = int(sd["pos_embed"].shape[1]) - 1
        fc1_out = int(sd["blocks.0.mlp.fc1.weight"].shape[0])
    except KeyError as exc:
        raise ValueError(f"official DINOv2 checkpoint lacks {exc.args[0]!r}") from None
    layers = 1 + max(int(m.group(1)) for k in sd if (m := re.match(r"^blocks\.(\d+)\.", k)))
    grid = math.isqrt(num_pos)
    if grid * grid != num_pos:
        raise ValueError(f"pos_embed holds {num_pos} patch positions, not a square grid")
    kwargs = {
        "hidden_size": hidden,
        "num_hidden_layers": layers,
        "num_attention_heads": hidden // _HEAD_DIM,
        "mlp_ratio": fc1_out // hidden,
        "patch_size": patch,
        "image_size": grid * patch,
        "qkv_bias": "blocks.0.attn.qkv.bias" in sd,
        "layerscale_value": 1.0,
        "layer_norm_eps": 1e-6,
    }
    if "register_tokens" in sd:
        return Dinov2WithRegistersConfig(num_register_tokens=int(sd["register_tokens"].shape[1]), **kwargs)
    return Dinov2Config(**kwargs)


# --------------------------------------------------------------------------------------------------
# Model loading
# --------------------------------------------------------------------------------------------------


def dinov2_small_config() -> Dinov2Config:
    """The architecture of ``facebook/dinov2-small`` (ViT-S/14, 384 dim, 12 blocks, 6 heads)."""
    return Dinov2Config(
        hidden_size=384,
        num_hidden_layers=12,
        num_attention_heads=6,
        mlp_ratio=4,
        patch_size=14,
        image_size=518,
        layerscale_value=1.0,
        layer_norm_eps=1e-6,
        qkv_bias=True,
        use_swiglu_ffn=False,
        hidden_act="gelu",
    )


def random_dinov2_small(seed: int = 0) -> Dinov2Model:
    """A ``facebook/dinov2-small``-shaped model with random weights (deterministic in ``seed``).

    Follows the transformers initialisation scheme (weights and CLS / position embeddings ~ N(0, 0.02),
    biases and mask token 0, LayerNorm 1 / 0, layer scale 1) but draws from a private generator, so the
    global torch RNG is untouched; it is also much faster than transformers' ``trunc_normal_`` init
    (a truncation at +-2 absolute is a no-op at std 0.02). Does not log; :class:`DinoAttention` does.
    """
    config = dinov2_small_config()
    with torch.device("meta"):
        model = Dinov2Model(config)
    model = model.to_empty(device="cpu")
    gen = torch.Generator().manual_seed(int(seed))
    std = config.initializer_range
    with torch.no_grad():
        for name, param in model.named_parameters():
            leaf = name.rsplit(".", 1)[-1]
            if leaf == "lambda1":
                param.fill_(config.layerscale_value)
            elif leaf == "bias" or name == "embeddings.mask_token":
                param.zero_()
            elif param.ndim == 1:  # LayerNorm weights
                param.fill_(1.0)
            else:  # Linear / Conv2d weights, cls token, position embeddings
                param.normal_(0.0, std, generator=gen)
    model.set_attn_implementation("sdpa")
    return model.eval()


def _is_offline(local_files_only: bool) -> bool:
    truthy = {"1", "ON", "YES", "TRUE"}
    env = (os.environ.get(name, "").strip().upper() for name in ("HF_HUB_OFFLINE", "TRANSFORMERS_OFFLINE"))
    return local_files_only or any(v in truthy for v in env)


def _looks_like_local_path(source: str) -> bool:
    # A Hugging Face id is "name" or "org/name"; anything else that names no existing path is a path.
    return (
        source.startswith(("/", ".", "~", "\\"))
        or source.lower().endswith(_CHECKPOINT_SUFFIXES)
        or source.count("/") > 1
        or "\\" in source
        or (len(source) > 1 and source[1] == ":")
    )


def _load_official(path: Path) -> DinoModel:
    try:
        sd = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:
        raise ValueError(f"could not read DINOv2 checkpoint {path}: {exc}") from exc
    if isinstance(sd, Mapping):
        for wrapper in ("teacher", "model", "state_dict"):
            if wrapper in sd and isinstance(sd[wrapper], Mapping):
                sd = sd[wrapper]
                break
    if not isinstance(sd, Mapping) or not all(isinstance(v, torch.Tensor) for v in sd.values()):
        raise ValueError(f"{path} is not a DINOv2 state dict (a mapping of names to tensors)")
    config = _config_from_official(sd)
    model_cls = Dinov2WithRegistersModel if isinstance(config, Dinov2WithRegistersConfig) else Dinov2Model
    # Every tensor comes from the checkpoint: build on the meta device to skip the (slow) init.
    with torch.device("meta"):
        model = model_cls(config)
    hf_sd = official_to_hf_state_dict(sd, legacy_names=_uses_legacy_hf_names(model))
    try:
        model.load_state_dict({k: v.float() for k, v in hf_sd.items()}, strict=True, assign=True)
    except RuntimeError as exc:
        raise ValueError(
            f"{path}: official checkpoint does not match the DINOv2 architecture: {exc}"
        ) from exc
    return model


def _load_hf(source: str, cache_dir: str | None, local_files_only: bool) -> DinoModel:
    offline = _is_offline(local_files_only) or os.path.isdir(source)
    kwargs = {"cache_dir": cache_dir, "local_files_only": offline}
    try:
        config = AutoConfig.from_pretrained(source, **kwargs)
    except OSError as exc:
        raise DinoWeightsNotFoundError(f"{_how_to_get_weights(source)}\n(underlying error: {exc})") from exc
    model_cls = _HF_MODEL_CLASSES.get(config.model_type)
    if model_cls is None:
        raise ValueError(f"{source!r} is a {config.model_type!r} model, not DINOv2")
    try:
        model, info = model_cls.from_pretrained(
            source,
            config=config,
            attn_implementation="sdpa",
            dtype=torch.float32,
            output_loading_info=True,
            **kwargs,
        )
    except OSError as exc:
        raise DinoWeightsNotFoundError(f"{_how_to_get_weights(source)}\n(underlying error: {exc})") from exc
    missing = list(info.get("missing_keys", []))
    if missing:
        raise DinoWeightsNotFoundError(
            f"{source!r} lacks {len(missing)} weight tensors (e.g. {missing[:3]}); refusing to use randomly "
            f"initialised weights.\n{_how_to_get_weights(source)}"
        )
    return model


def load_dinov2(
    source: str = DEFAULT_SOURCE,
    *,
    seed: int = 0,
    cache_dir: str | None = None,
    local_files_only: bool = False,
) -> DinoModel:
    """Load a DINOv2 model (float32, eval mode, SDPA attention) from any supported source.

    See :class:`AttentionConfig` for the meaning of ``source``. ``"random-init"`` logs a WARNING.

    Raises:
        DinoWeightsNotFoundError: The weights are not available locally (message says how to get them).
        ValueError: The source exists but is not a usable DINOv2 checkpoint.
    """
    source = str(source)
    if source == RANDOM_INIT:
        logger.warning(
            "DINOv2 built with RANDOM WEIGHTS (source=%r, seed=%d): the attention maps are "
            "meaningless; use this for tests and offline smoke runs only.",
            RANDOM_INIT,
            seed,
        )
        model = random_dinov2_small(seed)
    else:
        path = Path(source).expanduser()
        if path.is_file():
            model = _load_official(path)
        elif path.is_dir():
            if not (path / "config.json").is_file():
                raise DinoWeightsNotFoundError(
                    f"{path} is a directory without config.json (not a save_pretrained directory).\n"
                    f"{_how_to_get_weights(source)}"
                )
            model = _load_hf(str(path), cache_dir, True)
        elif _looks_like_local_path(source):
            raise DinoWeightsNotFoundError(
                f"no such file or directory: {source}\n{_how_to_get_weights(source)}"
            )
        else:
            model = _load_hf(source, cache_dir, local_files_only)
    model.set_attn_implementation("sdpa")
    model.requires_grad_(False)
    return model.eval()


def save_random_init(
    path: str | os.PathLike[str], fmt: Literal["hf", "official"] = "hf", seed: int = 0
) -> Path:
    """Write random ``facebook/dinov2-small``-shaped weights to disk (for tests / offline smoke runs).

    Args:
        path: Target directory (``fmt="hf"``, written with ``save_pretrained``) or ``.pth`` file
            (``fmt="official"``, the torch-hub key layout produced by :func:`hf_to_official_state_dict`).
        fmt: ``"hf"`` or ``"official"``.
        seed: Seed of the weights; identical to ``AttentionConfig(source="random-init", seed=seed)``.

    Returns:
        The path written.
    """
    path = Path(path)
    logger.warning(
        "writing RANDOM DINOv2 weights (seed=%d) to %s; they are not pretrained",
        seed,
        path,
    )
    model = random_dinov2_small(seed)
    if fmt == "hf":
        model.save_pretrained(path)
    elif fmt == "official":
        path.parent.mkdir(parents=True, exist_ok=True)
        torch.save(hf_to_official_state_dict(model.state_dict()), path)
    else:
        raise ValueError(f"fmt must be 'hf' or 'official', got {fmt!r}")
    return path


# --------------------------------------------------------------------------------------------------
# Featuriser
# --------------------------------------------------------------------------------------------------


class DinoAttention:
    """DINOv2 last-block CLS -> patch attention maps for camera images.

    ``featuriser(images)`` maps ``(N, H, W, 3)`` RGB images (uint8 in 0..255 or float in [0, 1]) to
    ``(N, k, H, W)`` float32 maps in [0, 1], one channel per selected head, computed as:

    1. resize each image bilinearly to ``input_size`` x ``input_size`` and normalise with the ImageNet
       mean / std; all N images form one batch;
    2. take the last block's softmax attention of the CLS query over the patch keys, per head
       (registers, if the model has any, and CLS itself are dropped after the softmax);
    3. min-max normalise each map (per image, per head) to [0, 1];
    4. resize bilinearly to the camera resolution ``H x W``;
    5. apply :func:`attention_mass_threshold` with ``config.threshold`` (``None``: skipped).
    """

    def __init__(self, config: AttentionConfig | None = None, device: str | torch.device = "cpu") -> None:
        """Load the weights named by ``config.source`` (see :func:`load_dinov2`) onto ``device``."""
        config = config if config is not None else AttentionConfig()
        model = load_dinov2(
            config.source,
            seed=config.seed,
            cache_dir=config.cache_dir,
            local_files_only=config.local_files_only,
        )
        self._setup(model, config, device)

    @classmethod
    def from_source(
        cls,
        source: str = DEFAULT_SOURCE,
        device: str | torch.device = "cpu",
        **kwargs: object,
    ) -> DinoAttention:
        """Build from a source plus any other :class:`AttentionConfig` fields as keyword arguments."""
        return cls(AttentionConfig(source=source, **kwargs), device=device)  # type: ignore[arg-type]

    @classmethod
    def from_model(
        cls,
        model: DinoModel,
        config: AttentionConfig | None = None,
        device: str | torch.device = "cpu",
    ) -> DinoAttention:
        """Wrap an already loaded transformers DINOv2 model (``config.source`` is then not loaded).

        The featuriser takes the model over without copying it: it is cast to float32, switched to
        SDPA attention and eval mode, and its gradients are disabled. Blocks 0..10 are packed for the
        lean trunk (q/k/v concatenated, layer scales folded: ~50 MB of copies for ViT-S); later
        changes to the model's parameters (in place or replaced) are detected and packed again.
        """
        if not isinstance(model, (Dinov2Model, Dinov2WithRegistersModel)):
            raise TypeError(
                f"expected a transformers Dinov2Model / Dinov2WithRegistersModel, got {type(model)}"
            )
        self = cls.__new__(cls)
        model = model.float()
        model.set_attn_implementation("sdpa")
        model.requires_grad_(False)
        self._setup(model.eval(), config if config is not None else AttentionConfig(), device)
        return self

    def _setup(self, model: DinoModel, config: AttentionConfig, device: str | torch.device) -> None:
        mc = model.config
        patch = mc.patch_size if isinstance(mc.patch_size, int) else mc.patch_size[0]
        if config.input_size % patch != 0:
            raise ValueError(f"input_size {config.input_size} is not a multiple of the patch size {patch}")
        _validate_heads(config.heads, mc.num_attention_heads)
        self.config = config
        self.device = torch.device(device)
        self.model = model.to(self.device)
        self.num_heads: int = mc.num_attention_heads
        self.num_register_tokens: int = int(getattr(mc, "num_register_tokens", 0) or 0)
        self.patch_size: int = patch
        self.grid: int = config.input_size // patch
        self._mean = torch.tensor(IMAGENET_MEAN, device=self.device).view(1, 3, 1, 1)
        self._std = torch.tensor(IMAGENET_STD, device=self.device).view(1, 3, 1, 1)
        # ImageNet normalisation folded into one multiply-add on the camera-sized image (see preprocess)
        self._pixel_scale = 1.0 / (255.0 * self._std)
        self._pixel_shift = -self._mean / self._std
        layers = self.model.encoder.layer
        self._last = layers[-1]
        self._trunk_layers = list(layers[:-1])
        self._trunk_dtype = torch.bfloat16 if config.precision == "bfloat16" else torch.float32
        # blocks 0..10: the packed lean forward where the layout allows (see fused_vit), else the
        # transformers layers themselves (a bfloat16 copy of them for precision="bfloat16")
        self._fused = FusedTrunk.build(self.model, self._trunk_layers, self._trunk_dtype)
        self._trunk: torch.nn.ModuleList | None = None
        if self._fused is None:
            self._layers_trunk()

    def _layers_trunk(self) -> torch.nn.ModuleList:
        """Blocks 0..10 as transformers layers (a bfloat16 copy for precision="bfloat16")."""
        if self._trunk is None:
            layers = self.model.encoder.layer[:-1]
            bf16 = self._trunk_dtype == torch.bfloat16
            self._trunk = copy.deepcopy(layers).to(torch.bfloat16) if bf16 else layers
        return self._trunk

    @property
    def heads(self) -> tuple[int, ...]:
        """The selected heads, in output-channel order."""
        return self.config.heads

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.config!r}, device={str(self.device)!r})"

    # ----------------------------------------------------------------------------------------------

    def _check_images(self, images: np.ndarray) -> np.ndarray:
        images = images.detach().cpu().numpy() if isinstance(images, torch.Tensor) else np.asarray(images)
        if images.ndim != 4:
            raise ValueError(
                f"images must have shape (N, H, W, 3), got {images.ndim} dims {images.shape}; "
                "wrap a single image as images[None]"
            )
        n, h, w, c = images.shape
        if c != 3:
            raise ValueError(
                f"images must have 3 (RGB) channels in the last axis, got {c} (shape {images.shape})"
            )
        if n == 0:
            raise ValueError("empty batch: images has N = 0")
        if h == 0 or w == 0:
            raise ValueError(f"images have zero height or width: shape {images.shape}")
        if images.dtype == np.uint8:
            return images
        if not np.issubdtype(images.dtype, np.floating):
            raise ValueError(f"images must be uint8 (0..255) or float (0..1), got dtype {images.dtype}")
        if not np.isfinite(images).all():
            raise ValueError("images contain NaN or infinite values")
        lo, hi = float(images.min()), float(images.max())
        if lo < -1e-3 or hi > 1.0 + 1e-3:
            raise ValueError(f"float images must lie in [0, 1], got values in [{lo:.4g}, {hi:.4g}]")
        return images

    def preprocess(self, images: np.ndarray) -> torch.Tensor:
        """``(N, H, W, 3)`` RGB images -> ``(N, 3, S, S)`` network input, ``S = input_size``.

        Validates the images (see :meth:`__call__`), scales uint8 to [0, 1], resizes bilinearly
        (antialiased when shrinking) to ``S x S`` and normalises with the ImageNet mean / std. The
        scaling and normalisation are applied (as one multiply-add) before the resize, which is the
        same map up to float32 rounding (~1e-7) and cheaper on camera images smaller than ``S``.
        """
        images = self._check_images(images)
        # (N, H, W, 3) -> contiguous (N, 3, H, W): the antialiased resize is faster on planar images
        if images.dtype == np.uint8:
            x = torch.from_numpy(np.ascontiguousarray(images)).to(self.device)
            x = x.permute(0, 3, 1, 2).contiguous().float()
            # (x / 255 - mean) / std as one multiply-add (equal up to float32 rounding, ~1e-7)
            x = x.mul_(self._pixel_scale).add_(self._pixel_shift)
        else:
            x = torch.from_numpy(np.ascontiguousarray(images, dtype=np.float32)).to(self.device)
            # clamp makes a new tensor: the caller's array is never written
            x = x.permute(0, 3, 1, 2).clamp(0.0, 1.0).contiguous()
            x = x.sub_(self._mean).div_(self._std)
        # Normalising before resizing is exact up to rounding: the bilinear weights of every output
        # pixel sum to 1, so the per-channel affine map commutes with the resize.
        size = self.config.input_size
        if x.shape[-2:] != (size, size):
            x = F.interpolate(
                x,
                size=(size, size),
                mode="bilinear",
                align_corners=False,
                antialias=True,
            )
        return x

    def attention_from_pixels(self, pixel_values: torch.Tensor) -> torch.Tensor:
        """Last-block CLS -> patch attention of all heads for ``(N, 3, S, S)`` network inputs.

        Args:
            pixel_values: Normalised input as produced by :meth:`preprocess`; ``S`` (both sides)
                must be a multiple of the patch size.

        Returns:
            ``(N, num_heads, S / 14, S / 14)`` float32 softmax probabilities of the CLS query; the
            softmax runs over all tokens, so a map sums to < 1 (CLS and registers take the rest).
        """
        if pixel_values.ndim != 4 or pixel_values.shape[1] != 3:
            raise ValueError(f"pixel_values must have shape (N, 3, S, S), got {tuple(pixel_values.shape)}")
        n, _, hgt, wid = pixel_values.shape
        if n == 0 or hgt % self.patch_size or wid % self.patch_size or hgt == 0 or wid == 0:
            raise ValueError(
                f"pixel_values {tuple(pixel_values.shape)}: need N > 0 and sides that are "
                f"positive multiples of {self.patch_size}"
            )
        grid = (hgt // self.patch_size, wid // self.patch_size)
        with torch.inference_mode():
            x = pixel_values.to(self.device, torch.float32)
            hidden = self._trunk_forward(x)
            probs = self._cls_attention(hidden)[:, :, 1 + self.num_register_tokens :]
        # cloning outside inference mode returns an ordinary tensor
        return probs.reshape(n, self.num_heads, *grid).clone()

    def _trunk_forward(self, x: torch.Tensor) -> torch.Tensor:
        """Float32 pixels -> hidden states after blocks 0..10 (in the trunk dtype)."""
        fused = self._fused
        if fused is not None and fused.stale():
            # the model's weights changed since they were packed: pack them again
            fused = self._fused = FusedTrunk.build(self.model, self._trunk_layers, self._trunk_dtype)
        if fused is None:
            hidden = self.model.embeddings(x).to(self._trunk_dtype)
            for layer in self._layers_trunk():  # transformers layers, SDPA kernel
                hidden = layer(hidden, None)
            return hidden
        return fused(fused.embed(x), overwrite=True)  # the tokens are ours: the blocks may overwrite them

    def _cls_attention(self, hidden: torch.Tensor) -> torch.Tensor:
        """Last block's softmax attention of the CLS query over all tokens: ``(N, heads, T)`` float32.

        Only ``norm1`` and the CLS query are evaluated. The key projection is folded into the query:
        ``q_h . (W_h y_j + b_h) = (W_h^T q_h) . y_j + q_h . b_h``, and the last term is the same for
        every token ``j``, so it drops out of the softmax; the scores are ``y_j . u_h`` with
        ``u_h = scaling * W_h^T q_h`` (one (C,)-vector per image and head instead of a key matmul).
        """
        attn = self._last.attention
        normed = self._last.norm1(hidden.float())  # (N, T, C)
        n, heads, dim = normed.shape[0], self.num_heads, attn.head_dim
        q = attn.q_proj(normed[:, 0]).view(n, heads, dim)
        w_k = attn.k_proj.weight.reshape(heads, dim, -1)  # (heads, head_dim, C)
        u = torch.einsum("nhd,hdc->nhc", q * attn.scaling, w_k)  # (N, heads, C)
        scores = torch.bmm(u, normed.transpose(1, 2))  # (N, heads, T)
        return scores.softmax(dim=-1)

    def raw_attention(self, images: np.ndarray) -> torch.Tensor:
        """All heads' last-block CLS -> patch attention, before normalisation / resizing / threshold.

        Args:
            images: ``(N, H, W, 3)`` uint8 or float [0, 1] RGB.

        Returns:
            ``(N, num_heads, input_size / 14, input_size / 14)`` float32 tensor of softmax probabilities.
        """
        return self.attention_from_pixels(self.preprocess(images))

    def __call__(self, images: np.ndarray) -> np.ndarray:
        """Attention maps for a batch of camera images.

        Args:
            images: ``(N, H, W, 3)`` uint8 (0..255) or float (0..1) RGB; all go through one batch.

        Returns:
            ``(N, len(heads), H, W)`` float32 array in [0, 1].

        Raises:
            ValueError: Wrong shape / ndim, channels != 3, empty batch, NaN / inf, bad dtype or range.
        """
        images = self._check_images(images)
        _, h, w, _ = images.shape
        raw = self.attention_from_pixels(self.preprocess(images))
        with torch.inference_mode():
            maps = minmax_normalise(raw[:, list(self.config.heads)])
            if maps.shape[-2:] != (h, w):
                maps = F.interpolate(maps, size=(h, w), mode="bilinear", align_corners=False)
            maps = attention_mass_threshold(maps.clamp_(0.0, 1.0), self.config.threshold)
            return maps.cpu().numpy().astype(np.float32, copy=False)


def native_bf16_supported() -> bool:
    """Whether this CPU computes bfloat16 natively (AMX or AVX-512 BF16, read from
    /proc/cpuinfo); elsewhere bfloat16 is emulated and slower than float32."""
    try:
        flags = Path("/proc/cpuinfo").read_text()
    except OSError:
        return False
    return bool(re.search(r"\b(amx_bf16|avx512_bf16)\b", flags))


def resolve_precision(precision: str) -> Precision:
    """``"auto"`` -> ``"bfloat16"`` on CPUs with native bfloat16, else ``"float32"``."""
    if precision == "auto":
        return "bfloat16" if native_bf16_supported() else "float32"
    if precision not in ("float32", "bfloat16"):
        raise ValueError(f"precision must be 'auto', 'float32' or 'bfloat16', got {precision!r}")
    return precision  # type: ignore[return-value]


_SHARED: dict[tuple[str, tuple[int, ...], int, str], DinoAttention] = {}


def shared_featuriser(
    source: str, heads: Sequence[int], input_size: int = 224, precision: str = "auto", device: str = "cpu"
) -> DinoAttention:
    """A process-wide featuriser per (source, heads, input size, precision, device): several envs
    share one model instead of loading the weights again. Random weights are announced
    (WARNING) every time they are handed out, cached or not. ``precision="auto"`` picks
    bfloat16 where the CPU has it natively (about 2.7x faster than float32 on AMX machines,
    maps within ~1e-3 of float32), float32 elsewhere."""
    dev = torch.device(device)
    if dev.type == "cuda" and not torch.cuda.is_available():
        raise ValueError(f"attention_device={device!r}, but PyTorch sees no CUDA device here; use 'cpu'")
    key = (str(source), tuple(int(h) for h in heads), int(input_size), resolve_precision(precision), str(dev))
    if key not in _SHARED:
        _SHARED[key] = DinoAttention(
            AttentionConfig(source=key[0], heads=key[1], input_size=key[2], precision=key[3]),  # type: ignore[arg-type]
            device=dev,
        )
    elif key[0] == RANDOM_INIT:
        logger.warning(
            "DINOv2 featuriser with RANDOM weights (dinov2=%r) reused: attention maps carry no "
            "pretrained information.",
            RANDOM_INIT,
        )
    return _SHARED[key]
