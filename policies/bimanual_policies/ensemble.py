"""Ensembles: several independently trained runs of one config as one policy.

Each role's networks vote by their probabilities: the translation classes (the S^3 voxels and,
with ``ModelConfig.stay_class``, "stay") are averaged as probabilities, the arg-max of the mean
picks the voxel, and every member's heads (rotation, gripper, collision, arm id) read their own
features at *that* voxel (the U-Net's heads read at a voxel, ``VoxelUNet.reads_at_voxel``), and are
averaged the same way. Why: a 10-demo network is right on a move about 80 % of the time, and
its errors differ from one training seed to the next; an episode needs every move right.

An ensemble is a run folder (``make_ensemble``, ``bimanual ensemble``) that ``BimanualPolicy.load``
and ``bimanual eval`` read as any run: ``config.json`` and ``language.json`` are its members'
(which must agree on everything but the training seed), and ``ensemble.json`` names the members,
by their paths relative to the folder, and the checkpoints they contribute; the weights stay in
the members' folders (``results/<config>/<demos>/<task>/<setting>/ensemble`` beside its
``seed<k>`` members holds no weights of its own).

A member may supply one role only (its ``steps`` name the roles it supplies): ``compose`` writes a
policy whose acting networks come from some runs and its stabilizing ones from others, each built
from its own run's config. VoxAct-B trains the two roles as separate networks, so a change that
helps one role (an input channel, a label rule) can be kept for that role alone. The two roles'
runs must agree on what the policy itself reads (``POLICY_FIELDS``: the observation, the arm
input, the offset head, the hold rule) and on the language encoder.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path
from typing import Any

import torch
from torch import nn

from bimanual_policies import checkpoint as ckpt
from bimanual_policies.config import TrainConfig
from bimanual_policies.data import ROLES
from bimanual_policies.model import PolicyOutput, unflat_voxels

#: The file that makes a run folder an ensemble.
ENSEMBLE_FILE = "ensemble.json"


def _mean_log_prob(logits: list[torch.Tensor], dim: int) -> torch.Tensor:
    """log of the mean of the members' softmax probabilities along ``dim`` (float32)."""
    lp = torch.stack([torch.log_softmax(x.float(), dim=dim) for x in logits])
    return torch.logsumexp(lp, dim=0) - torch.log(torch.tensor(float(len(logits))))


class EnsembleNet(nn.Module):
    """One role's members as one network: ``forward`` takes and returns what a member's does, with
    log mean probabilities in place of logits (an arg-max reads them the same way)."""

    def __init__(self, members: list[nn.Module]):
        super().__init__()
        if len(members) < 2:
            raise ValueError(f"an ensemble needs at least 2 members, got {len(members)}")
        self.members = nn.ModuleList(members)
        self.reads_at_voxel = bool(getattr(members[0], "reads_at_voxel", False))

    def forward(self, voxels, low_dim, lang, lang_mask, arm=None, at=None, bounds=None) -> PolicyOutput:
        kw = {} if bounds is None else {"bounds": bounds}
        # Members with a trunk (the U-Net) run their convolutions once: the heads are read from
        # it, first at ``at`` or each member's own arg-max, then at the ensemble's voxel.
        if all(hasattr(m, "trunk") for m in self.members):
            trunks = [m.trunk(voxels, low_dim, lang, lang_mask, arm, **kw) for m in self.members]

            def heads_at(at):
                return [m.read(t, at) for m, t in zip(self.members, trunks, strict=True)]
        else:

            def heads_at(at):
                return [m(voxels, low_dim, lang, lang_mask, arm, at, **kw) for m in self.members]

        outs = heads_at(at)
        b = voxels.shape[0]
        shape = outs[0].translation.shape
        stays = [o.stay for o in outs]
        if any(s is None for s in stays) and not all(s is None for s in stays):
            raise ValueError("the ensemble's members disagree on the stay class")
        cls = [
            o.translation.reshape(b, -1)
            if o.stay is None
            else torch.cat([o.translation.reshape(b, -1), o.stay[:, None]], 1)
            for o in outs
        ]
        trans = _mean_log_prob(cls, 1)
        stay = None if stays[0] is None else trans[:, -1]
        q = trans[:, : shape[1:].numel()].reshape(shape)
        if self.reads_at_voxel and at is None:  # every member's heads at the ensemble's voxel
            at = unflat_voxels(q.reshape(b, -1).argmax(-1), shape[-1])
            outs = heads_at(at)
        offsets = [o.offset for o in outs]
        return PolicyOutput(
            translation=q,
            rotation=_mean_log_prob([o.rotation for o in outs], -1),
            gripper=_mean_log_prob([o.gripper for o in outs], -1),
            collision=_mean_log_prob([o.collision for o in outs], -1),
            arm=_mean_log_prob([o.arm for o in outs], -1),
            stay=stay,
            offset=None if offsets[0] is None else torch.stack(offsets).mean(0),
        )


