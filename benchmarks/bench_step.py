"""Median time of ``env.step`` without motion, voxel observation without attention, per task.

    python benchmarks/bench_step.py [--tasks BimanualOpenJar-v0 ...] [--repeats 300]

To compare two versions of the simulator in one run, alternate this script between the
installed extension and another checkout's (``PYTHONPATH=OTHER/policies:OTHER/python_env/python``).
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import bimanual


def step_ms(task: str, repeats: int) -> float:
    env = gym.make(task, attention_heads=()).unwrapped
    _, info = env.reset(seed=0)
    hold = np.concatenate([np.r_[info["ee_pose"][a], 1, 0] for a in ("left", "right")]).astype(np.float32)
    env.step(hold)  # warm-up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        env.step(hold)
        times.append(time.perf_counter() - t0)
    env.close()
    return float(np.median(times)) * 1e3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--tasks", nargs="+", default=list(bimanual.TASKS.values()))
    parser.add_argument("--repeats", type=int, default=300)
    args = parser.parse_args()
    for task in args.tasks:
        ms = step_ms(task, args.repeats)
        print(f"{task}: env.step without motion, no attention: {ms:.2f} ms", flush=True)


if __name__ == "__main__":
    main()
