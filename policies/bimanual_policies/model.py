"""The PerceiverIO policy network of PerAct / VoxAct-B (one network per role).

Inputs: the voxel grid ``(B, C, S, S, S)``, proprio ``low_dim`` ``(B, 7)``, language token
features ``(B, L, E)`` with a mask ``(B, L)`` and, with ``ModelConfig.arm_input``, the physical
arm the network moves ``(B,)`` (0 left, 1 right; appended to the proprio as -1 / +1).
Outputs (:class:`PolicyOutput`): the translation Q-map, one logit per voxel of the full ``S^3``
grid, and logits of the rotation (3 x 72), gripper (2), ignore_collisions (2) and arm-id (2)
heads.

Two encoders/decoders around the same Perceiver core (:class:`PerceiverCore`):

* ``peract`` (config ``paper``): PerAct's. A 1x1x1 conv to 64 channels at full resolution
  (``d0``), a k5 s5 conv to 10^3 patch tokens, proprio through a dense layer tiled onto every
  token (64 + 64 = 128), language tokens projected to 128 and prepended, a learned positional
  encoding; the Perceiver (2048 x 512 latents, depth 6); the tokens cross-attend back to the
  latents, are upsampled (conv, trilinear x5, conv), joined with ``d0`` (skip connection) and
  decoded to one logit per voxel. The other heads read 3-D spatial-softmax + max-pool features of
  ``d0`` and of the decoder's features through an MLP.
* ``patch`` (config ``cpu``): each 5^3 patch is one token through a linear layer, proprio through
  a linear layer added to every token, and each decoded token emits a patch logit plus 125
  within-patch logits: ``Q(voxel) = patch_logit + log_softmax(within)``. The cross-entropy of that
  Q-map over all voxels is the sum of a 1000-way patch term and a 125-way within-patch term,
  which learns far faster on a CPU budget than a flat 125,000-way map from a conv decoder.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from bimanual import _native
from bimanual_policies.config import ModelConfig

LOW_DIM: int = 7
#: The offset head's neighbourhood: the 3^3 voxels around the target's (``VoxelUNet._local_geometry``).
_LOCAL_STEPS: list[tuple[int, int, int]] = [
    (i, j, k) for i in (-1, 0, 1) for j in (-1, 0, 1) for k in (-1, 0, 1)
]
LOCAL_CELLS: int = len(_LOCAL_STEPS)


@dataclass
class PolicyOutput:
    #: (B, S, S, S) translation logits (the Q-map).
    translation: torch.Tensor
    #: (B, 3, bins) rotation logits per Euler axis.
    rotation: torch.Tensor
    gripper: torch.Tensor  # (B, 2)
    collision: torch.Tensor  # (B, 2)
    arm: torch.Tensor  # (B, 2)
    #: (B,) logit of the "stay" class beside the Q-map's voxels (``ModelConfig.stay_class``), or None.
    stay: torch.Tensor | None = None
    #: (B, 3) where in the voxel the heads read the target lies, voxel units in (-0.5, 0.5)
    #: (``ModelConfig.translation_offset``, ``VoxelUNet``'s offset head), or None.
    offset: torch.Tensor | None = None


class GEGLU(nn.Module):
    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x, gates = x.chunk(2, dim=-1)
        return x * F.gelu(gates)


class FeedForward(nn.Module):
    def __init__(self, dim: int, mult: int = 4, dropout: float = 0.0):
        super().__init__()
        self.net = nn.Sequential(
            nn.LayerNorm(dim),
            nn.Linear(dim, dim * mult * 2),
            GEGLU(),
            nn.Dropout(dropout),
            nn.Linear(dim * mult, dim),
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x + self.net(x)


class Attention(nn.Module):
    """Pre-norm multi-head attention of ``x`` (queries) over ``context`` with a residual."""

    def __init__(
        self, query_dim: int, context_dim: int | None, heads: int, dim_head: int, dropout: float = 0.0
    ):
        """``context_dim`` None: self-attention."""
        super().__init__()
        inner = heads * dim_head
        self.heads, self.dropout = heads, dropout
        self.norm_q = nn.LayerNorm(query_dim)
        self.norm_kv = nn.LayerNorm(context_dim) if context_dim is not None else None
        self.to_q = nn.Linear(query_dim, inner, bias=False)
        self.to_kv = nn.Linear(context_dim or query_dim, inner * 2, bias=False)
        self.to_out = nn.Linear(inner, query_dim)

    def forward(self, x: torch.Tensor, context: torch.Tensor | None = None, mask: torch.Tensor | None = None):
        """``mask`` (B, N_context) bool: True where the context token may be attended to."""
        q_in = self.norm_q(x)
        ctx = q_in if self.norm_kv is None or context is None else self.norm_kv(context)
        b, n, _ = x.shape
        q = self.to_q(q_in).view(b, n, self.heads, -1).transpose(1, 2)
        k, v = self.to_kv(ctx).chunk(2, dim=-1)
        m = ctx.shape[1]
        k = k.view(b, m, self.heads, -1).transpose(1, 2)
        v = v.view(b, m, self.heads, -1).transpose(1, 2)
        attn_mask = None if mask is None else mask[:, None, None, :]
        out = F.scaled_dot_product_attention(
            q, k, v, attn_mask=attn_mask, dropout_p=self.dropout if self.training else 0.0
        )
        return x + self.to_out(out.transpose(1, 2).reshape(b, n, -1))


class PerceiverCore(nn.Module):
    """Latents read the tokens (cross-attention), think (self-attention x depth), and the
    tokens read the latents back (the decoder's cross-attention)."""

    def __init__(self, cfg: ModelConfig, token_dim: int):
        super().__init__()
        self.latents = nn.Parameter(torch.randn(cfg.num_latents, cfg.latent_dim) * 0.02)
        ad = cfg.attention_dropout
        self.cross = Attention(cfg.latent_dim, token_dim, cfg.cross_heads, cfg.cross_dim_head, ad)
        self.cross_ff = FeedForward(cfg.latent_dim, dropout=cfg.dropout)
        self.layers = nn.ModuleList()
        for _ in range(cfg.depth):
            self.layers.append(
                nn.ModuleList(
                    [
                        Attention(cfg.latent_dim, None, cfg.latent_heads, cfg.latent_dim_head, ad),
                        FeedForward(cfg.latent_dim, dropout=cfg.dropout),
                    ]
                )
            )
        self.decoder = Attention(token_dim, cfg.latent_dim, cfg.cross_heads, cfg.cross_dim_head, ad)

    def forward(self, tokens: torch.Tensor, mask: torch.Tensor | None) -> tuple[torch.Tensor, torch.Tensor]:
        lat = self.latents.expand(tokens.shape[0], -1, -1)
        lat = self.cross_ff(self.cross(lat, tokens, mask))
        for attn, ff in self.layers:
            lat = ff(attn(lat))
        return self.decoder(tokens, lat), lat


class SpatialSoftmax3D(nn.Module):
    """Expected normalised (x, y, z) position per channel under a softmax over the grid."""

    def __init__(self, size: int):
        super().__init__()
        lin = torch.linspace(-1.0, 1.0, size)
        gx, gy, gz = torch.meshgrid(lin, lin, lin, indexing="ij")
        self.register_buffer("grid", torch.stack([gx, gy, gz]).reshape(3, -1), persistent=False)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        p = torch.softmax(x.flatten(2), dim=-1)  # (B, C, V)
        return torch.einsum("bcv,kv->bck", p, self.grid).flatten(1)  # (B, 3C)


class BimanualPerceiver(nn.Module):
    def __init__(self, cfg: ModelConfig, in_channels: int, lang_dim: int):
        super().__init__()
        self.cfg, self.in_channels, self.lang_dim = cfg, in_channels, lang_dim
        s, p = cfg.voxel_size, cfg.patch_size
        self.spatial = s // p
        n_vox = self.spatial**3
        d = cfg.token_dim
        self.proprio_dim = LOW_DIM + (1 if cfg.arm_input else 0)
        if cfg.architecture == "peract":
            f = cfg.voxel_feature_dim
            self.preprocess = nn.Sequential(nn.Conv3d(in_channels, f, 1), nn.LeakyReLU(0.02))
            self.patchify = nn.Sequential(nn.Conv3d(f, d - f, p, stride=p), nn.LeakyReLU(0.02))
            self.proprio = nn.Sequential(nn.Linear(self.proprio_dim, f), nn.LeakyReLU(0.02))
            self.up = nn.Sequential(
                nn.Conv3d(d, cfg.final_dim, 3, padding=1),
                nn.LeakyReLU(0.02),
                nn.Upsample(scale_factor=p, mode="trilinear", align_corners=False),
                nn.Conv3d(cfg.final_dim, cfg.final_dim, 3, padding=1),
                nn.LeakyReLU(0.02),
            )
            self.final = nn.Sequential(
                nn.Conv3d(f + cfg.final_dim, cfg.final_dim, 3, padding=1), nn.LeakyReLU(0.02)
            )
            self.trans_out = nn.Conv3d(cfg.final_dim, 1, 3, padding=1)
            self.ss0, self.ss1 = SpatialSoftmax3D(s), SpatialSoftmax3D(s)
            pooled = 4 * f + 4 * cfg.final_dim
        else:
            self.patch_embed = nn.Linear(in_channels * p**3, d)
            self.proprio = nn.Linear(self.proprio_dim, d)
            self.trans_out = nn.Sequential(nn.LayerNorm(d), nn.Linear(d, 1 + p**3))
            pooled = d + cfg.latent_dim
        self.lang_proj = nn.Linear(lang_dim, d)
        self.pos = nn.Parameter(torch.randn(1, cfg.lang_tokens + n_vox, d) * 0.02)
        self.core = PerceiverCore(cfg, d)
        n_out = 3 * cfg.rotation_bins + 2 + 2 + 2
        self.heads = nn.Sequential(
            nn.Linear(pooled, cfg.head_hidden),
            nn.LeakyReLU(0.02),
            nn.Linear(cfg.head_hidden, cfg.head_hidden),
            nn.LeakyReLU(0.02),
            nn.Linear(cfg.head_hidden, n_out),
        )

    def _tokens_patch(self, voxels: torch.Tensor, low_dim: torch.Tensor) -> torch.Tensor:
        b, c = voxels.shape[:2]
        p, n = self.cfg.patch_size, self.spatial
        x = voxels.reshape(b, c, n, p, n, p, n, p).permute(0, 2, 4, 6, 1, 3, 5, 7).reshape(b, n**3, c * p**3)
        return self.patch_embed(x) + self.proprio(low_dim)[:, None, :]

    def forward(
        self,
        voxels: torch.Tensor,
        low_dim: torch.Tensor,
        lang: torch.Tensor,
        lang_mask: torch.Tensor,
        arm: torch.Tensor | None = None,
        at: torch.Tensor | None = None,
    ) -> PolicyOutput:
        """``arm`` (B,) 0 / 1: the physical arm this network moves; required with
        ``cfg.arm_input``, ignored without. ``at`` is the ``unet``'s (its heads read the features
        at a voxel); these heads read pooled features, so it is ignored."""
        cfg = self.cfg
        b = voxels.shape[0]
        low_dim = _checked_inputs(cfg, self.in_channels, voxels, low_dim, arm)
        n, p = self.spatial, cfg.patch_size
        if cfg.architecture == "peract":
            d0 = self.preprocess(voxels)
            x = self.patchify(d0)  # (B, d - f, n, n, n)
            prop = self.proprio(low_dim)[:, :, None, None, None].expand(-1, -1, n, n, n)
            x = torch.cat([x, prop], dim=1).flatten(2).transpose(1, 2)  # (B, n^3, d)
        else:
            x = self._tokens_patch(voxels, low_dim)
        lang_tokens = self.lang_proj(lang)
        tokens = torch.cat([lang_tokens, x], dim=1) + self.pos
        mask = torch.cat([lang_mask, torch.ones(b, n**3, dtype=torch.bool, device=voxels.device)], dim=1)
        out, lat = self.core(tokens, mask)
        vox_out = out[:, cfg.lang_tokens :]  # (B, n^3, d)
        if cfg.architecture == "peract":
            u = vox_out.transpose(1, 2).reshape(b, -1, n, n, n)
            u0 = self.up(u)
            feat = self.final(torch.cat([d0, u0], dim=1))
            q = self.trans_out(feat)[:, 0]
            pooled = torch.cat(
                [self.ss0(d0), d0.flatten(2).amax(-1), self.ss1(feat), feat.flatten(2).amax(-1)], dim=1
            )
        else:
            t = self.trans_out(vox_out)  # (B, n^3, 1 + p^3)
            q = t[..., :1] + F.log_softmax(t[..., 1:], dim=-1)
            q = q.reshape(b, n, n, n, p, p, p).permute(0, 1, 4, 2, 5, 3, 6).reshape(b, n * p, n * p, n * p)
            pooled = torch.cat([vox_out.amax(1), lat.mean(1)], dim=1)
        return _output(cfg, q, self.heads(pooled))


def unflat_voxels(flat: torch.Tensor, size: int) -> torch.Tensor:
    """(B,) row-major flat indices -> (B, 3) voxel indices ``(ix, iy, iz)``: the batched form of
    :func:`bimanual_policies.labels.unflat_voxel` (the voxel grid's own layout)."""
    return torch.stack([flat // (size * size), (flat // size) % size, flat % size], dim=-1)


def _checked_inputs(
    cfg: ModelConfig, in_channels: int, voxels: torch.Tensor, low_dim: torch.Tensor, arm: torch.Tensor | None
) -> torch.Tensor:
    """Checks the voxel grid's shape; returns ``low_dim`` with the arm appended (-1 / +1) when the
    network takes it (``cfg.arm_input``)."""
    b = voxels.shape[0]
    if voxels.shape[1:] != (in_channels, cfg.voxel_size, cfg.voxel_size, cfg.voxel_size):
        raise ValueError(
            f"voxels must have shape (B, {in_channels}, {cfg.voxel_size}, {cfg.voxel_size}, "
            f"{cfg.voxel_size}), got {tuple(voxels.shape)}"
        )
    if not cfg.arm_input:
        return low_dim
    if arm is None or arm.shape != (b,):
        got = None if arm is None else tuple(arm.shape)
        raise ValueError(f"this network takes the arm it moves (arm_input): arm must be ({b},), got {got}")
    return torch.cat([low_dim, (arm.to(low_dim.dtype) * 2 - 1)[:, None]], dim=1)


def _output(
    cfg: ModelConfig, q: torch.Tensor, h: torch.Tensor, stay: torch.Tensor | None = None
) -> PolicyOutput:
    """Splits the heads' logits ``h`` (B, 3 x bins + 6) into the output's parts."""
    b, r = h.shape[0], 3 * cfg.rotation_bins
    return PolicyOutput(
        translation=q,
        rotation=h[:, :r].reshape(b, 3, cfg.rotation_bins),
        gripper=h[:, r : r + 2],
        collision=h[:, r + 2 : r + 4],
        arm=h[:, r + 4 : r + 6],
        stay=stay,
    )


def translation_logits(out: PolicyOutput) -> torch.Tensor:
    """(B, S^3 [+ 1]) the translation classes: the Q-map's voxels (row-major), then "stay" when the
    network has it (class ``S^3``)."""
    q = out.translation.reshape(out.translation.shape[0], -1)
    return q if out.stay is None else torch.cat([q, out.stay[:, None]], dim=1)


def predicts_stay(out: PolicyOutput) -> torch.Tensor:
    """(B,) bool: the "stay" class beats every voxel (always False without it)."""
    b = out.translation.shape[0]
    if out.stay is None:
        return torch.zeros(b, dtype=torch.bool, device=out.translation.device)
    return out.stay > out.translation.reshape(b, -1).amax(-1)


def occupied_stem(
    voxels: torch.Tensor, occupied: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor | None
) -> torch.Tensor:
    """``F.conv3d(voxels, weight, bias, stride=2)`` for a 2^3 kernel (non-overlapping cells),
    computed on the occupied cells only; returned channels-last, (B, S/2, S/2, S/2, C_out).

    ``occupied`` (B, S, S, S) bool marks the voxels that may be nonzero: every other voxel must be
    zero in every channel, as the env's grid is (an empty voxel is all zeros, occupancy included;
    ``tests/python/test_policies.py`` checks it on the dataset's grids). Then a cell's output is the
    bias plus its 2^3 voxels, flattened, times the kernel, and a cell without an occupied voxel is
    the bias alone. The tasks' grids have ~3 % of their 50^3 voxels and ~6 % of their 25^3 cells
    occupied, so this is a patch embedding of a few thousand cells instead of a dense convolution
    over 125,000 voxels per sample, whose backward pass alone took ~13 % of a CPU training step.
    Equal to the dense convolution up to the order of the float sums."""
    b, c, s = voxels.shape[0], voxels.shape[1], voxels.shape[2]
    c_out, h = weight.shape[0], s // 2
    if weight.shape[1:] != (c, 2, 2, 2) or s % 2 or voxels.shape[2:] != (s, s, s):
        raise ValueError(
            f"occupied_stem needs a (C_out, {c}, 2, 2, 2) kernel and an even cube, got "
            f"{tuple(weight.shape)} and {tuple(voxels.shape)}"
        )
    bi, x, y, z = occupied.nonzero(as_tuple=True)
    cell = ((bi * h + x // 2) * h + y // 2) * h + z // 2
    cells, slot = torch.unique(cell, return_inverse=True)
    # (M cells, C, 2, 2, 2) as conv3d's kernel is laid out: channel, then the offset in x, y, z.
    patches = voxels.new_zeros(cells.shape[0], c, 8)
    patches[slot, :, (x % 2) * 4 + (y % 2) * 2 + z % 2] = voxels[bi, :, x, y, z]
    emb = patches.reshape(-1, c * 8) @ weight.reshape(c_out, c * 8).t()
    out = voxels.new_zeros(b * h**3, c_out) if bias is None else bias.expand(b * h**3, c_out)
    return out.index_copy(0, cells, emb if bias is None else emb + bias).reshape(b, h, h, h, c_out)


def _inference_on_cpu(x: torch.Tensor, weight: torch.Tensor) -> bool:
    """No gradient, float32 on the CPU, no autocast: where the fast inference paths apply."""
    return (
        not torch.is_grad_enabled()
        and x.device.type == "cpu"
        and x.dtype == weight.dtype == torch.float32
        and not torch.is_autocast_enabled("cpu")
    )


def _pointwise(x: torch.Tensor, conv: nn.Conv3d) -> torch.Tensor:
    """A 1x1x1 ``conv`` as a 1-D convolution over the flattened cells: the same sums, and about
    half the CPU time of ``conv3d``'s 1x1x1 path (forward + backward) at 25^3. In inference a
    batched matrix product: ``conv1d`` at batch 1 took ~17 ms for 16 -> 9 channels over 25^3
    cells, the product 0.2 ms."""
    w = conv.weight.flatten(1)
    if _inference_on_cpu(x, w):
        flat = x.reshape(x.shape[0], x.shape[1], -1)
        y = torch.matmul(w, flat)
        if conv.bias is not None:
            y = y + conv.bias[:, None]
    else:
        y = F.conv1d(x.flatten(2), w[..., None], conv.bias)
    return y.reshape(x.shape[0], -1, *x.shape[2:])


class Conv3d(nn.Conv3d):
    """``nn.Conv3d`` (the same parameters and state dict) that in inference on the CPU calls
    oneDNN's convolution directly. Why: PyTorch picks its im2col fallback for a batch-1 float32
    convolution whose N x C x D x H is under 20,480 (a heuristic made for 2-D images), which is
    every k3 convolution of the ``cpu`` U-Net at 25^3 and 13^3 when acting: 86 ms against 4 ms
    for 32 -> 16 channels at 25^3 on a 2-core EPYC. Training batches take oneDNN anyway."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if (
            self.padding_mode == "zeros"
            and not isinstance(self.padding, str)
            and torch.backends.mkldnn.is_available()
            and _inference_on_cpu(x, self.weight)
        ):
            return torch.mkldnn_convolution(
                x, self.weight, self.bias, self.padding, self.stride, self.dilation, self.groups
            )
        return super().forward(x)


def _conv_block(c_in: int, c_out: int, kernel: int = 3, stride: int = 1) -> nn.Sequential:
    pad = kernel // 2 if stride == 1 or kernel % 2 else 0
    return nn.Sequential(
        Conv3d(c_in, c_out, kernel, stride=stride, padding=pad), nn.GroupNorm(4, c_out), nn.LeakyReLU(0.02)
    )


@dataclass
class UNetTrunk:
    """What :meth:`VoxelUNet.trunk` computes once per input: the Q-map (B, S, S, S), the stay
    logit, the decoder's (S/2)^3 and 13^3 features and the global context that the heads read, the
    input grid and its crop (the offset head's local geometry)."""

    q: torch.Tensor
    stay: torch.Tensor | None
    d0: torch.Tensor
    d1: torch.Tensor
    glob: torch.Tensor
    grid: torch.Tensor
    bounds: torch.Tensor | None


class VoxelUNet(nn.Module):
    """A 3-D U-Net Q-network (config ``cpu``): translation-equivariant, so one handle seen in ten
    demos at ten places is one pattern, not ten.

    Why not the Perceiver on a CPU: its tokens carry learned absolute positions and its heads read
    pooled features, so from 10 demos it learns where the targets were, not what they look like
    (held-out rotation bins ~5 % exact in ``results/armbal``). Here the translation Q-map comes
    from convolutions, and the rotation / gripper / collision / arm-id heads read the decoder's
    features *at the target voxel* (the label's in training, the argmax at inference, as C2F-ARM's
    Q-attention), beside global features.

    Layout (grid S, channels ``c0, c1, c2`` = ``cfg.unet_channels``): a k2 s2 stem to (S/2)^3, two
    stride-2 levels, a global context (max-pooled bottleneck + proprio (+ arm) + the mean of the
    language tokens) added back to the bottleneck, a decoder with skip connections back to
    (S/2)^3, and per coarse voxel 1 + 8 logits: ``Q(voxel) = coarse + log_softmax(within its 2^3)``
    (the ``patch`` head's factorisation with 2^3 cells)."""

    #: The heads read the features at a voxel (``forward``'s ``at``).
    reads_at_voxel = True

    def __init__(self, cfg: ModelConfig, in_channels: int, lang_dim: int):
        super().__init__()
        self.cfg, self.in_channels, self.lang_dim = cfg, in_channels, lang_dim
        c0, c1, c2 = cfg.unet_channels
        self.proprio_dim = LOW_DIM + (1 if cfg.arm_input else 0)
        self.arm_channel = cfg.unet_arm_channel  # the config checks it has arm_input
        self.stem = _conv_block(in_channels + int(self.arm_channel), c0, kernel=2, stride=2)
        conv_decoder = cfg.unet_fine == "conv"
        self.enc0 = _conv_block(c0, c0) if cfg.unet_fine in ("conv", "encoder") else None
        self.down1, self.enc1 = _conv_block(c0, c1, stride=2), _conv_block(c1, c1)
        self.down2, self.enc2 = _conv_block(c1, c2, stride=2), _conv_block(c2, c2)
        self.proprio = nn.Linear(self.proprio_dim, c2)
        self.lang_proj = nn.Linear(lang_dim, c2)
        self.context = nn.Sequential(nn.Linear(2 * c2, c2), nn.LeakyReLU(0.02))
        self.mid = (
            _conv_block(c2, c2)
            if cfg.unet_mid_conv
            else nn.Sequential(nn.GroupNorm(4, c2), nn.LeakyReLU(0.02))
        )
        self.reduce1 = Conv3d(c2, c1, 1)
        self.dec1 = _conv_block(2 * c1 if cfg.unet_skip == "concat" else c1, c1)
        if conv_decoder:
            self.reduce0, self.dec0 = Conv3d(c1, c0, 1), _conv_block(2 * c0, c0)
        else:
            # d0 = act(norm(up(A d1) + B e0)): the 1x1 of the concatenation [up(d1), e0], with
            # A applied at 13^3 before the upsampling copy (the same sum, 8x fewer cells).
            # "learned": a k2 s2 transposed conv (a 1x1x1 to 8 x c0 at 13^3, each of a cell's
            # 2^3 children its own c0), so the children of one 13^3 cell differ even where the
            # stem saw nothing (a target in free space); a copy would give them one Q pattern.
            self.fine_coarse = Conv3d(c1, c0 * (8 if cfg.unet_upsample == "learned" else 1), 1)
            self.fine_skip = Conv3d(c0, c0, 1, bias=False)
            self.fine_norm = nn.Sequential(nn.GroupNorm(4, c0), nn.LeakyReLU(0.02))
            # "depthwise": then a k3 depthwise conv (each channel its own 3^3 kernel) and a 1x1x1
            # mix: the 25^3 neighbourhood at 1/c0 of a full k3 conv's multiply-adds.
            self.fine_dw = (
                nn.Sequential(
                    Conv3d(c0, c0, 3, padding=1, groups=c0),
                    Conv3d(c0, c0, 1),
                    nn.GroupNorm(4, c0),
                    nn.LeakyReLU(0.02),
                )
                if cfg.unet_fine == "depthwise"
                else None
            )
            # "decoder": then a k3 block on the fine features (16 -> 16 channels: half of the
            # conv decoder's k3 over the 32-channel concatenation).
            self.fine_conv = _conv_block(c0, c0) if cfg.unet_fine == "decoder" else None
        self.trans_out = Conv3d(c0, 1 + 8, 1)
        #: The occupancy channel (its zeros mark the voxels the stem skips), from the env's layout.
        self.occupancy = int(_native.voxel_channels(in_channels - _native.VOXEL_BASE_CHANNELS)["occupancy"])
        self.stay_out = nn.Linear(2 * c2, 1) if cfg.stay_class else None
        # ``cfg.stay_map``: per fine cell, evidence for "stay", pooled by log-sum-exp.
        self.stay_map = Conv3d(c0, 1, 1) if cfg.stay_map else None
        n_out = 3 * cfg.rotation_bins + 2 + 2 + 2
        p = cfg.unet_dropout
        self.heads = nn.Sequential(
            nn.Linear(c0 + c1 + 2 * c2, cfg.head_hidden),
            nn.LeakyReLU(0.02),
            *([nn.Dropout(p)] if p > 0 else []),
            nn.Linear(cfg.head_hidden, cfg.head_hidden),
            nn.LeakyReLU(0.02),
            *([nn.Dropout(p)] if p > 0 else []),
            nn.Linear(cfg.head_hidden, n_out),
        )
        #: ``cfg.unet_dropout``: whole channels of the encoder levels and the 13^3 decoder.
        self.channel_drop = nn.Dropout3d(p) if p > 0 else nn.Identity()
        #: The mean-xyz channels (the offset head's local geometry).
        self.xyz = int(_native.voxel_channels(in_channels - _native.VOXEL_BASE_CHANNELS)["xyz"])
        # The offset head (``cfg.translation_offset``): the fine and 13^3 features at the voxel and
        # the local geometry (``_local_geometry``), to 3 numbers.
        self.offset_head = (
            nn.Sequential(
                nn.Linear(c0 + c1 + LOCAL_CELLS * 4, cfg.head_hidden // 2),
                nn.LeakyReLU(0.02),
                nn.Linear(cfg.head_hidden // 2, 3),
            )
            if cfg.translation_offset
            else None
        )

    def forward(
        self,
        voxels: torch.Tensor,
        low_dim: torch.Tensor,
        lang: torch.Tensor,
        lang_mask: torch.Tensor,
        arm: torch.Tensor | None = None,
        at: torch.Tensor | None = None,
        bounds: torch.Tensor | None = None,
    ) -> PolicyOutput:
        """``arm`` as :class:`BimanualPerceiver`'s. ``at`` (B, 3) long: the voxel whose features
        the heads read (training: the label's); None: the Q-map's argmax (inference). ``bounds``
        (B, 2, 3): the grid's crop (min, max corners, m), which the offset head needs
        (``cfg.translation_offset``) to place the voxels' mean xyz within the grid."""
        return self.read(self.trunk(voxels, low_dim, lang, lang_mask, arm, bounds), at)

    def trunk(
        self,
        voxels: torch.Tensor,
        low_dim: torch.Tensor,
        lang: torch.Tensor,
        lang_mask: torch.Tensor,
        arm: torch.Tensor | None = None,
        bounds: torch.Tensor | None = None,
    ) -> UNetTrunk:
        """The convolutions: everything of ``forward`` that does not depend on ``at`` (the
        Q-map, the stay logit, the features the heads read). An ensemble reads its members'
        heads at a voxel chosen from all their Q-maps (``ensemble.EnsembleNet``) from one trunk
        each, not two forward passes."""
        cfg = self.cfg
        b, s = voxels.shape[0], cfg.voxel_size
        low_dim = _checked_inputs(cfg, self.in_channels, voxels, low_dim, arm)
        if self.offset_head is not None and (bounds is None or bounds.shape != (b, 2, 3)):
            got = None if bounds is None else tuple(bounds.shape)
            raise ValueError(
                f"the offset head (translation_offset) needs the crop: bounds must be ({b}, 2, 3), got {got}"
            )
        grid = voxels
        m = lang_mask.to(lang.dtype)[..., None]
        lang_mean = (lang * m).sum(1) / m.sum(1).clamp(min=1.0)
        cond = self.proprio(low_dim) + self.lang_proj(lang_mean)
        if self.arm_channel:
            y = torch.linspace(-1.0, 1.0, s, device=voxels.device, dtype=voxels.dtype)
            side = low_dim[:, -1, None, None, None, None] * y[None, None, None, :, None]  # the arm's sign
            voxels = torch.cat([voxels, side.expand(b, 1, s, s, s)], dim=1)
        conv, norm, act = self.stem  # the k2 s2 conv block; its conv on the occupied cells only
        if self.arm_channel:  # the side channel fills every voxel: nothing to skip
            e0 = conv(voxels)
        else:
            occupied = voxels[:, self.occupancy] != 0
            e0 = occupied_stem(voxels, occupied, conv.weight, conv.bias).permute(0, 4, 1, 2, 3)
        e0 = e0.contiguous(memory_format=self._memory_format(voxels.device))
        e0 = act(norm(e0))
        if self.enc0 is not None:
            e0 = self.enc0(e0)
        drop = self.channel_drop
        e0 = drop(e0)
        e1 = drop(self.enc1(self.down1(e0)))
        e2 = drop(self.enc2(self.down2(e1)))
        glob = torch.cat([e2.amax((2, 3, 4)), cond], dim=1)
        mid = self.mid(e2 + self.context(glob)[:, :, None, None, None])
        up1 = self._up(self.reduce1(mid), e1.shape[2:])
        d1 = drop(self.dec1(torch.cat([up1, e1], dim=1) if cfg.unet_skip == "concat" else up1 + e1))
        if cfg.unet_fine == "conv":
            d0 = self.dec0(torch.cat([self._up(self.reduce0(d1), e0.shape[2:]), e0], dim=1))
        else:
            coarse = _pointwise(d1, self.fine_coarse)
            if cfg.unet_upsample == "learned":  # (B, 2, 2, 2, c0, n, n, n) -> (B, c0, 2n, 2n, 2n), cropped
                n, h0 = coarse.shape[-1], e0.shape[-1]
                coarse = coarse.reshape(b, 2, 2, 2, -1, n, n, n).permute(0, 4, 5, 1, 6, 2, 7, 3)
                coarse = coarse.reshape(b, -1, 2 * n, 2 * n, 2 * n)[:, :, :h0, :h0, :h0]
            else:
                coarse = self._up(coarse, e0.shape[2:])
            d0 = self.fine_norm(coarse + _pointwise(e0, self.fine_skip))
            if self.fine_dw is not None:
                d0 = d0 + self.fine_dw(d0)
            if self.fine_conv is not None:
                d0 = self.fine_conv(d0)
        t = _pointwise(d0, self.trans_out)  # (B, 9, S/2, S/2, S/2)
        h = s // 2
        q = t[:, :1] + F.log_softmax(t[:, 1:], dim=1)
        q = q.reshape(b, 2, 2, 2, h, h, h).permute(0, 4, 1, 5, 2, 6, 3).reshape(b, s, s, s)
        stay = None if self.stay_out is None else self.stay_out(glob)[:, 0]
        if self.stay_map is not None:
            assert stay is not None  # the config checks stay_map has stay_class
            stay = stay.float() + _pointwise(d0, self.stay_map).float().reshape(b, -1).logsumexp(-1)
        return UNetTrunk(q=q, stay=stay, d0=d0, d1=d1, glob=glob, grid=grid, bounds=bounds)

    def read(self, trunk: UNetTrunk, at: torch.Tensor | None = None) -> PolicyOutput:
        """The heads at voxel ``at`` of ``trunk`` (None: its Q-map's argmax): ``forward``'s output."""
        q, d0, d1, glob = trunk.q, trunk.d0, trunk.d1, trunk.glob
        b, s = q.shape[0], self.cfg.voxel_size
        if at is None:
            flat = q.detach().reshape(b, -1).argmax(-1)
            at = unflat_voxels(flat, s)
        at = at.long().clamp(0, s - 1)
        rows = torch.arange(b, device=q.device)
        i0 = at // 2
        f0 = d0[rows, :, i0[:, 0], i0[:, 1], i0[:, 2]]
        # The 13^3 cell centred nearest that 25^3 cell (a k3 s2 p1 conv centres cell j on 2j).
        i1 = ((i0 + 1) // 2).clamp(max=d1.shape[2] - 1)
        f1 = d1[rows, :, i1[:, 0], i1[:, 1], i1[:, 2]]
        out = _output(self.cfg, q, self.heads(torch.cat([f0, f1, glob], dim=1)), trunk.stay)
        if self.offset_head is not None:
            assert trunk.bounds is not None  # checked in trunk
            local = self._local_geometry(trunk.grid, at, trunk.bounds)
            raw = self.offset_head(torch.cat([f0, f1, local.to(f0.dtype)], dim=1))
            out.offset = 0.5 * torch.tanh(raw.float())
        return out

    def _memory_format(self, device: torch.device) -> torch.memory_format:
        """The activations' layout (``ModelConfig.unet_memory_format``); the convolutions keep
        their input's."""
        fmt = self.cfg.unet_memory_format
        if fmt == "channels_last" or (fmt == "auto" and not torch.is_autocast_enabled(device.type)):
            return torch.channels_last_3d
        return torch.contiguous_format

    def _local_geometry(self, grid: torch.Tensor, at: torch.Tensor, bounds: torch.Tensor) -> torch.Tensor:
        """(B, 27 x 4) the points around voxel ``at``: for each voxel of its 3^3 block (clamped at the
        grid's faces), the mean xyz of its points in voxel units from ``at``'s centre (0 where empty)
        and its occupancy. The mean-xyz channels are metres in the world; the crop turns them into
        where in the grid, and so within a voxel, the surfaces lie: a geometry the convolutions'
        features (at 25^3 and coarser) do not resolve."""
        b, s = grid.shape[0], self.cfg.voxel_size
        d = torch.tensor(_LOCAL_STEPS, device=grid.device)
        idx = (at[:, None, :] + d[None]).clamp(0, s - 1)  # (B, 27, 3)
        rows = torch.arange(b, device=grid.device)[:, None].expand(b, LOCAL_CELLS)
        cells = grid[rows, :, idx[..., 0], idx[..., 1], idx[..., 2]].float()  # (B, 27, C)
        lo, hi = bounds[:, 0].float(), bounds[:, 1].float()
        res = (hi - lo) / s
        occ = (cells[..., self.occupancy] != 0).float()
        xyz = cells[..., self.xyz : self.xyz + 3]
        rel = ((xyz - lo[:, None]) / res[:, None] - at[:, None].float() - 0.5) * occ[..., None]
        return torch.cat([rel, occ[..., None]], dim=-1).reshape(b, -1)

    def _up(self, x: torch.Tensor, size) -> torch.Tensor:
        if self.cfg.unet_upsample in ("nearest", "learned"):
            return F.interpolate(x, size=size, mode="nearest")
        return F.interpolate(x, size=size, mode="trilinear", align_corners=False)


def build_model(cfg: ModelConfig, in_channels: int, lang_dim: int) -> nn.Module:
    """The network of one role for ``cfg.architecture``."""
    if cfg.architecture == "unet":
        return VoxelUNet(cfg, in_channels, lang_dim)
    return BimanualPerceiver(cfg, in_channels, lang_dim)


def random_batch(
    cfg: ModelConfig, channels: int, lang_dim: int, batch: int = 1, seed: int = 0
) -> dict[str, torch.Tensor]:
    """A batch of random inputs and labels of the right shapes (benchmarks, smoke tests)."""
    g = torch.Generator().manual_seed(seed)
    s, n = cfg.voxel_size, cfg.lang_tokens
    inputs = {
        "voxels": torch.rand(batch, channels, s, s, s, generator=g),
        "low_dim": torch.rand(batch, LOW_DIM, generator=g),
        "lang": torch.rand(batch, n, lang_dim, generator=g),
        "lang_mask": torch.ones(batch, n, dtype=torch.bool),
    }
    flat = torch.randint(0, s**3, (batch,), generator=g)
    extra = {}
    if cfg.stay_class:  # a quarter of the samples stay (class S^3)
        stay = torch.rand(batch, generator=g) < 0.25
        flat = torch.where(stay, s**3, flat)
        extra["stay"] = stay
    if cfg.translation_offset:
        extra["offset"] = torch.rand(batch, 3, generator=g) - 0.5
        extra["bounds"] = torch.tensor([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]]).expand(batch, 2, 3).clone()
    return {
        **inputs,
        **extra,
        "translation_flat": flat,
        "translation": unflat_voxels(flat.clamp(max=s**3 - 1), s),
        "rotation": torch.randint(0, cfg.rotation_bins, (batch, 3), generator=g),
        "gripper": torch.randint(0, 2, (batch,), generator=g),
        "collision": torch.randint(0, 2, (batch,), generator=g),
        "arm": torch.randint(0, 2, (batch,), generator=g),
    }


def policy_loss(
    out: PolicyOutput, batch: dict[str, torch.Tensor]
) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """Cross-entropy on every head, weight 1, summed (PerAct / VoxAct-B); means over the batch. With
    the stay class (``batch["stay"]``), translation is one (S^3 + 1)-way choice and the rotation,
    gripper and collision terms are means over the samples that move (a stay has no target pose).
    With the offset head (``out.offset``), an ``offset`` term: the smooth L1 (``OFFSET_BETA``) of
    the predicted against the label's offset within the voxel, summed over x, y, z, in voxel
    units, a mean over the moves. Mirrored draws (``batch["mirrored"]``, ``TrainConfig.mirror``)
    leave the rotation term out: a reflected gripper pose has two equivalent labels; with both
    labels in the batch (``batch["rotation_alt"]``, ``TrainConfig.mirror_rotation`` "either") each
    draw's rotation term is the smaller of its two cross-entropies."""
    b = out.translation.shape[0]
    stay = batch.get("stay")
    if stay is not None and out.stay is None:
        raise ValueError("the batch has stay labels, the network no stay class (ModelConfig.stay_class)")
    moves = None if stay is None else (~stay.bool()).to(out.rotation.dtype)
    rotates = moves
    either = "rotation_alt" in batch  # TrainConfig.mirror_rotation "either": mirrored draws rotate too
    if "mirrored" in batch and not either:
        real = (~batch["mirrored"].bool()).to(out.rotation.dtype)
        rotates = real if rotates is None else rotates * real

    def mean(ce: torch.Tensor, weight: torch.Tensor | None) -> torch.Tensor:
        if weight is None:
            return ce.mean()
        return (ce * weight).sum() / weight.sum().clamp(min=1.0)

    if either:  # per draw the nearer of its two labels (the same for a draw that is not mirrored)
        logits = out.rotation.reshape(b * 3, -1)
        ce = [
            F.cross_entropy(logits, batch[k].reshape(-1), reduction="none").reshape(b, 3).sum(1)
            for k in ("rotation", "rotation_alt")
        ]
        rotation = mean(torch.minimum(*ce), rotates)
    elif rotates is None:  # the plain sum of PerAct's losses, as before the masks
        rotation = F.cross_entropy(out.rotation.reshape(b * 3, -1), batch["rotation"].reshape(-1)) * 3
    else:
        rot = F.cross_entropy(
            out.rotation.reshape(b * 3, -1), batch["rotation"].reshape(-1), reduction="none"
        )
        rotation = mean(rot.reshape(b, 3).sum(1), rotates)
    terms = {
        "translation": F.cross_entropy(
            out.translation.reshape(b, -1) if stay is None else translation_logits(out),
            batch["translation_flat"],
        ),
        "rotation": rotation,
        "gripper": mean(F.cross_entropy(out.gripper, batch["gripper"], reduction="none"), moves),
        "collision": mean(F.cross_entropy(out.collision, batch["collision"], reduction="none"), moves),
        "arm": F.cross_entropy(out.arm, batch["arm"]),
    }
    if out.offset is not None:
        if "offset" not in batch:
            raise ValueError(
                "the network has the offset head (ModelConfig.translation_offset), the batch no offset labels"
            )
        off = F.smooth_l1_loss(
            out.offset.float(), batch["offset"].float(), beta=OFFSET_BETA, reduction="none"
        )
        terms["offset"] = mean(off.sum(1), moves)
    return sum(terms.values()), terms  # type: ignore[return-value]


#: ``policy_loss``'s offset term: smooth L1, quadratic within this many voxels of the label (an
#: L1 beyond, so the term stays on the cross-entropies' scale).
OFFSET_BETA: float = 0.1


#: ``accuracy``'s ``rot_within10``: the predicted rotation within this angle of the label's.
ROTATION_NEAR_DEG: float = 10.0


def _rotation_within(pred: torch.Tensor, label: torch.Tensor, degrees: float) -> torch.Tensor:
    """(B,) float: the rotation of each sample's predicted bins (B, 3) within ``degrees`` of its
    label bins' (the angle of the rotation between the two decoded poses)."""
    from bimanual_policies import labels

    p, q = pred.cpu().numpy(), label.cpu().numpy()
    ok = [
        labels.rotation_angle_between(labels.bins_to_quaternion(a), labels.bins_to_quaternion(c)) <= degrees
        for a, c in zip(p, q, strict=True)
    ]
    return torch.tensor(ok, dtype=torch.float32, device=pred.device)


@torch.no_grad()
def accuracy(out: PolicyOutput, batch: dict[str, torch.Tensor]) -> dict[str, float]:
    """Training-time metrics: translation argmax within 0 / 3 voxels (L-inf), rotation bins
    all exact and the rotation within 10 degrees, gripper / collision correct. With the stay
    class: ``stay_acc`` (stay predicted exactly when labelled), a stay mixed up with a move counts
    as S voxels off, and the rotation, gripper and collision metrics are over the samples that
    move. With the offset head and labels: ``trans_err_fine_vox``, the mean Euclidean distance
    (voxels) from where the arm would be sent (the argmax voxel plus its offset; the heads read at
    the voxel ``out`` was computed with) to the label's position, over the moves."""
    b, s = out.translation.shape[0], out.translation.shape[-1]
    flat = out.translation.reshape(b, -1).argmax(-1)
    idx = unflat_voxels(flat, s)
    err = (idx - batch["translation"]).abs().amax(-1)
    rot_ok = (out.rotation.argmax(-1) == batch["rotation"]).all(-1).float()
    rot_near = _rotation_within(out.rotation.argmax(-1), batch["rotation"], ROTATION_NEAR_DEG)
    grip_ok = (out.gripper.argmax(-1) == batch["gripper"]).float()
    coll_ok = (out.collision.argmax(-1) == batch["collision"]).float()
    fine = {}
    if out.offset is not None and "offset" in batch:
        sent = idx.float() + out.offset.float()
        label = batch["translation"].float() + batch["offset"].float()
        d = (sent - label).norm(dim=-1)
        if "stay" in batch:
            w = (~batch["stay"].bool()).float()
            fine["trans_err_fine_vox"] = ((d * w).sum() / w.sum().clamp(min=1.0)).item()
        else:
            fine["trans_err_fine_vox"] = d.mean().item()
    if "stay" not in batch:
        return {
            **fine,
            "trans_exact": (err == 0).float().mean().item(),
            "trans_within3": (err <= 3).float().mean().item(),
            "trans_err_vox": err.float().mean().item(),
            "rot_exact": rot_ok.mean().item(),
            "rot_within10": rot_near.mean().item(),
            "gripper_acc": grip_ok.mean().item(),
            "collision_acc": coll_ok.mean().item(),
        }
    stay, pred = batch["stay"].bool(), predicts_stay(out)
    err = torch.where(stay & pred, 0, torch.where(stay | pred, s, err))
    moves = (~stay).float()
    n = moves.sum().clamp(min=1.0)
    return {
        **fine,
        "trans_exact": (err == 0).float().mean().item(),
        "trans_within3": (err <= 3).float().mean().item(),
        "trans_err_vox": err.float().mean().item(),
        "rot_exact": ((rot_ok * moves).sum() / n).item(),
        "rot_within10": ((rot_near * moves).sum() / n).item(),
        "gripper_acc": ((grip_ok * moves).sum() / n).item(),
        "collision_acc": ((coll_ok * moves).sum() / n).item(),
        "stay_acc": (pred == stay).float().mean().item(),
    }
