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
