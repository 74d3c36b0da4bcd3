import numpy as np, torch, gymnasium as gym, bimanual
from bimanual_policies.policy import BimanualPolicy
from bimanual_policies.model import predicts_stay
run = "runs/exp/s3/labels-stay-acting/10/hand_over_item/none/seed0"
pol = BimanualPolicy.load(run)
env = gym.make("BimanualHandOverItem-v0", attention_heads=(), voxel_size=50)
for e in range(4):
    obs, info = env.reset(seed=43 * 1_000_000 + e, options={"acting_arm": "left" if e < 2 else "right"})
    pol.reset(env)
    rows = []
    orig = pol.models["acting"].forward
    for step in range(12):
        role = "stabilizing" if step % 2 == 0 else "acting"
        m = pol.models[role]
        captured = {}
        def hook(mod, inp, out):
            captured["out"] = out
        h = m.register_forward_hook(hook)
        a = pol.act(obs, info)
        h.remove()
        out = captured["out"]
        margin = None if out.stay is None else float(out.stay[0] - out.translation.reshape(1, -1).amax(-1)[0])
        rows.append((step, role[0], None if margin is None else round(margin, 2)))
        obs, _, term, trunc, info = env.step(a)
        if term or trunc or info["success"]:
            break
    print(e, rows)
