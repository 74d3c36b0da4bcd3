"""Evaluation of a trained run with the reference protocol (VoxAct-B).

``episodes`` episodes (25), the first half left-acting (0-11 of 25) and the rest right-acting;
at most 25 env steps per episode shared by both arms, the stabilizing network moving its arm on
even steps and the acting network on odd ones (the other arm holds its pose). A failed move
(unreachable pose, failed plan, invalid action) ends the episode as a failure. Episode ``e`` of
``--seed S`` resets the env with seed ``S * 1_000_000 + e``, so test episodes never coincide with
demo seeds (which count up from small numbers). Episodes run in worker processes; each is a pure
function of its seed and the checkpoint, so the result does not depend on the number of workers.

Output: the success rate with its 95 % Wilson interval, ``episodes.jsonl`` (one line per episode:
seed, arm, steps, outcome, failure reason, and a per-step trace of each arm's target and move
outcome), ``summary.json``, and with ``video`` one MP4 of the
front camera per episode.

``expert_steps=K`` (``--expert-steps``) is a diagnostic, not the protocol: the scripted expert takes
the first K env steps of every episode and the policy the rest, which says whether the policy
fails at the start or later. Its summary records ``expert_steps``.
"""

from __future__ import annotations

import json
import math
import multiprocessing
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

SEED_STRIDE = 1_000_000


