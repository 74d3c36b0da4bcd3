"""A trained run as a policy for the env: ``BimanualPolicy.load(run).act(obs, info) -> (18,)``.

The reference protocol alternates the roles: even env steps the stabilizing network moves its
arm, odd steps the acting network (the other arm holds its pose). ``act`` follows it from
``info["episode_step"]`` unless ``role=`` is given. The role's physical arm comes from
``info["acting_arm"]`` (as VoxAct-B, whose arm-id head is an auxiliary loss dropped at
evaluation); without it, from the arm-id head. The role's time feature is its own call count
(``episode_step // 2`` under the protocol), as in training.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from bimanual import _native
from bimanual_policies import checkpoint as ckpt
from bimanual_policies import ensemble, labels
from bimanual_policies.config import TrainConfig
from bimanual_policies.data import ROLES, role_arm, time_feature
from bimanual_policies.language import encoder_from_state
from bimanual_policies.model import predicts_stay
from bimanual_policies.train import build_models

ARMS: tuple[str, ...] = tuple(_native.ARMS)
#: What an arm that does not move this step is sent (``BimanualPolicy.hold``): ``commanded``, the
#: last target it was sent (the experts' rule, ``Waypoint::action`` in env_core's tasks/common.rs:
#: a hand pressing on something keeps pressing, as a position-controlled arm keeps its last goal),
#: or ``current``, its measured pose (a hand pressing on the cabinet top lets go of it).
HOLD_RULES: tuple[str, ...] = ("commanded", "current")
HOLD_DEFAULT = "commanded"
#: Where in the arg-max voxel the arm is sent (``BimanualPolicy.decode``): ``argmax``, its centre
#: (PerAct), or ``local-mean``, the mean of the 3 x 3 x 3 voxel centres around it weighted by the
#: Q-map's softmax over them (sub-voxel; a deviation). A network with the offset head
#: (``ModelConfig.translation_offset``) sends ``argmax`` to the voxel's centre plus its offset.
DECODE_RULES: tuple[str, ...] = ("argmax", "local-mean")
DECODE_DEFAULT = "argmax"
#: ``idle_limit``: after this many steps in a row in which both arms held, a network's "stay"
#: (``ModelConfig.stay_class``) moves its arm to the Q-map's arg-max voxel instead (None: never).
#: Why: with both arms holding, the next observation is the last one (only the time feature
#: moves), so a deterministic policy that stayed tends to stay until the episode's keyframes run
#: out; such a deadlock ended 16-28 of 100 test episodes of put item and hand-over, all timeouts.
IDLE_LIMIT_DEFAULT: int | None = None
#: ``hold_tolerance``: with hold keyframes (``TrainConfig.hold_keyframes``), a prediction within
#: this many voxels of the arm's own voxel (per axis), with its rotation bins and gripper, is a hold
#: too (0: only its own voxel). Why: after the pull, put item's stabilizing hand predicted a voxel
#: next to its own at most of its calls, so each "hold" moved the hand holding the drawer 1-2 cm
#: and back (docs/results.md, "Put item's handle grasp").
HOLD_TOLERANCE_DEFAULT = 0


def check_hold_tolerance(hold_tolerance: int) -> int:
    """``hold_tolerance`` if it is an integer >= 0, else a ValueError that says so."""
    if isinstance(hold_tolerance, bool) or not isinstance(hold_tolerance, int) or hold_tolerance < 0:
        raise ValueError(f"hold_tolerance must be an integer >= 0 (voxels), got {hold_tolerance!r}")
    return hold_tolerance


def check_idle_limit(idle_limit: int | None) -> int | None:
    """``idle_limit`` if it is None or a positive integer, else a ValueError that says so."""
    if idle_limit is None:
        return None
    if isinstance(idle_limit, bool) or not isinstance(idle_limit, int) or idle_limit < 1:
        raise ValueError(f"idle_limit must be a positive integer or None, got {idle_limit!r}")
    return idle_limit


_ARM_ACTION = int(_native.ARM_ACTION_DIM)
_LOW_DIM: tuple[str, ...] = tuple(_native.LOW_DIM_FIELDS)


@dataclass
class Prediction:
    role: str
    arm: str
    voxel: np.ndarray
    position: np.ndarray
    quaternion: np.ndarray
    gripper_open: bool
    ignore_collisions: bool
    arm_id: str
    q_map: np.ndarray  # (S, S, S) translation logits
    #: The "stay" class won (``ModelConfig.stay_class``): the arm keeps its pose; the rest is unused.
    stay: bool = False


class BimanualPolicy:
    """Both roles' networks of a run at chosen checkpoints."""

    def __init__(
        self,
        cfg: TrainConfig,
        models: dict[str, torch.nn.Module],
        language,
        run: Path,
        steps: dict[str, int],
        device: str = "cpu",
        hold: str = HOLD_DEFAULT,
        decode: str = DECODE_DEFAULT,
        idle_limit: int | None = IDLE_LIMIT_DEFAULT,
        hold_tolerance: int = HOLD_TOLERANCE_DEFAULT,
    ):
        self.idle_limit = check_idle_limit(idle_limit)
        self.hold_tolerance = check_hold_tolerance(hold_tolerance)
        #: Steps in a row this episode in which both arms held (``idle_limit``).
        self._idle = 0
        if hold not in HOLD_RULES:
            raise ValueError(f"hold must be one of {HOLD_RULES}, got {hold!r}")
        if decode not in DECODE_RULES:
            raise ValueError(f"decode must be one of {DECODE_RULES}, got {decode!r}")
        self.decode = decode
        self.cfg, self.models, self.language, self.run, self.steps = cfg, models, language, run, steps
        self.hold = hold
        #: Each arm's last target this episode (``hold="commanded"``).
        self._commanded: dict[str, np.ndarray] = {}
        self.device = torch.device(device)
        for m in models.values():
            m.to(self.device).eval()
        self.channels = int(_native.voxel_channels(cfg.saliency_channels)["total"])

    @classmethod
    def load(
        cls,
        run: str | Path,
        step: int | None = None,
        *,
        acting_step: int | None = None,
        stabilizing_step: int | None = None,
        device: str = "cpu",
        hold: str = HOLD_DEFAULT,
        decode: str = DECODE_DEFAULT,
        idle_limit: int | None = IDLE_LIMIT_DEFAULT,
        hold_tolerance: int = HOLD_TOLERANCE_DEFAULT,
    ) -> BimanualPolicy:
        """The run's networks at ``step`` (default: the run's ``selection.json``, else the last
        checkpoint; an ensemble folder, ``bimanual_policies.ensemble``, its members'); ``acting_step`` /
        ``stabilizing_step`` pick each role's checkpoint separately (checkpoint selection)."""
        run = Path(run)
        if not (run / "config.json").is_file():
            raise FileNotFoundError(f"{run} is not a training run (no config.json)")
        cfg = TrainConfig.load(run / "config.json")
        language = encoder_from_state(json.loads((run / "language.json").read_text()))
        group = ensemble.members(run)
        if group is not None:  # an ensemble folder (bimanual_policies.ensemble): its members' checkpoints
            if step is not None or acting_step is not None or stabilizing_step is not None:
                raise ValueError(
                    f"{run} is an ensemble: its checkpoints are its members' ({ensemble.ENSEMBLE_FILE})"
                )
            models = ensemble.load_models(run, cfg, language.dim)
            steps = ensemble.member_steps(group)
            return cls(cfg, models, language, run, steps, device, hold, decode, idle_limit, hold_tolerance)
        available = ckpt.list_checkpoints(run)
        default = ckpt.default_steps(run, step)
        steps = {
            "acting": acting_step or default["acting"],
            "stabilizing": stabilizing_step or default["stabilizing"],
        }
        models = build_models(cfg, language.dim)
        for role, m in models.items():
            if steps[role] not in available:
                raise FileNotFoundError(f"{run}: no checkpoint at step {steps[role]} (have {available})")
            ckpt.load_weights(ckpt.step_dir(run, steps[role]) / f"{role}.safetensors", m)
        return cls(cfg, models, language, run, steps, device, hold, decode, idle_limit, hold_tolerance)

    @property
    def saliency(self) -> str:
        return self.cfg.saliency

    def reset(self, env: Any = None) -> None:
        """Start of an episode: the arms' last targets are forgotten (the networks keep no state)."""
        self._commanded = {}

    def sb3(self, env: Any):
        """SB3's ``predict(observation, state, episode_start, deterministic)`` for this policy
        acting in ``env`` (see :class:`bimanual_policies.sb3.SB3PolicyAdapter`)."""
        from bimanual_policies.sb3 import SB3PolicyAdapter

        return SB3PolicyAdapter(self, env)

    def describe(self) -> str:
        return f"{self.run} (config {self.cfg.name}, saliency {self.cfg.saliency}, steps {self.steps})"

    @torch.no_grad()
    def predict(
        self, obs: dict[str, np.ndarray], info: dict[str, Any], role: str, keyframe_number: int
    ) -> Prediction:
        if role not in ROLES:
            raise ValueError(f"role must be one of {ROLES}, got {role!r}")
        vox = np.asarray(obs["voxels"], dtype=np.float32)
        s = self.cfg.model.voxel_size
        if vox.shape != (self.channels, s, s, s):
            raise ValueError(
                f"obs['voxels'] has shape {vox.shape}; this run was trained on "
                f"({self.channels}, {s}, {s}, {s}) "
                f"(saliency {self.cfg.saliency}, heads {list(self.cfg.attention_heads)}): make the env with "
                f"attention_heads={tuple(self.cfg.attention_heads)} and voxel_size={s}"
            )
        low = np.asarray(obs["low_dim"], dtype=np.float32).copy()
        low[_LOW_DIM.index("time")] = time_feature(keyframe_number)
        lang, mask = self.language.encode(info["instruction"])
        t = lambda a: torch.from_numpy(np.ascontiguousarray(a))[None].to(self.device)  # noqa: E731
        known = role_arm(role, info["acting_arm"]) if "acting_arm" in info else None
        arm_in = None
        if self.cfg.model.arm_input:
            if known is None:
                raise ValueError(
                    "this run's networks take the arm they move (arm_input), so info needs 'acting_arm'"
                )
            arm_in = torch.tensor([labels.ARM_IDS[known]], device=self.device)
        bounds = np.asarray(info["voxel_bounds"], dtype=np.float64)
        kw = {"bounds": t(bounds.astype(np.float32))} if self.cfg.model.translation_offset else {}
        out = self.models[role](t(vox), t(low), t(lang), t(mask), arm_in, **kw)
        q = out.translation[0]
        flat = int(q.reshape(-1).argmax())
        idx = labels.unflat_voxel(flat, s)
        arm_id = ARMS[int(out.arm[0].argmax())]
        arm = known if known is not None else arm_id
        position = labels.voxel_centre(idx, bounds, s)
        if out.offset is not None:  # the offset head: where in the voxel (ModelConfig.translation_offset)
            position = position + out.offset[0].double().cpu().numpy() * (bounds[1] - bounds[0]) / s
        if self.decode == "local-mean":
            position = self._local_mean(q.float().cpu().numpy(), idx, bounds, s)
        return Prediction(
            role=role,
            arm=arm,
            voxel=idx,
            position=position,
            quaternion=labels.bins_to_quaternion(out.rotation[0].argmax(-1).cpu().numpy()),
            gripper_open=bool(out.gripper[0].argmax()),
            ignore_collisions=bool(out.collision[0].argmax()),
            arm_id=arm_id,
            q_map=q.cpu().numpy(),
            stay=bool(predicts_stay(out)[0]),
        )

    @staticmethod
    def _local_mean(q: np.ndarray, idx: np.ndarray, bounds: np.ndarray, s: int) -> np.ndarray:
        """The softmax-weighted mean of the voxel centres in the 3 x 3 x 3 block around ``idx``
        (clipped at the grid's faces)."""
        lo, hi = np.maximum(idx - 1, 0), np.minimum(idx + 2, s)
        block = q[lo[0] : hi[0], lo[1] : hi[1], lo[2] : hi[2]].astype(np.float64)
        w = np.exp(block - block.max())
        w /= w.sum()
        res = (bounds[1] - bounds[0]) / s
        axes = [bounds[0][k] + (np.arange(lo[k], hi[k]) + 0.5) * res[k] for k in range(3)]
        grid = np.meshgrid(*axes, indexing="ij")
        return np.array([(w * g).sum() for g in grid])

    def _is_hold(self, p: Prediction, info: dict[str, Any], low: np.ndarray) -> bool:
        """Whether ``p`` is its arm's own pose as the labels encode it (same voxel, rotation bins and
        gripper): a hold keyframe (``TrainConfig.hold_keyframes``), kept exactly rather than moved
        to the voxel's centre."""
        here = np.asarray(info["ee_pose"][p.arm], dtype=np.float64)
        bounds = np.asarray(info["voxel_bounds"], dtype=np.float64)
        idx = labels.voxel_index(here[:3], bounds, self.cfg.model.voxel_size)
        return (
            idx is not None
            and int(np.max(np.abs(np.asarray(idx) - np.asarray(p.voxel)))) <= self.hold_tolerance
            and np.array_equal(labels.quaternion_to_bins(here[3:7]), labels.quaternion_to_bins(p.quaternion))
            and bool(low[_LOW_DIM.index(f"{p.arm}_gripper_open")] > 0.5) == p.gripper_open
        )

    def act(self, obs: dict[str, np.ndarray], info: dict[str, Any], role: str | None = None) -> np.ndarray:
        """The env action (``ACTION_DIM``,) float32: the role's arm to the predicted keyframe, the other arm
        held (``hold``: at its last target, or at its current pose) with its gripper as it is,
        collisions ignored (a hold corrects in place, as the experts'); both held when the role's
        network predicts a hold (the stay class, or its own pose with ``hold_keyframes``)."""
        step = int(info.get("episode_step", 0))
        if step == 0:
            self._commanded, self._idle = {}, 0
        if role is None:
            role = "stabilizing" if step % 2 == 0 else "acting"
        p = self.predict(obs, info, role, step // 2)
        action = np.zeros(len(ARMS) * _ARM_ACTION, np.float32)
        low = np.asarray(obs["low_dim"])
        if p.stay and self.idle_limit is not None and self._idle >= self.idle_limit:
            p = dataclasses.replace(p, stay=False)  # a deadlock: the arg-max voxel's move instead
        holds = p.stay or (self.cfg.hold_keyframes and self._is_hold(p, info, low))
        self._idle = self._idle + 1 if holds else 0
        for a, arm in enumerate(ARMS):
            part = action[a * _ARM_ACTION : (a + 1) * _ARM_ACTION]
            if arm == p.arm and not holds:
                part[:3], part[3:7] = p.position, p.quaternion
                part[7], part[8] = float(p.gripper_open), float(p.ignore_collisions)
            else:
                here = np.asarray(info["ee_pose"][arm], dtype=np.float32)
                part[:7] = self._commanded.get(arm, here) if self.hold == "commanded" else here
                part[7] = low[_LOW_DIM.index(f"{arm}_gripper_open")]  # its gripper stays as it is
                # A hold ignores collisions, as the experts' holds (env_core tasks/common.rs,
                # `Waypoint::action`): when the other arm's move has nudged it past the "already
                # there" tolerance it only corrects in place, and a collision-checked plan would
                # refuse a goal where a hand touches what it holds. Checked, such a hold ended 7 to 10
                # of the U-Net's failed test episodes per task ("goal configuration collides").
                part[8] = 1.0
            self._commanded[arm] = part[:7].copy()
        return action
