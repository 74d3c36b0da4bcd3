"""Evaluation and experiments: the expert through the evaluation loop, the oracle saliency
channel, checkpoint selection, export and the ablation table."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("bimanual_policies")

from bimanual import _native  # noqa: E402
from bimanual.demos.record import record_dataset  # noqa: E402
from bimanual_policies import ablate  # noqa: E402
from bimanual_policies import checkpoint as ckpt  # noqa: E402
from bimanual_policies.config import get_config  # noqa: E402
from bimanual_policies.evaluate import (  # noqa: E402
    EXPERT,
    EXPERT_QUANTIZED,
    SEED_STRIDE,
    ExpertPolicy,
    _oracle_voxels,
    episode_arm,
    evaluate,
    pool_summaries,
)
from bimanual_policies.saliency import NON_TASK_SEGMENTS  # noqa: E402

TASK = "open_drawer"


@pytest.fixture(scope="module")
def demos(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("demos") / "drawer.h5"
    record_dataset(path, TASK, 2, seed=30, progress=False)
    return path


def _expert_rollout(task: str, seed: int, arm: str) -> tuple[bool, int]:
    """The expert on its own: step its actions until it has none or the episode ends."""
    sim = _native.Sim(task)
    sim.reset(seed, arm)
    steps = 0
    while (a := sim.expert_action()) is not None and steps < 25:
        sim.step(a)
        steps += 1
        if sim.success:
            break
    return bool(sim.success), steps


@pytest.mark.parametrize("task", ["open_drawer", "hand_over_item"])
def test_the_expert_through_the_evaluation_loop_scores_what_the_expert_scores(task, tmp_path):
    n, seed = 4, 7
    s = evaluate(EXPERT, task, episodes=n, seed=seed, workers=2, out=tmp_path / "e", progress=False)
    rows = [json.loads(line) for line in (tmp_path / "e" / "episodes.jsonl").open()]
    direct = [_expert_rollout(task, seed * SEED_STRIDE + e, episode_arm(e, n)) for e in range(n)]
    assert [(r["success"], r["steps"]) for r in rows] == direct
    for r in rows:  # the trace has a row per step; the expert's first move is the stabilizing arm's
        assert len(r["trace"]) == r["steps"]
        stab = "right" if r["acting_arm"] == "left" else "left"
        first = r["trace"][0]
        if task == "open_drawer":
            assert first[stab]["outcome"] == "reached"
            assert first[r["acting_arm"]]["outcome"] == "already_there"
        assert all(len(step[a]["target"]) == 7 for step in r["trace"] for a in ("left", "right"))
        # what each hand holds after each step, and where the scene's objects are
        assert all(len(xyz) == 3 for step in r["trace"] for xyz in step["objects"].values())
        if task == "hand_over_item" and r["success"]:  # the stabilizing hand lifts the cube first
            assert any(step[stab]["held"] is not None for step in r["trace"])
            assert r["trace"][-1]["objects"]["cube"][2] > r["trace"][0]["objects"]["cube"][2] + 0.1
    assert s["successes"] == sum(ok for ok, _ in direct) and s["config"] == EXPERT
    assert s["successes"] >= n - 1  # the experts solve 98-100 % of seeds
    with pytest.raises(ValueError, match="output folder"):
        evaluate(EXPERT, task, episodes=1, progress=False)


def test_the_quantized_expert_moves_each_moving_arm_to_its_voxel_centre_and_rotation_bins(tmp_path):
    from bimanual_policies import labels

    size = 50
    env = gym.make("BimanualOpenDrawer-v0", attention_heads=(), voxel_size=size)
    obs, info = env.reset(seed=5, options={"acting_arm": "right"})
    plain, quant = ExpertPolicy(), ExpertPolicy(quantize_voxels=size)
    plain.reset(env)
    quant.reset(env)
    bounds = np.asarray(info["voxel_bounds"], np.float64)
    res = (bounds[1] - bounds[0]) / size
    w = int(_native.ARM_ACTION_DIM)
    moved = 0
    for _ in range(4):
        a, q = plain.act(obs, info), quant.act(obs, info)
        for k, arm in enumerate(_native.ARMS):
            pa, pq = a[k * w : (k + 1) * w], q[k * w : (k + 1) * w]
            here = np.asarray(info["ee_pose"][arm])
            assert np.array_equal(pa[7:], pq[7:])  # gripper and ignore_collisions untouched
            if np.allclose(pa[:3], here[:3], atol=1e-6):
                assert np.array_equal(pa, pq)  # a holding arm is left exactly where it is
                continue
            moved += 1
            idx = labels.voxel_index(pa[:3], bounds, size)
            np.testing.assert_allclose(pq[:3], labels.voxel_centre(idx, bounds, size), atol=1e-6)
            assert np.all(np.abs(pq[:3] - pa[:3]) <= res / 2 + 1e-6)
            assert labels.rotation_angle_between(pq[3:7], pa[3:7]) <= 2.5 * np.sqrt(3) + 1e-3
        obs, _, terminated, _, info = env.step(a)
        assert not terminated
    assert moved >= 3
    s = evaluate(EXPERT_QUANTIZED, "open_drawer", episodes=2, seed=3, out=tmp_path / "q", progress=False)
    assert s["config"] == EXPERT_QUANTIZED and s["successes"] >= 1


def test_eval_on_several_seeds_keeps_each_and_pools_them_into_one_interval(tmp_path, capsys):
    from bimanual_policies.cli import main

    out = tmp_path / "pooled"
    argv = ["eval", "--run", EXPERT, "--task", "open_drawer", "--episodes", "2", "--no-progress"]
    assert main([*argv, "--seeds", "88", "89", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "seed 88: " in printed and "seed 89: " in printed and "seed 88, 89" in printed
    pooled = json.loads((out / "summary.json").read_text())
    per = [json.loads((out / f"seed{s}" / "summary.json").read_text()) for s in (88, 89)]
    assert pooled["seeds"] == [88, 89] and pooled["episodes"] == 4
    assert pooled["successes"] == sum(p["successes"] for p in per)
    assert [r["successes"] for r in pooled["per_seed"]] == [p["successes"] for p in per]
    # the same seed alone gives the same episodes as a single-seed evaluation
    single = evaluate(EXPERT, "open_drawer", episodes=2, seed=88, out=tmp_path / "one", progress=False)
    assert single["successes"] == per[0]["successes"]
    lo, hi = pooled["wilson95"]
    assert 0 <= lo <= pooled["success_rate"] <= hi + 1e-9 and hi <= 1
    with pytest.raises(ValueError, match="seeds repeat"):
        pool_summaries([per[0], per[0]])
    with pytest.raises(ValueError, match="different task"):
        pool_summaries([per[0], {**per[1], "task": "open_jar"}])
    with pytest.raises(SystemExit):  # --seed and --seeds together
        main([*argv, "--seed", "43", "--seeds", "89", "--out", str(out)])


def test_expert_steps_hand_the_first_steps_to_the_expert_and_say_so(tmp_path):
    n, seed = 2, 4
    plain = evaluate(EXPERT, "open_drawer", episodes=n, seed=seed, out=tmp_path / "a", progress=False)
    assert plain["expert_steps"] == 0
    # The quantized expert with every step handed to the exact expert is the exact expert.
    s = evaluate(
        EXPERT_QUANTIZED,
        "open_drawer",
        episodes=n,
        seed=seed,
        out=tmp_path / "b",
        progress=False,
        expert_steps=25,
    )
    assert s["expert_steps"] == 25

    def rows(d: str) -> list[dict]:
        lines = (tmp_path / d / "episodes.jsonl").open()
        return [{k: v for k, v in json.loads(line).items() if k != "wall_s"} for line in lines]

    assert rows("a") == rows("b")
    with pytest.raises(ValueError, match="expert_steps"):
        evaluate(EXPERT, "open_drawer", episodes=1, out=tmp_path / "c", progress=False, expert_steps=-1)

    class Counting(ExpertPolicy):
        calls = 0

        def act(self, obs, info):
            Counting.calls += 1
            return super().act(obs, info)

    from bimanual_policies import evaluate as ev

    env = gym.make("BimanualOpenDrawer-v0", obs_mode="state")
    try:
        for k in (0, 3):
            Counting.calls = 0
            ev._WORKER.update(policy=Counting(), env=env, video=False, expert_steps=k)
            res, _ = ev._run_episode((0, 5, "left", None))
            assert res.steps > 3 and Counting.calls == res.steps - k  # the policy acts only after step k
    finally:
        ev._WORKER.clear()
        env.close()


def test_oracle_saliency_is_one_on_task_object_voxels_and_zero_elsewhere():
    size = 30
    env = gym.make("BimanualPutItemInDrawer-v0", attention_heads=(), voxel_size=size, obs_mode="voxels+rgbd")
    obs, info = env.reset(seed=12)
    vox = _oracle_voxels(env, info, size)
    sim = env.unwrapped.sim
    names = sim.segment_names()
    task_ids = [i for i, n in enumerate(names) if n not in NON_TASK_SEGMENTS]
    assert {names[i] for i in task_ids} >= {"cabinet", "item"}
    bounds = np.asarray(info["voxel_bounds"], np.float32)
    clouds = sim.point_clouds()
    pts = np.concatenate([c["points"] for c in clouds]).astype(np.float32)
    rgb = np.concatenate([c["rgb"] for c in clouds]).astype(np.float32)
    is_task = np.isin(np.concatenate([c["segment"] for c in clouds]), task_ids)
    occ = lambda m: _native.voxelize(pts[m], rgb[m], bounds, size)[-1] > 0  # noqa: E731
    task, other = occ(is_task), occ(~is_task)
    sal = vox[3]
    assert np.array_equal(vox[-1] > 0, task | other)
    assert np.all(sal[task & ~other] == 1.0) and (task & ~other).sum() > 50
    assert np.all(sal[~task] == 0.0)
    mixed = sal[task & other]
    assert np.all((mixed > 0) & (mixed < 1))
    # The rest of the grid is the env's own observation.
    assert np.array_equal(np.delete(vox, 3, axis=0), obs["voxels"])
    env.close()


def test_settings_from_the_command_line():
    s = ablate.settings_from([0, 1, 3, 5], "random-init", oracle=True)
    assert [x.name for x in s] == ["none", "random-init_h1", "random-init_h3", "random-init_h5", "oracle"]
    assert s[2].config(get_config("cpu")).attention_heads == (0, 1, 2)
    assert "ORACLE" in s[-1].label and "RANDOM-INIT" in s[1].label
    assert ablate.settings_from([1], "facebook/dinov2-small", False)[0].name == "dinov2_h1"
    with pytest.raises(ValueError, match="--dinov2"):
        ablate.settings_from([0, 1], None, False)
    with pytest.raises(ValueError, match="0..6"):
        ablate.settings_from([7], "random-init", False)
    with pytest.raises(ValueError, match="nothing to run"):
        ablate.settings_from([], None, False)
    assert ablate.paper_number("open_jar", s[2], ablation=True) is None  # random-init has no paper row
    assert ablate.paper_number("open_jar", s[0], ablation=True) == 40.8
    assert ablate.paper_number("open_drawer", ablate.Setting("dinov2", 1, "facebook/dinov2-small")) == 81.6


def test_ablate_trains_selects_exports_and_tests_each_setting(demos, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    from bimanual_policies.cli import main

    argv = [
        "ablate", "--task", TASK, "--data", str(demos), "--heads", "0", "--saliency", "oracle",
        "--config", "cpu-small", "--steps", "4", "--checkpoint-every", "2", "--val-every", "0",
        "--val-episodes", "2", "--episodes", "2", "--workers", "1", "--no-progress",
    ]  # fmt: skip
    assert main(argv) == 0
    for name in ("none", "oracle"):
        run, out = (
            tmp_path / "runs/ablate" / TASK / name / "seed0",
            tmp_path / "results" / TASK / name / "seed0",
        )
        sel = json.loads((run / "selection.json").read_text())
        assert [e["acting"] for e in sel["sweeps"]["acting"]] == [2, 4]
        assert all(e["stabilizing"] == 4 for e in sel["sweeps"]["acting"])
        assert all(e["acting"] == sel["chosen"]["acting"] for e in sel["sweeps"]["stabilizing"])
        # The export holds only the chosen weights, in float16, and is what the test scored.
        files = sorted(p.relative_to(out).as_posix() for p in out.rglob("*.safetensors"))
        chosen = sel["chosen"]
        assert files == sorted(
            f"checkpoints/step_{chosen[r]:07d}/{r}.safetensors" for r in ("acting", "stabilizing")
        ) or (chosen["acting"] == chosen["stabilizing"] and len(files) == 2)
        assert not list(out.rglob("optimizer.safetensors"))
        assert ckpt.default_steps(out) == chosen
        from safetensors.torch import load_file

        w = load_file(str(ckpt.step_dir(out, chosen["acting"]) / "acting.safetensors"))
        assert all(str(v.dtype) == "torch.float16" for v in w.values() if v.is_floating_point())
        summ = json.loads((out / f"eval_{TASK}_seed88" / "summary.json").read_text())
        assert summ["checkpoints"] == chosen and summ["episodes"] == 2 and summ["setting"] == name
    table = (tmp_path / "results" / TASK / "ablation.md").read_text()
    assert "no attention" in table and "ORACLE" in table and "73.6 %" in table
    assert (tmp_path / "results" / TASK / "ablation.png").stat().st_size > 5000
    assert ablate.failure_category("right arm planning_failed: the goal configuration collides with x") == (
        "goal collides"
    )
    # A second call reuses the complete runs (no retraining) and a changed config is refused.
    before = (tmp_path / "runs/ablate" / TASK / "none" / "seed0" / "log.csv").read_text()
    assert main(argv) == 0
    assert (tmp_path / "runs/ablate" / TASK / "none" / "seed0" / "log.csv").read_text() == before
    assert main([*argv[:-1], "--no-balance-keyframes", "--no-progress"]) == 2
    # More test seeds on a finished setting: only the new seeds are evaluated, then pooled.
    exported = tmp_path / "results" / TASK / "none" / "seed0"
    first = (exported / f"eval_{TASK}_seed88" / "summary.json").read_text()
    assert main([*argv[:-1], "--heads", "0", "--test-seeds", "88", "89", "--no-progress"]) == 0
    assert (exported / f"eval_{TASK}_seed88" / "summary.json").read_text() == first
    s89 = json.loads((exported / f"eval_{TASK}_seed89" / "summary.json").read_text())
    assert s89["episodes"] == 2 and s89["seed"] == 89
    # The exported run is re-evaluated on other seeds by the plain eval command.
    res = evaluate(exported, TASK, episodes=1, seed=5, progress=False)
    sel = json.loads((tmp_path / "runs/ablate" / TASK / "none" / "seed0" / "selection.json").read_text())
    assert res["checkpoints"] == sel["chosen"]
    # The Q-map diagnostic of an exported run on held-out demos: a figure and its numbers.
    q = tmp_path / "qmap.png"
    assert (
        main(
            [
                "qmap",
                "--run",
                str(tmp_path / "results" / TASK / "oracle" / "seed0"),
                "--data",
                str(demos),
                "--out",
                str(q),
            ]
        )
        == 0
    )
    stats = json.loads(q.with_suffix(".json").read_text())
    assert set(stats) == {"acting", "stabilizing"} and stats["acting"]["samples"] > 0
    assert 0 <= stats["acting"]["translation_within_3_voxels"] <= 1 and q.stat().st_size > 10000
    rows = stats["acting"]["per_sample"]
    assert len(rows) == stats["acting"]["samples"] and {r["frame"] for r in rows} >= {0}
    starts = [r["translation_error_voxels"] for r in rows if r["frame"] == 0]
    assert stats["acting"]["start_frame_samples"] == len(starts) > 0
    assert stats["acting"]["start_frame_translation_error_median_voxels"] == float(np.median(starts))
    # The exported results alone are enough to skip a finished setting: without the training
    # runs (a fresh clone with results/), a rerun neither retrains nor re-tests.
    summary = exported / f"eval_{TASK}_seed88" / "summary.json"
    tested = summary.read_text()
    shutil.rmtree(tmp_path / "runs/ablate")
    assert main(argv) == 0
    assert not (tmp_path / "runs/ablate").exists() and summary.read_text() == tested


def test_a_finished_setting_is_matched_on_the_config_fields_not_the_name(tmp_path):
    cfg = get_config("cpu").replace(steps=10)
    (tmp_path / "config.json").write_text(json.dumps({**cfg.to_dict(), "name": "renamed"}))
    assert ablate._same_config(tmp_path, cfg)  # a run of the same config under an older name
    assert not ablate._same_config(tmp_path, cfg.replace(steps=11))
    assert not ablate._same_config(tmp_path / "missing", cfg)
