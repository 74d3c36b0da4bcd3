"""Per-op profile of the `cpu` U-Net's training step (one role, batch 8, float32, channels-last as
`unet_memory_format="auto"` picks without native bfloat16) on this machine."""
import dataclasses
import sys
import time

import torch
from torch.profiler import ProfilerActivity, profile

from bimanual import _native
from bimanual_policies.config import get_config
from bimanual_policies.model import build_model, policy_loss, random_batch
from bimanual_policies.train import _float32, forward

fmt = sys.argv[1] if len(sys.argv) > 1 else "channels_last"
torch.manual_seed(0)
cfg = dataclasses.replace(get_config("cpu").model, unet_memory_format=fmt)
ch = _native.VOXEL_BASE_CHANNELS
net = build_model(cfg, ch, 64)
b = random_batch(cfg, ch, 64, batch=8)
g = torch.Generator().manual_seed(1)
occ = torch.rand(8, *b["voxels"].shape[2:], generator=g) < 0.03
b["voxels"] = b["voxels"] * occ[:, None]
b["voxels"][:, net.occupancy] = occ.float()
opt = torch.optim.AdamW(net.parameters(), 1e-3)


def step():
    opt.zero_grad(set_to_none=True)
    out = forward(net, b)
    loss, _ = policy_loss(_float32(out), b)
    loss.backward()
    opt.step()


for _ in range(3):
    step()
ts = []
for _ in range(5):
    t = time.perf_counter()
    step()
    ts.append(time.perf_counter() - t)
print(fmt, "step ms", [round(1000 * x) for x in ts])
with profile(activities=[ProfilerActivity.CPU], record_shapes=True) as prof:
    for _ in range(3):
        step()
print(prof.key_averages(group_by_input_shape=True).table(sort_by="self_cpu_time_total", row_limit=25, max_name_column_width=40, max_shapes_column_width=60))
