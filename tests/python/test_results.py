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


def _select(run: Path, wins: int, n: int = 10) -> None:
    """A selection.json whose chosen pair scored ``wins`` of ``n`` validation episodes."""
    row = {"acting": 500, "stabilizing": 1000, "successes": wins, "episodes": n}
    (run / "selection.json").write_text(
        json.dumps({"chosen": {"acting": 500, "stabilizing": 1000}, "sweeps": {"acting": [row]}})
    )


@pytest.fixture
def tree(tmp_path, monkeypatch):
    """cpu/10/open_drawer/none: seed0 tested on 88 (10/25) and 89 (15/25), plus a validation
    folder (seed 43, 25/25), a suffixed old test and a seed-92 folder, none of which count; seed1
    on 88 (5/25). cpu/100/open_drawer/none/seed0 on 88 (20/25). An older config, ``old``, with a
    perfect open_jar cell and no validation record, which the headline must not show."""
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
    _select(root / "cpu" / "100" / "open_drawer" / "none" / "seed0", 6)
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
    assert drawer[1] == R.fmt_rate(30, 75) + ", 2 seeds, `cpu`"
    assert drawer[2] == R.fmt_rate(20, 25) + ", `cpu`"  # 100 demos, one training seed: no seed count
    assert drawer[3:] == ["73.6 %", "81.6 %", "72.8 %", "87.2 %"]
    jar = rows["open_jar"].strip("| ").split(" | ")
    assert jar[1:3] == ["—", "—"]  # the `old` config's perfect cell was chosen on nothing: not shown
    assert jar[3:] == ["40.0 %", "55.8 %", "59.2 %", "60.4 %"]
    flat = " ".join(text.split())
    assert "did best on the validation episodes" in flat and "test seeds present (here 88, 89;" in flat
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


def test_each_task_shows_the_config_chosen_on_validation(tree):
    """Per task and column, the config whose chosen checkpoints did best on validation; ties go to
    the default config, then to more training seeds, then to the most recent; test results choose
    nothing."""
    import shutil

    def headline(demos: int = 10) -> dict[str, str]:
        return {t: c.config for t, c in R.headline_cells(R.cells(R.scan(tree)), tree, demos).items()}

    assert headline() == {"open_drawer": "cpu"}  # `old`'s open_jar cell has no validation record
    assert headline(100) == {"open_drawer": "cpu"}
    # a config that did better on validation takes the task, however badly it tests
    other = tree / "new" / "10" / "open_drawer" / "none" / "seed0"
    _test(other, "open_drawer", 88, 1)
    _select(other, 9)
    assert headline()["open_drawer"] == "new"
    # a tie on validation (4/10 each) goes to the default config
    _select(other, 4)
    assert headline()["open_drawer"] == "cpu"
    # ... and without the default config, to more training seeds, then to the most recent
    shutil.move(tree / "cpu", tree / "cpu-a")

    def touch(folder: Path, t: float) -> None:
        for p in folder.rglob("*"):
            os.utime(p, (t, t))

    _select(tree / "cpu-a" / "10" / "open_drawer" / "none" / "seed1", 4)  # 8/20: the same rate, 2 seeds
    touch(tree / "cpu-a", 1_000_000)
    touch(tree / "new", 2_000_000)
    assert headline()["open_drawer"] == "cpu-a"
    shutil.rmtree(tree / "cpu-a" / "10" / "open_drawer" / "none" / "seed1")
    assert headline()["open_drawer"] == "new"  # one seed each: the most recent
    touch(tree / "new", 500_000)
    assert headline()["open_drawer"] == "cpu-a"
    # a config with the headline's training seeds takes the task over better-validated ones without
    three = tree / "three" / "10" / "open_drawer" / "none"
    for k in range(R.HEADLINE_SEEDS):
        _test(three / f"seed{k}", "open_drawer", 88, 2)
        _select(three / f"seed{k}", 1)
    assert headline()["open_drawer"] == "three"
    shutil.rmtree(three / "seed2")  # two seeds: back to the validation rule
    assert headline()["open_drawer"] == "cpu-a"
    shutil.rmtree(tree / "three")
    table = R.readme_table(tree)
    rows = {
        line.split(" | ")[0].strip("| "): line.strip("| ").split(" | ")
        for line in table.splitlines()
        if line.startswith("| ")
    }
    assert rows["open_drawer"][1] == R.fmt_rate(25, 50) + ", `cpu-a`"  # seed 0 alone: 10 + 15 of 50
    assert rows["open_jar"][1] == "—"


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


