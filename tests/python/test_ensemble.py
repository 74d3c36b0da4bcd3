"""Ensembles (``bimanual ensemble``): several training runs of one config as one policy, on runs
the tests train themselves."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch

pytest.importorskip("bimanual_policies")

from bimanual.demos.record import record_dataset  # noqa: E402
from bimanual_policies import checkpoint as ckpt  # noqa: E402
from bimanual_policies.config import get_config  # noqa: E402
from bimanual_policies.ensemble import EnsembleNet, make_ensemble  # noqa: E402
from bimanual_policies.evaluate import evaluate  # noqa: E402
from bimanual_policies.model import VoxelUNet, random_batch  # noqa: E402
from bimanual_policies.policy import BimanualPolicy  # noqa: E402
from bimanual_policies.train import train  # noqa: E402


def _cfg(seed: int, **kw):
    return get_config("cpu-small").replace(
        steps=4, log_every=1, checkpoint_every=2, val_every=0, language="learned", seed=seed, **kw
    )


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> list[Path]:
    root = tmp_path_factory.mktemp("ensemble")
    demos = root / "drawer.h5"
    record_dataset(demos, "open_drawer", 2, seed=20, progress=False)
    out = []
    for seed in (0, 1):
        train(_cfg(seed), demos, root / f"seed{seed}", progress=False)
        out.append(root / f"seed{seed}")
    return out


def test_the_ensemble_averages_its_members_probabilities_and_reads_the_heads_at_its_voxel():
    cfg = get_config("cpu-small").replace(hold_keyframes=True, model={"stay_class": True}).model
    torch.manual_seed(0)
    members = [VoxelUNet(cfg, 10, 16).eval() for _ in range(3)]
    net = EnsembleNet(members).eval()
    b = random_batch(cfg, 10, 16, batch=2, seed=1)
    args = (b["voxels"], b["low_dim"], b["lang"], b["lang_mask"], b["arm"])
    with torch.no_grad():
        out = net(*args)
        outs = [m(*args) for m in members]
        s = cfg.voxel_size
        probs = torch.stack(
            [torch.cat([o.translation.reshape(2, -1), o.stay[:, None]], 1).softmax(1) for o in outs]
        ).mean(0)
        assert torch.allclose(out.translation.reshape(2, -1).exp(), probs[:, :-1], atol=1e-6)
        assert torch.allclose(out.stay.exp(), probs[:, -1], atol=1e-6)
        flat = probs[:, :-1].argmax(1)
        at = torch.stack([flat // (s * s), (flat // s) % s, flat % s], 1)
        heads = [m(*args, at) for m in members]  # every member's heads at the ensemble's voxel
        rot = torch.stack([h.rotation.softmax(-1) for h in heads]).mean(0)
        assert torch.allclose(out.rotation.exp(), rot, atol=1e-6)
        grip = torch.stack([h.gripper.softmax(-1) for h in heads]).mean(0)
        assert torch.allclose(out.gripper.exp(), grip, atol=1e-6)
    with pytest.raises(ValueError, match="at least 2 members"):
        EnsembleNet(members[:1])


class _ForwardOnly(torch.nn.Module):
    """A member seen through its ``forward`` alone (no trunk): the two-pass ensemble."""

    def __init__(self, net: torch.nn.Module):
        super().__init__()
        self.net, self.reads_at_voxel = net, net.reads_at_voxel

    def forward(self, *args, **kw):
        return self.net(*args, **kw)


def test_the_ensemble_runs_each_members_convolutions_once_with_the_two_pass_result(monkeypatch):
    cfg = get_config("cpu-small").replace(hold_keyframes=True, model={"stay_class": True}).model
    torch.manual_seed(0)
    members = [VoxelUNet(cfg, 10, 16).eval() for _ in range(3)]
    b = random_batch(cfg, 10, 16, batch=2, seed=3)
    args = (b["voxels"], b["low_dim"], b["lang"], b["lang_mask"], b["arm"])
    with torch.no_grad():
        two_pass = EnsembleNet([_ForwardOnly(m) for m in members])(*args)
        calls = []
        for m in members:
            monkeypatch.setattr(m, "trunk", lambda *a, _f=m.trunk, **k: calls.append(1) or _f(*a, **k))
        once = EnsembleNet(members)(*args)
    assert len(calls) == 3  # one trunk per member, not two
    for name in ("translation", "stay", "rotation", "gripper", "collision", "arm"):
        assert torch.equal(getattr(once, name), getattr(two_pass, name)), name


def test_make_ensemble_writes_a_run_that_loads_acts_and_evaluates(runs, tmp_path):
    out = tmp_path / "ens"
    info = make_ensemble(runs, out)
    assert [m["seed"] for m in info["members"]] == [0, 1]
    assert json.loads((out / "ensemble.json").read_text()) == info
    assert ckpt.list_checkpoints(out) == []  # the weights stay in the members' folders
    assert [(out / m["run"]).resolve() for m in info["members"]] == [r.resolve() for r in runs]
    policy = BimanualPolicy.load(out)
    assert all(isinstance(m, EnsembleNet) and len(m.members) == 2 for m in policy.models.values())
    # the members' weights are the runs' chosen ones, unchanged
    single = BimanualPolicy.load(runs[1])
    for role in ("acting", "stabilizing"):
        got = policy.models[role].members[1].state_dict()
        for k, v in single.models[role].state_dict().items():
            assert torch.equal(got[k], v), k
    env = gym.make("BimanualOpenDrawer-v0", attention_heads=(), voxel_size=policy.cfg.model.voxel_size)
    obs, info_ = env.reset(seed=3)
    a = policy.act(obs, {**info_, "episode_step": 0})
    assert a.shape == (18,) and np.all(np.isfinite(a))
    s = evaluate(out, "open_drawer", episodes=1, seed=7, out=tmp_path / "eval", progress=False)
    steps = [ckpt.default_steps(r) for r in runs]
    assert s["episodes"] == 1
    assert s["checkpoints"] == {role: [st[role] for st in steps] for role in ("acting", "stabilizing")}
    with pytest.raises(ValueError, match="an ensemble"):
        BimanualPolicy.load(out, acting_step=2)
    evaluate(out, "open_drawer", episodes=1, seed=7, out=tmp_path / "eval2", progress=False)

    def episodes(d: Path) -> list[dict]:
        rows = [json.loads(line) for line in (d / "episodes.jsonl").open()]
        return [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]

    assert episodes(tmp_path / "eval") == episodes(tmp_path / "eval2")  # deterministic for a seed


def test_make_ensemble_refuses_what_is_not_one_ensemble(runs, tmp_path, monkeypatch):
    with pytest.raises(ValueError, match="at least 2 runs"):
        make_ensemble(runs[:1], tmp_path / "a")
    with pytest.raises(ValueError, match="listed twice"):
        make_ensemble([runs[0], runs[0]], tmp_path / "b")
    with pytest.raises(FileNotFoundError, match="not a training run"):
        make_ensemble([runs[0], tmp_path], tmp_path / "c")
    (tmp_path / "exists").mkdir()
    with pytest.raises(FileExistsError):
        make_ensemble(runs, tmp_path / "exists")
    other = tmp_path / "other"
    other.mkdir()
    for f in ("language.json", "selection.json"):
        if (runs[1] / f).exists():
            (other / f).write_text((runs[1] / f).read_text())
    cfg = json.loads((runs[1] / "config.json").read_text())
    cfg["lr"] = cfg["lr"] * 2
    (other / "config.json").write_text(json.dumps(cfg))
    with pytest.raises(ValueError, match=r"another config .*'lr'"):
        make_ensemble([runs[0], other], tmp_path / "d")
    assert not (tmp_path / "d").exists()  # nothing half-written
    ens = tmp_path / "ens"
    make_ensemble(runs, ens)
    with pytest.raises(ValueError, match="an ensemble itself"):
        make_ensemble([ens, runs[0]], tmp_path / "e")


def test_a_snapshot_ensemble_takes_one_runs_checkpoints(runs, tmp_path):
    info = make_ensemble(runs[:1], tmp_path / "snap", checkpoints=[2, 4])
    assert [m["steps"] for m in info["members"]] == [
        {"acting": 2, "stabilizing": 2},
        {"acting": 4, "stabilizing": 4},
    ]
    policy = BimanualPolicy.load(tmp_path / "snap")
    early = BimanualPolicy.load(runs[0], step=2)
    for k, v in early.models["acting"].state_dict().items():
        assert torch.equal(policy.models["acting"].members[0].state_dict()[k], v), k
    with pytest.raises(FileNotFoundError, match="no checkpoint at steps \\[3\\]"):
        make_ensemble(runs[:1], tmp_path / "x", checkpoints=[2, 3])
    with pytest.raises(ValueError, match="give one run"):
        make_ensemble(runs, tmp_path / "y", checkpoints=[2, 4])
    with pytest.raises(ValueError, match="2 distinct checkpoints"):
        make_ensemble(runs[:1], tmp_path / "z", checkpoints=[2, 2])


def test_the_ensemble_command(runs, tmp_path, capsys):
    from bimanual_policies.cli import main

    assert main(["ensemble", "--runs", *map(str, runs), "--out", str(tmp_path / "ens")]) == 0
    assert "ensemble of 2 runs" in capsys.readouterr().out
    assert main(["ensemble", "--runs", str(runs[0]), "--out", str(tmp_path / "one")]) == 2
    assert "at least 2 runs" in capsys.readouterr().err


def test_a_composed_policy_takes_each_role_from_its_own_runs_and_configs(runs, tmp_path):
    from bimanual_policies.ensemble import compose

    demos = next(runs[0].parent.glob("*.h5"))
    arm = tmp_path / "arm"  # another model config: the arm as a U-Net channel
    train(_cfg(2, model={"unet_arm_channel": True}), demos, arm, progress=False)
    info = compose(runs, [arm], tmp_path / "composed")
    assert [(m["seed"], list(m["steps"])) for m in info["members"]] == [
        (0, ["acting"]),
        (1, ["acting"]),
        (2, ["stabilizing"]),
    ]
    policy = BimanualPolicy.load(tmp_path / "composed")
    acting, stab = policy.models["acting"], policy.models["stabilizing"]
    assert isinstance(acting, EnsembleNet) and [m.arm_channel for m in acting.members] == [False, False]
    assert isinstance(stab, VoxelUNet) and stab.arm_channel  # one run: its own network
    for net, run, role in ((acting.members[1], runs[1], "acting"), (stab, arm, "stabilizing")):
        want = BimanualPolicy.load(run).models[role].state_dict()
        for k, v in net.state_dict().items():
            assert torch.equal(v, want[k]), (run, k)
    s = evaluate(
        tmp_path / "composed", "open_drawer", episodes=1, seed=7, out=tmp_path / "eval", progress=False
    )
    assert s["checkpoints"] == {
        "acting": [ckpt.default_steps(r)["acting"] for r in runs],
        "stabilizing": [ckpt.default_steps(arm)["stabilizing"]],
    }
    with pytest.raises(ValueError, match=r"another config .*'model'.*stabilizing ensemble"):
        compose([runs[0]], [arm, runs[1]], tmp_path / "mixed")  # one role's runs: one config


def test_compose_refuses_runs_that_cannot_act_as_one_policy(runs, tmp_path):
    from bimanual_policies.cli import main
    from bimanual_policies.ensemble import compose

    with pytest.raises(ValueError, match="at least one stabilizing run"):
        compose([runs[0]], [], tmp_path / "a")
    other = tmp_path / "other"
    shutil.copytree(runs[1], other)
    cfg = json.loads((runs[1] / "config.json").read_text())
    cfg["model"]["arm_input"] = False  # the policy feeds the arm to both roles or to neither
    (other / "config.json").write_text(json.dumps(cfg))
    with pytest.raises(ValueError, match=r"model.arm_input.*both roles"):
        compose([runs[0]], [other], tmp_path / "b")
    assert not (tmp_path / "b").exists()
    cfg = json.loads((runs[1] / "config.json").read_text())
    cfg["lr"] = cfg["lr"] * 2  # one role's runs are one ensemble: one config
    (other / "config.json").write_text(json.dumps(cfg))
    with pytest.raises(ValueError, match=r"another config .*'lr'.*stabilizing ensemble"):
        compose([runs[0]], [runs[1], other], tmp_path / "c")
    assert compose([runs[0]], [other], tmp_path / "d")  # across roles the training may differ
    assert main(["ensemble", "--acting", str(runs[0]), "--out", str(tmp_path / "e")]) == 2
    assert (
        main(
            [
                "ensemble",
                "--acting",
                str(runs[0]),
                "--stabilizing",
                str(runs[1]),
                "--out",
                str(tmp_path / "f"),
            ]
        )
        == 0
    )
    assert (tmp_path / "f" / "ensemble.json").is_file()
