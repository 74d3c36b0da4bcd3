"""Speed of the learning pipeline (a benchmark, not a test).

* training of ``--config`` (default ``cpu``, the U-Net; ``cpu-patch`` the Perceiver): samples per
  second of the real training loop (``bimanual_policies.train``: data loading from the HDF5
  demos, the Rust observation builder, forward, backward, the optimiser), both roles, over
  ``--steps`` steps after a warm-up. Target >= 40 samples/s on the 2-core development machine
  (set for the Perceiver; the U-Net trains at ~25 and needs half the steps).
* the data pipeline alone: augmented samples per second (one process).
* ``paper``: forward + backward + LAMB step per sample (batch 1, random 11-channel input).
* inference: one ``BimanualPolicy.predict`` call of ``cpu`` on an env observation (attention
  excluded: the env makes the observation). Target <= 20 ms.

    python benchmarks/bench_policy.py [--data D.h5] [--steps 40] [--workers 1]
"""

from __future__ import annotations

import argparse
import csv
import json
import statistics
import tempfile
import time
from pathlib import Path

import gymnasium as gym
import torch

import bimanual  # noqa: F401
from bimanual.demos.dataset import DemoDataset
from bimanual.demos.record import record_dataset
from bimanual_policies.config import CONFIGS, get_config
from bimanual_policies.data import KeyframeDataset
from bimanual_policies.language import make_encoder
from bimanual_policies.model import BimanualPerceiver, policy_loss, random_batch
from bimanual_policies.policy import BimanualPolicy
from bimanual_policies.saliency import make_saliency
from bimanual_policies.train import build_models, make_optimizer, train


def training_rate(data: Path, steps: int, workers: int, language: str, config: str) -> float:
    with tempfile.TemporaryDirectory() as tmp:
        cfg = get_config(config).replace(
            steps=steps, log_every=10, val_every=0, checkpoint_every=10**9, language=language
        )
        train(cfg, data, Path(tmp) / "run", workers=workers, progress=False)
        rows = list(csv.DictReader((Path(tmp) / "run" / "log.csv").open()))
    rates = [float(r["samples_per_s"]) for r in rows[1:]] or [float(rows[-1]["samples_per_s"])]
    return statistics.median(rates)


def data_rate(data: Path, n: int, language: str) -> float:
    cfg = get_config("cpu")
    with DemoDataset(data) as ds:
        instructions = sorted({d.instruction for d in ds})
    enc = make_encoder(language, cfg.model.lang_tokens, instructions)
    ds = KeyframeDataset(data, "acting", cfg, enc, make_saliency("none"))
    ds[(0, 0)]
    t = time.perf_counter()
    for i in range(n):
        ds[(i % len(ds), i)]
    return n / (time.perf_counter() - t)


def paper_rate(iters: int) -> float:
    cfg = get_config("paper")
    torch.manual_seed(0)
    model = BimanualPerceiver(cfg.model, 11, 512)
    opt = make_optimizer(cfg, model.parameters())
    b = random_batch(cfg.model, 11, 512)
    times = []
    for i in range(iters + 1):
        t = time.perf_counter()
        opt.zero_grad()
        out = model(b["voxels"], b["low_dim"], b["lang"], b["lang_mask"], b["arm"])
        loss, _ = policy_loss(out, b)
        loss.backward()
        opt.step()
        if i:
            times.append(time.perf_counter() - t)
    return 1.0 / statistics.median(times)


def act_latency(calls: int, language: str, config: str) -> float:
    cfg = get_config(config)
    env = gym.make("BimanualOpenDrawer-v0", attention_heads=())
    obs, info = env.reset(seed=0)
    enc = make_encoder(language, cfg.model.lang_tokens, [info["instruction"]])
    torch.manual_seed(0)
    policy = BimanualPolicy(cfg, build_models(cfg, enc.dim), enc, Path("."), {"acting": 0, "stabilizing": 0})
    policy.predict(obs, info, "acting", 0)
    times = []
    for i in range(calls):
        t = time.perf_counter()
        policy.predict(obs, info, ("acting", "stabilizing")[i % 2], 0)
        times.append(time.perf_counter() - t)
    env.close()
    return statistics.median(times) * 1e3


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", default=None, help="demo file (default: record 4 open_drawer demos)")
    ap.add_argument("--steps", type=int, default=40)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--language", default="minilm")
    ap.add_argument("--config", default="cpu", choices=sorted(CONFIGS), help="config to train and act with")
    ap.add_argument("--paper-iters", type=int, default=3)
    ap.add_argument("--out", default="outputs/bench_policy.json")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        data = Path(args.data) if args.data else Path(tmp) / "drawer.h5"
        if not args.data:
            record_dataset(data, "open_drawer", 4, seed=0, progress=False)
        res = {
            "torch_threads": torch.get_num_threads(),
            "config": args.config,
            "cpu_train_samples_per_s": training_rate(
                data, args.steps, args.workers, args.language, args.config
            ),
            "data_samples_per_s": data_rate(data, 100, args.language),
            "paper_train_samples_per_s": paper_rate(args.paper_iters),
            "cpu_act_ms": act_latency(40, args.language, args.config),
            "workers": args.workers,
        }
    table = [
        (f"{args.config} training: data + fwd/bwd + step", res["cpu_train_samples_per_s"], "samples/s"),
        ("data pipeline alone (voxelise + augment)", res["data_samples_per_s"], "samples/s"),
        ("paper training, batch 1, fwd + bwd + LAMB", res["paper_train_samples_per_s"], "samples/s"),
        (f"{args.config} act, one network call (attention excluded)", res["cpu_act_ms"], "ms"),
    ]
    for name, value, unit in table:
        print(f"{name:<58} {value:10.3f} {unit}")
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(res, indent=2) + "\n")
    print(json.dumps({k: round(v, 3) if isinstance(v, float) else v for k, v in res.items()}))


if __name__ == "__main__":
    main()
