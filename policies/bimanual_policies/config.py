"""Named configurations (dataclasses, JSON on disk): the model and the training run.

* ``paper``: VoxAct-B's network and hyper-parameters exactly (PerAct's PerceiverIO with its
  conv encoder/decoder, 2048 x 512 latents, depth 6, patch 5, LAMB 5e-4, batch 1). What a user
  with a GPU trains.
* ``cpu``: sized to learn on 2 CPU cores: a 3-D U-Net Q-network (architecture ``unet``) instead of
  PerAct's Perceiver: a k2 s2 stem to 25^3, two stride-2 levels (16 / 32 / 64 channels), a global
  context (max-pooled bottleneck + proprio + mean language token) added back, a decoder with
  skips, and one logit per voxel of the full 50^3 grid (a coarse logit + a softmax within each
  2^3 cell); the rotation / gripper / collision / arm-id heads read the decoder's features at the
  target voxel (the label's in training, the argmax when acting) beside the global context.
  Batch 8, AdamW lr 1e-3 instead of LAMB 5e-4, the controlled arm as an input
  (``ModelConfig.arm_input``), no SE(3) augmentation and keyframe-balanced sampling
  (``balance_keyframes``). Convolutions are translation-equivariant, which is what 10 demos
  need; the Perceiver (``cpu-patch``) fitted its demos and generalised poorly (README,
  docs/policies.md).
* ``cpu-patch``: the ``cpu`` config before 2026-12-15: a small Perceiver (128 x 128 latents,
  depth 2) over 5^3 patch tokens (a linear patch embedding instead of the 64-channel convs), a
  per-token sub-voxel decoder (a patch logit + 125 within-patch logits), heads from max-pooled
  tokens and the mean latent; otherwise as ``cpu``.
* ``cpu-small`` / ``paper-small``: the same architectures shrunk (tests, smoke runs).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

Architecture = Literal["patch", "peract", "unet"]


@dataclass(frozen=True)
class ModelConfig:
    """The network of one role (acting or stabilizing); both roles use the same config."""

    architecture: Architecture = "patch"
    voxel_size: int = 50
    patch_size: int = 5
    #: Channels of PerAct's conv features (``peract``) / per-token feature size before the
    #: proprio part (``patch``: the token width is ``token_dim``).
    voxel_feature_dim: int = 64
    #: Width of the tokens the Perceiver reads (PerAct: 64 voxel + 64 proprio = 128).
    token_dim: int = 128
    num_latents: int = 128
    latent_dim: int = 128
    depth: int = 2
    cross_heads: int = 1
    cross_dim_head: int = 64
    latent_heads: int = 4
    latent_dim_head: int = 32
    dropout: float = 0.1
    #: Dropout on the attention weights (PerAct: the same 0.1). ``cpu`` keeps the feed-forward
    #: dropout but none on the 1077 x 128 attention maps, whose masks cost ~15 % of a CPU step.
    attention_dropout: float = 0.1
    #: Language tokens the network reads (CLIP's 77; shorter instructions are padded and masked).
    lang_tokens: int = 77
    rotation_bins: int = 72
    #: Width of the MLP of the rotation / gripper / collision / arm-id heads.
    head_hidden: int = 256
    #: Channels of PerAct's decoder (``peract`` only).
    final_dim: int = 64
    #: The physical arm the network moves as an input: one entry (-1 left, +1 right) appended to
    #: the proprio ``low_dim``. A deviation from VoxAct-B, whose networks tell the arms apart only
    #: by the instruction's one differing word (left / right); on 10 demos the ``cpu`` network
    #: did not learn that word and sent a stabilizing hand to the other arm's rest spot. The arm
    #: is known at evaluation (the instruction names it), so this adds no privileged information.
    #: The arm-id head's label is then an input too, so that auxiliary loss becomes trivial.
    arm_input: bool = False
    #: Channels of the ``unet`` levels (25^3, 13^3, 7^3 for a 50^3 grid).
    unet_channels: tuple[int, int, int] = (16, 32, 64)
    #: ``unet`` with ``arm_input``: one more input channel, the grid's y coordinate (-1..1, the
    #: robot's left is +y) times the arm (-1 left / +1 right), so "this arm's side of the scene" is
    #: a linear feature of every voxel instead of a product the network has to learn from 5 demos
    #: per side. Without it the stabilizing network sent the hand to the other arm's rest spot in
    #: 7 of 25 open_drawer test episodes (``results/unet/open_drawer``).
    unet_arm_channel: bool = False
    #: ``unet``: one more translation class beside the S^3 voxels, "stay": the arm keeps its pose
    #: (a hold keyframe, ``TrainConfig.hold_keyframes``). A hold as the arm's own voxel needs that
    #: voxel in the crop, and the waiting hands of hand_over_item and open_jar rest at home, above
    #: theirs (their holds were left out). The logit comes from the global context (the max-pooled
    #: bottleneck, proprio, language); the rotation / gripper / collision losses skip stay samples.
    stay_class: bool = False
    #: ``unet``: what runs at the fine (S/2)^3 level. ``conv`` (the U-Net until 2026-12-21,
    #: config ``cpu-unet``): a k3 encoder block after the stem and a k3 decoder block on the
    #: skip concatenation, ~half of the network's CPU time. ``pointwise``: no k3 convolution at
    #: that level: the stem's features feed the stride-2 level directly, and the fine features
    #: are a per-cell mix of the stem's and the upsampled coarse decoder's (the cells' context
    #: comes from the 13^3 and 7^3 levels' convolutions).
    #: ``encoder``: the k3 encoder block kept, the decoder pointwise. ``depthwise``: pointwise, then
    #: a residual k3 depthwise + 1x1x1 block on the fine features.
    #: ``decoder``: no encoder block, a k3 block after the pointwise merge.
    unet_fine: Literal["conv", "pointwise", "encoder", "depthwise", "decoder"] = "conv"
    #: ``unet``: how decoder features go up a level: ``trilinear``, ``nearest`` (a copy) or, with
    #: ``unet_fine="pointwise"``, ``learned``: to 25^3 a k2 s2 transposed convolution (each of a
    #: 13^3 cell's 2^3 children its own linear map), to 13^3 a copy. With a copy to 25^3 and no k3
    #: conv there, the children of one 13^3 cell that the stem saw empty (a target in free space)
    #: get one Q pattern: a batch of 4 did not fit below a loss of 1.56 (conv: 0.46 in 31 steps).
    unet_upsample: Literal["trilinear", "nearest", "learned"] = "trilinear"
    #: ``unet``: the 13^3 decoder's skip: ``concat`` (k3 conv over 2 x c1 channels) or ``add``
    #: (k3 conv over the sum, half the multiply-adds).
    unet_skip: Literal["concat", "add"] = "concat"
    #: ``unet``: the k3 block after the global context is added at the 7^3 bottleneck (off: the
    #: context is added and passed through the activation only).
    unet_mid_conv: bool = True
    #: ``unet``: an offset head regresses where in the read voxel the target lies, (dx, dy, dz) in
    #: voxel units within (-0.5, 0.5), from the features at the voxel and the points of the 3^3
    #: voxels around it (``VoxelUNet._local_geometry``), and the arm is sent there instead of the
    #: voxel's centre (a deviation from PerAct, whose targets are voxel centres). Why: a 50^3 grid
    #: over a 0.8 m crop has 16 mm voxels, and open_drawer's hold is decided below that: the
    #: expert's stabilizing hand is commanded 7 mm into the cabinet top. The label is the label
    #: pose's offset from its voxel's centre; the loss a smooth L1 over the moves (``policy_loss``).
    #: Measured with commanded labels on open_drawer: the failures after the pull halve, validation
    #: shows no gain (docs/results.md, "The press"), so off in every named config.
    translation_offset: bool = False
    #: ``unet`` with ``stay_class``: the stay logit also reads a map, one more 1x1x1 output on the
    #: fine (S/2)^3 features, pooled by log-sum-exp over its cells (added to the global logit), so
    #: that "stay" and "move" are two maps of evidence on one scale: the voxels' total mass is the
    #: same log-sum-exp over the coarse Q-map. Why: the global logit reads the max-pooled 7^3
    #: bottleneck, where an opened drawer is a small change; put_item_in_drawer's acting hand
    #: waited too long or left too early in 28-42 of 100 test episodes (docs/results.md).
    stay_map: bool = False
    #: ``unet``: the activations' memory layout from the stem on. ``channels_last`` (NDHWC, the
    #: layout the stem computes in, so it costs no copy) runs oneDNN's float32 convolutions
    #: without reorders: ~1.2x the network's training step and ~1.26x the training loop with the
    #: kernels capped at AVX2 (an emulation on an AVX-512 CPU, ``docs/benchmarks.md``), ~1.1x with
    #: AVX-512. Under bfloat16 autocast it was slower (148 against 131 ms a step). ``auto``:
    #: channels-last unless autocast is on. Only the order of float sums changes.
    unet_memory_format: Literal["contiguous", "channels_last", "auto"] = "contiguous"
    #: ``unet``: dropout while training (none at inference): whole channels (``Dropout3d``) of
    #: the encoder's three levels and the 13^3 decoder, and units of the heads' hidden layers,
    #: each with this probability. Why: from 10 demos the network fits its samples within ~250
    #: steps while the held-out loss rises, and the three training seeds of a cell averaged as
    #: one policy (``bimanual ensemble``) beat their members by 7-14 points: much of the error is
    #: variance, which dropout trades against fitting speed. 0 (off) in every named config.
    unet_dropout: float = 0.0

    def __post_init__(self) -> None:
        if self.architecture not in ("patch", "peract", "unet"):
            raise ValueError(f"architecture must be 'patch', 'peract' or 'unet', got {self.architecture!r}")
        object.__setattr__(self, "unet_channels", tuple(int(c) for c in self.unet_channels))
        ch = self.unet_channels
        if len(ch) != 3 or min(ch) < 4 or any(c % 4 for c in ch):
            raise ValueError(
                f"unet_channels must be 3 multiples of 4 (GroupNorm of 4 groups), got {self.unet_channels}"
            )
        if self.unet_memory_format not in ("contiguous", "channels_last", "auto"):
            raise ValueError(
                "unet_memory_format must be 'contiguous', 'channels_last' or 'auto', "
                f"got {self.unet_memory_format!r}"
            )
        if self.unet_arm_channel and not (self.architecture == "unet" and self.arm_input):
            raise ValueError(
                "unet_arm_channel needs the unet architecture and arm_input (it is the arm's sign times y), "
                f"got architecture {self.architecture!r}, arm_input {self.arm_input}"
            )
        for name, allowed in (
            ("unet_fine", ("conv", "pointwise", "encoder", "depthwise", "decoder")),
            ("unet_upsample", ("trilinear", "nearest", "learned")),
            ("unet_skip", ("concat", "add")),
        ):
            if getattr(self, name) not in allowed:
                raise ValueError(f"{name} must be one of {allowed}, got {getattr(self, name)!r}")
        if self.unet_upsample == "learned" and self.unet_fine == "conv":
            raise ValueError("unet_upsample 'learned' needs a pointwise fine decoder (unet_fine not 'conv')")
        if self.stay_class and self.architecture != "unet":
            raise ValueError(f"stay_class needs the unet architecture, got {self.architecture!r}")
        if self.stay_map and not self.stay_class:
            raise ValueError("stay_map is a second input of the stay logit: it needs stay_class")
        if self.translation_offset and self.architecture != "unet":
            raise ValueError(f"translation_offset needs the unet architecture, got {self.architecture!r}")
        if self.architecture == "unet" and self.voxel_size % 2:
            raise ValueError(f"the unet architecture needs an even voxel_size, got {self.voxel_size}")
        if self.architecture != "unet" and self.voxel_size % self.patch_size:
            raise ValueError(
                f"voxel_size {self.voxel_size} must be a multiple of patch_size {self.patch_size}"
            )
        for name in ("voxel_size", "patch_size", "token_dim", "num_latents", "latent_dim", "depth"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)}")
        for name in ("dropout", "unet_dropout"):
            if not 0.0 <= getattr(self, name) < 1.0:
                raise ValueError(f"{name} must be in [0, 1), got {getattr(self, name)}")


@dataclass(frozen=True)
class TrainConfig:
    """A training run: the model, the optimiser and the data pipeline."""

    name: str = "cpu"
    model: ModelConfig = field(default_factory=ModelConfig)
    batch_size: int = 8
    #: ``lamb`` (timm's LAMB, as PerAct / VoxAct-B) or ``adamw``.
    optimizer: Literal["lamb", "adamw"] = "lamb"
    lr: float = 5e-4
    weight_decay: float = 1e-6
    grad_clip: float | None = None
    #: An exponential moving average of the weights (decay per step; 0: none). Checkpoints, the
    #: validation loss and every evaluation use the average (``ROLE.safetensors``); the weights being
    #: trained are kept beside it (``ROLE.train.safetensors``) for ``--resume``. Its decay warms up as
    #: ``min(ema, (1 + step) / (10 + step))``, so the first steps' random weights leave it quickly.
    ema: float = 0.0
    steps: int = 10_000
    checkpoint_every: int = 1000
    log_every: int = 20
    #: Steps between validation passes (0: never); needs validation data.
    val_every: int = 200
    seed: int = 0
    #: PerAct's SE(3) augmentation: translation U(-f, f) x crop extent per axis, yaw a random
    #: multiple of ``yaw_step_deg`` in [-yaw_max_deg, yaw_max_deg].
    augment: bool = True
    augment_translation: float = 0.125
    augment_yaw_max_deg: float = 45.0
    augment_yaw_step_deg: float = 5.0
    #: Mirror augmentation: each draw is, with probability 1/2, the demo reflected through the
    #: robots' midplane (world y -> -y): the grid flipped along y, the arms swapped (the arm input,
    #: the proprio's per-arm entries, "left" and "right" in the instruction), the label voxel
    #: flipped. The two arms are mirror images and so are the task layouts, so a right-acting demo
    #: becomes a left-acting one: 10 demos give 10 per side instead of 5. The rotation label is
    #: not mirrored (the reflected gripper frame has two equivalent poses, 180 degrees apart about
    #: the approach axis, and which one the expert would take is its own rule), so mirrored draws
    #: train translation, gripper, collision and arm only. Not for open_jar: the lid unscrews
    #: anti-clockwise, and its mirror image turns the other way. A deviation from VoxAct-B.
    mirror: bool = False
    #: The roles whose draws ``mirror`` reflects. A role's labels are valid mirrored only where the
    #: expert's behaviour for that role is its own mirror image: open_drawer's stabilizing hand
    #: rests at a spot per arm that is not the other arm's reflected (``REST_CANONICAL``, 11 cm
    #: apart in the cabinet's frame; ``runs/exp/s16_mirror_symmetry.py``), its acting hand's grasp
    #: and pull are; put item's two roles are.
    mirror_roles: tuple[str, ...] = ("acting", "stabilizing")
    #: The rotation label of a mirrored draw: ``drop`` (left out of the loss) or ``either``: the
    #: reflected gripper frame ``M R M`` or that frame turned 180 degrees about the approach axis,
    #: whichever the network is nearer (the smaller of the two cross-entropies). The symmetric hand
    #: makes the two the same grasp, and the experts take one of them by their own rule; ``either``
    #: lets mirrored draws teach the turn of a grasp too, in the convention the real draws of the
    #: arm set. Measured worse on put item (validation 12/150 against 37/150): the stabilizing hand
    #: then takes the other arm's way up on the handle, which its arm does not reach.
    mirror_rotation: str = "drop"
    #: The pose a keyframe's label aims at: ``achieved`` (PerAct: the gripper's pose at the
    #: keyframe) or ``commanded`` (the target the expert's action of that step sent the arm to).
    #: The two differ where a move is not reached by design: the stabilizing hand presses down on
    #: the cabinet top and the acting hand pulls further than the drawer goes (~0.5 voxel in
    #: open_drawer). A policy that sends the achieved pose hovers on the top instead of holding it
    #: down; the ``expert-quantized`` ceiling already sends the commanded targets.
    label_pose: Literal["achieved", "commanded"] = "achieved"
    #: The roles whose labels follow ``label_pose``; the others' stay ``achieved``. ``("stabilizing",)``
    #: with ``commanded``: the stabilizing hand is sent where the expert pressed it (open_drawer: 7 mm
    #: into the cabinet top), while the acting hand's pull stays where the drawer stopped it, not
    #: past it.
    label_pose_roles: tuple[str, ...] = ("acting", "stabilizing")
    #: Demo augmentation: every n-th frame is also a start observation.
    demo_augmentation_every: int = 10
    #: Draw samples so that every keyframe transition (a demo's label keyframe) has the same
    #: weight, instead of every start frame (PerAct / VoxAct-B: uniform over start frames, so a
    #: label after a long approach is drawn ~15x as often as a gripper change in place).
    balance_keyframes: bool = False
    #: Hold keyframes (``data.with_holds``): where the other arm makes two keyframes in a row while
    #: this one rests, this arm's call between them is a hold (label: its own pose), and the
    #: policy keeps its pose exactly when it predicts its own voxel, rotation bins and gripper. A
    #: deviation: PerAct's heuristic makes every rest a keyframe each few frames, the recorder's
    #: (``require_motion``) none, so under the alternating protocol a waiting arm goes for its
    #: next real target at its first call (hand_over_item: the receiving hand to the hand-over
    #: pose before the item is picked). One hold per call is what the alternation asks.
    hold_keyframes: bool = False
    #: With ``model.stay_class``: the roles whose networks have the stay class. A role left out
    #: keeps its holds as its own voxel (``hold_keyframes``; a hold outside the crop is skipped).
    #: ``("acting",)``: the receiving hand of hand_over_item waits at home (above the crop, so only
    #: a stay can say "wait"), while the giving hand, whose holds are in the crop, cannot stop by a
    #: false stay where it should grasp or lift.
    stay_roles: tuple[str, ...] = ("acting", "stabilizing")
    #: A keyframe outside the crop has no voxel to label. ``skip`` (as before): its samples are left
    #: out, yet it still counts as one of the arm's calls, so the time feature of every later call
    #: counts a call the network never learns. ``drop``: it is not a call; the frames before it are
    #: labelled with the arm's next keyframe in the crop, and calls are counted without it. (Only
    #: open_jar has such keyframes: each arm's first move, to a rest pose above the crop.)
    outside_crop: Literal["skip", "drop"] = "skip"
    #: An arm's first keyframe that only moves it a few cm from where it started with its gripper
    #: unchanged: the experts' start-noise move (``START_NOISE_RADIUS``; VoxAct-B's random pre-waypoint),
    #: whose label is a random offset around the hand's start pose. ``keep`` (as before): it is a call,
    #: so at its start pose the network learns "go where you are", which a hold keyframe config turns
    #: into a hold; put item's acting hand then held at home with the drawer open (docs/results.md,
    #: thirteenth session). ``drop``: it is not a call; the frames before it are labelled with the
    #: arm's next keyframe (a stay, or its first real move), and calls are counted without it. The
    #: envs never add that noise at evaluation: the hand starts at home.
    start_noise: Literal["keep", "drop"] = "keep"
    #: An arm's keyframe whose label repeats its previous keyframe's (the same voxel, rotation bins
    #: and gripper state) with no keyframe of the other arm between them: PerAct's heuristic makes
    #: one wherever a gripper change is followed by a stop in place (the fingers close, then the arm
    #: is still), 19-47 % of the consecutive keyframe pairs in the four tasks' demos. ``keep`` (PerAct):
    #: it is a call whose label is "stay where you are", from a state that, closed loop, looks like
    #: the one whose label is the next real move, so a policy can repeat that no-op forever
    #: (hand_over_item: the giving hand grasps, then re-sends the grasp pose instead of lifting).
    #: ``drop`` (VoxAct-B's ``keypoint_discovery_no_duplicate``, in label space): it is not a call.
    #: A repeat with a keyframe of the other arm after the previous one and up to it stays: it is a
    #: hold of the alternation (the other arm moves meanwhile).
    repeats: Literal["keep", "drop"] = "keep"
    #: An arm's keyframe where it stops before its gripper changes in place (the next keyframe has
    #: the same voxel and rotation bins, the other gripper state, and the other arm makes no
    #: keyframe between). ``keep`` (PerAct): two calls, "go there open", then "close here", from two
    #: states that differ only by the gripper flag, so closed loop a policy can skip the close and
    #: pull with open fingers (open_drawer: the hand goes to the handle open, then pulls, and again).
    #: ``merge``: one call, "go there and close", as the experts' calls (the env moves the arm, then
    #: actuates the gripper); the arrival frame stays a start frame, labelled with the close.
    arrivals: Literal["keep", "merge"] = "keep"
    #: Who must have recorded the training and validation demos (the file's ``expert`` attribute):
    #: None, any; ``encoded-50``, the expert through the policies' action encoding
    #: (``bimanual encoded-demos``, ``bimanual_policies.encoded``). A file of another is refused.
    demo_expert: str | None = None
    #: ``minilm`` (all-MiniLM-L6-v2 from the vetted wheel), ``learned`` (a trained embedding of
    #: the instruction words; a named deviation), or ``clip:/path/RN50.pt`` (VoxAct-B's CLIP).
    language: str = "minilm"
    #: Saliency channel: ``none`` (VoxAct-B's 10 channels), ``dinov2`` (the seed paper's
    #: attention; needs ``dinov2`` weights) or ``oracle`` (ground-truth task-object masks; an
    #: upper bound, always labelled).
    saliency: Literal["none", "dinov2", "oracle"] = "none"
    attention_heads: tuple[int, ...] = ()
    dinov2: str = "facebook/dinov2-small"
    attention_input_size: int = 224
    attention_precision: str = "auto"
    #: The training step's arithmetic: ``float32``, ``bfloat16`` (autocast: convolutions and
    #: matrix products in bfloat16, the weights, the optimiser and the losses in float32) or
    #: ``auto``: bfloat16 where the CPU computes it natively (AMX or AVX-512 BF16), else float32,
    #: where bfloat16 is emulated and slower. The resolved choice is in the run's ``run.json``.
    #: Evaluation and acting run in float32 either way.
    precision: Literal["float32", "bfloat16", "auto"] = "float32"

    def __post_init__(self) -> None:
        if self.batch_size <= 0 or self.steps < 0 or self.checkpoint_every <= 0:
            raise ValueError("batch_size and checkpoint_every must be positive and steps >= 0")
        if self.optimizer not in ("lamb", "adamw"):
            raise ValueError(f"optimizer must be 'lamb' or 'adamw', got {self.optimizer!r}")
        if not (0.0 <= self.augment_translation <= 0.5 and 0.0 <= self.augment_yaw_max_deg <= 180.0):
            raise ValueError(
                "augment_translation must be in [0, 0.5] (of the crop extent) and augment_yaw_max_deg in "
                f"[0, 180], got {self.augment_translation} and {self.augment_yaw_max_deg}"
            )
        if self.saliency not in ("none", "dinov2", "oracle"):
            raise ValueError(f"saliency must be 'none', 'dinov2' or 'oracle', got {self.saliency!r}")
        if self.precision not in ("float32", "bfloat16", "auto"):
            raise ValueError(f"precision must be 'float32', 'bfloat16' or 'auto', got {self.precision!r}")
        if self.label_pose not in ("achieved", "commanded"):
            raise ValueError(f"label_pose must be 'achieved' or 'commanded', got {self.label_pose!r}")
        if self.start_noise not in ("keep", "drop"):
            raise ValueError(f"start_noise must be 'keep' or 'drop', got {self.start_noise!r}")
        if self.outside_crop not in ("skip", "drop"):
            raise ValueError(f"outside_crop must be 'skip' or 'drop', got {self.outside_crop!r}")
        if self.repeats not in ("keep", "drop"):
            raise ValueError(f"repeats must be 'keep' or 'drop', got {self.repeats!r}")
        if not 0.0 <= self.ema < 1.0:
            raise ValueError(f"ema must be in [0, 1) (a decay per step; 0: none), got {self.ema}")
        if self.mirror_rotation not in ("drop", "either"):
            raise ValueError(f"mirror_rotation must be 'drop' or 'either', got {self.mirror_rotation!r}")
        if self.arrivals not in ("keep", "merge"):
            raise ValueError(f"arrivals must be 'keep' or 'merge', got {self.arrivals!r}")
        heads = tuple(int(h) for h in self.attention_heads)
        object.__setattr__(self, "attention_heads", heads)
        if self.saliency == "dinov2" and not heads:
            raise ValueError("saliency 'dinov2' needs attention_heads (e.g. (0,))")
        for key in ("stay_roles", "label_pose_roles", "mirror_roles"):
            roles = tuple(str(r) for r in getattr(self, key))
            object.__setattr__(self, key, roles)
            if not roles or set(roles) - {"acting", "stabilizing"} or len(set(roles)) != len(roles):
                raise ValueError(f"{key} must be distinct roles among 'acting', 'stabilizing', got {roles}")
        if self.model.stay_class and not self.hold_keyframes:
            raise ValueError("model.stay_class labels the hold keyframes: it needs hold_keyframes=True")
        if self.saliency == "none" and heads:
            raise ValueError(f"attention_heads {heads} given with saliency 'none'; use saliency 'dinov2'")

    @property
    def saliency_channels(self) -> int:
        """Channels between RGB and xyz in the voxel grid (k of the env's ``_native.voxel_channels(k)``)."""
        if self.saliency == "dinov2":
            return len(self.attention_heads)
        return 1 if self.saliency == "oracle" else 0

    def role_model(self, role: str) -> ModelConfig:
        """The network config of ``role``: ``model``, without the stay class where ``stay_roles``
        leaves the role out."""
        if self.model.stay_class and role not in self.stay_roles:
            return dataclasses.replace(self.model, stay_class=False, stay_map=False)
        return self.model

    def stays(self, role: str) -> bool:
        """Whether ``role``'s holds are stay labels (its network has the stay class)."""
        return self.role_model(role).stay_class

    def replace(self, **changes: Any) -> TrainConfig:
        model_changes = changes.pop("model", None)
        cfg = dataclasses.replace(self, **changes)
        if model_changes:
            cfg = dataclasses.replace(cfg, model=dataclasses.replace(cfg.model, **model_changes))
        return cfg

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> TrainConfig:
        d = dict(d)
        fields = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - fields)
        if unknown:
            raise ValueError(f"unknown training config keys {unknown}")
        model = ModelConfig(**d.pop("model", {}))
        if "attention_heads" in d:
            d["attention_heads"] = tuple(d["attention_heads"])
        for key in ("stay_roles", "label_pose_roles", "mirror_roles"):
            if key in d:
                d[key] = tuple(d[key])
        return cls(model=model, **d)

    def save(self, path: str | Path) -> None:
        Path(path).write_text(json.dumps(self.to_dict(), indent=2) + "\n")

    @classmethod
    def load(cls, path: str | Path) -> TrainConfig:
        return cls.from_dict(json.loads(Path(path).read_text()))


