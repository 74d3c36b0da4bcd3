"""Keyframe datasets per role, rebuilt from the stored camera data with the env's own code.

For each demo and role (``acting`` / ``stabilizing``), the role's physical arm is the demo's
acting or stabilizing arm. Start observations are frame 0, every keyframe of that arm but its
last, and every ``demo_augmentation_every``-th frame before its last keyframe (VoxAct-B's demo
augmentation; with ``hold_keyframes`` the arm's keyframes include its holds, ``with_holds``;
with ``outside_crop="drop"`` they leave out those outside the crop, with ``start_noise="drop"`` the
start-noise move, with ``repeats="drop"`` those
that repeat the previous one in place, ``without_repeats``, and with ``arrivals="merge"`` those
where the arm only stops before its gripper changes in place, ``without_arrivals``);
the label of a start frame is the arm's next keyframe: TCP position (as a voxel of
the episode's crop), rotation (3 x 72 Euler bins), gripper open, ignore_collisions (of the env
step that produced the keyframe), and the physical arm. A label outside the crop is reported
(``KeyframeDataset.skipped``) and the sample left out, never clipped.

The voxel grid of a sample is built by ``bimanual._native.ObservationBuilder`` from the frame's
three stored images, intrinsics and extrinsics, the demo's crop and the saliency maps: the same
back-projection, attention lookup and voxeliser as the env, so an un-augmented sample equals what
the env showed at that moment. Proprio ``low_dim`` is the env's layout (per arm gripper open and
the two fingers) with the time entry replaced by the role's keyframe index, PerAct's time feature:
``(1 - i / 24) * 2 - 1`` where ``i`` counts the role's keyframes before the frame (at evaluation
the role's i-th call).

PerAct's SE(3) augmentation moves the points (``transform``) and the label together: a
translation U(-0.125, 0.125) x the crop extent per axis and a yaw about the crop centre by a random
multiple of 5 degrees in [-45, 45]; a transform that takes the label out of the grid is redrawn.
Every sample is a pure function of ``(index, seed)``, so training is reproducible and resumable
without a data-loader state.
"""

from __future__ import annotations

import logging
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from bimanual import _native
from bimanual.demos.dataset import ARMS, DatasetError, DemoDataset
from bimanual.demos.keyframes import STOP_VELOCITY
from bimanual.envs import CAMERAS, MAX_EPISODE_STEPS, low_dim_vector
from bimanual_policies import labels
from bimanual_policies.config import TrainConfig
from bimanual_policies.language import LanguageEncoder
from bimanual_policies.saliency import SaliencySource

logger = logging.getLogger(__name__)

ROLES: tuple[str, str] = ("acting", "stabilizing")
_ARM_ACTION = int(_native.ARM_ACTION_DIM)


def role_arm(role: str, acting_arm: str) -> str:
    if role not in ROLES:
        raise ValueError(f"role must be one of {ROLES}, got {role!r}")
    other = "right" if acting_arm == "left" else "left"
    return acting_arm if role == "acting" else other


def time_feature(i: int) -> float:
    """PerAct's time feature of the role's i-th keyframe call: 1 at the first, -1 at the 25th."""
    return float(np.clip((1.0 - i / (MAX_EPISODE_STEPS - 1)) * 2.0 - 1.0, -1.0, 1.0))


def low_dim_at(gripper_open: np.ndarray, fingers: np.ndarray, i: int) -> np.ndarray:
    """The env's ``low_dim`` (``_native.LOW_DIM_FIELDS``) from a frame's gripper states and
    finger positions, with the time entry of the role's i-th keyframe call."""
    return low_dim_vector(gripper_open, fingers, time_feature(i))


#: Tasks whose mirror image (world y -> -y, the arms swapped) is not the task (``TrainConfig.mirror``
#: leaves them unmirrored): open_jar's lid unscrews anti-clockwise, its mirror image clockwise. The
#: simulator owns the list (``TaskKind::chiral``).
CHIRAL_TASKS: frozenset[str] = frozenset(_native.CHIRAL_TASKS)


def mirror_instruction(text: str) -> str:
    """The instruction of the mirrored episode: "left" and "right" swapped (the reference's
    instructions name both hands, swapped when the other arm acts)."""
    return re.sub(r"\b(left|right)\b", lambda m: "right" if m.group(1) == "left" else "left", text)


