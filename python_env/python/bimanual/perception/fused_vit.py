"""A lean inference forward of transformers' DINOv2 embeddings and blocks (used by the attention featuriser).

:class:`FusedTrunk` runs the patch embedding and a run of ``Dinov2Layer`` / ``Dinov2WithRegistersLayer``
blocks with the kernels of transformers' SDPA forward (matmuls, ``F.layer_norm``,
``F.scaled_dot_product_attention``, exact GELU), but with fewer launches, copies, passes and
allocations:

* the query / key / value projections are one matmul against the concatenated weight, and SDPA reads
  q / k / v as strided views of its output (no ``contiguous`` copies); SDPA's output is already laid
  out as ``(N, T, heads, head_dim)``, so merging the heads is free;
* folds that are exact in real arithmetic (see :func:`pack_block`): the key bias is dropped (the
  softmax cancels it), the value bias moves into the output projection's bias, and the layer scales
  into the rows of the output projection / second MLP matmul; so the residual stream is updated in
  place *inside* those two matmuls (``addmm_`` with beta = 1), followed by one bias add;
* the large intermediates (qkv, MLP hidden) live in reused per-thread buffers and GELU runs in
  place: on CPU a fresh multi-megabyte tensor per op means fresh pages from the OS, whose faults
  cost about as much as the GELU itself;
* the interpolated position embedding for the input grid is computed once and cached;
* CLS (+ position), register tokens and the position-shifted patch tokens are written into one
  buffer instead of two concatenations.

Nothing is approximated: the results agree with transformers' forward to float32 rounding (~1e-7
relative). The weights are packed at construction: q / k / v concatenated, the two scaled matrices
copied (about 50 MB for ViT-S blocks 0..10 in float32), the other tensors are the parameters
themselves (float32) or their casts (bfloat16). :meth:`FusedTrunk.stale` tells when a source
parameter was replaced or changed in place since, so that the caller can pack again.
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from typing import NamedTuple

import torch
import torch.nn.functional as F
from torch import nn

__all__ = ["FusedTrunk", "PackedBlock", "block_forward_", "pack_block"]


class PackedBlock(NamedTuple):
    """The tensors of one transformer block, as :func:`block_forward_` consumes them (see
    :func:`pack_block` for the folds)."""

    norm1_weight: torch.Tensor
    norm1_bias: torch.Tensor
    norm1_eps: float
    qkv_weight: torch.Tensor  # (3 D, C): query, key, value rows
    q_bias: torch.Tensor | None  # (D,): the key bias drops out, the value bias is folded into out_bias
    out_weight: torch.Tensor  # layer_scale1 * W_o
    out_bias: torch.Tensor | None  # layer_scale1 * (b_o + W_o b_v)
    norm2_weight: torch.Tensor
    norm2_bias: torch.Tensor
    norm2_eps: float
    fc1_weight: torch.Tensor
    fc1_bias: torch.Tensor | None
    fc2_weight: torch.Tensor  # layer_scale2 * W_2
    fc2_bias: torch.Tensor | None  # layer_scale2 * b_2
    heads: int
    head_dim: int
    scaling: float


def _is_exact_gelu(act: nn.Module) -> bool:
    """transformers' ``ACT2FN["gelu"]`` (``GELUActivation`` wrapping ``F.gelu``) or ``nn.GELU()``."""
    if isinstance(act, nn.GELU):
        return act.approximate == "none"
    return type(act).__name__ == "GELUActivation" and getattr(act, "act", None) is F.gelu


