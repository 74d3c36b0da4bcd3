"""The scripted experts through the public gymnasium env: per task, over a range of
seeds (the acting arm alternates with the seed), the success rate by the reference's
check (``info["success"]``, which also ends the episode) and by the strict one
(``info["success_strict"]``), the worst slip of an object held by friction, and the
wall time per episode. State observations (no rendering), as the experts need none.

python benchmarks/expert_env.py [--seeds 50] [--task BimanualOpenJar-v0] [--jar-thread]
"""

from __future__ import annotations

import argparse
import statistics
import time

import gymnasium as gym

import bimanual  # noqa: F401
from bimanual.envs import ARMS, TASKS


def run(env_id: str, seeds: int, jar_thread: bool) -> str:
    kwargs = {"jar_thread": True} if jar_thread else {}
    env = gym.make(env_id, obs_mode="state", **kwargs)
    sim = env.unwrapped.sim
    ok = strict = 0
    worst_slip = (0.0, 0)
    times = []
    for seed in range(seeds):
        t0 = time.perf_counter()
        _, info = env.reset(seed=seed)
        done = False
        while not done:
            action = sim.expert_action()
            if action is None:
                break
            _, _, terminated, truncated, info = env.step(action)
            done = terminated or truncated
        times.append(time.perf_counter() - t0)
        ok += bool(info["success"])
        strict += bool(info["success_strict"])
        slip = max(sim.max_slip(arm) for arm in ARMS)
        if slip > worst_slip[0]:
            worst_slip = (slip, seed)
        if not info["success"]:
            why = info.get("failure") or "goal not reached"
            print(f"  {env_id} seed {seed} ({info['acting_arm']} acting): {why}")
    env.close()
    return (
        f"| {env_id} | {100 * ok / seeds:.0f}% | {100 * strict / seeds:.0f}% | {seeds} | "
        f"{worst_slip[0] * 1e3:.1f} ({worst_slip[1]}) | {statistics.mean(times):.3f} | {max(times):.3f} |"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seeds", type=int, default=50)
    parser.add_argument("--task", default=None, help="one env id (default: all four)")
    parser.add_argument("--jar-thread", action="store_true", help="open_jar with the threaded lid")
    args = parser.parse_args()
    env_ids = [args.task] if args.task else list(TASKS.values())
    rows = [run(env_id, args.seeds, args.jar_thread and "Jar" in env_id) for env_id in env_ids]
    print(
        "| env | success | strict | episodes | worst slip mm (seed) "
        "| wall s / episode (mean) | wall s (max) |"
    )
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(r)


if __name__ == "__main__":
    main()