PAPER_MODEL = ModelConfig(
    architecture="peract",
    voxel_feature_dim=64,
    token_dim=128,
    num_latents=2048,
    latent_dim=512,
    depth=6,
    cross_heads=1,
    cross_dim_head=64,
    latent_heads=8,
    latent_dim_head=64,
    dropout=0.1,
    head_hidden=256,
    final_dim=64,
)

#: What the two small variants (tests, smoke runs) shrink alike.
_SMALL_MODEL: dict[str, Any] = dict(
    voxel_size=20,
    num_latents=16,
    latent_dim=32,
    depth=1,
    latent_heads=2,
    latent_dim_head=16,
    cross_dim_head=16,
    lang_tokens=16,
    dropout=0.0,
    attention_dropout=0.0,
)
_SMALL_RUN: dict[str, Any] = dict(steps=200, checkpoint_every=50, val_every=50)

# A 3-D U-Net Q-network, AdamW 1e-3, no SE(3) augmentation, keyframe-balanced draws, the arm as an
# input (docs/policies.md, "The networks"). Replaced the Perceiver (``cpu-patch``) on 2026-12-15:
# open_drawer test 6/25 against 1/25, in half the training. Since 2026-12-21 the ``cpu-unet`` config.
_CPU_UNET = TrainConfig(
    name="cpu-unet",
    model=ModelConfig(architecture="unet", arm_input=True, dropout=0.0, attention_dropout=0.0),
    batch_size=8,
    optimizer="adamw",
    lr=1e-3,
    steps=20_000,
    augment=False,
    balance_keyframes=True,
)
# ``cpu-unet``'s network and run, trained in bfloat16 where the CPU computes it natively
# (``precision="auto"``; float32 elsewhere). The faster networks below lost held-out accuracy.
# Since 2026-12-24 (eighth session) with channels-last activations where it trains in float32
# (no native bfloat16).
_CPU = dataclasses.replace(
    _CPU_UNET,
    name="cpu",
    precision="auto",
    model=dataclasses.replace(_CPU_UNET.model, unet_memory_format="auto"),
)
# Cheaper 25^3 levels (docs/policies.md, "The networks"; measured in docs/results.md).
_FINE = dict(unet_upsample="learned", unet_skip="add")

