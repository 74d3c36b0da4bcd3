"""Speed of the learning pipeline, and the held-out accuracy that the speed must not cost (a
benchmark, not a test).

* training (``--configs``, default ``cpu-unet cpu``): samples per second of the real training
  loop as a user runs it, ``bimanual train`` in a fresh process (data loading from the HDF5
  demos, the Rust observation builder, forward, backward, AdamW; each build's own defaults for
  the data-loader processes), both roles, batch 8. The configs are trained in turn, ``--rounds``
  times, so a machine whose speed drifts affects them alike; the figure is the median over the
  rounds of each run's median logged rate after its first log row (the first holds the start:
  the grids built for the first time). ``--baseline PATH`` adds the learning package of another
  checkout (``PATH/policies``, e.g. a ``git worktree`` of an older commit) training its own
  ``cpu`` config: the old build against this one in one run. Target: ``cpu`` >= 40 samples/s on
  a 2-core machine. ``--isa avx2`` runs them as on an AVX2-only CPU (oneDNN and ATen capped at
  AVX2 by their environment variables, float32 training): an emulation, named so in its output.
* held-out accuracy at equal samples (``--heldout RUN_A RUN_B --val-data D``): for every
  checkpoint step both runs have, both roles' held-out metrics on ``D`` (translation within 3
  voxels, rotation within 10 degrees, with the heads at the predicted voxel, as when acting).
* the data pipeline alone: augmented samples per second (one process).
* ``paper``: forward + backward + LAMB step per sample (batch 1, random 11-channel input).
* inference: one ``BimanualPolicy.predict`` call of ``cpu`` on an env observation (attention
  excluded: the env makes the observation). Target <= 20 ms.

    python benchmarks/bench_policy.py [--data D.h5] [--steps 60] [--rounds 2] [--baseline ../old]
    python benchmarks/bench_policy.py --heldout runs/a runs/b --val-data data/open_drawer_val5.h5
    python benchmarks/bench_policy.py --act-only --rounds 3 --baseline ../old
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import gymnasium as gym
import torch

import bimanual  # noqa: F401
from bimanual.demos.dataset import DemoDataset
from bimanual.demos.record import record_dataset
from bimanual_policies import checkpoint as ckpt
from bimanual_policies.config import CONFIGS, get_config
from bimanual_policies.data import ROLES, KeyframeDataset
from bimanual_policies.language import make_encoder
from bimanual_policies.model import BimanualPerceiver, policy_loss, random_batch
from bimanual_policies.policy import BimanualPolicy
from bimanual_policies.saliency import make_saliency
from bimanual_policies.train import build_models, evaluate, make_optimizer, validation_batches


def cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


#: ``--isa avx2``: the environment that caps oneDNN's and ATen's kernels at AVX2 on a CPU with more
#: (both libraries read these variables), with float32 training, what ``precision="auto"`` picks on
#: an AVX2-only CPU (no native bfloat16). An emulation of such a machine, said as one in results.
AVX2_ENV = {"ONEDNN_MAX_CPU_ISA": "AVX2", "ATEN_CPU_CAPABILITY": "avx2"}


def train_once(
    data: Path, config: str, steps: int, language: str, pythonpath: str | None, isa: str = "native"
) -> dict[str, float]:
    """One ``bimanual train`` run in a fresh process; its logged training rates."""
    with tempfile.TemporaryDirectory() as tmp:
        run = Path(tmp) / "run"
        cmd = [
            sys.executable,
            "-m",
            "bimanual_policies.cli",
            "train",
            "--data",
            str(data),
            "--config",
            config,
        ]
        cmd += [
            "--steps",
            str(steps),
            "--log-every",
            "10",
            "--val-every",
            "0",
            "--checkpoint-every",
            "1000000",
        ]
        cmd += ["--language", language, "--out", str(run), "--no-progress"]
        env = dict(os.environ)
        if isa == "avx2":
            env.update(AVX2_ENV)
            cmd += ["--precision", "float32"]
        if pythonpath:
            env["PYTHONPATH"] = os.pathsep.join([pythonpath, env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
        t = time.perf_counter()
        subprocess.run(cmd, env=env, check=True, capture_output=True)
        wall = time.perf_counter() - t
        rows = list(csv.DictReader((run / "log.csv").open()))
    rates = [float(r["samples_per_s"]) for r in rows]
    steady = rates[1:] or rates
    return {
        "steady_samples_per_s": statistics.median(steady),
        "run_samples_per_s": steps * 16 / sum(float(r["time_s"]) for r in rows),
        "process_wall_s": wall,
    }


def training_rates(
    data: Path,
    variants: list[tuple[str, str, str | None]],
    steps: int,
    rounds: int,
    language: str,
    isa: str = "native",
) -> dict[str, dict[str, float]]:
    """Median over ``rounds`` alternating rounds of each variant (label, config, PYTHONPATH)."""
    runs: dict[str, list[dict[str, float]]] = {label: [] for label, _, _ in variants}
    for r in range(rounds):
        for label, config, path in variants:
            res = train_once(data, config, steps, language, path, isa)
            runs[label].append(res)
            print(f"  round {r + 1}: {label:<28} {res['steady_samples_per_s']:6.1f} samples/s", flush=True)
    return {
        label: {k: statistics.median(x[k] for x in res) for k in res[0]} | {"rounds": len(res)}
        for label, res in runs.items()
    }


def heldout(runs: list[Path], val_data: Path) -> list[dict]:
    """Both roles' held-out metrics of each run at every checkpoint step all the runs have."""
    steps = sorted(set.intersection(*(set(ckpt.list_checkpoints(r)) for r in runs)))
    rows = []
    for run in runs:
        val = None  # the run's held-out batches, built once for all its checkpoints
        for step in steps:
            policy = BimanualPolicy.load(run, step)
            if val is None:
                saliency = make_saliency(policy.cfg.saliency)
                sets = {
                    role: KeyframeDataset(
                        val_data, role, policy.cfg, policy.language, saliency, augment=False
                    )
                    for role in ROLES
                }
                val = validation_batches(sets, 8)
            m = evaluate(policy.models, val, torch.device("cpu"))
            row = {"run": str(run), "config": policy.cfg.name, "step": step, "samples": step * 16}
            for role in ROLES:
                for k in ("trans_within3", "rot_within10", "rot_exact", "gripper_acc"):
                    row[f"{role}/{k}"] = m[f"val/{role}/{k}"]
            rows.append(row)
            print(
                f"  {run} step {step}: "
                + ", ".join(
                    f"{role} within 3 vox {row[f'{role}/trans_within3']:.2f}, "
                    f"rot within 10 deg {row[f'{role}/rot_within10']:.2f}"
                    for role in ROLES
                ),
                flush=True,
            )
    return rows


