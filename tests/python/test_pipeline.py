"""The main job runs end to end at its smallest scale and writes its report."""

from __future__ import annotations

from bimanual_policies.pipeline import MainJobConfig, main_job


def test_main_job_writes_a_report(tmp_path):
    report = main_job(
        MainJobConfig(
            out=str(tmp_path),
            episodes=1,
            train_demos=2,
            train_steps=4,
            checkpoints=2,
            val_episodes=1,
            eval_episodes=2,
            eval_workers=1,
        )
    )
    text = report.read_text()
    assert "## Scripted motion" in text and "## Expert demonstrations" in text
    assert "RANDOM weights" in text
    for task in ("open_jar", "open_drawer", "put_item_in_drawer", "hand_over_item"):
        assert f"| {task} |" in text
    assert (tmp_path / "observation.png").stat().st_size > 0
    assert "## Policy training" in text and "| acting |" in text
    assert (tmp_path / "run" / "loss.png").stat().st_size > 0
    assert "## Evaluation" in text and "| scripted expert | 2/2" in text and "| trained `cpu` policy" in text
    assert "### Checkpoint selection" in text and "Chosen: acting" in text and "committed full runs" in text
    assert len((tmp_path / "eval_policy" / "episodes.jsonl").read_text().splitlines()) == 2
    assert (tmp_path / "episode.png").stat().st_size > 5000 and "![episode](episode.png)" in text


def test_the_budget_follows_the_cpu_and_explicit_fields_win():
    import pytest

    from bimanual_policies.pipeline import BUDGETS, auto_budget

    auto = MainJobConfig().resolved()
    assert auto.budget == auto_budget() and auto.train_steps == BUDGETS[auto.budget].train_steps
    f32 = MainJobConfig(budget="float32", train_steps=40).resolved()
    assert (f32.train_demos, f32.train_steps, f32.checkpoints) == (BUDGETS["float32"].train_demos, 40, 1)
    with pytest.raises(ValueError, match="budget must be"):
        MainJobConfig(budget="fast").resolved()
    with pytest.raises(ValueError, match="divide train_steps"):
        MainJobConfig(train_steps=5, checkpoints=2).resolved()


def test_the_main_job_cli_takes_budget_fields():
    import argparse

    from bimanual_policies.cli import add_main_job_arguments

    p = argparse.ArgumentParser()
    add_main_job_arguments(p)
    args = p.parse_args(["--train_steps", "7", "--budget", "float32"])
    assert args.train_steps == 7 and args.train_demos is None and args.budget == "float32"