_CPU_ENCODED = dataclasses.replace(
    _CPU,
    name="cpu-encoded",
    demo_expert="encoded-50",
    repeats="drop",
    hold_keyframes=True,
    stay_roles=("acting",),
    model=dataclasses.replace(_CPU.model, stay_class=True),
)
_CPU_ARRIVALS = dataclasses.replace(_CPU, name="cpu-arrivals", arrivals="merge")
_CPU_ARRIVALS_ARM = dataclasses.replace(
    _CPU_ARRIVALS, name="cpu-arrivals-arm", model=dataclasses.replace(_CPU.model, unet_arm_channel=True)
)
_CPU_ARRIVALS_ARM_EMA = dataclasses.replace(_CPU_ARRIVALS_ARM, name="cpu-arrivals-arm-ema", ema=0.99)

CONFIGS: dict[str, TrainConfig] = {
    "cpu": _CPU,
    # cpu with the mirror augmentation (TrainConfig.mirror; not for open_jar). Measured worse:
    # open_drawer 15/100 against cpu's 29/100 (docs/results.md).
    "cpu-mirror": dataclasses.replace(_CPU, name="cpu-mirror", mirror=True),
    # cpu on demos through the action encoding (``bimanual encoded-demos``: the states a right move
    # of a policy reaches), with the calls of a waiting hand (hold keyframes; the acting network's
    # as a stay class) and no call that repeats the last in place. hand_over_item, 10 demos:
    # 48/100 against 0/100 (docs/results.md, "Demos through the encoding").
    "cpu-encoded": _CPU_ENCODED,
    # cpu with one call for "stop at a grasp, then close" (TrainConfig.arrivals "merge"). open_drawer,
    # 10 demos: 57/100 against cpu's 29/100 (docs/results.md, "One call to grasp").
    "cpu-arrivals": _CPU_ARRIVALS,
    # cpu-arrivals with the arm's side as a U-Net input channel (ModelConfig.unet_arm_channel).
    # open_drawer, 10 demos, training seed 1: 42/100 against cpu-arrivals' 18/100, the stabilizing
    # hand's first move to the other arm's side (IK fails) 23 -> 4 of 100.
    "cpu-arrivals-arm": _CPU_ARRIVALS_ARM,
    # cpu-arrivals-arm with a moving average of the weights (TrainConfig.ema). open_drawer, 10 demos,
    # three training seeds: 123/300 against cpu-arrivals-arm's 97/300 (docs/results.md).
    "cpu-arrivals-arm-ema": _CPU_ARRIVALS_ARM_EMA,
    # cpu-arrivals-arm-ema with the stabilizing network's labels at the expert's targets
    # (TrainConfig.label_pose_roles): open_drawer's hand is sent 7 mm into the cabinet top, where
    # the expert pressed, not where the top stopped it; the acting hand's pull keeps its achieved
    # label. open_drawer, chosen on validation (50 episodes per seed, 96/150 against 89/150); test:
    # 10 demos, six seeds 334/600 against 253/600; 100 demos, three seeds 246/300 against 176/300
    # (docs/results.md, "The press for the stabilizing hand only").
    "cpu-arrivals-arm-ema-cmdstab": dataclasses.replace(
        _CPU_ARRIVALS_ARM_EMA,
        name="cpu-arrivals-arm-ema-cmdstab",
        label_pose="commanded",
        label_pose_roles=("stabilizing",),
    ),
    # cpu-encoded with the mirror augmentation for both roles (TrainConfig.mirror): put item's
    # expert is its own mirror image in both roles (runs/exp/s16_mirror_symmetry.py), so 10 demos
    # give 10 per side. put_item_in_drawer, 10 demos, three training seeds, validation (50 episodes
    # per seed) 37/150 against 27/150 on the same demos (docs/results.md, "Mirrored draws where
    # the expert is symmetric").
    "cpu-encoded-mirror": dataclasses.replace(_CPU_ENCODED, name="cpu-encoded-mirror", mirror=True),
    # cpu-encoded with one call to grasp. hand_over_item, 10 demos: 58/100 against cpu-encoded's
    # 48/100 (docs/results.md, "One call to grasp").
    "cpu-encoded-arrivals": dataclasses.replace(_CPU_ENCODED, name="cpu-encoded-arrivals", arrivals="merge"),
    # The cpu config from 2026-12-15 to 2026-12-21 (results/cpu-unet), float32 everywhere.
    "cpu-unet": _CPU_UNET,
    # No k3 convolution at 25^3: ~2.2x fewer CPU seconds per step than cpu-unet, and worse
    # (open_drawer: held-out acting translation within 3 voxels 0.52-0.63 against 0.70-0.76, test
    # 3/25 against 8/25).
    "cpu-pointwise": dataclasses.replace(
        _CPU_UNET,
        name="cpu-pointwise",
        model=dataclasses.replace(_CPU_UNET.model, unet_fine="pointwise", **_FINE),
    ),
    # The k3 encoder block kept, the decoder pointwise: ~1.8x cpu-unet's rate, held-out acting
    # translation within 3 voxels 0.48-0.51 against 0.70-0.76.
    "cpu-encoder": dataclasses.replace(
        _CPU_UNET,
        name="cpu-encoder",
        model=dataclasses.replace(_CPU_UNET.model, unet_fine="encoder", **_FINE),
    ),
    # The cpu config until 2026-12-15 (the committed results before results/unet): a small
    # Perceiver over 5^3 patch tokens (feed-forward dropout 0.1), otherwise as cpu. AdamW 1e-3
    # instead of LAMB 5e-4: several times faster learning per step at this size (docs/policies.md,
    # "Optimiser").
    "cpu-patch": dataclasses.replace(
        _CPU_UNET, name="cpu-patch", model=ModelConfig(attention_dropout=0.0, arm_input=True)
    ),
    "paper": TrainConfig(
        name="paper",
        model=PAPER_MODEL,
        batch_size=1,
        steps=1_000_000,
        checkpoint_every=10_000,
        val_every=10_000,
    ),
    "cpu-small": TrainConfig(
        name="cpu-small",
        model=ModelConfig(
            **_SMALL_MODEL,
            token_dim=32,
            head_hidden=64,
            arm_input=True,
            architecture="unet",
            unet_channels=(8, 8, 16),
        ),
        # Balanced like cpu; the augmentation stays on so the training tests cover both paths.
        balance_keyframes=True,
        **_SMALL_RUN,
        batch_size=4,
    ),
    "paper-small": TrainConfig(
        name="paper-small",
        model=dataclasses.replace(
            PAPER_MODEL, **_SMALL_MODEL, voxel_feature_dim=8, token_dim=16, head_hidden=32, final_dim=8
        ),
        **_SMALL_RUN,
        batch_size=2,
    ),
}