def pack_block(layer: nn.Module, dtype: torch.dtype) -> PackedBlock | None:
    """Pack a transformers DINOv2 block, or ``None`` if its layout is not the plain ViT block.

    Supported: pre-norm LayerNorm blocks with ``q/k/v/o_proj`` attention (transformers >= 5 names),
    layer scale, an ``fc1 -> exact GELU -> fc2`` MLP, and no active drop path (eval mode). Anything
    else (SwiGLU FFN, other activations, legacy module names, training mode) returns ``None`` and
    the caller keeps the transformers layers.
    """
    try:
        attn, mlp = layer.attention, layer.mlp
        projections = (attn.q_proj, attn.k_proj, attn.v_proj, attn.o_proj)
        norms = (layer.norm1, layer.norm2)
        scales = (layer.layer_scale1.lambda1, layer.layer_scale2.lambda1)
        fcs = (mlp.fc1, mlp.fc2)
        act = mlp.activation_fn
        heads, head_dim, scaling = int(attn.num_attention_heads), int(attn.head_dim), float(attn.scaling)
    except AttributeError:
        return None
    if layer.training or mlp.training or attn.training:  # dropout / drop path may be active
        return None
    if not all(isinstance(m, nn.Linear) for m in (*projections, *fcs)):
        return None
    if not all(isinstance(m, nn.LayerNorm) and m.elementwise_affine and m.bias is not None for m in norms):
        return None
    if not _is_exact_gelu(act) or not all(len(m.normalized_shape) == 1 for m in norms):
        return None
    q, k, v, o = projections
    (w1, w2), (ls1, ls2) = fcs, scales
    with torch.no_grad():
        qkv_weight = torch.cat([q.weight, k.weight, v.weight]).to(dtype)
        # Folds, exact in real arithmetic (only the float32 rounding differs, ~1e-7 relative):
        # * the key bias adds q_i . b_k to every score of query i, which the softmax cancels;
        # * the value bias adds sum_j p_ij b_v = b_v (the probabilities sum to 1) to every context
        #   row, i.e. W_o b_v to the output projection's bias;
        # * the layer scales multiply the rows of W_o / W_2 and their biases.
        out_bias = o.bias.float() if o.bias is not None else None
        if v.bias is not None:
            folded = o.weight.float() @ v.bias.float()
            out_bias = folded if out_bias is None else out_bias + folded
        ls1, ls2 = ls1.float(), ls2.float()
        out_weight = (o.weight.float() * ls1[:, None]).to(dtype)
        out_bias = None if out_bias is None else (out_bias * ls1).to(dtype)
        fc2_weight = (w2.weight.float() * ls2[:, None]).to(dtype)
        fc2_bias = None if w2.bias is None else (w2.bias.float() * ls2).to(dtype)

    def cast(t: torch.Tensor | None) -> torch.Tensor | None:
        return None if t is None else t.detach().to(dtype)

    n1, n2 = norms
    return PackedBlock(
        cast(n1.weight),  # type: ignore[arg-type]
        cast(n1.bias),  # type: ignore[arg-type]
        float(n1.eps),
        qkv_weight,
        cast(q.bias),
        out_weight,
        out_bias,
        cast(n2.weight),  # type: ignore[arg-type]
        cast(n2.bias),  # type: ignore[arg-type]
        float(n2.eps),
        cast(w1.weight),  # type: ignore[arg-type]
        cast(w1.bias),
        fc2_weight,
        fc2_bias,
        heads,
        head_dim,
        scaling,
    )


class _Workspace:
    """Reusable intermediate buffers (one set per thread), so that the block loop does not allocate.

    Fresh multi-megabyte CPU allocations are not free: glibc serves them with new pages (mmap, or
    after a heap trim), and the page faults cost about as much as the GELU itself. The buffers stay
    allocated between calls: about 8 MB for three 224 px images with ViT-S (qkv and MLP hidden),
    ~180 MB at 1036 px; a new input shape replaces them.
    """

    def __init__(self) -> None:
        self._local = threading.local()

    def get(self, name: str, shape: tuple[int, ...], like: torch.Tensor) -> torch.Tensor:
        buffers: dict[str, torch.Tensor] = self._local.__dict__.setdefault("buffers", {})
        t = buffers.get(name)
        if t is None or t.shape != shape or t.dtype != like.dtype or t.device != like.device:
            t = buffers[name] = torch.empty(shape, dtype=like.dtype, device=like.device)
        return t


def block_forward_(
    hidden: torch.Tensor, batch: int, tokens: int, b: PackedBlock, ws: _Workspace
) -> torch.Tensor:
    """One block on the contiguous ``(batch * tokens, C)`` residual stream ``hidden``, updated in place
    (also returned); the large intermediates live in ``ws``. The kernels are those of transformers'
    SDPA forward (matmuls, ``F.layer_norm``, SDPA, exact GELU), on the folded weights of
    :func:`pack_block`."""
    rows, dim = hidden.shape
    y = F.layer_norm(hidden, (dim,), b.norm1_weight, b.norm1_bias, b.norm1_eps)
    qkv = ws.get("qkv", (rows, b.qkv_weight.shape[0]), hidden)
    torch.mm(y, b.qkv_weight.t(), out=qkv)
    width = b.heads * b.head_dim
    if b.q_bias is not None:
        qkv[:, :width].add_(b.q_bias)
    qkv5 = qkv.view(batch, tokens, 3, b.heads, b.head_dim).permute(2, 0, 3, 1, 4)
    ctx = F.scaled_dot_product_attention(qkv5[0], qkv5[1], qkv5[2], scale=b.scaling)
    ctx = ctx.transpose(1, 2).reshape(rows, width)
    hidden.addmm_(ctx, b.out_weight.t())  # the residual add happens inside the matmul (beta = 1)
    if b.out_bias is not None:
        hidden.add_(b.out_bias)
    y = F.layer_norm(hidden, (dim,), b.norm2_weight, b.norm2_bias, b.norm2_eps)
    mid = ws.get("mid", (rows, b.fc1_weight.shape[0]), hidden)
    if b.fc1_bias is None:
        torch.mm(y, b.fc1_weight.t(), out=mid)
    else:
        torch.addmm(b.fc1_bias, y, b.fc1_weight.t(), out=mid)
    torch._C._nn.gelu_(mid)
    hidden.addmm_(mid, b.fc2_weight.t())
    if b.fc2_bias is not None:
        hidden.add_(b.fc2_bias)
    return hidden


