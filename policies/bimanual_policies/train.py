"""Training both roles' networks (acting and stabilizing) by behaviour cloning.

Each step draws one batch per role (``batch_keys``: a pure function of seed, step and rank),
sums the two networks' losses (cross-entropy on every head, as the paper), and takes one
optimiser step. LAMB is timm's (maintained, PerAct's choice); ``adamw`` is torch's. Dropout draws
from a generator seeded by the step, so a resumed run continues exactly.

Several processes: launch with ``torchrun --nproc-per-node N -m bimanual_policies.cli train ...``;
each rank draws its own batches and DDP averages the gradients (nccl on GPUs, gloo on CPUs).
"""

from __future__ import annotations

import copy
import csv
import json
import logging
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
import torch.distributed as dist
from torch.nn.parallel import DistributedDataParallel

from bimanual import _native
from bimanual_policies import checkpoint as ckpt
from bimanual_policies.config import TrainConfig
from bimanual_policies.data import ROLES, KeyframeDataset, batch_keys, collate, sample_seed
from bimanual_policies.language import LanguageEncoder, encoder_from_state, make_encoder
from bimanual_policies.model import accuracy, build_model, policy_loss
from bimanual_policies.saliency import SaliencySource, make_saliency

logger = logging.getLogger(__name__)


def _float32(out):
    """A network's outputs in float32 (the losses' precision, whatever autocast computed)."""
    import dataclasses

    return dataclasses.replace(
        out,
        **{
            f.name: v.float()
            for f in dataclasses.fields(out)
            if isinstance(v := getattr(out, f.name), torch.Tensor)
        },
    )


def build_models(
    cfg: TrainConfig, lang_dim: int, roles: tuple[str, ...] | list[str] = ROLES
) -> dict[str, torch.nn.Module]:
    """The networks of ``roles`` (default both) as ``cfg`` builds them."""
    in_ch = int(_native.voxel_channels(cfg.saliency_channels)["total"])
    return {role: build_model(cfg.role_model(role), in_ch, lang_dim) for role in roles}


def make_ema(models: dict[str, torch.nn.Module]) -> dict[str, torch.nn.Module]:
    """Copies of ``models`` that hold the moving average of their weights (``TrainConfig.ema``)."""
    out = {}
    for role, m in models.items():
        e = copy.deepcopy(m)
        e.requires_grad_(False)
        out[role] = e
    return out


@torch.no_grad()
def update_ema(
    averaged: dict[str, torch.nn.Module], models: dict[str, torch.nn.Module], decay: float
) -> None:
    """``averaged <- decay * averaged + (1 - decay) * models``, parameters and floating buffers."""
    for role, m in models.items():
        e = averaged[role]
        ours = [t for t in (*e.parameters(), *e.buffers()) if t.is_floating_point()]
        theirs = [t for t in (*m.parameters(), *m.buffers()) if t.is_floating_point()]
        torch._foreach_lerp_(ours, theirs, 1.0 - decay)


def make_optimizer(cfg: TrainConfig, params) -> torch.optim.Optimizer:
    params = list(params)
    if cfg.optimizer == "lamb":
        from timm.optim import Lamb

        return Lamb(params, lr=cfg.lr, weight_decay=cfg.weight_decay)
    return torch.optim.AdamW(params, lr=cfg.lr, weight_decay=cfg.weight_decay)


def forward(model: torch.nn.Module, batch: dict[str, torch.Tensor], teacher: bool = True):
    """The network on a batch. ``teacher``: heads that read the features at a voxel (``unet``)
    read them at the label's (training and the validation loss); otherwise at the Q-map's argmax,
    as when acting."""
    at = batch["translation"] if teacher else None
    kw = {"bounds": batch["bounds"]} if "bounds" in batch else {}  # the offset head's crop
    return model(batch["voxels"], batch["low_dim"], batch["lang"], batch["lang_mask"], batch["arm"], at, **kw)


def reads_at_voxel(model: torch.nn.Module) -> bool:
    """Whether the network's heads read the features at a voxel (``forward``'s ``teacher``)."""
    inner = getattr(model, "module", model)  # DDP
    return bool(getattr(inner, "reads_at_voxel", False))


@dataclass
class Distributed:
    rank: int = 0
    world: int = 1
    device: torch.device = torch.device("cpu")

    @classmethod
    def from_env(cls, device: str) -> Distributed:
        world = int(os.environ.get("WORLD_SIZE", "1"))
        if world == 1:
            return cls(0, 1, torch.device(device))
        rank = int(os.environ["RANK"])
        local = int(os.environ.get("LOCAL_RANK", rank))
        if device.startswith("cuda"):
            torch.cuda.set_device(local)
            dev = torch.device("cuda", local)
            backend = "nccl"
        else:
            dev, backend = torch.device("cpu"), "gloo"
        if not dist.is_initialized():
            dist.init_process_group(backend)
        return cls(rank, world, dev)


