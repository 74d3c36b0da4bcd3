"""The main job runs end to end at its smallest scale and writes its report."""

from __future__ import annotations

from bimanual.pipeline import MainJobConfig, main_job


def test_main_job_writes_a_report(tmp_path):
    report = main_job(MainJobConfig(out=str(tmp_path), episodes=1, train_steps=4))
    text = report.read_text()
    assert "## Scripted motion" in text and "## Expert demonstrations" in text
    assert "RANDOM weights" in text
    for task in ("open_jar", "open_drawer", "put_item_in_drawer", "hand_over_item"):
        assert f"| {task} |" in text
    assert (tmp_path / "observation.png").stat().st_size > 0
    assert "## Policy training" in text and "| acting |" in text
    assert (tmp_path / "run" / "loss.png").stat().st_size > 0