def get_config(name: str) -> TrainConfig:
    if name not in CONFIGS:
        raise ValueError(f"unknown config {name!r}; named configs: {', '.join(CONFIGS)}")
    return CONFIGS[name]


def add_training_switches(p: argparse.ArgumentParser) -> None:
    """The options ``train`` and ``ablate`` share for what a run trains on and with: the SE(3)
    augmentation and its size, the arm input, keyframe-balanced draws (see
    :func:`training_switch_changes`)."""
    p.add_argument(
        "--augment",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="PerAct's SE(3) augmentation on / off (default: the config's; cpu: off, paper: on)",
    )
    p.add_argument(
        "--augment-translation",
        type=float,
        default=None,
        help="SE(3) augmentation: translation U(-f, f) x crop extent per axis (default: the config's)",
    )
    p.add_argument(
        "--augment-yaw",
        type=float,
        default=None,
        help="SE(3) augmentation: yaw in [-deg, deg] (default: the config's)",
    )
    p.add_argument(
        "--arm-input",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="the network takes the arm it moves as an input (default: the config's; cpu: on, paper: off)",
    )
    p.add_argument(
        "--unet-arm-channel",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="unet with the arm input: one more input channel, the grid's y times the arm's sign (off)",
    )
    p.add_argument(
        "--translation-offset",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="unet: an offset head places the target within its voxel, and the arm goes there "
        "instead of the voxel's centre (off)",
    )
    p.add_argument(
        "--balance-keyframes",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="draw every keyframe transition equally often, not every start frame (default: the config's)",
    )
    p.add_argument(
        "--hold-keyframes",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="a resting arm gets a hold keyframe at each of the other arm's keyframes (default: off)",
    )
    p.add_argument(
        "--stay-class",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="unet: hold keyframes are a 'stay' class beside the voxels (implies --hold-keyframes; off)",
    )
    p.add_argument(
        "--stay-map",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="unet with --stay-class: the stay logit also pools a map of the fine features (off)",
    )
    p.add_argument(
        "--label-pose",
        choices=("achieved", "commanded"),
        default=None,
        help="a label aims at the hand's pose at the keyframe (achieved) or the expert's target (commanded)",
    )
    p.add_argument(
        "--unet-dropout",
        type=float,
        default=None,
        help="unet: dropout of channels and head units while training (default: the config's, 0)",
    )
    p.add_argument(
        "--label-pose-roles",
        nargs="+",
        choices=("acting", "stabilizing"),
        default=None,
        help="the roles whose labels follow --label-pose (default: both; the others' are achieved)",
    )
    p.add_argument(
        "--mirror-rotation",
        choices=("drop", "either"),
        default=None,
        help="with --mirror: a mirrored draw's rotation label left out of the loss (drop, default) or "
        "the reflected grasp or it turned 180 degrees about the approach axis, the nearer (either)",
    )
    p.add_argument(
        "--mirror-roles",
        nargs="+",
        choices=("acting", "stabilizing"),
        default=None,
        help="with --mirror: the roles whose draws are mirrored (default: both)",
    )
    p.add_argument(
        "--mirror",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="half the draws reflected through the robots' midplane, the arms swapped (not open_jar; off)",
    )
    p.add_argument(
        "--stay-roles",
        nargs="+",
        choices=("acting", "stabilizing"),
        default=None,
        help="with --stay-class: the roles whose networks get it (default: both)",
    )
    p.add_argument(
        "--precision",
        choices=("float32", "bfloat16", "auto"),
        default=None,
        help="training arithmetic: float32, bfloat16 autocast, or auto (bfloat16 where the CPU has it "
        "natively; default: the config's)",
    )
    p.add_argument(
        "--outside-crop",
        choices=("skip", "drop"),
        default=None,
        help="a keyframe outside the crop: skip its samples but count the call (default), or drop the call",
    )
    p.add_argument(
        "--start-noise",
        choices=("keep", "drop"),
        default=None,
        help="an arm's first keyframe that only moves it a few cm with its gripper unchanged (the experts' "
        "start noise): keep it as a call (default) or drop it",
    )
    p.add_argument(
        "--repeats",
        choices=("keep", "drop"),
        default=None,
        help="a keyframe that repeats the arm's previous one in place (no other-arm keyframe between): "
        "keep it as a call (PerAct, default) or drop it",
    )
    p.add_argument(
        "--ema",
        type=float,
        default=None,
        help="decay per step of an exponential moving average of the weights, which the checkpoints "
        "hold (0: none; default: the config's)",
    )
    p.add_argument(
        "--arrivals",
        choices=("keep", "merge"),
        default=None,
        help="a keyframe where the arm stops before its gripper changes in place: keep it as a call "
        "(PerAct, default) or merge it into the gripper change (one call: go there, then close)",
    )


