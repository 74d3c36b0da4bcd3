"""``bimanual scripted-motion``: a scripted keyframe motion of both arms; prints what happened,
writes pictures and a JSON report."""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np


@dataclass
class ScriptedMotionConfig:
    task: str = "open_jar"
    seed: int = 0
    out: str = "outputs/scripted_motion"


def _top_down(yaw: float = 0.0) -> np.ndarray:
    """Quaternion (xyzw) of a hand pointing straight down, rotated by ``yaw`` about z."""
    # Rx(pi) followed by a yaw about the world z axis.
    return np.array([np.cos(yaw / 2), -np.sin(yaw / 2), 0.0, 0.0])


def scripted_motion(cfg: ScriptedMotionConfig) -> dict:
    import gymnasium as gym

    import bimanual  # noqa: F401  (registers the envs)
    from bimanual.envs import TASKS
    from bimanual.viz import save_scene

    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    env = gym.make(TASKS.get(cfg.task, cfg.task), obs_mode="state").unwrapped
    obs, info = env.reset(seed=cfg.seed)
    save_scene(env.sim, out / "start.png", title="start")
    q = _top_down()
    # (left target, left gripper open, right target, right gripper open)
    plan = [
        ((0.45, 0.20, 0.25), True, tuple(info["ee_pose"]["right"][:3]), True),
        ((0.45, 0.20, 0.25), True, (0.45, -0.20, 0.25), True),
        # Hands 24 cm apart: each hand is 20 cm long across its fingers.
        ((0.40, 0.12, 0.15), False, (0.40, -0.12, 0.15), False),
        ((0.55, 0.15, 0.40), True, (0.55, -0.15, 0.40), True),
        (tuple(info["ee_pose"]["left"][:3]), True, tuple(info["ee_pose"]["right"][:3]), True),
    ]
    rows = []
    print(f"task {env.task}, seed {cfg.seed}: {info['instruction']}")
    print(f"{'step':>4} {'arm':>5} {'target (m)':>24} {'outcome':>15} {'err mm':>7} {'wall ms':>8}")
    for k, (lp, lo, rp, ro) in enumerate(plan):
        action = np.concatenate(
            [
                np.r_[lp, q if k < 4 else info["ee_pose"]["left"][3:], float(lo), 0.0],
                np.r_[rp, q if k < 4 else info["ee_pose"]["right"][3:], float(ro), 0.0],
            ]
        ).astype(np.float32)
        t0 = time.perf_counter()
        obs, reward, terminated, truncated, step_info = env.step(action)
        wall = (time.perf_counter() - t0) * 1e3
        for arm, target in (("left", lp), ("right", rp)):
            move = step_info["move"][arm]
            rows.append({"step": k, "arm": arm, "target": list(target), **move, "wall_ms": wall})
            print(
                f"{k:>4} {arm:>5} {np.array2string(np.asarray(target), precision=3):>24} "
                f"{move['outcome']:>15} {move['position_error'] * 1e3:7.2f} {wall:8.1f}"
            )
        if terminated or truncated:
            print(f"episode ended: {step_info['failure']}")
            break
        if k == 2:
            save_scene(env.sim, out / "reach.png", title="both hands down, grippers closed")
    save_scene(env.sim, out / "end.png", title="end")
    report = {
        "config": asdict(cfg),
        "keyframes": rows,
        "physics_steps": env.sim.physics_steps,
        "sim_time_s": env.sim.time,
    }
    (out / "report.json").write_text(json.dumps(report, indent=2))
    reached = sum(r["outcome"] in ("reached", "already_there") for r in rows)
    print(
        f"{reached}/{len(rows)} arm moves reached their targets; "
        f"{env.sim.physics_steps} physics steps ({env.sim.time:.2f} s simulated)"
    )
    print(f"pictures and report in {out}/")
    return report
