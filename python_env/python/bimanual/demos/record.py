"""Recording demonstrations: run a policy (the task's scripted expert) in the env and
record every control frame with the simulator's frame recorder.

* :func:`run_episode` is the one loop shared by recording and replay: reset with the
  seed, switch the frame recorder on, snapshot the start state as frame 0, then step
  the keyframe actions (each rounded to float32, the dtype stored) and collect frames.
* :func:`record_episode` turns that into a :class:`~bimanual.demos.dataset.Demo`
  (with per-arm keyframes).
* :func:`record_dataset` records a whole dataset with retries (a failed expert episode
  is retried with the next seed), resuming an existing output file.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from bimanual import _native
from bimanual.demos.dataset import (
    ACTION_DIM,
    ARMS,
    FRAME_FIELDS,
    REPORT_FIELDS,
    DatasetError,
    DatasetWriter,
    Demo,
)
from bimanual.demos.keyframes import KEYFRAME_RULES, demo_keyframes, observation_frames, stop_buffers
from bimanual.envs import CAMERAS as CAMERA_NAMES
from bimanual.envs import MAX_EPISODE_STEPS, TASKS

#: Physics steps between recorded frames: 240 Hz / 12 = 20 Hz, RLBench's control rate.
DEFAULT_RECORD_EVERY: int = 12
#: Consecutive failed expert episodes after which :func:`record_dataset` gives up.
MAX_CONSECUTIVE_FAILURES: int = 10
#: Demos appended between two commits of the output file (and at the end, always).
DEFAULT_COMMIT_EVERY: int = 10

#: A policy maps the env to its next keyframe action (18,), or None when it is done.
Policy = Callable[[gym.Env], "np.ndarray | None"]


class DemoRecordingError(RuntimeError):
    """Recording a dataset failed (the expert failed too often, or there is no expert)."""


def task_name(task: str) -> str:
    """Normalises a task name or gymnasium id to the task name (``open_jar``)."""
    if task in TASKS:
        return task
    for name, env_id in TASKS.items():
        if env_id == task:
            return name
    raise ValueError(f"unknown task {task!r}; valid tasks: {', '.join(TASKS)}")


#: Env kwargs of recording runs unless the caller overrides them.
DEFAULT_ENV_KWARGS: dict[str, Any] = {"obs_mode": "state"}


def make_env(task: str, env_kwargs: Mapping[str, Any] | None = None) -> gym.Env:
    """``gymnasium.make`` of the task's env with ``env_kwargs`` (default ``obs_mode="state"``:
    recording needs no voxel observation, and the cameras are recorded separately)."""
    return gym.make(TASKS[task_name(task)], **{**DEFAULT_ENV_KWARGS, **dict(env_kwargs or {})})


def expert_policy(env: gym.Env) -> np.ndarray | None:
    """The task's scripted expert (``env.unwrapped.expert_action()``)."""
    return env.unwrapped.expert_action()


def action_sequence_policy(actions: Sequence[np.ndarray] | np.ndarray) -> Policy:
    """A policy that plays back ``actions`` in order, then returns None."""
    it: Iterator[np.ndarray] = iter(list(np.asarray(actions)))

    def policy(env: gym.Env) -> np.ndarray | None:
        return next(it, None)

    return policy


# -- frames --------------------------------------------------------------------------------


