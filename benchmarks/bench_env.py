"""Wall time of the gymnasium env: reset and one keyframe step (a 0.3 m reach).

python benchmarks/bench_env.py [--repeats 20]
"""

from __future__ import annotations

import argparse
import statistics
import time

import gymnasium as gym
import numpy as np

import bimanual  # noqa: F401

DOWN = np.array([1.0, 0.0, 0.0, 0.0])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--task", default="BimanualOpenJar-v0")
    args = parser.parse_args()
    env = gym.make(args.task, obs_mode="state")
    resets, steps = [], []
    for k in range(args.repeats):
        t0 = time.perf_counter()
        obs, info = env.reset(seed=k)
        resets.append(time.perf_counter() - t0)
        start = info["ee_pose"]["left"][:3]
        target = start + np.array([-0.1, -0.1, -0.26])  # 0.3 m
        action = np.r_[target, DOWN, 1, 0, info["ee_pose"]["right"], 1, 0].astype(np.float32)
        t0 = time.perf_counter()
        obs, _, _, _, info = env.step(action)
        steps.append(time.perf_counter() - t0)
        assert info["outcome"]["left"] == "reached", info["outcome"]
    print("| env | median | max |\n|---|---|---|")
    print(f"| reset | {statistics.median(resets) * 1e3:.1f} ms | {max(resets) * 1e3:.1f} ms |")
    print(f"| step, 0.3 m reach | {statistics.median(steps) * 1e3:.1f} ms | {max(steps) * 1e3:.1f} ms |")


if __name__ == "__main__":
    main()