class FusedTrunk:
    """Embeddings + blocks of a transformers DINOv2 model as a lean forward (see the module docstring).

    Built with :meth:`build`, which returns ``None`` when a block's layout is unsupported.
    :meth:`embed` maps pixels to tokens (with the cached position embedding); calling the trunk runs
    the packed blocks on the tokens.
    """

    def __init__(
        self,
        embeddings: nn.Module,
        blocks: Sequence[PackedBlock],
        sources: Sequence[tuple[nn.Module, str]],
        dtype: torch.dtype,
    ) -> None:
        self.embeddings = embeddings
        self.blocks = list(blocks)
        self.dtype = dtype
        # (owning module, name, tensor, version) of every source parameter, for stale()
        self._sources = [(m, name, m._parameters[name], m._parameters[name]._version) for m, name in sources]
        self._pos_key: tuple[object, ...] | None = None
        self._pos: torch.Tensor | None = None
        self._workspace = _Workspace()

    @staticmethod
    def _parameters_of(model: nn.Module, layers: Sequence[nn.Module]) -> list[tuple[nn.Module, str]]:
        """(module, parameter name) of every parameter the trunk depends on."""
        return [
            (module, name)
            for root in (*layers, model.embeddings)
            for module in root.modules()
            for name, p in module._parameters.items()
            if p is not None
        ]

    @classmethod
    def build(cls, model: nn.Module, layers: Sequence[nn.Module], dtype: torch.dtype) -> FusedTrunk | None:
        """Pack ``model.embeddings`` and ``layers`` (blocks of ``model``), or ``None`` if unsupported."""
        emb = getattr(model, "embeddings", None)
        if not all(hasattr(emb, a) for a in ("interpolate_pos_encoding", "patch_embeddings", "cls_token")):
            return None
        blocks = [pack_block(layer, dtype) for layer in layers]
        if any(b is None for b in blocks):
            return None
        return cls(emb, blocks, cls._parameters_of(model, layers), dtype)  # type: ignore[arg-type]

    def stale(self) -> bool:
        """Whether a parameter packed from the model was replaced or modified in place since (a cheap
        check of the owners' parameter slots and the tensors' version counters)."""
        return any(m._parameters.get(name) is not t or t._version != v for m, name, t, v in self._sources)

    def _position_embedding(self, tokens: int, height: int, width: int, like: torch.Tensor) -> torch.Tensor:
        key = (tokens, height, width, like.dtype, like.device)
        if self._pos is None or self._pos_key != key:
            probe = torch.zeros(1, tokens, like.shape[-1], dtype=like.dtype, device=like.device)
            self._pos = self.embeddings.interpolate_pos_encoding(probe, height, width).detach()
            self._pos_key = key
        return self._pos

    def embed(self, pixel_values: torch.Tensor) -> torch.Tensor:
        """``(N, 3, H, W)`` float32 pixels -> ``(N, T, C)`` float32 tokens (CLS, registers, patches).

        Same arithmetic as transformers' ``Dinov2(WithRegisters)Embeddings.forward`` without a mask;
        the interpolated position embedding is cached per input size (staleness: :meth:`stale`).
        """
        emb = self.embeddings
        n, _, height, width = pixel_values.shape
        patches = emb.patch_embeddings(pixel_values)  # (N, P, C), a transposed view
        registers = getattr(emb, "register_tokens", None)
        r = 0 if registers is None else registers.shape[1]
        p, dim = patches.shape[1], patches.shape[2]
        pos = self._position_embedding(1 + p, height, width, patches)  # (1, 1 + P, C)
        out = torch.empty(n, 1 + r + p, dim, dtype=patches.dtype, device=patches.device)
        out[:, :1] = emb.cls_token + pos[:, :1]  # the same in every image
        if registers is not None:
            out[:, 1 : 1 + r] = registers
        torch.add(patches, pos[:, 1:], out=out[:, 1 + r :])
        return out

    def __call__(self, hidden: torch.Tensor, *, overwrite: bool = False) -> torch.Tensor:
        """``(N, T, C)`` tokens -> hidden states after the packed blocks, in ``self.dtype``.

        The blocks update the residual stream in place and keep their intermediates in per-thread
        buffers (no large allocation per block). ``overwrite=True`` lets them work in ``hidden``
        itself when it is a contiguous ``self.dtype`` tensor (the result is then ``hidden``);
        otherwise ``hidden`` is copied first. Call inside ``torch.inference_mode()`` or
        ``torch.no_grad()``.
        """
        n, tokens, dim = hidden.shape
        flat = hidden.to(self.dtype, memory_format=torch.contiguous_format, copy=not overwrite)
        flat = flat.view(n * tokens, dim)
        for b in self.blocks:
            block_forward_(flat, n, tokens, b, self._workspace)
        return flat.view(n, tokens, dim)