class StepBatches(torch.utils.data.Dataset):
    """Item ``s``: the batches of step ``s`` for both roles (so a DataLoader's workers prefetch
    whole steps while the networks train)."""

    def __init__(
        self, datasets: dict[str, KeyframeDataset], cfg: TrainConfig, rank: int, first: int, last: int
    ):
        self.datasets, self.cfg, self.rank, self.first, self.last = datasets, cfg, rank, first, last
        self.weights = {
            role: ds.sample_weights() if cfg.balance_keyframes else None for role, ds in datasets.items()
        }

    def __len__(self) -> int:
        return max(0, self.last - self.first)

    def __getitem__(self, i: int) -> dict[str, dict[str, torch.Tensor]]:
        step = self.first + i
        out = {}
        for r, role in enumerate(ROLES):
            ds = self.datasets[role]
            keys = batch_keys(
                len(ds), self.cfg.batch_size, self.cfg.seed, step, self.rank, r, self.weights[role]
            )
            out[role] = collate([ds[k] for k in keys])
        return out


def training_dtype(cfg: TrainConfig, device: torch.device) -> torch.dtype:
    """The autocast dtype of ``cfg.precision`` on ``device`` (float32: no autocast)."""
    if cfg.precision == "float32":
        return torch.float32
    if cfg.precision == "bfloat16" or device.type == "cuda":
        return torch.bfloat16
    from bimanual.perception.attention import native_bf16_supported

    return torch.bfloat16 if native_bf16_supported() else torch.float32


def default_workers(cfg: TrainConfig) -> int:
    """Data-loader processes for ``cfg``: none when no sample is augmented (each grid is built once
    and kept, ``KeyframeDataset.voxels``, so a process of its own would only compete for the
    cores), else one to build the augmented grids beside the network."""
    return 1 if cfg.augment else 0


def _loader(batches: StepBatches, workers: int):
    # Workers are spawned, not forked: a forked child inherits the parent's rayon (voxeliser)
    # and OpenMP pools without their threads and deadlocks on first use.
    return torch.utils.data.DataLoader(
        batches,
        batch_size=None,
        shuffle=False,
        num_workers=workers,
        persistent_workers=False,
        prefetch_factor=2 if workers > 0 else None,
        multiprocessing_context="spawn" if workers > 0 else None,
    )


def validation_batches(
    datasets: dict[str, KeyframeDataset], batch: int
) -> dict[str, list[dict[str, torch.Tensor]]]:
    """Every validation sample once, un-augmented, in fixed batches."""
    out = {}
    for role, ds in datasets.items():
        items = [ds[(i, None)] for i in range(len(ds))]
        out[role] = [collate(items[i : i + batch]) for i in range(0, len(items), batch)]
    return out


@torch.no_grad()
def evaluate(
    models: dict[str, torch.nn.Module], val: dict[str, list[dict[str, torch.Tensor]]], device
) -> dict[str, float]:
    metrics: dict[str, float] = {}
    for role, batches in val.items():
        m = models[role]
        was = m.training
        m.eval()
        tot, n = {}, 0
        for b in batches:
            b = {k: v.to(device) for k, v in b.items()}
            out = forward(m, b)
            loss, terms = policy_loss(out, b)
            # The metrics as when acting: heads at the predicted voxel, not the label's.
            acc = accuracy(forward(m, b, teacher=False) if reads_at_voxel(m) else out, b)
            k = b["voxels"].shape[0]
            for name, v in {
                "loss": loss.item(),
                **{f"{t}": x.item() for t, x in terms.items()},
                **acc,
            }.items():
                tot[name] = tot.get(name, 0.0) + v * k
            n += k
        m.train(was)
        metrics.update({f"val/{role}/{name}": v / max(n, 1) for name, v in tot.items()})
    return metrics


