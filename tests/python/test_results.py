"""The results tables are generated from results/: the committed README and docs/results.md equal
what ``bimanual results`` generates, and the generator pools test episodes, computes the Wilson
interval and counts only the test seeds 88-91 (never the validation seed 43)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from bimanual.cli import main
from bimanual_policies import results as R
from bimanual_policies.evaluate import wilson_interval

ROOT = Path(__file__).resolve().parents[2]


def test_committed_tables_equal_the_generated_ones(capsys):
    """Fails when README.md's results table or docs/results.md's tables are stale: run
    `bimanual results` and commit."""
    rc = main(
        [
            "results",
            "--check",
            "--results",
            str(ROOT / "results"),
            "--readme",
            str(ROOT / "README.md"),
            "--docs",
            str(ROOT / "docs/results.md"),
        ]
    )
    out = capsys.readouterr()
    assert rc == 0, out.out + out.err


def _test(run: Path, task: str, seed: int, wins: int, n: int = 25, suffix: str = "") -> None:
    folder = run / f"eval_{task}_seed{seed}{suffix}"
    folder.mkdir(parents=True)
    summary = {
        "run": str(run),
        "task": task,
        "seed": seed,
        "episodes": n,
        "successes": wins,
        "expert_steps": 0,
    }
    (folder / "summary.json").write_text(json.dumps(summary))
    rows = [
        {
            "episode": e,
            "steps": 3 + e % 5,
            "success": e < wins,
            "failure_reason": "" if e < wins else "left: inverse kinematics failed for the target",
        }
        for e in range(n)
    ]
    (folder / "episodes.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))


def _cli(tree: Path, readme: Path, docs: Path, *extra: str) -> int:
    return main(["results", *extra, "--results", str(tree), "--readme", str(readme), "--docs", str(docs)])


def _files(tmp_path: Path) -> tuple[Path, Path]:
    readme, docs = tmp_path / "README.md", tmp_path / "results.md"
    readme.write_text("# top\n\n" + "\n".join(R.README_MARKERS) + "\n\n## after\n")
    docs.write_text("# docs\n" + "\n".join(R.DOCS_MARKERS) + "\n")
    return readme, docs


@pytest.fixture
def tree(tmp_path, monkeypatch):
    """cpu/10/open_drawer/none: seed0 tested on 88 (10/25) and 89 (15/25), plus a validation
    folder (seed 43, 25/25), a suffixed old test and a seed-92 folder, none of which count; seed1
    on 88 (5/25). cpu/100/open_drawer/none/seed0 on 88 (20/25). An older config, ``old``, with a
    perfect open_jar cell the headline must not show."""
    monkeypatch.setenv("GIT_DIR", str(tmp_path / "no-git"))  # recency from file times, not a repo
    root = tmp_path / "results"
    cell = root / "cpu" / "10" / "open_drawer" / "none"
    _test(cell / "seed0", "open_drawer", 88, 10)
    _test(cell / "seed0", "open_drawer", 89, 15)
    _test(cell / "seed0", "open_drawer", 43, 25)
    _test(cell / "seed0", "open_drawer", 88, 25, suffix="_checked-hold")
    _test(cell / "seed0", "open_drawer", 92, 25)
    _test(cell / "seed1", "open_drawer", 88, 5)
    (cell / "seed0" / "selection.json").write_text(
        json.dumps(
            {
                "chosen": {"acting": 500, "stabilizing": 1000},
                "sweeps": {"acting": [{"acting": 500, "stabilizing": 1000, "successes": 4, "episodes": 10}]},
            }
        )
    )
    _test(root / "cpu" / "100" / "open_drawer" / "none" / "seed0", "open_drawer", 88, 20)
    _test(root / "old" / "10" / "open_jar" / "none" / "seed0", "open_jar", 88, 25)
    (root / "cpu" / "10" / "open_drawer" / "ablation.png").write_bytes(b"not a setting")
    return root


def test_pooling_wilson_and_test_seeds(tree):
    cells = {(c.config, c.demos, c.task, c.setting): c for c in R.cells(R.scan(tree))}
    c = cells[("cpu", 10, "open_drawer", "none")]
    assert [r.seed for r in c.runs] == [0, 1]
    assert [t.seed for t in c.runs[0].tests] == [88, 89]  # not 43, not 92, not the suffixed folder
    assert (c.successes, c.episodes) == (30, 75)
    assert c.wilson == wilson_interval(30, 75)
    assert c.seed_rates == [0.5, 0.2]
    assert c.runs[0].chosen == (500, 1000) and c.runs[0].validation == (4, 10)
    assert c.outcomes == {"success": 30, "IK failed": 45}
    lo, hi = wilson_interval(30, 75)
    assert R.fmt_rate(30, 75) == f"30/75 = 40 % ({100 * lo:.0f}-{100 * hi:.0f} %)"


def test_the_generated_tables(tree, tmp_path):
    readme, docs = _files(tmp_path)
    assert _cli(tree, readme, docs) == 0
    text = readme.read_text()
    assert text.startswith("# top\n\n" + R.README_MARKERS[0]) and text.endswith(
        R.README_MARKERS[1] + "\n\n## after\n"
    )
    rows = {line.split(" | ")[0].strip("| "): line for line in text.splitlines() if line.startswith("| ")}
    drawer = rows["open_drawer"].strip("| ").split(" | ")
    assert drawer[1] == R.fmt_rate(30, 75) + ", 2 seeds"
    assert drawer[2] == R.fmt_rate(20, 25)  # 100 demos, one training seed: no seed count
    assert drawer[3:] == ["73.6 %", "81.6 %", "72.8 %", "87.2 %"]
    jar = rows["open_jar"].strip("| ").split(" | ")
    assert jar[1:3] == ["—", "—"]  # the `old` config's perfect cell is not the headline's
    assert jar[3:] == ["40.0 %", "55.8 %", "59.2 %", "60.4 %"]
    flat = " ".join(text.split())
    assert "the `cpu` config (the default config" in flat and "test seeds present (here 88, 89;" in flat
    detail = docs.read_text()
    assert "| cpu | 10 | open_drawer | none (no attention) | 0, 1 | 88, 89 | " + R.fmt_rate(30, 75) in detail
    assert "| 35 % (20-50 %) |" in detail  # mean and min-max over the training seeds
    assert "| `results/cpu/10/open_drawer/none/seed0` | 500, 1000 | 4/10 | 89 | 15/25 = 60 %" in detail
    assert "| 43 |" not in detail and "| 92 |" not in detail
    assert "| old | 10 | open_jar |" in detail
    # --check: up to date, then stale with a diff
    assert _cli(tree, readme, docs, "--check") == 0
    readme.write_text(text.replace("30/75", "31/75"))
    assert _cli(tree, readme, docs, "--check") == 1


def test_check_prints_a_diff(tree, tmp_path, capsys):
    readme, docs = _files(tmp_path)
    assert _cli(tree, readme, docs, "--check") == 1
    out = capsys.readouterr()
    assert "+| open_drawer | 30/75" in out.out and "bimanual results" in out.err


def test_headline_falls_back_to_the_most_recent_config(tree):
    import shutil

    shutil.move(tree / "cpu", tree / "cpu-a")

    def touch(folder: Path, t: float) -> None:
        for p in folder.rglob("*"):
            os.utime(p, (t, t))

    touch(tree / "cpu-a", 1_000_000)
    touch(tree / "old", 2_000_000)
    config, why = R.headline_config(R.cells(R.scan(tree)), tree)
    assert config == "old" and "most recent of those" in why
    touch(tree / "old", 500_000)
    assert R.headline_config(R.cells(R.scan(tree)), tree)[0] == "cpu-a"
    # A config with more tasks tested wins however recent the other is.
    _test(tree / "old" / "10" / "open_drawer" / "none" / "seed0", "open_drawer", 88, 3)
    touch(tree / "old", 400_000)
    assert R.headline_config(R.cells(R.scan(tree)), tree)[0] == "old"


def test_inconsistent_folders_are_errors(tree, tmp_path, capsys):
    folder = tree / "cpu" / "10" / "open_drawer" / "none" / "seed1" / "eval_open_drawer_seed88"
    (folder / "episodes.jsonl").write_text((folder / "episodes.jsonl").read_text().splitlines()[0] + "\n")
    with pytest.raises(R.ResultsError, match="stale"):
        R.scan(tree)
    readme, docs = _files(tmp_path)
    assert _cli(tree, readme, docs) == 2
    assert "stale" in capsys.readouterr().err
    (folder / "episodes.jsonl").unlink()
    s = json.loads((folder / "summary.json").read_text())
    (folder / "summary.json").write_text(json.dumps({**s, "seed": 89}))
    with pytest.raises(R.ResultsError, match="seed 89"):
        R.scan(tree)
    (folder / "summary.json").write_text(json.dumps({**s, "expert_steps": 2}))
    with pytest.raises(R.ResultsError, match="expert-steps"):
        R.scan(tree)


def test_missing_markers_are_an_error(tree, tmp_path):
    readme, docs = _files(tmp_path)
    readme.write_text("# no markers\n")
    assert _cli(tree, readme, docs) == 2


def test_paper_numbers_agree_with_the_ablation_table():
    """``ablate.PAPER`` still carries the 10-demo numbers for its per-task tables; they must be
    ``results.PAPER``'s."""
    from bimanual_policies.ablate import PAPER as ABLATE_PAPER

    assert ABLATE_PAPER["voxact_b"] == R.PAPER[10]["voxact_b"]
    assert ABLATE_PAPER["attention_h1"] == R.PAPER[10]["attention"]


