"""The scripted-motion main job writes its pictures and report."""

from __future__ import annotations

import json

from bimanual.cli import main


def test_scripted_motion_writes_pictures_and_report(tmp_path, capsys):
    assert main(["scripted-motion", "--out", str(tmp_path), "--task", "hand_over_item"]) == 0
    for name in ("start.png", "reach.png", "end.png", "report.json"):
        assert (tmp_path / name).stat().st_size > 0
    report = json.loads((tmp_path / "report.json").read_text())
    assert all(r["outcome"] in ("reached", "already_there") for r in report["keyframes"])
    assert "arm moves reached their targets" in capsys.readouterr().out