def loss_figure(log_csv: Path):
    """Both networks' training and validation loss from a run's ``log.csv`` (None when empty)."""
    from matplotlib.figure import Figure  # the object API: no pyplot state, no global backend

    rows = list(csv.DictReader(log_csv.open())) if log_csv.is_file() else []
    if not rows:
        return None
    fig = Figure(figsize=(11, 4))
    axes = fig.subplots(1, 2)
    for ax, role in zip(axes, ROLES, strict=True):
        tr = [(int(r["step"]), float(r[f"train/{role}/loss"])) for r in rows if r.get(f"train/{role}/loss")]
        va = [(int(r["step"]), float(r[f"val/{role}/loss"])) for r in rows if r.get(f"val/{role}/loss")]
        if tr:
            ax.plot(*zip(*tr, strict=True), label="train", lw=1)
        if va:
            ax.plot(*zip(*va, strict=True), "o-", label="validation", ms=3)
        ax.set_title(f"{role} network: total loss (sum of heads)")
        ax.set_xlabel("step")
        ax.set_yscale("log")
        ax.grid(alpha=0.3)
        ax.legend()
    fig.tight_layout()
    return fig


def plot_losses(log_csv: Path, out_png: Path) -> None:
    fig = loss_figure(log_csv)
    if fig is not None:
        fig.savefig(out_png, dpi=110)


def _write_log(path: Path, rows: list[dict[str, Any]]) -> None:
    keys: list[str] = []
    for r in rows:
        keys.extend(k for k in r if k not in keys)
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)