#: The config fields that the policy reads for both roles (``BimanualPolicy.predict`` and the
#: evaluation's env), which the runs of a composed policy must share. Dotted: a model field.
POLICY_FIELDS = (
    "saliency",
    "attention_heads",
    "dinov2",
    "attention_input_size",
    "attention_precision",
    "hold_keyframes",
    "model.voxel_size",
    "model.arm_input",
    "model.translation_offset",
)


def members(run: str | Path) -> list[dict[str, Any]] | None:
    """The members of the ensemble at ``run`` (``ensemble.json``: each ``run``, relative to the
    folder, and its ``steps``), or None for a plain run."""
    f = Path(run) / ENSEMBLE_FILE
    if not f.is_file():
        return None
    return list(json.loads(f.read_text())["members"])


def member_steps(group: list[dict[str, Any]]) -> dict[str, list[int]]:
    """Per role, the checkpoints of the members that supply it, in order (what an evaluation of
    the ensemble records)."""
    return {role: [int(m["steps"][role]) for m in group if role in m["steps"]] for role in ROLES}


def load_models(run: str | Path, cfg: TrainConfig, lang_dim: int) -> dict[str, nn.Module]:
    """Each role's network of the ensemble at ``run``: an ``EnsembleNet`` of the members that
    supply the role, or that member's network where one does (a composed policy). Each member's
    networks are built from its own folder's ``config.json`` (as ``train.build_models`` builds a
    run's; ``cfg`` where a member folder has none) and its weights loaded from there."""
    from bimanual_policies.train import build_models

    run = Path(run)
    group = members(run)
    if group is None:
        raise FileNotFoundError(f"{run} is not an ensemble (no {ENSEMBLE_FILE})")
    nets: dict[str, list[nn.Module]] = {role: [] for role in ROLES}
    for m in group:
        src = run / m["run"]
        available = ckpt.list_checkpoints(src)
        own = TrainConfig.load(src / "config.json") if (src / "config.json").is_file() else cfg
        for role, net in build_models(own, lang_dim, [r for r in ROLES if r in m["steps"]]).items():
            step = int(m["steps"][role])
            if step not in available:
                raise FileNotFoundError(f"{run}: member {src} has no checkpoint at step {step}")
            ckpt.load_weights(ckpt.step_dir(src, step) / f"{role}.safetensors", net)
            nets[role].append(net)
    missing = [role for role in ROLES if not nets[role]]
    if missing:
        raise ValueError(f"{run}: no member of {ENSEMBLE_FILE} supplies the {' and '.join(missing)} role")
    return {role: n[0] if len(n) == 1 else EnsembleNet(n) for role, n in nets.items()}


def _comparable(cfg: TrainConfig) -> dict[str, Any]:
    d = cfg.to_dict()
    d.pop("seed")
    return d


def make_ensemble(
    runs: list[str | Path], out: str | Path, checkpoints: list[int] | None = None
) -> dict[str, Any]:
    """Writes the ensemble of ``runs`` (each at its chosen checkpoints: ``selection.json``, else
    the last) to the run folder ``out``, and returns its ``ensemble.json``. The runs must share
    their config but for the seed, and their language encoder; ``out`` must not exist yet.
    ``checkpoints``: one run's checkpoints at these steps instead (both roles at each step; a
    snapshot ensemble, no more training)."""
    runs = [Path(r) for r in runs]
    out = Path(out)
    if checkpoints is not None:
        if len(runs) != 1:
            raise ValueError(
                f"checkpoints make an ensemble of one run's steps: give one run, got {len(runs)}"
            )
        if len(set(checkpoints)) != len(checkpoints) or len(checkpoints) < 2:
            raise ValueError(f"an ensemble needs at least 2 distinct checkpoints, got {list(checkpoints)}")
        available = ckpt.list_checkpoints(runs[0])
        missing = [s for s in checkpoints if s not in available]
        if missing:
            raise FileNotFoundError(f"{runs[0]}: no checkpoint at steps {missing} (have {available})")
        steps = [{role: int(s) for role in ROLES} for s in checkpoints]
        runs = runs * len(checkpoints)
    elif len(runs) < 2:
        raise ValueError(f"an ensemble needs at least 2 runs, got {len(runs)}")
    elif len({r.resolve() for r in runs}) != len(runs):
        raise ValueError(f"a run is listed twice: {[str(r) for r in runs]}")
    if out.exists():
        raise FileExistsError(f"{out} exists: an ensemble is written to a new folder")
    cfgs, langs = [], []
    for r in runs:
        if not (r / "config.json").is_file():
            raise FileNotFoundError(f"{r} is not a training run (no config.json)")
        if members(r) is not None:
            raise ValueError(f"{r} is an ensemble itself: list its members instead")
        cfgs.append(TrainConfig.load(r / "config.json"))
        langs.append(json.loads((r / "language.json").read_text()))
    for r, c, lang in zip(runs[1:], cfgs[1:], langs[1:], strict=True):
        if _comparable(c) != _comparable(cfgs[0]):
            diff = sorted(k for k, v in _comparable(c).items() if _comparable(cfgs[0]).get(k) != v)
            raise ValueError(f"{r} has another config than {runs[0]} (differs in {diff}): not one ensemble")
        if lang != langs[0]:
            raise ValueError(f"{r} has another language encoder than {runs[0]}")
    if checkpoints is None:
        steps = [ckpt.default_steps(r) for r in runs]
    out.mkdir(parents=True)
    try:
        shutil.copyfile(runs[0] / "config.json", out / "config.json")
        shutil.copyfile(runs[0] / "language.json", out / "language.json")
        info = {
            "rule": "mean of the members' probabilities; the heads read at the mean's arg-max voxel",
            "members": [
                {"run": os.path.relpath(r.resolve(), out.resolve()), "seed": c.seed, "steps": st}
                for r, c, st in zip(runs, cfgs, steps, strict=True)
            ],
        }
        (out / ENSEMBLE_FILE).write_text(json.dumps(info, indent=2) + "\n")
    except Exception:
        shutil.rmtree(out)  # nothing half-written stays behind
        raise
    return info