def test_the_ablation_tables_read_the_papers_one_table():
    """The per-task ablation tables and the README's read the same paper numbers
    (``paper.TABLE1``): VoxAct-B for no attention, + attention for one DINOv2 head, Table 2 for
    open_jar's head ablation; the random-init control has no paper figure."""
    from bimanual_policies.ablate import Setting, paper_number
    from bimanual_policies.paper import OPEN_JAR_HEADS, TABLE1

    assert R.PAPER is TABLE1
    for task in R.TASK_ORDER:
        assert paper_number(task, Setting("none")) == TABLE1[10]["voxact_b"][task]
        assert paper_number(task, Setting("dinov2", 1)) == TABLE1[10]["attention"][task]
        assert paper_number(task, Setting("dinov2", 1, "random-init")) is None
    assert paper_number("open_jar", Setting("none"), ablation=True) == OPEN_JAR_HEADS[0]
    assert paper_number("open_jar", Setting("dinov2", 5)) == OPEN_JAR_HEADS[5]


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
    # The picture's line per cell: seed1 logged 0.75 at step 500 and chose 500 with 2/10 there.
    seed1 = tree / "cpu" / "10" / "open_drawer" / "none" / "seed1"
    header = "step,val/acting/trans_within3,val/stabilizing/trans_within3"
    (seed1 / "log.csv").write_text(f"{header}\n500,0.75,1.0\n")
    _select(seed1, 2)
    series = C.budget_series(R.cells(R.scan(tree)))
    assert series[("cpu", 10, "open_drawer")] == [
        C.BudgetPoint(250, 0.5, 0.75, None),
        C.BudgetPoint(500, 0.6875, 0.9375, (6, 20)),  # held-out means, validation pooled
    ]
    assert C.budget_seeds(R.cells(R.scan(tree)), ("cpu", 10, "open_drawer")) == 2
    md = C.curves_markdown(R.cells(R.scan(tree)))
    assert "| cpu | open_drawer | none (no attention) | 100 | " + R.fmt_rate(20, 25) + " | 1 |" in md
    assert "| cpu/10/open_drawer seed0 | 500 | 62 % | 88 % | 4/10 |" in md
    readme, docs = _files(tmp_path)
    assert _cli(tree, readme, docs) == 0
    for f in C.FIGURES:
        assert (tmp_path / f).read_bytes().startswith(b"\x89PNG")
    assert "### Success against the number of demos" in docs.read_text()


def test_an_ensemble_gets_its_column_beside_its_cell(tree, tmp_path):
    cell = tree / "cpu" / "10" / "open_drawer" / "none"
    e = cell / R.ENSEMBLE_DIR
    e.mkdir()
    members = [
        {"run": f"../seed{k}", "seed": k, "steps": {"acting": 500, "stabilizing": 1000}} for k in (0, 1)
    ]
    (e / "ensemble.json").write_text(json.dumps({"members": members}))
    _test(e, "open_drawer", 88, 20)
    _test(e, "open_drawer", 89, 21)
    _test(e, "open_drawer", 43, 25)  # validation: never counted
    readme, docs = _files(tmp_path)
    assert _cli(tree, readme, docs) == 0
    text = readme.read_text()
    header = next(line for line in text.splitlines() if line.startswith("| task"))
    assert header.split(" | ")[1:4] == [
        "ours, 10 demos",
        "ours, 10 demos, ensemble of its seeds",
        "ours, 100 demos",
    ]
    rows = {line.split(" | ")[0].strip("| "): line for line in text.splitlines() if line.startswith("| ")}
    drawer = rows["open_drawer"].strip("| ").split(" | ")
    assert drawer[1] == R.fmt_rate(30, 75) + ", 2 seeds, `cpu`"
    assert drawer[2] == R.fmt_rate(41, 50) + ", 2 members"
    assert drawer[4:] == ["73.6 %", "81.6 %", "72.8 %", "87.2 %"]
    assert rows["open_jar"].strip("| ").split(" | ")[2] == "—"
    assert "Ensemble: the same cell's training seeds" in " ".join(text.split())
    # the ensembles table compares with the members on the same test seeds (88 and 89: 30/75)
    detail = docs.read_text()
    row = f"| `results/cpu/10/open_drawer/none/ensemble` | 2 | 88, 89 | {R.fmt_rate(41, 50)} "
    assert row + f"| {R.fmt_rate(30, 75)} |" in detail
    # an ensemble is not a training seed of its cell
    cells = {(c.config, c.demos, c.task, c.setting): c for c in R.cells(R.scan(tree))}
    assert [r.seed for r in cells[("cpu", 10, "open_drawer", "none")].runs] == [0, 1]