def train(
    cfg: TrainConfig,
    data: str | Path,
    out: str | Path,
    *,
    val_data: str | Path | None = None,
    resume: bool = False,
    device: str = "cpu",
    workers: int | None = None,
    progress: bool = True,
) -> dict[str, Any]:
    """Trains both roles on ``data`` into the run folder ``out``; returns the last metrics.
    ``workers``: data-loader processes; None: :func:`default_workers`."""
    run = Path(out)
    if workers is None:
        workers = default_workers(cfg)
    env = Distributed.from_env(device)
    main = env.rank == 0
    existing = ckpt.list_checkpoints(run)
    if (run / "config.json").exists() and not resume:
        raise FileExistsError(
            f"{run} already holds a run; pass --resume to continue it or choose another --out"
        )
    if resume:
        if not (run / "config.json").exists():
            raise FileNotFoundError(f"--resume: {run} holds no run (no config.json)")
        saved = TrainConfig.load(run / "config.json")
        if saved.replace(steps=cfg.steps) != cfg.replace(steps=cfg.steps):
            raise ValueError(
                f"--resume: the config differs from the run's {run / 'config.json'} (only --steps may change)"
            )
    if env.world > 1:
        dist.barrier()  # every rank has checked the folder before rank 0 writes into it
    torch.manual_seed(cfg.seed)
    saliency: SaliencySource = make_saliency(
        cfg.saliency, cfg.attention_heads, cfg.dinov2, cfg.attention_input_size, cfg.attention_precision
    )
    language: LanguageEncoder
    if env.world > 1 and not main:
        dist.barrier()  # rank 0 fills the attention cache first; the others then read it
    if resume and (run / "language.json").exists():
        language = encoder_from_state(json.loads((run / "language.json").read_text()))
    else:
        from bimanual.demos.dataset import DemoDataset

        with DemoDataset(data) as ds:
            instructions = sorted({d.instruction for d in ds})
        language = make_encoder(cfg.language, cfg.model.lang_tokens, instructions)
    datasets = {r: KeyframeDataset(data, r, cfg, language, saliency) for r in ROLES}
    val = None
    if val_data is not None:
        val_sets = {r: KeyframeDataset(val_data, r, cfg, language, saliency, augment=False) for r in ROLES}
        val = validation_batches(val_sets, cfg.batch_size)
    if env.world > 1 and main:
        dist.barrier()
    models = build_models(cfg, language.dim)
    for m in models.values():
        m.to(env.device).train()
    dtype = training_dtype(cfg, env.device)
    optim = make_optimizer(cfg, [p for m in models.values() for p in m.parameters()])
    averaged = make_ema(models) if cfg.ema else None
    start = 0
    rows: list[dict[str, Any]] = []
    if resume and existing:
        start = existing[-1]
        d = ckpt.step_dir(run, start)
        for role, m in models.items():
            if averaged is None:
                ckpt.load_weights(d / f"{role}.safetensors", m)
            else:
                ckpt.load_weights(d / f"{role}.train.safetensors", m)
                ckpt.load_weights(d / f"{role}.safetensors", averaged[role])
        ckpt.load_optimizer(d / "optimizer.safetensors", optim)
        if (run / "log.csv").exists():
            rows = [r for r in csv.DictReader((run / "log.csv").open()) if int(r["step"]) <= start]
    if main:
        run.mkdir(parents=True, exist_ok=True)
        cfg.save(run / "config.json")
        (run / "language.json").write_text(json.dumps(language.state(), indent=2) + "\n")
        info = {
            "data": str(Path(data).resolve()),
            "val_data": str(Path(val_data).resolve()) if val_data else None,
            "saliency": saliency.describe(),
            "language": language.name,
            "world_size": env.world,
            "keyframe_rule": next(iter(datasets.values())).keyframe_rule,
            "demo_expert": next(iter(datasets.values())).demo_expert,
            "samples": {r: len(ds) for r, ds in datasets.items()},
            "skipped": {r: ds.skipped for r, ds in datasets.items()},
            "dropped": {r: ds.dropped for r, ds in datasets.items()},  # outside_crop="drop"
            "parameters": {r: sum(p.numel() for p in m.parameters()) for r, m in models.items()},
            "precision": {"config": cfg.precision, "used": str(dtype).removeprefix("torch.")},
        }
        (run / "run.json").write_text(json.dumps(info, indent=2) + "\n")
        logger.info("run %s: saliency %s; %s samples", run, saliency.describe(), info["samples"])
    nets = {r: DistributedDataParallel(m) if env.world > 1 else m for r, m in models.items()}
    autocast = dtype != torch.float32
    writer = None
    if main:
        from torch.utils.tensorboard import SummaryWriter

        writer = SummaryWriter(str(run / "tb"), purge_step=start + 1 if start else None)
    from tqdm import tqdm

    bar = tqdm(
        total=cfg.steps, initial=start, disable=not (progress and main), unit="step", dynamic_ncols=True
    )
    loader = _loader(StepBatches(datasets, cfg, env.rank, start + 1, cfg.steps + 1), workers)
    params = [p for m in models.values() for p in m.parameters()]
    t0, seen = time.perf_counter(), 0
    agg: dict[str, float] = {}
    n_agg = 0
    metrics: dict[str, Any] = {}
    for i, batches in enumerate(loader):
        step = start + 1 + i
        torch.manual_seed(sample_seed(cfg.seed, step, env.rank, 7, 0))  # dropout of this step
        optim.zero_grad(set_to_none=True)
        total = torch.zeros((), device=env.device)
        for role in ROLES:
            b = {k: v.to(env.device, non_blocking=True) for k, v in batches[role].items()}
            with torch.autocast(env.device.type, dtype=dtype, enabled=autocast):
                out = forward(nets[role], b)
            out = _float32(out)
            loss, terms = policy_loss(out, b)
            total = total + loss
            agg[f"train/{role}/loss"] = agg.get(f"train/{role}/loss", 0.0) + loss.item()
            for t, v in terms.items():
                agg[f"train/{role}/{t}"] = agg.get(f"train/{role}/{t}", 0.0) + v.item()
            for t, v in accuracy(out, b).items():  # teacher-forced heads (unet), unlike validation's
                agg[f"train/{role}/{t}"] = agg.get(f"train/{role}/{t}", 0.0) + v
        total.backward()
        if cfg.grad_clip:
            torch.nn.utils.clip_grad_norm_(params, cfg.grad_clip)
        optim.step()
        if averaged is not None:
            update_ema(averaged, models, min(cfg.ema, (1 + step) / (10 + step)))
        n_agg += 1
        seen += cfg.batch_size * len(ROLES) * env.world
        at_val = bool(cfg.val_every) and (step % cfg.val_every == 0 or step == cfg.steps)
        validate = val is not None and at_val
        if validate or step % cfg.log_every == 0 or step == cfg.steps:  # a validation step is a log row
            dt = time.perf_counter() - t0
            metrics = {k: v / n_agg for k, v in agg.items()}
            metrics["samples_per_s"] = seen / max(dt, 1e-9)
            if validate:
                metrics.update(evaluate(averaged or models, val, env.device))
            if main:
                row = {"step": step, "time_s": round(dt, 2), **{k: round(v, 6) for k, v in metrics.items()}}
                rows.append(row)
                _write_log(run / "log.csv", rows)
                for k, v in metrics.items():
                    writer.add_scalar(k, v, step)
                bar.set_postfix(
                    loss=f"{metrics['train/acting/loss']:.2f}/{metrics['train/stabilizing/loss']:.2f}",
                    sps=f"{metrics['samples_per_s']:.1f}",
                )
            agg, n_agg = {}, 0
            t0, seen = time.perf_counter(), 0
        if main and (step % cfg.checkpoint_every == 0 or step == cfg.steps):
            ckpt.save_checkpoint(run, step, models, optim, metrics, averaged)
            plot_losses(run / "log.csv", run / "loss.png")
        bar.update(1)
    bar.close()
    if writer is not None:
        writer.close()
    if env.world > 1:
        dist.barrier()
    return metrics