def mirror_grid(grid: np.ndarray, saliency_channels: int) -> np.ndarray:
    """A voxel grid (C, S, S, S) reflected through the world's y = 0 plane: the crop's mirror image
    (y bounds negated and swapped) seen from the same cameras' mirror images. The y axis of the
    grid is flipped; in every occupied voxel the mean-y channel is negated and the grid-position-y
    channel becomes the flipped index's (``(S - 1 - i) / S``); empty voxels stay zero."""
    ch = _native.voxel_channels(saliency_channels)
    size = grid.shape[2]
    out = np.ascontiguousarray(grid[:, :, ::-1, :])
    occupied = out[ch["occupancy"]] > 0
    out[ch["xyz"] + 1] *= -1.0
    gy = out[ch["grid_position"] + 1]
    flipped = np.float32(size - 1) - np.rint(gy[occupied] * np.float32(size))  # the flipped index
    gy[occupied] = flipped / np.float32(size)  # as the voxeliser writes it: index / size, in f32
    return out


def mirror_bounds(bounds: np.ndarray) -> np.ndarray:
    """A crop (2, 3) reflected through the world's y = 0 plane, as ``mirror_grid``'s grid: the y
    bounds negated and swapped."""
    out = np.array(bounds, copy=True)
    out[0, 1], out[1, 1] = -bounds[1, 1], -bounds[0, 1]
    return out


#: The reflection through the world's y = 0 plane.
_MIRROR = np.diag([1.0, -1.0, 1.0])
#: A half turn about the gripper's approach axis (its z) in the gripper's frame.
_HALF_TURN_Z = np.diag([-1.0, -1.0, 1.0])