def canonical_frames(raw: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """The recorder's frames in the stored dtypes/shapes (lossless casts only)."""
    missing = [k for k in FRAME_FIELDS if k not in raw]
    if missing:
        raise ValueError(f"Sim.take_frames() lacks the field(s) {missing}")
    t = int(np.shape(raw["time"])[0])
    out: dict[str, np.ndarray] = {}
    for key, (dtype, tail) in FRAME_FIELDS.items():
        arr = np.asarray(raw[key])
        if arr.size != t * int(np.prod(tail, dtype=np.int64)):
            raise ValueError(f"Sim.take_frames()['{key}'] has shape {arr.shape}, expected {(t, *tail)}")
        arr = arr.reshape((t, *tail))
        if arr.dtype != dtype:
            cast = arr.astype(dtype)
            if not np.array_equal(cast.astype(arr.dtype), arr, equal_nan=arr.dtype.kind == "f"):
                raise ValueError(
                    f"Sim.take_frames()['{key}'] has dtype {arr.dtype}, "
                    f"which does not convert losslessly to {dtype}"
                )
            arr = cast
        out[key] = np.ascontiguousarray(arr)
    return out


def concat_frames(chunks: Sequence[Mapping[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """Concatenates frame chunks along time."""
    if not chunks:
        return {k: np.zeros((0, *tail), dtype=dtype) for k, (dtype, tail) in FRAME_FIELDS.items()}
    return {k: np.concatenate([c[k] for c in chunks], axis=0) for k in FRAME_FIELDS}


def reports_to_columns(reports: Sequence[Mapping[str, Any]]) -> dict[str, np.ndarray]:
    """Per-step reports (``info`` of ``env.step``) as the stored columns (K,)."""
    cols: dict[str, list[Any]] = {k: [] for k in REPORT_FIELDS}
    for r in reports:
        for arm in ARMS:
            move = r["move"][arm]
            cols[f"{arm}/outcome"].append(str(move["outcome"]))
            cols[f"{arm}/detail"].append(str(move.get("detail") or ""))
            cols[f"{arm}/position_error"].append(float(move["position_error"]))
            cols[f"{arm}/rotation_error"].append(float(move["rotation_error"]))
        cols["failure"].append(str(r.get("failure") or ""))
        cols["invalid_action"].append(str(r.get("invalid_action") or ""))
        cols["physics_steps"].append(int(r["physics_steps"]))
        cols["success"].append(bool(r["success"]))
    out: dict[str, np.ndarray] = {}
    for key, kind in REPORT_FIELDS.items():
        if isinstance(kind, str):
            out[key] = np.asarray(cols[key], dtype=object).reshape(-1)
        else:
            out[key] = np.asarray(cols[key], dtype=kind).reshape(-1)
    return out


@dataclass
class EpisodeRun:
    """What :func:`run_episode` returns."""

    frames: dict[str, np.ndarray]
    actions: np.ndarray
    reports: dict[str, np.ndarray]
    success: bool
    terminated: bool
    truncated: bool
    failure_reason: str
    info: dict[str, Any] = field(default_factory=dict)
    obs: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    #: VoxAct-B's voxel crop of the episode, fixed at reset: centre (3,) and half-width (m).
    crop_centre: list[float] = field(default_factory=list)
    crop_half_width: float = 0.0


def run_episode(
    env: gym.Env,
    seed: int,
    policy: Policy,
    *,
    record_every: int = DEFAULT_RECORD_EVERY,
    acting_arm: str | None = None,
    max_steps: int = MAX_EPISODE_STEPS,
    capture: Sequence[int] | None = None,
) -> EpisodeRun:
    """Resets to ``seed`` and steps ``policy``'s actions while recording frames.

    Frame 0 is the state right after the reset (``keyframe_index`` -1) unless the
    recorder already delivers a frame at that time; the recorder then adds a frame every
    ``record_every`` physics steps. Every action is rounded to float32 before it is sent,
    so the stored actions are exactly the ones executed.

    ``capture``: demo frame indices whose three camera images are rendered during the run
    (frame 0 right after the reset, frame f >= 1 when the recorder records it), returned
    in ``EpisodeRun.obs`` in the dataset's ``obs/<camera>`` layout.
    """
    sim = env.unwrapped.sim
    if record_every <= 0:
        raise ValueError(f"record_every must be > 0, got {record_every}")
    options = {"acting_arm": acting_arm} if acting_arm else None
    _, info = env.reset(seed=int(seed), options=options)
    # The crop the env's voxel observation uses this episode (from the reset's front image).
    crop_centre, crop_half_width = sim.crop()
    sim.set_record_every(int(record_every))
    try:
        sim.take_frames()  # whatever the recorder held before this episode
        start = canonical_frames(sim.current_frame())
        first_images = None
        if capture is not None:
            wanted = sorted({int(f) for f in capture})
            # The recorder's ordinal o is demo frame o + 1 (frame 0 is the reset snapshot).
            sim.set_capture_frames([f - 1 for f in wanted if f > 0])
            sim.take_captures()
            if wanted and wanted[0] == 0:
                first_images = sim.render_cameras()
        chunks: list[dict[str, np.ndarray]] = []
        actions: list[np.ndarray] = []
        reports: list[dict[str, Any]] = []
        terminated = truncated = False
        ended_by_policy = False
        for _ in range(max_steps):
            a = policy(env)
            if a is None:
                ended_by_policy = True
                break
            a32 = np.asarray(a, dtype=np.float32)
            if a32.shape != (ACTION_DIM,):
                raise ValueError(f"policy returned an action of shape {a32.shape}, expected (18,)")
            _, _, terminated, truncated, info = env.step(a32)
            actions.append(a32)
            reports.append({**info, "success": bool(sim.success)})
            chunks.append(canonical_frames(sim.take_frames()))
            if terminated or truncated:
                break
    finally:
        sim.set_record_every(0)
    recorded = concat_frames(chunks)
    if recorded["time"].size == 0 or recorded["time"][0] > start["time"][0]:
        recorded = concat_frames([start, recorded])
    obs = _captured_obs(sim, first_images) if capture is not None else {}
    success = bool(sim.success)
    reason = ""
    if not success:
        last = reports[-1] if reports else {}
        if last.get("invalid_action"):
            reason = f"invalid action: {last['invalid_action']}"
        elif last.get("failure"):
            reason = f"failure: {last['failure']}"
        elif not reports:
            reason = "the policy gave no action"
        elif ended_by_policy:
            reason = f"the policy stopped after {len(reports)} steps without success"
        else:
            reason = f"not solved within {len(reports)} steps"
    return EpisodeRun(
        frames=recorded,
        actions=np.asarray(actions, dtype=np.float32).reshape(-1, ACTION_DIM),
        reports=reports_to_columns(reports),
        success=success,
        terminated=bool(terminated),
        truncated=bool(truncated),
        failure_reason=reason,
        info=dict(info),
        obs=obs,
        crop_centre=[float(v) for v in crop_centre],
        crop_half_width=float(crop_half_width),
    )


def _captured_obs(sim: Any, first: dict[str, np.ndarray] | None) -> dict[str, dict[str, np.ndarray]]:
    """The captured camera images as ``{camera: {frame_index, rgb, depth, segmentation,
    intrinsics, extrinsics}}``."""
    caps = sim.take_captures()
    frame = caps["frame"].astype(np.int32) + 1
    parts = {key: caps[key] for key in ("rgb", "depth", "segmentation", "intrinsics", "extrinsics")}
    if first is not None:
        frame = np.r_[np.int32(0), frame].astype(np.int32)
        parts = {key: np.concatenate([first[key][None], parts[key]]) for key in parts}
    return {
        name: {"frame_index": frame, **{key: np.ascontiguousarray(v[:, c]) for key, v in parts.items()}}
        for c, name in enumerate(CAMERA_NAMES)
    }


def record_episode(
    env: gym.Env,
    seed: int,
    *,
    policy: Policy = expert_policy,
    record_every: int = DEFAULT_RECORD_EVERY,
    acting_arm: str | None = None,
    env_kwargs: Mapping[str, Any] | None = None,
    images: bool = True,
    keyframe_rule: str = "peract",
) -> Demo:
    """Runs one episode and returns it as a :class:`Demo` (successful or not).

    ``acting_arm`` None keeps the env's default (derived from the seed); an explicit arm
    is stored (``acting_arm_option``) so that replay resets the same way. With ``images``
    the three cameras are stored at frame 0, every 10th frame and every keyframe.
    ``keyframe_rule``: one of ``keyframes.KEYFRAME_RULES`` (stored as the demo's ``keyframe_rule``).
    """
    if keyframe_rule not in KEYFRAME_RULES:
        raise ValueError(f"keyframe_rule must be one of {KEYFRAME_RULES}, got {keyframe_rule!r}")
    run = run_episode(env, seed, policy, record_every=record_every, acting_arm=acting_arm)
    sim = env.unwrapped.sim
    acting = str(sim.acting_arm)
    kf = demo_keyframes(keyframe_rule, run.frames, run.actions, run.reports, acting)
    obs: dict[str, dict[str, np.ndarray]] = {}
    if images and run.success:
        # Which frames need images is known only afterwards (keyframes); the simulator is
        # deterministic, so the episode is run again with those frames captured, and the
        # second run must reproduce the first bit for bit.
        wanted = observation_frames(int(run.frames["time"].shape[0]), kf.values())
        again = run_episode(
            env,
            seed,
            action_sequence_policy(run.actions),
            record_every=record_every,
            acting_arm=acting_arm,
            capture=wanted,
        )
        for key, value in run.frames.items():
            if not np.array_equal(value, again.frames[key]):
                raise DemoRecordingError(f"seed {seed}: the capture run diverged from the recording ({key})")
        obs = again.obs
    task = str(sim.task)
    return Demo(
        task=task,
        env_id=TASKS[task],
        seed=int(seed),
        acting_arm=acting,
        instruction=str(sim.instruction),
        success=run.success,
        frames=run.frames,
        actions=run.actions,
        reports=run.reports,
        keyframes=kf,
        variation=str(sim.variation),
        env_kwargs=dict(env_kwargs or {}),
        record_every=int(record_every),
        segment_names=list(sim.segment_names()) if hasattr(sim, "segment_names") else [],
        obs=obs,
        crop_centre=run.crop_centre,
        crop_half_width=run.crop_half_width,
        extra_attrs={
            "acting_arm_option": acting_arm or "",
            "failure_reason": run.failure_reason,
            "terminated": run.terminated,
            "truncated": run.truncated,
            "keyframe_rule": keyframe_rule,
            "stop_buffers": stop_buffers(acting),
            "physics_dt": float(_native.PHYSICS_DT),
        },
    )


# -- datasets ------------------------------------------------------------------------------


@dataclass
class RecordSummary:
    """The outcome of :func:`record_dataset`."""

    out: Path
    task: str
    requested: int
    existing: int
    recorded: int
    failed: int
    failed_seeds: list[int]
    next_seed: int
    elapsed_s: float

    @property
    def total(self) -> int:
        """Demos in the file now."""
        return self.existing + self.recorded

    def line(self) -> str:
        """One summary line."""
        return (
            f"{self.total}/{self.requested} {self.task} demos in {self.out} "
            f"({self.recorded} new, {self.existing} existing); "
            f"{self.failed} failed expert episode(s) retried with the next seed; "
            f"next seed {self.next_seed}; {self.elapsed_s:.1f} s"
        )


#: Makes one episode for a seed (the default runs the expert in the env).
EpisodeFn = Callable[[int], Demo]


def record_dataset(
    out: str | os.PathLike[str],
    task: str,
    episodes: int,
    seed: int = 0,
    *,
    env_kwargs: Mapping[str, Any] | None = None,
    record_every: int = DEFAULT_RECORD_EVERY,
    policy: Policy = expert_policy,
    accept: Callable[[Demo], bool] | None = None,
    max_consecutive_failures: int = MAX_CONSECUTIVE_FAILURES,
    commit_every: int = DEFAULT_COMMIT_EVERY,
    progress: bool = True,
    episode_fn: EpisodeFn | None = None,
    images: bool = True,
    shard: tuple[int, int] | None = None,
    keyframe_rule: str = "peract",
    expert: str = "scripted",
) -> RecordSummary:
    """Records ``episodes`` successful demos of ``task`` into ``out`` (HDF5).

    ``shard=(i, n)`` records shard ``i`` of ``n`` of that dataset, so that ``n`` machines
    split the work: its seeds are ``seed + i``, ``seed + i + n``, ... (a failed seed is
    retried with the shard's next one) and it holds its share of the ``episodes``
    (``episodes // n``, one more for the first ``episodes % n`` shards); ``bimanual merge``
    joins the shards.

    Seeds run from ``seed`` upwards; a failed episode (``accept`` false, by default
    "not successful") is counted and retried with the next seed, and after
    ``max_consecutive_failures`` failures in a row :class:`DemoRecordingError` is raised
    (the demos recorded until then are kept). An existing ``out`` made with the same task,
    env kwargs, start seed and ``record_every`` is resumed: only the missing demos are
    recorded, continuing from the seed after the last one tried. The file is committed
    atomically every ``commit_every`` demos and at the end.

    ``keyframe_rule`` (``keyframes.KEYFRAME_RULES``) is the file's ``keyframe_rule``; a file
    recorded with another rule is not resumed (an error says so).

    ``expert`` names what ``policy`` is when it is not the scripted expert itself (for example
    ``encoded-50``: the expert's targets through a learner's action encoding); it is the file's
    ``expert`` attribute (absent: ``scripted``), and a file recorded by another is not resumed.

    ``episode_fn(seed) -> Demo`` replaces the env + ``policy`` recording (for tests).
    """
    from tqdm import tqdm

    name = task_name(task)
    if episodes < 0:
        raise ValueError(f"episodes must be >= 0, got {episodes}")
    if max_consecutive_failures < 1:
        raise ValueError("max_consecutive_failures must be >= 1")
    if commit_every < 1:
        raise ValueError("commit_every must be >= 1")
    if keyframe_rule not in KEYFRAME_RULES:
        raise ValueError(f"keyframe_rule must be one of {KEYFRAME_RULES}, got {keyframe_rule!r}")
    index, count = shard if shard is not None else (0, 1)
    if not (isinstance(index, int) and isinstance(count, int) and count >= 1 and 0 <= index < count):
        raise ValueError(f"shard must be (i, n) with 0 <= i < n, got {shard!r}")
    episodes = episodes // count + (1 if index < episodes % count else 0)
    stride = count
    kwargs = {**DEFAULT_ENV_KWARGS, **dict(env_kwargs or {})}
    accept = accept or (lambda d: d.success)
    env: gym.Env | None = None
    if episode_fn is None:
        env = make_env(name, kwargs)

        def episode_fn(s: int) -> Demo:
            assert env is not None
            return record_episode(
                env,
                s,
                policy=policy,
                record_every=record_every,
                env_kwargs=kwargs,
                images=images,
                keyframe_rule=keyframe_rule,
            )

    attrs = {
        "task": name,
        "env_id": TASKS[name],
        "env_kwargs": kwargs,
        "start_seed": int(seed),
        "record_every": int(record_every),
        "keyframe_rule": keyframe_rule,
        **({"expert": expert} if expert != "scripted" else {}),
        **({"shard": f"{index}/{count}"} if shard is not None else {}),
        "next_seed": int(seed) + index,
        "failed_attempts": 0,
        "failed_seeds": [],
    }
    t0 = time.perf_counter()
    writer = DatasetWriter(
        out,
        attrs=attrs,
        match=("task", "env_id", "env_kwargs", "start_seed", "record_every", "keyframe_rule")
        + (("shard",) if shard is not None else ()),
    )
    failed_seeds: list[int] = []
    try:
        with writer:
            existing = writer.num_demos
            prev = writer.existing_attrs
            had = str(prev.get("expert", "scripted")) if prev else expert
            if had != expert:
                raise DatasetError(
                    f"{out}: cannot append, its demos were recorded by expert={had!r} but this run's "
                    f"expert is {expert!r}; use another output file"
                )
            next_seed = int(prev.get("next_seed", seed + index)) if prev else int(seed) + index
            prior_failed = int(prev.get("failed_attempts", 0)) if prev else 0
            prior_seeds = json.loads(prev.get("failed_seeds", "[]")) if prev else []
            consecutive = 0
            bar = tqdm(
                total=episodes,
                initial=min(existing, episodes),
                desc=f"{name} demos",
                unit="demo",
                disable=not progress,
                dynamic_ncols=True,
            )
            with bar:
                if existing >= episodes:
                    bar.write(f"{out} already holds {existing} demos (>= {episodes}); nothing to do")
                while writer.num_demos < episodes:
                    s = next_seed
                    next_seed += stride
                    demo = episode_fn(s)
                    if accept(demo):
                        consecutive = 0
                        demo_name = writer.append(demo)
                        writer.set_attrs(next_seed=next_seed)
                        bar.update(1)
                        bar.write(
                            f"{demo_name}: seed {s}, {demo.acting_arm} arm acting: "
                            f"{'success' if demo.success else 'accepted (not successful)'} "
                            f"({demo.num_steps} steps, {demo.num_frames} frames, keyframes "
                            f"{len(demo.keyframes['left'])} left / "
                            f"{len(demo.keyframes['right'])} right)"
                        )
                        if writer.pending_demos >= commit_every:
                            writer.commit()
                    else:
                        consecutive += 1
                        failed_seeds.append(s)
                        writer.set_attrs(
                            next_seed=next_seed,
                            failed_attempts=prior_failed + len(failed_seeds),
                            failed_seeds=[*prior_seeds, *failed_seeds],
                        )
                        reason = demo.extra_attrs.get("failure_reason") or "not successful"
                        if demo.num_steps == 0 and env is not None and policy is expert_policy:
                            raise DemoRecordingError(
                                f"the {name} expert gave no action for seed {s} "
                                "(Sim.expert_action() returned None at the first step): "
                                "is the task's expert implemented?"
                            )
                        bar.write(
                            f"seed {s}, {demo.acting_arm} arm acting: FAILED ({reason}); "
                            f"retrying with seed {next_seed}"
                        )
                        if consecutive >= max_consecutive_failures:
                            raise DemoRecordingError(
                                f"the {name} expert failed {consecutive} consecutive episodes "
                                f"(seeds {s - consecutive + 1}..{s}; last: {reason}); "
                                f"{writer.num_demos} demos are in {out}, rerun to resume or "
                                "raise --max-consecutive-failures"
                            )
                        bar.set_postfix(failed=len(failed_seeds))
    finally:
        if env is not None:
            env.close()
    return RecordSummary(
        out=Path(out),
        task=name,
        requested=episodes,
        existing=existing,
        recorded=writer.num_demos - existing,
        failed=len(failed_seeds),
        failed_seeds=failed_seeds,
        next_seed=next_seed,
        elapsed_s=time.perf_counter() - t0,
    )


def parse_shard(text: str) -> tuple[int, int]:
    """``"I/N"`` -> (I, N), checked."""
    try:
        i, n = (int(v) for v in text.split("/"))
    except ValueError:
        raise ValueError(f"--shard takes I/N (e.g. 0/4), got {text!r}") from None
    if not (n >= 1 and 0 <= i < n):
        raise ValueError(f"--shard I/N needs 0 <= I < N, got {text!r}")
    return i, n


def demos_command(args: Any, policy: Policy = expert_policy, expert: str = "scripted") -> int:
    """``bimanual demos``: the CLI entry (argparse namespace in, exit status out). ``policy`` and
    ``expert`` as ``record_dataset``'s (another package's command that records another way)."""
    try:
        summary = record_dataset(
            args.out,
            args.task,
            args.episodes,
            args.seed,
            record_every=args.record_every,
            max_consecutive_failures=args.max_consecutive_failures,
            commit_every=args.commit_every,
            progress=not args.no_progress,
            images=not getattr(args, "no_images", False),
            shard=parse_shard(args.shard) if getattr(args, "shard", None) else None,
            keyframe_rule=getattr(args, "keyframes", "peract"),
            policy=policy,
            expert=expert,
        )
    except (DemoRecordingError, DatasetError, ValueError) as e:
        print(f"error: {e}")
        return 1
    print(summary.line())
    return 0