def wilson_interval(successes: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """95 % Wilson score interval of a binomial proportion."""
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return max(0.0, c - h), min(1.0, c + h)


def episode_arm(e: int, episodes: int) -> str:
    """The reference split: episodes 0 .. n//2 - 1 left-acting, the rest right-acting."""
    return "left" if e < episodes // 2 else "right"


@dataclass
class EpisodeResult:
    episode: int
    seed: int
    acting_arm: str
    steps: int
    success: bool
    outcome: str  # success | failure | timeout
    failure_reason: str
    wall_s: float
    #: Per env step and arm: the action's target (xyz, quaternion xyzw), gripper open and
    #: ignore_collisions, and the move's outcome (``reached``, ``already_there``, ...).
    trace: list[dict[str, Any]] = field(default_factory=list)


_WORKER: dict[str, Any] = {}


def _env_kwargs(cfg) -> dict[str, Any]:
    kw: dict[str, Any] = {"voxel_size": cfg.model.voxel_size, "attention_heads": ()}
    if cfg.saliency == "dinov2":
        kw.update(
            attention_heads=tuple(cfg.attention_heads),
            dinov2=cfg.dinov2,
            attention_input_size=cfg.attention_input_size,
            attention_precision=cfg.attention_precision,
        )
    return kw


#: ``evaluate(EXPERT, ...)``: the task's scripted expert, driven through the same loop.
EXPERT = "expert"
#: ``evaluate(EXPERT_QUANTIZED, ...)``: the expert with each moving arm's target put through the
#: policies' action encoding (the centre of its voxel of the episode's 50^3 crop, rotation to the
#: nearest 5-degree Euler bins). A perfect classifier can score no more: the discretisation's ceiling.
EXPERT_QUANTIZED = "expert-quantized"
EXPERTS = (EXPERT, EXPERT_QUANTIZED)


class ExpertPolicy:
    """The scripted expert behind the policy interface (``reset(env)``, ``act(obs, info)``), so
    the evaluation loop that scores a trained run scores the expert the same way. Its actions are
    ``env.unwrapped.expert_action()``; when the expert has no further step it holds both arms."""

    saliency = "none"

    def __init__(self, quantize_voxels: int | None = None) -> None:
        self._env = None
        self._sim = None
        self.quantize_voxels = quantize_voxels

    def reset(self, env) -> None:
        self._env = env.unwrapped
        self._sim = self._env.sim

    def act(self, obs: dict[str, np.ndarray], info: dict[str, Any]) -> np.ndarray:
        if self._sim is None:
            raise RuntimeError("ExpertPolicy.act before reset(env)")
        from bimanual.demos.dataset import ARMS

        a = self._env.expert_action()
        if a is not None:
            if self.quantize_voxels is None:
                return a
            from bimanual_policies.encoded import quantize_action

            return quantize_action(a, info, int(self.quantize_voxels))

        hold = []
        for arm in ARMS:
            hold.extend(
                [*np.asarray(info["ee_pose"][arm], np.float32), float(self._sim.gripper_open(arm)), 0.0]
            )
        return np.asarray(hold, np.float32)


def _load(
    run: str,
    steps: dict[str, int | None],
    hold: str | None = None,
    decode: str | None = None,
    idle_limit: int | None = None,
    hold_tolerance: int = 0,
):
    """The policy and the env kwargs it needs (a run folder, ``EXPERT`` or ``EXPERT_QUANTIZED``)."""
    if run == EXPERT:
        return ExpertPolicy(), {"obs_mode": "state"}
    if run == EXPERT_QUANTIZED:
        from bimanual_policies.config import CONFIGS

        size = CONFIGS["cpu"].model.voxel_size
        return ExpertPolicy(quantize_voxels=size), {"attention_heads": (), "voxel_size": size}
    from bimanual_policies.policy import DECODE_DEFAULT, HOLD_DEFAULT, BimanualPolicy

    policy = BimanualPolicy.load(
        run,
        acting_step=steps["acting"],
        stabilizing_step=steps["stabilizing"],
        hold=hold or HOLD_DEFAULT,
        decode=decode or DECODE_DEFAULT,
        idle_limit=idle_limit,
        hold_tolerance=hold_tolerance,
    )
    return policy, _env_kwargs(policy.cfg)


def _init(
    run: str,
    steps: dict[str, int | None],
    task: str,
    video: bool,
    expert_steps: int = 0,
    hold: str | None = None,
    decode: str | None = None,
    idle_limit: int | None = None,
    hold_tolerance: int = 0,
) -> None:
    import gymnasium as gym
    import torch

    import bimanual  # noqa: F401  (registers the envs)
    from bimanual.envs import TASKS

    torch.set_num_threads(1)
    policy, kw = _load(run, steps, hold, decode, idle_limit, hold_tolerance)
    env = gym.make(TASKS.get(task, task), render_mode="rgb_array" if video else None, **kw)
    _WORKER.update(policy=policy, env=env, video=video, expert_steps=expert_steps)


def _oracle_voxels(env, info: dict[str, Any], size: int) -> np.ndarray:
    """The oracle saliency observation: the env's grid with the ground-truth task-object mask in
    the saliency channel, built by the same observation builder as training."""
    from bimanual import _native
    from bimanual_policies.saliency import task_object_mask

    sim = env.unwrapped.sim
    im = sim.render_cameras()
    mask = task_object_mask(im["segmentation"], sim.segment_names())
    return _native.ObservationBuilder().build(
        im["rgb"],
        im["depth"],
        im["intrinsics"],
        im["extrinsics"],
        np.asarray(info["voxel_bounds"]),
        size,
        attention=np.ascontiguousarray(mask),
    )


def _trace_step(
    action: np.ndarray, info: dict[str, Any], objects: dict[str, Any] | None = None
) -> dict[str, Any]:
    """One step of an episode's trace: what each arm was sent, what its move did and what it holds
    after it, and where the scene's objects are after the step (``objects``: name -> world pose;
    their positions, in m, go in the row's ``objects``), so a failed episode's stage can be read
    from the trace: whether an item was grasped, lifted, carried, how far a drawer opened."""
    from bimanual import _native

    n = int(_native.ARM_ACTION_DIM)
    row: dict[str, Any] = {}
    outcomes = info.get("outcome") or {}
    held = info.get("held_objects") or {}
    for a, arm in enumerate(_native.ARMS):
        part = np.asarray(action[a * n : (a + 1) * n], dtype=np.float64)
        row[arm] = {
            "target": [round(float(v), 4) for v in part[:7]],
            "gripper_open": bool(part[7] > 0.5),
            "ignore_collisions": bool(part[8] > 0.5),
            "outcome": str(outcomes.get(arm, "")),
            "held": held.get(arm),
        }
    if objects is not None:
        row["objects"] = {name: [round(float(v), 4) for v in pose[:3]] for name, pose in objects.items()}
    return row


def _run_episode(args: tuple[int, int, str, str | None]) -> tuple[EpisodeResult, list[np.ndarray]]:
    e, seed, arm, video_dir = args
    policy, env = _WORKER["policy"], _WORKER["env"]
    expert_steps = int(_WORKER.get("expert_steps", 0))
    t0 = time.perf_counter()
    obs, info = env.reset(seed=seed, options={"acting_arm": arm})
    policy.reset(env)
    frames = [env.render()] if video_dir else []
    steps, outcome, reason = 0, "timeout", ""
    trace: list[dict[str, Any]] = []
    while True:
        if policy.saliency == "oracle":
            obs = {**obs, "voxels": _oracle_voxels(env, info, policy.cfg.model.voxel_size)}
        action = env.unwrapped.expert_action() if steps < expert_steps else None
        if action is None:
            action = policy.act(obs, info)
        obs, _, terminated, truncated, info = env.step(action)
        steps += 1
        trace.append(_trace_step(action, info, env.unwrapped.sim.object_poses()))
        if video_dir:
            frames.append(env.render())
        if info["success"]:
            outcome = "success"
            break
        if terminated:
            outcome = "failure"
            reason = str(info.get("invalid_action") or info.get("failure") or "terminated")
            break
        if truncated:
            reason = f"not solved within {steps} steps"
            break
    wall = time.perf_counter() - t0
    res = EpisodeResult(e, seed, arm, steps, outcome == "success", outcome, reason, wall, trace)
    return res, frames


def episode_frames(run: str | Path, task: str, *, seed: int = 88, episode: int = 0, episodes: int = 25):
    """Test episode ``episode`` of ``evaluate(run, task, seed=seed, episodes=episodes)`` run in this
    process: its result and the front camera's frames (reset, then one per step)."""
    steps = ckpt_steps(run)
    _init(str(run), steps, task, True)
    try:
        return _run_episode((episode, seed * SEED_STRIDE + episode, episode_arm(episode, episodes), "frames"))
    finally:
        _WORKER.pop("env").close()
        _WORKER.clear()


def ckpt_steps(run: str | Path) -> dict[str, int | None]:
    from bimanual_policies.ensemble import members

    if str(run) in EXPERTS or members(run) is not None:  # an ensemble loads its members' own
        return {"acting": None, "stabilizing": None}
    from bimanual_policies import checkpoint as ckpt

    return dict(ckpt.default_steps(Path(run)))


def evaluate(
    run: str | Path,
    task: str,
    *,
    episodes: int = 25,
    seed: int = 88,
    workers: int = 1,
    video: bool = False,
    out: str | Path | None = None,
    step: int | None = None,
    acting_step: int | None = None,
    stabilizing_step: int | None = None,
    progress: bool = True,
    expert_steps: int = 0,
    hold: str | None = None,
    decode: str | None = None,
    idle_limit: int | None = None,
    hold_tolerance: int = 0,
) -> dict[str, Any]:
    """``hold``: what the arm that does not move is sent (``policy.HOLD_RULES``; default
    ``policy.HOLD_DEFAULT``); ``decode``: where in the arg-max voxel a move goes
    (``policy.DECODE_RULES``); ``idle_limit``: after how many steps with both arms held a
    predicted stay moves instead (``policy.IDLE_LIMIT_DEFAULT``); ``hold_tolerance``: how many
    voxels from its own a prediction may be and still hold (``policy.HOLD_TOLERANCE_DEFAULT``);
    all recorded in the summary."""
    from bimanual_policies import checkpoint as ckpt
    from bimanual_policies.config import TrainConfig
    from bimanual_policies.ensemble import member_steps, members
    from bimanual_policies.policy import (
        DECODE_DEFAULT,
        DECODE_RULES,
        HOLD_DEFAULT,
        HOLD_RULES,
        check_hold_tolerance,
        check_idle_limit,
    )

    hold, decode = hold or HOLD_DEFAULT, decode or DECODE_DEFAULT
    if hold not in HOLD_RULES:
        raise ValueError(f"hold must be one of {HOLD_RULES}, got {hold!r}")
    if decode not in DECODE_RULES:
        raise ValueError(f"decode must be one of {DECODE_RULES}, got {decode!r}")
    idle_limit = check_idle_limit(idle_limit)
    hold_tolerance = check_hold_tolerance(hold_tolerance)

    if expert_steps < 0:
        raise ValueError(f"expert_steps must be >= 0, got {expert_steps}")
    expert = str(run) in EXPERTS
    name = str(run)
    run = Path(run)
    group = None if expert else members(run)
    if expert:
        cfg, steps = None, {"acting": None, "stabilizing": None}
        if out is None:
            raise ValueError("evaluating the expert needs an output folder (out=...)")
    elif group is not None:  # an ensemble: its members' checkpoints (ensemble.json)
        if step is not None or acting_step is not None or stabilizing_step is not None:
            raise ValueError(f"{run} is an ensemble: its checkpoints are its members' (ensemble.json)")
        cfg = TrainConfig.load(run / "config.json")
        steps = {"acting": None, "stabilizing": None}
    else:
        cfg = TrainConfig.load(run / "config.json")
        default = ckpt.default_steps(run, step)
        steps = {
            "acting": acting_step or default["acting"],
            "stabilizing": stabilizing_step or default["stabilizing"],
        }
    out = Path(out) if out else run / f"eval_{task}_seed{seed}"
    out.mkdir(parents=True, exist_ok=True)
    video_dir = str(out / "videos") if video else None
    if video:
        (out / "videos").mkdir(exist_ok=True)
        try:
            import imageio.v2 as imageio
        except ImportError as e:
            raise RuntimeError('--video needs imageio: pip install "bimanual-policies[video]"') from e
    jobs = [(e, seed * SEED_STRIDE + e, episode_arm(e, episodes), video_dir) for e in range(episodes)]
    t0 = time.perf_counter()
    results: list[EpisodeResult] = []
    from tqdm import tqdm

    bar = tqdm(total=episodes, disable=not progress, unit="episode")
    if workers <= 1:
        _init(str(run), steps, task, video, expert_steps, hold, decode, idle_limit, hold_tolerance)
        done = map(_run_episode, jobs)
    else:
        pool = ProcessPoolExecutor(
            workers,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=_init,
            initargs=(str(run), steps, task, video, expert_steps, hold, decode, idle_limit, hold_tolerance),
        )
        done = pool.map(_run_episode, jobs)
    for res, frames in done:
        results.append(res)
        if video and frames:
            imageio.mimsave(out / "videos" / f"episode_{res.episode:03d}.mp4", frames, fps=2)
        bar.update(1)
        bar.set_postfix(success=f"{sum(r.success for r in results)}/{len(results)}")
    bar.close()
    if workers > 1:
        pool.shutdown()
    results.sort(key=lambda r: r.episode)
    k = sum(r.success for r in results)
    lo, hi = wilson_interval(k, len(results))
    with (out / "episodes.jsonl").open("w") as f:
        for r in results:
            f.write(json.dumps(asdict(r)) + "\n")
    summary = {
        "run": str(run),
        "task": task,
        "seed": seed,
        "episodes": len(results),
        "successes": k,
        "success_rate": k / max(len(results), 1),
        "wilson95": [lo, hi],
        "checkpoints": steps if group is None else member_steps(group),
        "config": cfg.name if cfg else name,
        "saliency": cfg.saliency if cfg else "none",
        "attention_heads": list(cfg.attention_heads) if cfg else [],
        "dinov2": cfg.dinov2 if cfg and cfg.saliency == "dinov2" else None,
        "language": json.loads((run / "language.json").read_text())["name"] if cfg else None,
        "outcomes": {o: sum(r.outcome == o for r in results) for o in ("success", "failure", "timeout")},
        "wall_s": time.perf_counter() - t0,
        "workers": workers,
        "expert_steps": expert_steps,
        "hold": None if expert else hold,
        "decode": None if expert else decode,
        "idle_limit": None if expert else idle_limit,
        "hold_tolerance": None if expert else hold_tolerance,
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary


def pool_summaries(summaries: list[dict[str, Any]]) -> dict[str, Any]:
    """One summary of several test seeds' (each :func:`evaluate`'s) of the same checkpoints: the
    episodes pooled into one Wilson interval, each seed's row kept under ``per_seed``."""
    if not summaries:
        raise ValueError("no summaries to pool")
    first = summaries[0]
    for s in summaries[1:]:
        for key in ("run", "task", "checkpoints", "config", "saliency"):
            if s.get(key) != first.get(key):
                raise ValueError(
                    f"cannot pool evaluations with different {key}: {first.get(key)} / {s.get(key)}"
                )
    seeds = [s["seed"] for s in summaries]
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"the seeds repeat: {seeds}")
    k = sum(s["successes"] for s in summaries)
    n = sum(s["episodes"] for s in summaries)
    lo, hi = wilson_interval(k, n)
    outcomes = {o: sum(s["outcomes"].get(o, 0) for s in summaries) for o in first["outcomes"]}
    per_seed = [
        {key: s[key] for key in ("seed", "episodes", "successes", "success_rate", "wilson95")}
        for s in summaries
    ]
    pooled = {key: v for key, v in first.items() if key not in ("seed", "wall_s")}
    pooled.update(
        seeds=seeds,
        episodes=n,
        successes=k,
        success_rate=k / max(n, 1),
        wilson95=[lo, hi],
        outcomes=outcomes,
        wall_s=sum(s.get("wall_s", 0.0) for s in summaries),
        per_seed=per_seed,
    )
    return pooled


def evaluate_seeds(
    run: str | Path, task: str, seeds: list[int], *, out: str | Path | None = None, **kwargs: Any
) -> dict[str, Any]:
    """:func:`evaluate` on each of ``seeds`` (each into its own ``eval_TASK_seedN`` folder, or
    ``OUT/seedN``), pooled (:func:`pool_summaries`) into ``eval_TASK_pooled_A-B/summary.json``
    (``OUT/summary.json``). The paper's protocol is one seed of 25 episodes; four (88-91) give 100
    episodes and an interval half as wide."""
    if len(set(seeds)) != len(seeds) or not seeds:
        raise ValueError(f"seeds must be distinct and at least one, got {seeds}")
    per = [
        evaluate(run, task, seed=s, out=None if out is None else Path(out) / f"seed{s}", **kwargs)
        for s in seeds
    ]
    pooled = pool_summaries(per)
    folder = Path(out) if out is not None else Path(run) / f"eval_{task}_pooled_{min(seeds)}-{max(seeds)}"
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "summary.json").write_text(json.dumps(pooled, indent=2) + "\n")
    return pooled