def _policy_fields(cfg: TrainConfig) -> dict[str, Any]:
    d = cfg.to_dict()
    return {f: d["model"][f[6:]] if f.startswith("model.") else d[f] for f in POLICY_FIELDS}


def compose(acting: list[str | Path], stabilizing: list[str | Path], out: str | Path) -> dict[str, Any]:
    """Writes the policy whose acting networks are ``acting``'s runs and whose stabilizing ones are
    ``stabilizing``'s (each at its chosen checkpoints: ``selection.json``, else the last) to the new
    run folder ``out``, and returns its ``ensemble.json``. Several runs for a role are that role's
    ensemble and must share their config but for the seed; the two roles' runs may differ in
    everything but ``POLICY_FIELDS`` and the language encoder. ``config.json`` is the first acting
    run's (what the policy reads for both roles, the same in all of them)."""
    roles = {"acting": [Path(r) for r in acting], "stabilizing": [Path(r) for r in stabilizing]}
    out = Path(out)
    for role, runs in roles.items():
        if not runs:
            raise ValueError(f"a composed policy needs at least one {role} run")
        if len({r.resolve() for r in runs}) != len(runs):
            raise ValueError(f"a {role} run is listed twice: {[str(r) for r in runs]}")
    if out.exists():
        raise FileExistsError(f"{out} exists: a composed policy is written to a new folder")
    cfgs: dict[str, list[TrainConfig]] = {}
    langs = []
    for role, runs in roles.items():
        cfgs[role] = []
        for r in runs:
            if not (r / "config.json").is_file():
                raise FileNotFoundError(f"{r} is not a training run (no config.json)")
            if members(r) is not None:
                raise ValueError(f"{r} is an ensemble itself: list its members instead")
            cfgs[role].append(TrainConfig.load(r / "config.json"))
            langs.append((r, json.loads((r / "language.json").read_text())))
        first = _comparable(cfgs[role][0])
        for r, c in zip(runs[1:], cfgs[role][1:], strict=True):
            if _comparable(c) != first:
                diff = sorted(k for k, v in _comparable(c).items() if first.get(k) != v)
                raise ValueError(
                    f"{r} has another config than {runs[0]} (differs in {diff}): not one {role} ensemble"
                )
    ref = _policy_fields(cfgs["acting"][0])
    for role in ROLES:
        for r, c in zip(roles[role], cfgs[role], strict=True):
            got = _policy_fields(c)
            diff = sorted(k for k in POLICY_FIELDS if got[k] != ref[k])
            if diff:
                raise ValueError(
                    f"{r} differs from {roles['acting'][0]} in {diff}, which the policy reads for both "
                    "roles: they cannot act as one policy"
                )
    for r, lang in langs[1:]:
        if lang != langs[0][1]:
            raise ValueError(f"{r} has another language encoder than {langs[0][0]}")
    out.mkdir(parents=True)
    try:
        shutil.copyfile(roles["acting"][0] / "config.json", out / "config.json")
        shutil.copyfile(roles["acting"][0] / "language.json", out / "language.json")
        info = {
            "rule": "per role, its runs' networks (their probabilities averaged where there are several)",
            "members": [
                {
                    "run": os.path.relpath(r.resolve(), out.resolve()),
                    "seed": c.seed,
                    "config": c.name,
                    "steps": {role: ckpt.default_steps(r)[role]},
                }
                for role in ROLES
                for r, c in zip(roles[role], cfgs[role], strict=True)
            ],
        }
        (out / ENSEMBLE_FILE).write_text(json.dumps(info, indent=2) + "\n")
    except Exception:
        shutil.rmtree(out)  # nothing half-written stays behind
        raise
    return info