def mirror_rotation_bins(quat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The two rotation labels (bins) of a gripper pose ``quat`` reflected through the world's
    y = 0 plane (``TrainConfig.mirror_rotation`` "either"): ``M R M`` (the reflected approach and
    x axes, the finger axis reflected and negated, so a right-handed frame) and that frame turned
    180 degrees about its approach axis, which for the symmetric hand is the same grasp."""
    r = _MIRROR @ labels.quaternion_to_matrix(quat) @ _MIRROR
    return (
        labels.quaternion_to_bins(labels.matrix_to_quaternion(r)),
        labels.quaternion_to_bins(labels.matrix_to_quaternion(r @ _HALF_TURN_Z)),
    )


def mirror_low_dim(low: np.ndarray) -> np.ndarray:
    """The proprio vector (``_native.LOW_DIM_FIELDS``) with the two arms' entries swapped."""
    fields = list(_native.LOW_DIM_FIELDS)
    out = low.copy()
    for i, name in enumerate(fields):
        for a, b in (("left_", "right_"), ("right_", "left_")):
            if name.startswith(a):
                out[fields.index(b + name[len(a) :])] = low[i]
    return out


#: How far (m) an arm's first keyframe may take its hand from the start pose, its gripper unchanged,
#: and be a start-noise move (``TrainConfig.start_noise``): the experts' noise is at most ~3.4 cm
#: (xy +-2 cm diagonal, z +-1.75 cm; docs/tasks.md), every real first move goes farther.
START_NOISE_RADIUS: float = 0.05


def start_noise_keyframe(kfs: list[int], frames: dict, arm: int) -> int | None:
    """The first of ``kfs`` if it is arm ``arm``'s start-noise move: within ``START_NOISE_RADIUS``
    of the hand's pose at frame 0, the gripper as it was; else None."""
    if not kfs:
        return None
    k = kfs[0]
    tcp, grip = frames["tcp_pose"][:, arm], frames["gripper_open"][:, arm]
    near = float(np.linalg.norm(np.asarray(tcp[k, :3], np.float64) - tcp[0, :3])) <= START_NOISE_RADIUS
    return k if near and bool(np.all(grip[: k + 1] == grip[0])) else None


#: A hold keyframe needs the resting arm still (PerAct's stop speed) over this many frames before it.
HOLD_STILL_FRAMES: int = 4


def with_holds(own: list[int], other: list[int], frames: dict, arm: int) -> list[int]:
    """``own`` keyframes of arm ``arm`` with the holds the alternating protocol asks for: where the
    other arm makes two keyframes in a row (k_prev, then k) while this one rests, this arm's call
    between them stays put, recorded as a hold at k (label: its pose at k). Then the n-th entry
    is the outcome of the arm's n-th call, as the time feature (the count of entries up to a
    frame) assumes. "Rests": every joint still over the ``HOLD_STILL_FRAMES`` frames before k
    and the gripper unchanged up to k. Only before the arm's own last keyframe."""

    grip, vel = frames["gripper_open"][:, arm], frames["joint_velocities"][:, arm]
    mine = set(own)
    events = sorted(mine | set(other))
    holds = []
    for n, k in enumerate(events):
        if k in mine or k >= own[-1] or n == 0 or events[n - 1] in mine:
            continue  # own move, after the last, first of all, or right after an own move
        lo = k - HOLD_STILL_FRAMES  # the frames before k: the arm may start its own move at k
        if lo >= 0 and np.all(np.abs(vel[lo:k]) <= STOP_VELOCITY) and np.all(grip[lo : k + 1] == grip[k]):
            holds.append(int(k))
    return sorted(mine | set(holds))


def without_repeats(own: list[int], other: list[int], same) -> list[int]:
    """``own`` keyframes without those that repeat the arm's previous kept keyframe in place
    (``same(prev, k)``: their labels are equal) with no keyframe of the other arm after the
    previous one and up to ``k`` (``TrainConfig.repeats == "drop"``). A repeat with an other-arm
    keyframe in that span is a hold of the alternation (the other arm moves meanwhile, as at the
    episode's last frame) and stays; so does the first keyframe."""
    others = sorted(other)
    kept: list[int] = []
    for k in own:
        if kept:
            p = kept[-1]
            j = int(np.searchsorted(others, p, side="right"))
            between = j < len(others) and others[j] <= k
            if not between and same(p, k):
                continue
        kept.append(k)
    return kept


def without_arrivals(own: list[int], other: list[int], in_place) -> list[int]:
    """``own`` keyframes without the arrivals (``TrainConfig.arrivals == "merge"``): a keyframe ``p``
    whose next own keyframe ``k`` changes only the gripper, in place (``in_place(p, k)``: the same
    voxel and rotation bins, the gripper state differs), with no keyframe of the other arm after
    ``p`` and up to ``k``. PerAct's heuristic makes one where the arm stops at a grasp before its
    fingers close; merged, the call before goes to ``k`` (the env moves the arm, then actuates the
    gripper), as the experts' own calls do. An other-arm keyframe at ``p`` itself also keeps it (a
    hold of the alternation could land there), and so does a dropped arrival just before ``p``: then
    ``p`` is the gripper change it merged into (open, close, open in place stays two calls)."""
    others = sorted(other)
    kept: list[int] = []
    merged = False
    for n, p in enumerate(own):
        if n + 1 < len(own) and not merged:
            k = own[n + 1]
            j = int(np.searchsorted(others, p, side="left"))
            between = j < len(others) and others[j] <= k
            if not between and in_place(p, k):
                merged = True
                continue
        merged = False
        kept.append(p)
    return kept


@dataclass(frozen=True)
class Sample:
    demo: int
    frame: int  # start observation
    image: int  # row of the demo's camera arrays holding that frame
    keyframe: int  # label frame
    arm: str
    keyframe_number: int  # i: role keyframes before ``frame``
    #: The label is a hold in the stay class (``ModelConfig.stay_class``): no voxel, no pose.
    stay: bool = False


@dataclass
class _DemoData:
    name: str
    seed: int
    instruction: str
    acting_arm: str
    bounds: np.ndarray  # (2, 3) float32
    rgb: np.ndarray  # (M, 3, H, W, 3)
    depth: np.ndarray
    intrinsics: np.ndarray
    extrinsics: np.ndarray
    saliency: np.ndarray | None  # (M, 3, k, H, W) float32
    frames: dict[str, np.ndarray]
    actions: np.ndarray
    frame_rows: dict[int, int]


class KeyframeDataset(torch.utils.data.Dataset):
    """Samples of one role from a demo file; ``dataset[(index, seed)]`` gives one augmented
    sample (``seed`` None: no augmentation), as a dict of tensors."""

    def __init__(
        self,
        path: str | Path,
        role: str,
        cfg: TrainConfig,
        language: LanguageEncoder,
        saliency: SaliencySource,
        *,
        augment: bool | None = None,
    ):
        if role not in ROLES:
            raise ValueError(f"role must be one of {ROLES}, got {role!r}")
        self.path, self.role, self.cfg, self.language = Path(path), role, cfg, language
        self.augment = cfg.augment if augment is None else augment
        #: Mirror draws (``TrainConfig.mirror``) where the SE(3) augmentation would be allowed: never
        #: in a validation set (``augment=False``).
        self.augment_mirror = augment is not False
        self.size = cfg.model.voxel_size
        self.samples: list[Sample] = []
        self.skipped: list[str] = []
        #: Keyframes that are not calls (``TrainConfig.outside_crop`` or ``repeats`` "drop"), one line each.
        self.dropped: list[str] = []
        self.demos: list[_DemoData] = []
        with DemoDataset(self.path) as ds:
            if len(ds) == 0:
                raise DatasetError(f"{self.path}: the file holds no demos")
            #: How the file's keyframes were found (``bimanual.demos.keyframes.KEYFRAME_RULES``).
            self.keyframe_rule = str(ds.attrs["keyframe_rule"])
            #: Who recorded the demos: ``scripted`` or ``encoded-<voxels>`` (``bimanual_policies.encoded``).
            self.demo_expert = str(ds.attrs.get("expert", "scripted"))
            if cfg.demo_expert is not None and self.demo_expert != cfg.demo_expert:
                raise DatasetError(
                    f"{self.path}: its demos were recorded by expert {self.demo_expert!r}, and config "
                    f"{cfg.name!r} trains on demos of {cfg.demo_expert!r} "
                    "(record them with `bimanual encoded-demos`)"
                )
            task = str(ds.attrs.get("task", ""))
            if cfg.mirror and task in CHIRAL_TASKS:
                raise ValueError(
                    f"{self.path}: mirror augmentation is not for {task}: its mirror image is another task "
                    "(the lid would unscrew the other way); train it without --mirror"
                )
            for d, demo in enumerate(ds):
                self.demos.append(self._load_demo(ds, d, demo, saliency))
        if not self.samples:
            raise DatasetError(
                f"{self.path}: no {role} samples ({len(self.skipped)} skipped: {self.skipped[:3]})"
            )
        for msg in self.skipped:
            logger.warning("skipped %s", msg)
        for msg in self.dropped:
            logger.info("not a call: %s", msg)
        # Language features once per instruction (the encoder itself stays out of worker processes).
        texts = self.instructions() + (
            [mirror_instruction(t) for t in self.instructions()] if cfg.mirror else []
        )
        self._lang = {ins: language.encode(ins) for ins in texts}
        self._builder: _native.ObservationBuilder | None = None
        #: Un-augmented grids already built, per (demo, image row): the occupied voxels' flat
        #: indices and their channels (see :meth:`voxels`).
        self._grids: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}

    def __getstate__(self) -> dict:
        # For spawned data-loader workers: no encoder model, no native builder (made anew there).
        return {**self.__dict__, "language": None, "_builder": None}

    @property
    def cached_grids(self) -> int:
        """How many un-augmented grids :meth:`voxels` holds."""
        return len(self._grids)

    def voxels(self, demo: int, image: int, transform: np.ndarray | None = None) -> np.ndarray:
        """The voxel grid (C, S, S, S) float32 of a demo's stored frame (``image``: its row of
        the camera arrays), moved by ``transform`` (4, 4) first when given.

        Un-augmented grids are built once and kept as their occupied voxels (flat indices and
        channels: ~3 % of a 50^3 grid, ~0.15 MB instead of 5 MB), then written back into a
        zero grid: the same bits as a fresh build, since an empty voxel is zero in every channel.
        An un-augmented training run (the ``cpu`` config) builds each frame once instead of once
        per draw (~3-18 ms a build on 2 cores, the training loop's largest cost after the
        network), so it needs no data-loader process."""
        d = self.demos[demo]
        if transform is None and (demo, image) in self._grids:
            flat, values = self._grids[(demo, image)]
            grid = np.zeros((values.shape[0], self.size**3), np.float32)
            grid[:, flat] = values
            return grid.reshape(values.shape[0], self.size, self.size, self.size)
        if self._builder is None:
            self._builder = _native.ObservationBuilder()
        grid = self._builder.build(
            d.rgb[image],
            d.depth[image],
            d.intrinsics[image],
            d.extrinsics[image],
            d.bounds,
            self.size,
            attention=None if d.saliency is None else d.saliency[image],
            transform=transform,
        )
        if transform is None:
            c = grid.shape[0]
            flat = np.flatnonzero(grid.reshape(c, -1).any(axis=0))
            self._grids[(demo, image)] = (flat, np.ascontiguousarray(grid.reshape(c, -1)[:, flat]))
        return grid

    # -- loading -------------------------------------------------------------------------

    def _load_demo(self, ds: DemoDataset, d: int, demo, saliency: SaliencySource) -> _DemoData:
        where = f"{self.path}:{demo.name} (seed {demo.seed})"
        missing = [c for c in CAMERAS if c not in demo.obs]
        if missing:
            raise DatasetError(
                f"{where}: no camera images for {', '.join(missing)}; record with images (no --no-images)"
            )
        for cam in CAMERAS:
            for key in ("rgb", "depth", "intrinsics", "extrinsics"):
                if key not in demo.obs[cam]:
                    raise DatasetError(f"{where}: obs/{cam}/{key} is missing")
        fi = demo.obs["front"]["frame_index"]
        for cam in CAMERAS[1:]:
            if not np.array_equal(demo.obs[cam]["frame_index"], fi):
                raise DatasetError(f"{where}: cameras were captured at different frames")
        stack = {
            key: np.stack([demo.obs[c][key] for c in CAMERAS], axis=1)
            for key in ("rgb", "depth", "intrinsics", "extrinsics")
        }
        rows = {int(f): i for i, f in enumerate(fi)}
        c = np.asarray(demo.crop_centre, np.float32)
        hw = np.float32(demo.crop_half_width)
        bounds = np.stack([c - hw, c + hw])
        seg = (
            np.stack([demo.obs[cm]["segmentation"] for cm in CAMERAS], axis=1)
            if "segmentation" in demo.obs["front"]
            else None
        )
        sal = saliency.maps(ds, demo, stack["rgb"], seg)
        data = _DemoData(
            name=demo.name,
            seed=demo.seed,
            instruction=demo.instruction,
            acting_arm=demo.acting_arm,
            bounds=bounds,
            rgb=stack["rgb"],
            depth=stack["depth"],
            intrinsics=stack["intrinsics"],
            extrinsics=stack["extrinsics"],
            saliency=sal,
            frames=demo.frames,
            actions=demo.actions,
            frame_rows=rows,
        )
        arm = role_arm(self.role, demo.acting_arm)
        kfs = [int(k) for k in demo.keyframes[arm]]
        if not kfs:
            self.skipped.append(f"{where}: the {arm} arm has no keyframes")
            return data
        a = ARMS.index(arm)
        other_kfs = [int(k) for k in demo.keyframes[ARMS[1 - a]]]
        if self.cfg.start_noise == "drop":
            noise = start_noise_keyframe(kfs, demo.frames, a)
            if noise is not None:
                self.dropped.append(f"{where}: {arm} keyframe {noise} (start noise)")
                kfs = kfs[1:]
            other_noise = start_noise_keyframe(other_kfs, demo.frames, 1 - a)
            if other_noise is not None:  # not a call of the other arm either, so not one to hold for
                other_kfs = other_kfs[1:]
            if not kfs:
                self.skipped.append(f"{where}: the {arm} arm has no keyframes but its start noise")
                return data
        if self.cfg.repeats == "drop":
            kept = without_repeats(kfs, other_kfs, lambda p, k: self._same_label(data, p, k, a))
            if len(kept) < len(kfs):
                self.dropped.append(f"{where}: {arm} keyframes {sorted(set(kfs) - set(kept))} (repeats)")
            if self.cfg.hold_keyframes:  # the other arm's calls, for the holds: its repeats are none
                other_kfs = without_repeats(other_kfs, kfs, lambda p, k: self._same_label(data, p, k, 1 - a))
            kfs = kept
        arrivals: set[int] = set()
        if self.cfg.arrivals == "merge":
            kept = without_arrivals(kfs, other_kfs, lambda p, k: self._in_place(data, p, k, a))
            arrivals = set(kfs) - set(kept)
            if arrivals:
                self.dropped.append(f"{where}: {arm} keyframes {sorted(arrivals)} (arrivals)")
            if self.cfg.hold_keyframes:  # the other arm's calls, for the holds
                other_kfs = without_arrivals(other_kfs, kfs, lambda p, k: self._in_place(data, p, k, 1 - a))
            kfs = kept
        holds: set[int] = set()
        if self.cfg.hold_keyframes:
            own = set(kfs)
            kfs = with_holds(kfs, other_kfs, demo.frames, a)
            if self.cfg.stays(self.role):
                holds = set(kfs) - own
        if self.cfg.outside_crop == "drop":
            inside = [
                k
                for k in kfs
                if k in holds
                or labels.voxel_index(self.label_pose(data, k, a)[:3], bounds, self.size) is not None
            ]
            if len(inside) < len(kfs):
                out = sorted(set(kfs) - set(inside))
                self.dropped.append(f"{where}: {arm} keyframes {out} (outside the crop)")
            kfs = inside
            if not kfs:
                self.skipped.append(f"{where}: the {arm} arm has no keyframes in the crop")
                return data
        every = self.cfg.demo_augmentation_every
        # An arrival stays a start frame (its label is the gripper change it preceded).
        early = {f for f in arrivals if f < kfs[-1]}
        starts = sorted(
            {0, *kfs[:-1], *early, *range(0, kfs[-1], every)} if every > 0 else {0, *kfs[:-1], *early}
        )
        for f in starts:
            i = int(np.searchsorted(kfs, f, side="right"))  # keyframes at or before f
            k = kfs[i]
            if f not in rows:
                raise DatasetError(
                    f"{where}: frame {f} has no camera images "
                    "(the recorder captures frame 0, every 10th and every keyframe)"
                )
            if k in holds:  # a stay: no voxel, so the crop does not matter
                self.samples.append(Sample(d, f, rows[f], k, arm, i, stay=True))
                continue
            pos = self.label_pose(data, k, a)[:3]
            if labels.voxel_index(pos, bounds, self.size) is None:
                self.skipped.append(
                    f"{where}: {arm} keyframe {k} at {np.round(pos, 3).tolist()} lies outside the crop "
                    f"{np.round(bounds, 3).tolist()}"
                )
                continue
            self.samples.append(Sample(d, f, rows[f], k, arm, i))
        return data

    # -- samples -------------------------------------------------------------------------

    def __len__(self) -> int:
        return len(self.samples)

    def sample_weights(self) -> np.ndarray:
        """Probabilities (n,) that give every keyframe transition (a demo's label keyframe) the
        same total weight, however many start frames lead to it: a label reached after a long
        approach has ~15 start frames (demo augmentation), a gripper change in place only one."""
        groups: dict[tuple[int, int], int] = {}
        for s in self.samples:
            groups[(s.demo, s.keyframe)] = groups.get((s.demo, s.keyframe), 0) + 1
        w = np.array([1.0 / groups[(s.demo, s.keyframe)] for s in self.samples])
        return w / w.sum()

    def instructions(self) -> list[str]:
        return sorted({d.instruction for d in self.demos})

    def label_pose(self, demo: _DemoData, keyframe: int, a: int) -> np.ndarray:
        """(7,) the pose a label of arm ``a`` at ``keyframe`` aims at (``TrainConfig.label_pose``):
        where the hand is at the keyframe (``achieved``), or the target the expert's action of that
        step sent it to (``commanded``), which differs where the move was not reached: a hand
        pressing down on the cabinet top, a pull the drawer resists. Roles outside
        ``TrainConfig.label_pose_roles`` always get the achieved pose."""
        step = int(demo.frames["keyframe_index"][keyframe])
        role = "acting" if ARMS[a] == demo.acting_arm else "stabilizing"
        commanded = self.cfg.label_pose == "commanded" and role in self.cfg.label_pose_roles
        if commanded and step >= 0:
            return np.asarray(demo.actions[step, a * _ARM_ACTION : a * _ARM_ACTION + 7], np.float64)
        return np.asarray(demo.frames["tcp_pose"][keyframe, a], np.float64)

    def _same_label(self, demo: _DemoData, p: int, k: int, a: int) -> bool:
        """Whether arm ``a``'s labels at keyframes ``p`` and ``k`` are one: the same voxel of the
        crop, rotation bins and gripper state (a call from ``p`` to ``k`` would send it nowhere)."""
        grip = demo.frames["gripper_open"][:, a]
        return bool(grip[p]) == bool(grip[k]) and self._same_pose(demo, p, k, a)

    def _in_place(self, demo: _DemoData, p: int, k: int, a: int) -> bool:
        """Whether arm ``a``'s label at ``k`` is its label at ``p`` with the gripper changed."""
        grip = demo.frames["gripper_open"][:, a]
        return bool(grip[p]) != bool(grip[k]) and self._same_pose(demo, p, k, a)

    def _same_pose(self, demo: _DemoData, p: int, k: int, a: int) -> bool:
        """Whether arm ``a``'s label poses at ``p`` and ``k`` share the voxel and rotation bins."""
        pp, pk = self.label_pose(demo, p, a), self.label_pose(demo, k, a)
        vp = labels.voxel_index(pp[:3], demo.bounds, self.size)
        vk = labels.voxel_index(pk[:3], demo.bounds, self.size)
        return (
            vp is not None
            and vk is not None
            and np.array_equal(vp, vk)
            and np.array_equal(labels.quaternion_to_bins(pp[3:7]), labels.quaternion_to_bins(pk[3:7]))
        )

    def label(self, s: Sample) -> dict[str, np.ndarray]:
        """The un-augmented label of sample ``s``: position (3,), quaternion (4,), classes."""
        demo = self.demos[s.demo]
        a = ARMS.index(s.arm)
        pose = self.label_pose(demo, s.keyframe, a)
        step = int(demo.frames["keyframe_index"][s.keyframe])
        ignore = bool(demo.actions[step, a * _ARM_ACTION + 8] > 0.5) if step >= 0 else False
        return {
            "position": pose[:3].astype(np.float64),
            "quaternion": labels.normalise_quaternion(pose[3:7]),
            "gripper": np.int64(bool(demo.frames["gripper_open"][s.keyframe, a])),
            "collision": np.int64(ignore),
            "arm": np.int64(labels.ARM_IDS[s.arm]),
        }

    def _transform(
        self, demo: _DemoData, position: np.ndarray | None, rng: np.random.Generator
    ) -> np.ndarray | None:
        """A rigid transform that keeps ``position`` (the label) in the grid (None: any)."""
        cfg = self.cfg
        extent = demo.bounds[1].astype(np.float64) - demo.bounds[0]
        centre = demo.bounds.mean(0).astype(np.float64)
        steps = int(round(cfg.augment_yaw_max_deg / cfg.augment_yaw_step_deg))
        for _ in range(20):
            t = rng.uniform(-cfg.augment_translation, cfg.augment_translation, 3) * extent
            yaw = np.radians(cfg.augment_yaw_step_deg * rng.integers(-steps, steps + 1))
            r = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]])
            m = np.eye(4)
            m[:3, :3] = r
            m[:3, 3] = centre - r @ centre + t
            if position is None:
                return m
            if labels.voxel_index(m[:3, :3] @ position + m[:3, 3], demo.bounds, self.size) is not None:
                return m
        return None

    def augmentation(self, index: int, seed: int | None) -> np.ndarray | None:
        """The rigid transform (4, 4) of sample ``index`` drawn from ``seed`` (None: none)."""
        if not self.augment or seed is None:
            return None
        s = self.samples[index]
        position = None if s.stay else self.label(s)["position"]
        return self._transform(self.demos[s.demo], position, np.random.default_rng(seed))

    def mirrored(self, seed: int | None) -> bool:
        """Whether the draw with ``seed`` is mirrored (``TrainConfig.mirror``, for the roles of
        ``TrainConfig.mirror_roles``; None: never). Its own stream, so turning mirroring on leaves
        the SE(3) draws as they were."""
        if not self.cfg.mirror or seed is None or not self.augment_mirror:
            return False
        if self.role not in self.cfg.mirror_roles:
            return False
        return bool(np.random.default_rng(np.random.SeedSequence([seed, 0x4D495252])).random() < 0.5)

    def __getitem__(self, key: int | tuple[int, int | None]) -> dict[str, torch.Tensor]:
        index, seed = key if isinstance(key, tuple) else (key, None)
        s = self.samples[index]
        demo = self.demos[s.demo]
        lab = self.label(s)
        mirror = self.mirrored(seed)
        transform = self.augmentation(index, seed)
        position, quat = lab["position"], lab["quaternion"]
        if transform is not None:
            position = transform[:3, :3] @ position + transform[:3, 3]
            quat = labels.matrix_to_quaternion(transform[:3, :3] @ labels.quaternion_to_matrix(quat))
        if s.stay:  # class S^3; the voxel only feeds the masked heads (teacher forcing)
            vox_idx, flat = np.zeros(3, np.int64), self.size**3
        else:
            vox_idx = labels.voxel_index(position, demo.bounds, self.size)
            assert vox_idx is not None  # checked at load (no transform) or by _transform
            flat = labels.flat_voxel(vox_idx, self.size)
        offset = np.zeros(3, np.float32)  # a stay's feeds no loss
        if self.cfg.model.translation_offset and not s.stay:
            offset = labels.voxel_offset(position, vox_idx, demo.bounds, self.size)
        voxels = self.voxels(s.demo, s.image, transform)
        a_frames = demo.frames
        low = low_dim_at(
            a_frames["gripper_open"][s.frame], a_frames["finger_positions"][s.frame], s.keyframe_number
        )
        instruction, arm = demo.instruction, lab["arm"]
        rotation = labels.quaternion_to_bins(quat)
        rotation_alt = rotation
        if mirror and self.cfg.mirror_rotation == "either" and not s.stay:
            rotation, rotation_alt = mirror_rotation_bins(quat)
        if mirror:
            voxels = mirror_grid(voxels, self.cfg.saliency_channels)
            low = mirror_low_dim(low)
            instruction = mirror_instruction(instruction)
            arm = np.int64(labels.ARM_IDS[ARMS[1 - ARMS.index(s.arm)]])
            if not s.stay:
                vox_idx = vox_idx.copy()
                vox_idx[1] = self.size - 1 - vox_idx[1]
                flat = labels.flat_voxel(vox_idx, self.size)
                offset = offset * np.array([1, -1, 1], np.float32)  # y -> -y about the grid's centre
        lang, mask = self._lang[instruction]
        extra = {"stay": torch.tensor(s.stay)} if self.cfg.stays(self.role) else {}
        if self.cfg.mirror:
            extra["mirrored"] = torch.tensor(mirror)
            if self.cfg.mirror_rotation == "either":
                extra["rotation_alt"] = torch.from_numpy(rotation_alt)
        if self.cfg.model.translation_offset:  # with the crop the offset head places the points in
            extra["offset"] = torch.from_numpy(offset)
            extra["bounds"] = torch.from_numpy(
                mirror_bounds(demo.bounds) if mirror else demo.bounds.copy()
            ).float()
        return {
            **extra,
            "voxels": torch.from_numpy(voxels),
            "low_dim": torch.from_numpy(low),
            "lang": torch.from_numpy(lang),
            "lang_mask": torch.from_numpy(mask),
            "translation": torch.from_numpy(vox_idx),
            "translation_flat": torch.tensor(flat),
            "rotation": torch.from_numpy(rotation),
            "gripper": torch.tensor(lab["gripper"]),
            "collision": torch.tensor(lab["collision"]),
            "arm": torch.tensor(arm),
        }


def collate(items: list[dict[str, torch.Tensor]]) -> dict[str, torch.Tensor]:
    return {k: torch.stack([it[k] for it in items]) for k in items[0]}


def sample_seed(seed: int, step: int, rank: int, role: int, j: int) -> int:
    """The seed of the j-th sample of a step (a pure function: resume needs no loader state)."""
    return int(np.random.SeedSequence([seed, step, rank, role, j]).generate_state(1)[0])


def batch_keys(
    n: int, batch: int, seed: int, step: int, rank: int, role: int, weights: np.ndarray | None = None
) -> list[tuple[int, int]]:
    """(sample index, augmentation seed) of each item of a step's batch; samples drawn uniformly,
    or with probabilities ``weights`` (n,)."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, step, rank, role, 1 << 20]))
    if weights is None:
        idx = rng.integers(0, n, batch)
    else:
        if weights.shape != (n,):
            raise ValueError(f"weights must have shape ({n},), got {weights.shape}")
        idx = rng.choice(n, batch, p=weights)
    return [(int(i), sample_seed(seed, step, rank, role, j)) for j, i in enumerate(idx)]
