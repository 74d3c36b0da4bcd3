"""Soak: many episodes of the scripted experts with voxel observations in one process, the
resident memory every ``--every`` episodes (it should stay flat) and the episodes per second.

python benchmarks/soak.py [--episodes 1000] [--every 100] [--voxel-size 50]

The tasks take turns (episode i is task i % 4, seed i); observations are the default
attention-free voxel grid, built at every step as a policy would see them.
"""

from __future__ import annotations

import argparse
import resource
import time
from pathlib import Path

import gymnasium as gym

import bimanual  # noqa: F401  (registers the envs)
from bimanual.envs import TASKS


def rss_mb() -> float:
    """Current resident set size (MB) from /proc, else the peak from getrusage."""
    status = Path("/proc/self/status")
    if status.is_file():
        for line in status.read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--episodes", type=int, default=1000)
    ap.add_argument("--every", type=int, default=100)
    ap.add_argument("--voxel-size", type=int, default=50)
    args = ap.parse_args()
    envs = [gym.make(env_id, attention_heads=(), voxel_size=args.voxel_size) for env_id in TASKS.values()]
    t0 = time.perf_counter()
    steps = successes = 0
    print(f"{'episodes':>8} {'rss MB':>8} {'episodes/s':>10} {'success':>8}")
    print(f"{0:>8} {rss_mb():8.1f} {'':>10} {'':>8}", flush=True)
    for i in range(args.episodes):
        env = envs[i % len(envs)]
        obs, info = env.reset(seed=i)
        done = False
        while not done:
            action = env.unwrapped.expert_action()
            if action is None:
                break
            obs, _, terminated, truncated, info = env.step(action)
            steps += 1
            done = terminated or truncated
        successes += bool(info["success"])
        if (i + 1) % args.every == 0:
            rate = (i + 1) / (time.perf_counter() - t0)
            print(f"{i + 1:>8} {rss_mb():8.1f} {rate:10.2f} {successes / (i + 1):8.1%}", flush=True)
    wall = time.perf_counter() - t0
    rate = args.episodes / wall
    print(f"{args.episodes} episodes, {steps} env steps in {wall:.0f} s: {rate:.2f} episodes/s")


if __name__ == "__main__":
    main()