def data_rate(data: Path, n: int, language: str) -> float:
    cfg = get_config("cpu").replace(augment=True)  # augmented: every sample a fresh build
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


def act_latency_of(pythonpath: str | None, calls: int, language: str, config: str) -> float:
    """:func:`act_latency` in a fresh process, with another checkout's learning package first on
    the path (``--baseline``): the old build's act against this one's."""
    code = (
        "import sys; sys.path.insert(0, sys.argv[1]); from bench_policy import act_latency; "
        "print(act_latency(int(sys.argv[2]), sys.argv[3], sys.argv[4]))"
    )
    env = dict(os.environ)
    if pythonpath:
        env["PYTHONPATH"] = os.pathsep.join([pythonpath, env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    here = str(Path(__file__).resolve().parent)
    out = subprocess.run(
        [sys.executable, "-c", code, here, str(calls), language, config],
        env=env,
        check=True,
        capture_output=True,
        text=True,
    )
    return float(out.stdout.strip().splitlines()[-1])


def act_latencies(baseline: str | None, rounds: int, language: str) -> dict[str, float]:
    """``cpu_act_ms``: this build's act latency; with ``baseline`` also ``baseline_cpu_act_ms``, the
    two builds in fresh processes, alternating, median over ``rounds``."""
    if not baseline:
        return {"cpu_act_ms": act_latency(40, language, "cpu")}
    base_path = str(Path(baseline).resolve() / "policies")
    old, new = [], []
    for _ in range(rounds):
        old.append(act_latency_of(base_path, 40, language, "cpu"))
        new.append(act_latency_of(None, 40, language, "cpu"))
    return {"baseline_cpu_act_ms": statistics.median(old), "cpu_act_ms": statistics.median(new)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", default=None, help="demo file (default: record 4 open_drawer demos)")
    ap.add_argument("--steps", type=int, default=60, help="training steps per run")
    ap.add_argument("--rounds", type=int, default=2, help="alternating rounds of the training runs")
    ap.add_argument("--configs", nargs="+", default=["cpu-unet", "cpu"], choices=sorted(CONFIGS))
    ap.add_argument(
        "--baseline",
        default=None,
        help="another checkout: its learning package trains its own cpu config too",
    )
    ap.add_argument(
        "--isa",
        choices=("native", "avx2"),
        default="native",
        help="avx2: the training runs with oneDNN and ATen capped at AVX2 and in float32, as on an "
        "AVX2-only CPU (an emulation on this CPU; the extras stay native)",
    )
    ap.add_argument("--language", default="minilm")
    ap.add_argument("--paper-iters", type=int, default=3)
    ap.add_argument("--skip-extras", action="store_true", help="training rates only")
    ap.add_argument(
        "--act-only",
        action="store_true",
        help="the act latency only (with --baseline: old and new, alternating)",
    )
    ap.add_argument("--heldout", nargs="+", default=None, help="runs to compare on --val-data (no training)")
    ap.add_argument("--val-data", default=None)
    ap.add_argument("--out", default="outputs/bench_policy.json")
    args = ap.parse_args()
    res: dict = {
        "cpu": cpu_name(),
        "isa": args.isa,
        "torch": torch.__version__,
        "torch_threads": torch.get_num_threads(),
    }
    if args.heldout:
        if not args.val_data:
            ap.error("--heldout needs --val-data")
        res["heldout"] = heldout([Path(r) for r in args.heldout], Path(args.val_data))
    elif args.act_only:
        res.update(act_latencies(args.baseline, args.rounds, args.language))
        for key in ("baseline_cpu_act_ms", "cpu_act_ms"):
            if key in res:
                print(f"{key:<24} {res[key]:8.1f} ms (median of {args.rounds} alternating processes)")
    else:
        with tempfile.TemporaryDirectory() as tmp:
            data = Path(args.data) if args.data else Path(tmp) / "drawer.h5"
            if not args.data:
                record_dataset(data, "open_drawer", 4, seed=0, progress=False)
            variants = [(c, c, None) for c in args.configs]
            if args.baseline:
                base = Path(args.baseline).resolve()
                variants.insert(0, (f"baseline {base.name} cpu", "cpu", str(base / "policies")))
            isa = " (kernels capped at AVX2, float32: an emulation)" if args.isa == "avx2" else ""
            print(f"training rates on {res['cpu']}{isa}, {args.steps} steps per run, {args.rounds} rounds")
            res["training"] = training_rates(data, variants, args.steps, args.rounds, args.language, args.isa)
            res["steps"] = args.steps
            if not args.skip_extras:
                res["data_samples_per_s"] = data_rate(data, 100, args.language)
                res["paper_train_samples_per_s"] = paper_rate(args.paper_iters)
                res.update(act_latencies(args.baseline, args.rounds, args.language))
        for label, r in res["training"].items():
            print(
                f"{label + ' training (data + fwd/bwd + AdamW, both roles)':<62} "
                f"{r['steady_samples_per_s']:8.1f} samples/s (whole run {r['run_samples_per_s']:.1f})"
            )
        for key, name, unit in (
            ("data_samples_per_s", "data pipeline alone (voxelise + augment)", "samples/s"),
            ("paper_train_samples_per_s", "paper training, batch 1, fwd + bwd + LAMB", "samples/s"),
            ("baseline_cpu_act_ms", "baseline cpu act, one network call (attention excluded)", "ms"),
            ("cpu_act_ms", "cpu act, one network call (attention excluded)", "ms"),
        ):
            if key in res:
                print(f"{name:<62} {res[key]:8.3f} {unit}")
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(res, indent=2) + "\n")
    print(f"written {args.out}")


if __name__ == "__main__":
    main()
