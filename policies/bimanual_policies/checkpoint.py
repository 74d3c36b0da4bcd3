"""Checkpoints that load without running code: weights and optimiser tensors in safetensors,
everything else JSON. A shared checkpoint cannot execute anything (no pickle anywhere).

Layout of a run folder::

    runs/NAME/
      config.json            TrainConfig (JSON)
      run.json               data paths, saliency and language descriptions, world size
      language.json          the language encoder's state (vocabulary of 'learned', CLIP path)
      log.csv, tb/           training log (CSV, TensorBoard)
      loss.png               loss curves
      checkpoints/step_0001000/
        acting.safetensors, stabilizing.safetensors   network weights (the average, with TrainConfig.ema)
        acting.train.safetensors, ...                 with TrainConfig.ema: the trained weights, for --resume
        optimizer.safetensors                         optimiser tensors (+ JSON in its metadata)
        state.json                                    step, metrics
      selection.json         (optional) the checkpoint per role that loading defaults to, as
                             written by checkpoint selection (``bimanual ablate``)

An exported run (``results/``) holds only the selected weights of each role, in float16.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path
from typing import Any

import torch
from safetensors.torch import load_file, safe_open, save_file

ROLES = ("acting", "stabilizing")


def step_dir(run: Path, step: int) -> Path:
    return run / "checkpoints" / f"step_{step:07d}"


def list_checkpoints(run: Path) -> list[int]:
    d = Path(run) / "checkpoints"
    if not d.is_dir():
        return []
    steps = []
    for p in d.iterdir():
        if p.name.startswith("step_") and (p / "state.json").is_file():
            steps.append(int(p.name[5:]))
    return sorted(steps)


def default_steps(run: Path, step: int | None = None) -> dict[str, int]:
    """The checkpoint of each role to load: ``step`` for both when given, else the run's
    ``selection.json`` (checkpoint selection), else the last checkpoint."""
    run = Path(run)
    available = list_checkpoints(run)
    if not available:
        raise FileNotFoundError(f"{run} has no checkpoints")
    if step is None and (run / "selection.json").is_file():
        chosen = json.loads((run / "selection.json").read_text())["chosen"]
        return {role: int(chosen[role]) for role in ROLES}
    s = available[-1] if step is None else step
    return {role: s for role in ROLES}


def export_weights(run: Path, steps: dict[str, int], out: Path, dtype: torch.dtype = torch.float16) -> None:
    """Copies each role's selected weights (cast to ``dtype``, without optimiser state) into the
    run folder ``out``, which must already hold the run's JSON files."""
    for role, s in steps.items():
        src = step_dir(run, s)
        dst = step_dir(out, s)
        dst.mkdir(parents=True, exist_ok=True)
        w = load_file(str(src / f"{role}.safetensors"))
        save_file(
            {k: v.to(dtype) if v.is_floating_point() else v for k, v in w.items()},
            str(dst / f"{role}.safetensors"),
        )
        shutil.copyfile(src / "state.json", dst / "state.json")


def _optimizer_to_flat(state: dict[str, Any]) -> tuple[dict[str, torch.Tensor], dict[str, str]]:
    tensors: dict[str, torch.Tensor] = {}
    groups = []
    for g, group in enumerate(state["param_groups"]):
        groups.append({})
        for name, v in group.items():
            if torch.is_tensor(v):
                tensors[f"group.{g}.{name}"] = v.detach().cpu().contiguous()
            else:
                groups[-1][name] = v
    plain: dict[str, Any] = {"param_groups": groups, "state": {}}
    for idx, s in state["state"].items():
        plain["state"][str(idx)] = {}
        for name, v in s.items():
            if torch.is_tensor(v):
                tensors[f"state.{idx}.{name}"] = v.detach().cpu().contiguous()
            else:
                plain["state"][str(idx)][name] = v
    return tensors, {"json": json.dumps(plain)}


def _optimizer_from_flat(tensors: dict[str, torch.Tensor], meta: dict[str, str]) -> dict[str, Any]:
    plain = json.loads(meta["json"])
    state: dict[int, dict[str, Any]] = {int(k): dict(v) for k, v in plain["state"].items()}
    for key, v in tensors.items():
        kind, idx, name = key.split(".", 2)
        if kind == "group":
            plain["param_groups"][int(idx)][name] = v
        else:
            state.setdefault(int(idx), {})[name] = v
    return {"state": state, "param_groups": plain["param_groups"]}


def save_checkpoint(
    run: Path,
    step: int,
    models: dict[str, torch.nn.Module],
    optimizer: torch.optim.Optimizer,
    metrics: dict,
    ema: dict[str, torch.nn.Module] | None = None,
) -> Path:
    """Writes the checkpoint into a temp folder, then renames it (never half a checkpoint). With
    ``ema`` (``TrainConfig.ema``), ``ROLE.safetensors`` holds the averaged weights (what a policy
    loads) and ``ROLE.train.safetensors`` the trained ones (what ``--resume`` continues)."""
    final = step_dir(run, step)
    tmp = final.with_name(f".{final.name}.{os.getpid()}.tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)

    def write(m: torch.nn.Module, name: str) -> None:
        save_file({k: v.detach().cpu().contiguous() for k, v in m.state_dict().items()}, str(tmp / name))

    for role, m in models.items():
        if ema is None:
            write(m, f"{role}.safetensors")
        else:
            write(ema[role], f"{role}.safetensors")
            write(m, f"{role}.train.safetensors")
    tensors, meta = _optimizer_to_flat(optimizer.state_dict())
    save_file(tensors, str(tmp / "optimizer.safetensors"), metadata=meta)
    (tmp / "state.json").write_text(json.dumps({"step": step, "metrics": metrics}, indent=2) + "\n")
    if final.exists():
        shutil.rmtree(final)
    os.replace(tmp, final)
    return final


def load_weights(path: Path, model: torch.nn.Module) -> None:
    if not Path(path).is_file():
        raise FileNotFoundError(f"no weights at {path}")
    model.load_state_dict(load_file(str(path)))


def load_optimizer(path: Path, optimizer: torch.optim.Optimizer) -> None:
    tensors = load_file(str(path))
    with safe_open(str(path), framework="pt") as f:
        meta = f.metadata()
    optimizer.load_state_dict(_optimizer_from_flat(tensors, meta))