def training_switch_changes(args: argparse.Namespace) -> dict:
    """The config changes of ``--[no-]augment``, ``--augment-translation``, ``--augment-yaw``,
    ``--[no-]balance-keyframes``, ``--[no-]hold-keyframes``, ``--outside-crop``, ``--start-noise``,
    ``--repeats``, ``--arrivals``, ``--ema``, ``--[no-]mirror``, ``--mirror-roles``, ``--mirror-rotation``,
    ``--[no-]arm-input``, ``--[no-]unet-arm-channel``, ``--[no-]translation-offset``, ``--[no-]stay-class``
    and ``--[no-]stay-map`` (the last five as ``model={...}``, which :meth:`TrainConfig.replace` applies
    to the model config)."""
    changes = {}
    if args.augment is not None:
        changes["augment"] = args.augment
    if args.balance_keyframes is not None:
        changes["balance_keyframes"] = args.balance_keyframes
    if args.hold_keyframes is not None:
        changes["hold_keyframes"] = args.hold_keyframes
    if args.outside_crop is not None:
        changes["outside_crop"] = args.outside_crop
    if getattr(args, "start_noise", None) is not None:
        changes["start_noise"] = args.start_noise
    if getattr(args, "repeats", None) is not None:
        changes["repeats"] = args.repeats
    if getattr(args, "arrivals", None) is not None:
        changes["arrivals"] = args.arrivals
    if getattr(args, "ema", None) is not None:
        changes["ema"] = args.ema
    if getattr(args, "stay_roles", None) is not None:
        changes["stay_roles"] = tuple(args.stay_roles)
    if getattr(args, "label_pose", None) is not None:
        changes["label_pose"] = args.label_pose
    if getattr(args, "label_pose_roles", None) is not None:
        changes["label_pose_roles"] = tuple(args.label_pose_roles)
    if getattr(args, "mirror_rotation", None) is not None:
        changes["mirror_rotation"] = args.mirror_rotation
    if getattr(args, "mirror_roles", None) is not None:
        changes["mirror_roles"] = tuple(args.mirror_roles)
    if getattr(args, "mirror", None) is not None:
        changes["mirror"] = args.mirror
    if getattr(args, "precision", None) is not None:
        changes["precision"] = args.precision
    if args.augment_translation is not None:
        changes["augment_translation"] = args.augment_translation
    if args.augment_yaw is not None:
        changes["augment_yaw_max_deg"] = args.augment_yaw
    if "augment" not in changes and ({"augment_translation", "augment_yaw_max_deg"} & set(changes)):
        changes["augment"] = True  # sizing the augmentation asks for it (cpu has it off)
    model = {}
    if args.arm_input is not None:
        model["arm_input"] = args.arm_input
    if args.unet_arm_channel is not None:
        model["unet_arm_channel"] = args.unet_arm_channel
    if getattr(args, "translation_offset", None) is not None:
        model["translation_offset"] = args.translation_offset
    if args.stay_class is not None:
        model["stay_class"] = args.stay_class
        if args.stay_class and args.hold_keyframes is None:
            changes["hold_keyframes"] = True  # the stay class labels the holds
    if getattr(args, "stay_map", None) is not None:
        model["stay_map"] = args.stay_map
    if getattr(args, "unet_dropout", None) is not None:
        model["unet_dropout"] = args.unet_dropout
    if model:
        changes["model"] = model
    return changes