def test_each_demos_column_picks_its_own_config(tree):
    """A `cpu` column with fewer tasks than another config's does not take that column over, and
    the other column stays `cpu`."""
    _test(tree / "old" / "10" / "open_drawer" / "none" / "seed0", "open_drawer", 88, 3)
    all_cells = R.cells(R.scan(tree))
    config, why = R.headline_config(all_cells, tree, 10)
    assert config == "old" and "fewer tasks tested" in why
    assert R.headline_config(all_cells, tree, 100)[0] == "cpu"
    table = R.readme_table(tree)
    rows = {
        line.split(" | ")[0].strip("| "): line.strip("| ").split(" | ")
        for line in table.splitlines()
        if line.startswith("| ")
    }
    assert rows["open_jar"][1] == R.fmt_rate(25, 25) and rows["open_jar"][2] == "—"
    assert rows["open_drawer"][1] == R.fmt_rate(3, 25) and rows["open_drawer"][2] == R.fmt_rate(20, 25)
    flat = " ".join(table.split())
    assert "10 demos: the `old` config" in flat and "100 demos: the `cpu` config (the default config" in flat


def test_learning_curves(tree, tmp_path):
    """The demos curve pools each demo count's cell; the budget curve joins log.csv's held-out rows
    with the selection's acting sweep; `bimanual results` draws both pictures."""
    C = R

    all_cells = R.cells(R.scan(tree))
    series = C.demos_curves(all_cells)
    assert list(series) == [("cpu", "open_drawer", "none")]  # `old` has one demo count only
    assert series[("cpu", "open_drawer", "none")] == [
        C.DemosPoint(10, 30, 75, 2),
        C.DemosPoint(100, 20, 25, 1),
    ]
    run = tree / "cpu" / "10" / "open_drawer" / "none" / "seed0"
    (run / "log.csv").write_text(
        "step,val/acting/trans_within3,val/stabilizing/trans_within3\n20,,\n250,0.5,0.75\n500,0.625,0.875\n"
    )
    r = next(r for c in all_cells for r in c.runs if r.path == run)
    assert C.budget_curve(r) == [
        C.BudgetPoint(250, 0.5, 0.75, None),
        C.BudgetPoint(500, 0.625, 0.875, (4, 10)),
    ]
    md = C.curves_markdown(R.cells(R.scan(tree)))
    assert "| cpu | open_drawer | none (no attention) | 100 | " + R.fmt_rate(20, 25) + " | 1 |" in md
    assert "| cpu/10/open_drawer seed0 | 500 | 62 % | 88 % | 4/10 |" in md
    readme, docs = _files(tmp_path)
    assert _cli(tree, readme, docs) == 0
    for f in C.FIGURES:
        assert (tmp_path / f).read_bytes().startswith(b"\x89PNG")
    assert "### Success against the number of demos" in docs.read_text()
