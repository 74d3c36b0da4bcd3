"""Session 2026-12-25 (thirteenth): why put item's acting hand waits with the drawer open. Replays
validation episodes with the policy (same seed and acting arm, so the same episode) and, at each
acting call after the drawer is 10 cm open, asks the acting network again with only the time
feature changed: the stay class's margin over the best voxel (> 0: it stays) per keyframe number.

    python runs/exp/s15_wait_probe.py RUN EPISODES.jsonl STAGE [MAX_EPISODES]
"""

from __future__ import annotations

import json
import sys

import gymnasium as gym
import numpy as np
import torch

import bimanual  # noqa: F401
from bimanual.envs import TASKS
from bimanual_policies.evaluate import _env_kwargs
from bimanual_policies.policy import BimanualPolicy

sys.path.insert(0, "runs/exp")
from s15_put_item_stages import OPEN, opening, stage  # noqa: E402

NUMBERS = range(1, 9)


def margins(policy: BimanualPolicy, obs, info, i: int) -> float:
    captured = {}
    models = policy.models["acting"]
    orig = models.forward

    def hook(*a, **kw):
        out = orig(*a, **kw)
        captured["out"] = out
        return out

    models.forward = hook  # type: ignore[method-assign]
    try:
        policy.predict(obs, info, "acting", i)
    finally:
        models.forward = orig  # type: ignore[method-assign]
    out = captured["out"]
    return float(out.stay[0] - out.translation.reshape(1, -1).amax(-1)[0])


def main() -> None:
    run, episodes, want = sys.argv[1], sys.argv[2], sys.argv[3]
    limit = int(sys.argv[4]) if len(sys.argv) > 4 else 6
    policy = BimanualPolicy.load(run)
    env = gym.make(TASKS["put_item_in_drawer"], **_env_kwargs(policy.cfg))
    torch.set_num_threads(1)
    done = 0
    for line in open(episodes):
        ep = json.loads(line)
        if stage(ep) != want or done >= limit:
            continue
        done += 1
        obs, info = env.reset(seed=ep["seed"], options={"acting_arm": ep["acting_arm"]})
        policy.reset(env)
        first = None
        rows = []
        for step in range(25):
            if step % 2 == 1 and first is not None and opening(first_row, first) >= OPEN:
                rows.append((step, step // 2, [round(margins(policy, obs, info, i), 2) for i in NUMBERS]))
            a = policy.act(obs, info)
            obs, _, term, trunc, info = env.step(a)
            poses = env.unwrapped.sim.object_poses()
            first_row = {"objects": {k: v[:3].tolist() for k, v in poses.items()}}
            if first is None:
                first = first_row
            if term or trunc or info["success"]:
                break
        print(f"episode {ep['episode']} ({ep['acting_arm']} acting): step, own keyframe number, stay margin at numbers {list(NUMBERS)}")
        for r in rows[:5]:
            print("  ", r)


if __name__ == "__main__":
    main()
