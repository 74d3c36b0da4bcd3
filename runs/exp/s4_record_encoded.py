import sys, numpy as np
from bimanual.demos.record import record_dataset
from bimanual_policies.evaluate import ExpertPolicy
from bimanual.demos.dataset import ARMS
task, n, out = sys.argv[1], int(sys.argv[2]), sys.argv[3]
seed = int(sys.argv[4]) if len(sys.argv) > 4 else 11
q = ExpertPolicy(quantize_voxels=50)
def policy(env):
    u = env.unwrapped
    a = u.expert_action()
    if a is None:
        return None
    info = u.current_info()
    c, hw = u.sim.crop()
    c = np.asarray(c, np.float64)
    info["voxel_bounds"] = np.stack([c - hw, c + hw])
    return q._quantize(a, info, ARMS)
s = record_dataset(out, task, n, seed, policy=policy, progress=False)
print(s.line())
