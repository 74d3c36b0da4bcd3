"""The results tables, generated from ``results/``: the README's headline table and the detail
tables of ``docs/results.md``, each written between its markers.

    bimanual results            # rewrite both tables from results/
    bimanual results --check    # exit 1 and print a diff when README.md or docs/results.md differ

It reads every run folder of the layout

    results/<config>/<demos>/<task>/<setting>/seed<k>/eval_<task>_seed<N>/summary.json

where ``<demos>`` is a number (the training demos), ``<k>`` the training seed and ``<N>`` a test
seed: only 88, 89, 90 and 91 count (``TEST_SEEDS``; never the validation seed 43, nor a folder with
a suffix such as ``eval_open_jar_seed88_checked-hold``). A *cell* is one (config, demos, task,
setting); its figure pools every test episode of every training seed and test seed present into
one 95 % Wilson interval, and the detail tables add the mean and min-max over training seeds and a
row per run and test seed. ``episodes.jsonl`` beside a ``summary.json``, where present, gives how
the episodes ended and must agree with the summary.

The README's table has one row per task: ours with 10 and 100 demos (setting ``none``), each
cell from one config (``headline_cells``: among the configs with ``HEADLINE_SEEDS`` validated
training seeds where any has them, the one whose chosen checkpoints did best on validation; test
episodes choose nothing); then the seed paper's four columns (``PAPER``).

Learning curves, also written by ``bimanual results``: tables in ``docs/results.md`` (checked by
``--check`` with the rest) and pictures (``docs/figures/curve_demos.png``, ``curve_budget.png``).

* **Demos**: for every (config, task, setting) tested at two or more demo counts, the pooled test
  success (every training seed and test seed 88-91 present) with its 95 % Wilson interval.
* **Budget**: for every run, at each checkpoint step, the held-out translation accuracy (within 3
  voxels, the 5 held-out demos, ``log.csv``) of both roles, and the validation success (seed 43)
  of that acting checkpoint beside the last stabilizing one (the selection's acting sweep). These
  are validation figures, never test seeds: they are what the checkpoint selection saw.
"""

from __future__ import annotations

import argparse
import csv
import difflib
import json
import math
import re
import subprocess
import sys
import textwrap
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from bimanual_policies.ablate import failure_category
from bimanual_policies.evaluate import wilson_interval
from bimanual_policies.paper import TABLE1

#: The seed paper's Table 1 (``paper.TABLE1``): per demos, column and task, success (%).
PAPER: dict[int, dict[str, dict[str, float]]] = TABLE1
#: The tasks in the paper's order (jar, drawer, put item, hand-over).
TASK_ORDER = ("open_jar", "open_drawer", "put_item_in_drawer", "hand_over_item")
#: The test seeds (25 episodes each; 88 alone is the reference's protocol).
TEST_SEEDS = (88, 89, 90, 91)
#: The validation seed checkpoints are chosen on: never a test seed.
VALIDATION_SEED = 43
DEFAULT_CONFIG = "cpu"
HEADLINE_SETTING = "none"
HEADLINE_DEMOS = (10, 100)
README_MARKERS = ("<!-- results-table:begin -->", "<!-- results-table:end -->")
DOCS_MARKERS = ("<!-- results-detail:begin -->", "<!-- results-detail:end -->")
SETTING_ORDER = ("none", "oracle")

_SEED_DIR = re.compile(r"seed(\d+)")


@dataclass
class Test:
    """One test folder ``eval_<task>_seed<N>`` of a run."""

    seed: int
    successes: int
    episodes: int
    path: Path
    outcomes: Counter = field(default_factory=Counter)
    steps: list[int] = field(default_factory=list)
    #: What the arm that does not move was sent (``policy.HOLD_RULES``); tests from before the rule
    #: was recorded sent the measured pose, ``current``.
    hold: str = "current"


@dataclass
class Run:
    """One training run folder ``seed<k>`` with its test folders."""

    config: str
    demos: int
    task: str
    setting: str
    seed: int
    path: Path
    tests: list[Test]
    chosen: tuple[int, int] | None = None
    validation: tuple[int, int] | None = None

    @property
    def successes(self) -> int:
        return sum(t.successes for t in self.tests)

    @property
    def episodes(self) -> int:
        return sum(t.episodes for t in self.tests)


@dataclass
class Cell:
    """Every run of one (config, demos, task, setting)."""

    config: str
    demos: int
    task: str
    setting: str
    runs: list[Run]

    @property
    def tested(self) -> list[Run]:
        return [r for r in self.runs if r.tests]

    @property
    def successes(self) -> int:
        return sum(r.successes for r in self.runs)

    @property
    def episodes(self) -> int:
        return sum(r.episodes for r in self.runs)

    @property
    def wilson(self) -> tuple[float, float]:
        return wilson_interval(self.successes, self.episodes)

    @property
    def seed_rates(self) -> list[float]:
        """Each tested training seed's success rate over its test episodes."""
        return [r.successes / r.episodes for r in self.tested]

    @property
    def test_seeds(self) -> list[int]:
        return sorted({t.seed for r in self.runs for t in r.tests})

    @property
    def outcomes(self) -> Counter:
        c: Counter = Counter()
        for r in self.runs:
            for t in r.tests:
                c.update(t.outcomes)
        return c


class ResultsError(ValueError):
    """A run folder that does not hold what its layout says."""


def _dirs(path: Path) -> list[Path]:
    return sorted(p for p in path.iterdir() if p.is_dir() and not p.name.startswith("."))


def _read_test(folder: Path, task: str, seed: int) -> Test:
    summary = json.loads((folder / "summary.json").read_text())
    if summary.get("task") != task or int(summary.get("seed", -1)) != seed:
        raise ResultsError(
            f"{folder}: summary.json is task {summary.get('task')!r} seed {summary.get('seed')}, "
            f"the folder says {task!r} seed {seed}"
        )
    if summary.get("expert_steps", 0):
        raise ResultsError(f"{folder}: an --expert-steps diagnostic, not a test of the protocol")
    k, n = int(summary["successes"]), int(summary["episodes"])
    if not 0 <= k <= n:
        raise ResultsError(f"{folder}: {k} successes of {n} episodes")
    test = Test(seed=seed, successes=k, episodes=n, path=folder, hold=str(summary.get("hold") or "current"))
    episodes = folder / "episodes.jsonl"
    if episodes.is_file():
        rows = [json.loads(line) for line in episodes.read_text().splitlines() if line.strip()]
        wins = sum(bool(r["success"]) for r in rows)
        if (len(rows), wins) != (n, k):
            raise ResultsError(
                f"{folder}: episodes.jsonl has {wins}/{len(rows)}, summary.json {k}/{n}: one of them is stale"
            )
        test.outcomes = Counter(
            "success" if r["success"] else failure_category(r.get("failure_reason", "")) for r in rows
        )
        test.steps = sorted(int(r["steps"]) for r in rows)
    return test


def _selection(run: Path) -> tuple[tuple[int, int] | None, tuple[int, int] | None]:
    """The chosen (acting, stabilizing) pair and its validation successes / episodes."""
    f = run / "selection.json"
    if not f.is_file():
        return None, None
    sel = json.loads(f.read_text())
    chosen = sel.get("chosen") or {}
    if "acting" not in chosen or "stabilizing" not in chosen:
        return None, None
    pair = (int(chosen["acting"]), int(chosen["stabilizing"]))
    for rows in (sel.get("sweeps") or {}).values():
        for r in rows:
            if (r.get("acting"), r.get("stabilizing")) == pair:
                return pair, (int(r["successes"]), int(r["episodes"]))
    return pair, None


def _tests(run: Path, task: str, test_dir: re.Pattern) -> list[Test]:
    """A run folder's test folders ``eval_<task>_seed<N>`` of the test seeds, by seed."""
    tests = []
    for folder in _dirs(run):
        t = test_dir.fullmatch(folder.name)
        if t and int(t.group(1)) in TEST_SEEDS and (folder / "summary.json").is_file():
            tests.append(_read_test(folder, task, int(t.group(1))))
    return sorted(tests, key=lambda t: t.seed)


def _settings(root: Path):
    """Every ``<config>/<demos>/<task>/<setting>`` folder of the layout: (config, demos, task,
    setting) names, the folder, and the task's test-folder pattern."""
    for config in _dirs(root):
        for demos in _dirs(config):
            if not demos.name.isdigit():
                continue
            for task in _dirs(demos):
                test_dir = re.compile(rf"eval_{re.escape(task.name)}_seed(\d+)")
                for setting in _dirs(task):
                    yield (config.name, int(demos.name), task.name, setting.name), setting, test_dir


def scan(root: str | Path) -> list[Run]:
    """Every ``seed<k>`` run folder of the layout under ``root`` (tested or not)."""
    root = Path(root)
    if not root.is_dir():
        raise FileNotFoundError(f"no results folder {root}")
    runs = []
    for (config, demos, task, setting), folder, test_dir in _settings(root):
        for seed_dir in _dirs(folder):
            m = _SEED_DIR.fullmatch(seed_dir.name)
            if not m:
                continue
            chosen, validation = _selection(seed_dir)
            runs.append(
                Run(
                    config=config,
                    demos=demos,
                    task=task,
                    setting=setting,
                    seed=int(m.group(1)),
                    path=seed_dir,
                    tests=_tests(seed_dir, task, test_dir),
                    chosen=chosen,
                    validation=validation,
                )
            )
    return runs


#: The folder of a setting's ensemble of its training seeds (``bimanual ensemble``), beside them.
ENSEMBLE_DIR = "ensemble"


@dataclass
class EnsembleCell:
    """``<config>/<demos>/<task>/<setting>/ensemble``: the setting's training seeds as one policy."""

    config: str
    demos: int
    task: str
    setting: str
    path: Path
    members: int
    tests: list[Test]

    successes = Run.successes
    episodes = Run.episodes


def scan_ensembles(root: str | Path) -> dict[tuple[str, int, str, str], EnsembleCell]:
    """Every ``ensemble`` folder of the layout under ``root``, by (config, demos, task, setting)."""
    out = {}
    for key, folder, test_dir in _settings(Path(root)):
        e = folder / ENSEMBLE_DIR
        if (e / "ensemble.json").is_file():
            members = json.loads((e / "ensemble.json").read_text())["members"]
            out[key] = EnsembleCell(*key, e, len(members), _tests(e, key[2], test_dir))
    return out


def _task_key(task: str) -> tuple[int, str]:
    return (TASK_ORDER.index(task) if task in TASK_ORDER else len(TASK_ORDER), task)


def _setting_key(setting: str) -> tuple[int, str]:
    if setting in SETTING_ORDER:
        return (SETTING_ORDER.index(setting), setting)
    return (len(SETTING_ORDER) + (0 if setting.startswith("random-init") else 1), setting)


def cells(runs: list[Run]) -> list[Cell]:
    """The runs grouped per (config, demos, task, setting), in table order."""
    groups: dict[tuple, list[Run]] = {}
    for r in runs:
        groups.setdefault((r.config, r.demos, r.task, r.setting), []).append(r)
    out = [Cell(*key, runs=sorted(rs, key=lambda r: r.seed)) for key, rs in groups.items()]
    return sorted(out, key=lambda c: (c.config, c.demos, _task_key(c.task), _setting_key(c.setting)))


def _recency(folder: Path) -> float:
    """When ``folder`` last changed: its last commit's time, +inf when it holds nothing committed yet,
    and outside git the newest modification time of its files."""
    try:
        out = subprocess.run(
            ["git", "log", "-1", "--format=%ct", "--", folder.name],
            cwd=folder.parent,
            capture_output=True,
            text=True,
            timeout=60,
        )
    except (OSError, subprocess.SubprocessError):
        out = None
    if out is not None and out.returncode == 0:
        return float(out.stdout.strip()) if out.stdout.strip() else math.inf
    return max((p.stat().st_mtime for p in folder.rglob("*") if p.is_file()), default=0.0)


def validation_rate(cell: Cell) -> tuple[int, int] | None:
    """The validation successes / episodes of the cell's chosen checkpoints, pooled over its tested
    runs that recorded them (``selection.json``); None when none did."""
    vals = [r.validation for r in cell.tested if r.validation]
    if not vals:
        return None
    return sum(k for k, _ in vals), sum(n for _, n in vals)


#: Training seeds of a headline cell (the issue's protocol; the paper trains five): a cell with
#: fewer is shown only where no config of the task has this many.
HEADLINE_SEEDS: int = 3


def headline_cells(all_cells: list[Cell], root: str | Path, demos: int) -> dict[str, Cell]:
    """Per task, the cell of the README's ``demos`` column: among the configs with a tested
    ``HEADLINE_SETTING`` cell whose checkpoints were chosen on validation, those with
    ``HEADLINE_SEEDS`` training seeds if any has them, and of those the one whose chosen checkpoints
    did best on validation (pooled over its training seeds). Ties: the default config, then more
    training seeds, then the most recent. Test episodes choose nothing; a cell without a validation
    record is never shown."""
    out: dict[str, Cell] = {}
    for task in {c.task for c in all_cells}:
        pool = [
            c
            for c in all_cells
            if c.demos == demos
            and c.task == task
            and c.setting == HEADLINE_SETTING
            and c.episodes
            and validation_rate(c)
        ]
        if not pool:
            continue

        def rank(c: Cell) -> tuple:
            k, n = validation_rate(c) or (0, 1)
            recency = _recency(Path(root) / c.config)
            seeded = len({r.seed for r in c.tested if r.validation}) >= HEADLINE_SEEDS
            return (seeded, k / n, c.config == DEFAULT_CONFIG, len(c.tested), recency, c.config)

        out[task] = max(pool, key=rank)
    return out


HEADLINE_RULE = (
    f"per task, among the configs with {HEADLINE_SEEDS} training seeds (any config where none has), "
    "the one whose chosen checkpoints did best on the validation episodes (pooled over its training "
    f"seeds; ties: the default config `{DEFAULT_CONFIG}`, then more training seeds, then the most "
    "recent); test episodes choose nothing"
)


def fmt_rate(k: int, n: int) -> str:
    """``k/n = p % (lo-hi %)`` with the 95 % Wilson interval."""
    if n == 0:
        return "—"
    lo, hi = wilson_interval(k, n)
    return f"{k}/{n} = {100 * k / n:.0f} % ({100 * lo:.0f}-{100 * hi:.0f} %)"


def _seeds(values) -> str:
    """88, 89, 90, 91 -> "88-91"; 0, 2 -> "0, 2"."""
    values = sorted(set(values))
    if len(values) > 2 and values == list(range(values[0], values[-1] + 1)):
        return f"{values[0]}-{values[-1]}"
    return ", ".join(str(v) for v in values) or "—"


def _ended(c: Counter) -> str:
    return ", ".join(f"{k} {v}" for k, v in sorted(c.items(), key=lambda kv: (-kv[1], kv[0]))) or "—"


def _paper(demos: int, task: str, setting: str) -> str:
    column = "voxact_b" if setting == "none" else "attention" if setting.startswith("dinov2_h") else None
    value = PAPER.get(demos, {}).get(column or "", {}).get(task)
    return "—" if value is None else f"{value:.1f} %"


def readme_table(root: str | Path) -> str:
    """The README's headline table (without its markers); each cell names its config
    (:func:`headline_cells`)."""
    all_cells = cells(scan(root))
    column = {d: headline_cells(all_cells, root, d) for d in HEADLINE_DEMOS}
    if not any(column.values()):
        return "No tested runs in `results/` yet (`bimanual results` fills this table from them)."
    shown = [c for d in HEADLINE_DEMOS for c in column[d].values()]
    train_seeds = _seeds(r.seed for c in shown for r in c.tested)
    test_seeds = _seeds(s for c in shown for s in c.test_seeds)
    caption = (
        f"Ours: {HEADLINE_RULE}; setting `{HEADLINE_SETTING}` "
        "(VoxAct-B's 10 channels, no attention): successes / test episodes pooled over the training "
        f"seeds (here {train_seeds}) and the test seeds present (here {test_seeds}; 25 episodes each), "
        "with the 95 % Wilson interval, and the config (`results/<config>/<demos>/`). Paper: the seed "
        "paper's Table 1 (%). Generated by `bimanual results` from `results/`; every cell and run is "
        "in `docs/results.md`."
    )
    ensembles = scan_ensembles(root)

    def ensemble_of(c: Cell | None) -> EnsembleCell | None:
        e = None if c is None else ensembles.get((c.config, c.demos, c.task, c.setting))
        return e if e is not None and e.episodes else None

    with_ensemble = {d: any(ensemble_of(c) for c in column[d].values()) for d in HEADLINE_DEMOS}
    if any(with_ensemble.values()):
        caption += (
            " Ensemble: the same cell's training seeds as one policy (`bimanual ensemble`, their "
            "probabilities averaged; `<cell>/ensemble/`) on the same test episodes."
        )
    header = ["task"]
    for d in HEADLINE_DEMOS:
        header.append(f"ours, {d} demos")
        if with_ensemble[d]:
            header.append(f"ours, {d} demos, ensemble of its seeds")
    header += [
        "VoxAct-B, 10 demos",
        "+ DINOv2 attention, 10 demos",
        "VoxAct-B, 100 demos",
        "+ DINOv2 attention, 100 demos",
    ]
    lines = [
        textwrap.fill(caption, 100, break_long_words=False, break_on_hyphens=False),
        "",
        "| " + " | ".join(header) + " |",
        "|" + "---|" * len(header),
    ]
    for task in TASK_ORDER:
        ours = []
        for d in HEADLINE_DEMOS:
            c = column[d].get(task)
            if c is None:
                ours.append("—")
            else:
                n_seeds = len(c.tested)
                seeds = f", {n_seeds} seeds" if n_seeds > 1 else ""
                ours.append(f"{fmt_rate(c.successes, c.episodes)}{seeds}, `{c.config}`")
            if with_ensemble[d]:
                e = ensemble_of(c)
                ours.append("—" if e is None else f"{fmt_rate(e.successes, e.episodes)}, {e.members} members")
        paper = [f"{PAPER[d][col][task]:.1f} %" for d in HEADLINE_DEMOS for col in ("voxact_b", "attention")]
        lines.append(f"| {task} | " + " | ".join(ours + paper) + " |")
    return "\n".join(lines)


def detail_tables(root: str | Path) -> str:
    """``docs/results.md``'s generated part (without its markers): every cell, then every run and
    test seed."""
    all_cells = cells(scan(root))
    caption = (
        f"Generated by `bimanual results` from `results/`. The README's table shows, {HEADLINE_RULE}. "
        f"Test seeds: {', '.join(map(str, TEST_SEEDS))} (25 episodes each where run); the "
        f"validation seed {VALIDATION_SEED} is never counted. ORACLE is the ground-truth task-object mask "
        "(an upper bound), RANDOM-INIT DINOv2 with random weights (a control). Hold: what the arm that "
        "does not move was sent in the test episodes, `commanded` its last target (the experts' rule, the "
        "default since 2026-12-24) or `current` its measured pose (the rule before)."
    )
    lines = [
        textwrap.fill(caption, 100, break_long_words=False, break_on_hyphens=False),
        "",
        "### Every cell",
        "",
        "| config | demos | task | setting | training seeds | test seeds "
        "| test success, pooled (95 % Wilson) | mean over training seeds (min-max) | paper, same demos "
        "| how the test episodes ended |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for c in all_cells:
        rates = [100 * r for r in c.seed_rates]
        spread = (
            f"{sum(rates) / len(rates):.0f} % ({min(rates):.0f}-{max(rates):.0f} %)"
            if len(rates) > 1
            else "—"
        )
        lines.append(
            f"| {c.config} | {c.demos} | {c.task} | {_label(c.setting)} | {_seeds(r.seed for r in c.runs)} "
            f"| {_seeds(c.test_seeds)} | {fmt_rate(c.successes, c.episodes) if c.episodes else 'not tested'} "
            f"| {spread} | {_paper(c.demos, c.task, c.setting)} | {_ended(c.outcomes)} |"
        )
    lines += [
        "",
        "### Every run and test seed",
        "",
        "| run | checkpoints (acting, stabilizing) | validation, chosen pair | test seed | success "
        "| median steps | how the episodes ended | hold |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for c in all_cells:
        for r in c.runs:
            path = Path(Path(root).name) / r.path.relative_to(root)
            chosen = f"{r.chosen[0]}, {r.chosen[1]}" if r.chosen else "—"
            val = f"{r.validation[0]}/{r.validation[1]}" if r.validation else "—"
            if not r.tests:
                lines.append(f"| `{path.as_posix()}` | {chosen} | {val} | — | not tested | — | — | — |")
            for t in r.tests:
                median = str(t.steps[len(t.steps) // 2]) if t.steps else "—"
                lines.append(
                    f"| `{path.as_posix()}` | {chosen} | {val} | {t.seed} "
                    f"| {fmt_rate(t.successes, t.episodes)} | {median} | {_ended(t.outcomes)} | {t.hold} |"
                )
    ensembles = scan_ensembles(root)
    if ensembles:
        by_key = {(c.config, c.demos, c.task, c.setting): c for c in all_cells}
        lines += [
            "",
            "### Ensembles",
            "",
            "Each setting's training seeds as one policy (`bimanual ensemble`), beside the same seeds "
            "tested one by one on the same test seeds.",
            "",
            "| ensemble | members | test seeds | test success, pooled (95 % Wilson) "
            "| its members one by one, pooled |",
            "|---|---|---|---|---|",
        ]
        for key, e in sorted(
            ensembles.items(), key=lambda kv: (kv[0][0], kv[0][1], _task_key(kv[0][2]), kv[0][3])
        ):
            c = by_key.get(key)
            seeds = {t.seed for t in e.tests}
            k = sum(t.successes for r in (c.runs if c else []) for t in r.tests if t.seed in seeds)
            n = sum(t.episodes for r in (c.runs if c else []) for t in r.tests if t.seed in seeds)
            path = Path(Path(root).name) / e.path.relative_to(root)
            lines.append(
                f"| `{path.as_posix()}` | {e.members} | {_seeds(seeds)} "
                f"| {fmt_rate(e.successes, e.episodes) if e.episodes else 'not tested'} | {fmt_rate(k, n)} |"
            )
    lines += ["", curves_markdown(all_cells)]
    return "\n".join(lines)


def _label(setting: str) -> str:
    if setting == "none":
        return "none (no attention)"
    if setting == "oracle":
        return "ORACLE saliency"
    m = re.fullmatch(r"(random-init|dinov2)_h(\d+)", setting)
    if m:
        src = "RANDOM-INIT DINOv2" if m.group(1) == "random-init" else "DINOv2"
        return f"{src}, {m.group(2)} head{'s' if m.group(2) != '1' else ''}"
    return setting


def replace_between(text: str, markers: tuple[str, str], body: str, name: str = "the file") -> str:
    """``text`` with everything between the two marker lines replaced by ``body``."""
    begin, end = markers
    if text.count(begin) != 1 or text.count(end) != 1 or text.index(begin) > text.index(end):
        raise ResultsError(f"{name} needs one {begin} line and, after it, one {end} line")
    head, rest = text.split(begin, 1)
    _, tail = rest.split(end, 1)
    return f"{head}{begin}\n{body.strip()}\n{end}{tail}"


def generate(root: str | Path, readme: str | Path, docs: str | Path) -> dict[Path, tuple[str, str]]:
    """path -> (current text, generated text) for the README and docs/results.md."""
    out = {}
    for path, markers, body in (
        (Path(readme), README_MARKERS, readme_table(root)),
        (Path(docs), DOCS_MARKERS, detail_tables(root)),
    ):
        old = path.read_text()
        out[path] = (old, replace_between(old, markers, body, str(path)))
    return out


def add_results_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--results", default="results", help="the results folder (default: results)")
    p.add_argument("--readme", default="README.md", help="the README with the headline table")
    p.add_argument("--docs", default="docs/results.md", help="the detail tables' file")
    p.add_argument(
        "--check", action="store_true", help="write nothing; exit 1 with a diff when a file differs"
    )


def results_command(args: argparse.Namespace) -> int:
    try:
        files = generate(args.results, args.readme, args.docs)
    except (ResultsError, FileNotFoundError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    stale = [p for p, (old, new) in files.items() if old != new]
    if args.check:
        for p in stale:
            old, new = files[p]
            sys.stdout.writelines(
                difflib.unified_diff(
                    old.splitlines(keepends=True),
                    new.splitlines(keepends=True),
                    f"{p} (committed)",
                    f"{p} (generated by bimanual results)",
                )
            )
        if stale:
            print(
                f"stale: {', '.join(map(str, stale))}; run `bimanual results` to regenerate", file=sys.stderr
            )
            return 1
        print("results tables up to date")
        return 0
    for p in stale:
        p.write_text(files[p][1])
    for p in files:
        print(f"{p}: {'updated' if p in stale else 'unchanged'}")
    for p in plot_curves(cells(scan(args.results)), Path(args.docs).parent):
        print(f"{p}: drawn")
    return 0


# Learning curves

#: Where ``bimanual results`` writes the two pictures (relative to the docs file's folder).
FIGURES = ("figures/curve_demos.png", "figures/curve_budget.png")


@dataclass(frozen=True)
class DemosPoint:
    demos: int
    successes: int
    episodes: int
    training_seeds: int


@dataclass(frozen=True)
class BudgetPoint:
    step: int
    acting_within3: float | None
    stabilizing_within3: float | None
    #: Validation successes / episodes of (this acting checkpoint, the last stabilizing one).
    validation: tuple[int, int] | None


def demos_curves(all_cells: list[Cell]) -> dict[tuple[str, str, str], list[DemosPoint]]:
    """(config, task, setting) -> points by demos, for the series tested at two or more demos."""
    series: dict[tuple[str, str, str], list[DemosPoint]] = {}
    for c in all_cells:
        if c.episodes:
            series.setdefault((c.config, c.task, c.setting), []).append(
                DemosPoint(c.demos, c.successes, c.episodes, len(c.tested))
            )
    return {k: sorted(v, key=lambda p: p.demos) for k, v in series.items() if len(v) >= 2}


def _float(x: str | None) -> float | None:
    return float(x) if x not in (None, "") else None


def budget_curve(run: Run) -> list[BudgetPoint]:
    """The run's checkpoint steps with their held-out accuracy and validation success (empty when the
    run has neither ``log.csv`` validation rows nor a selection)."""
    held: dict[int, tuple[float | None, float | None]] = {}
    log = run.path / "log.csv"
    if log.is_file():
        with log.open() as f:
            for row in csv.DictReader(f):
                a = _float(row.get("val/acting/trans_within3"))
                s = _float(row.get("val/stabilizing/trans_within3"))
                if a is not None or s is not None:
                    held[int(row["step"])] = (a, s)
    val: dict[int, tuple[int, int]] = {}
    sel = run.path / "selection.json"
    if sel.is_file():
        for r in (json.loads(sel.read_text()).get("sweeps") or {}).get("acting", []):
            val[int(r["acting"])] = (int(r["successes"]), int(r["episodes"]))
    steps = sorted(set(held) | set(val))
    return [BudgetPoint(k, *held.get(k, (None, None)), val.get(k)) for k in steps]


def _mean(xs: list[float | None]) -> float | None:
    """The mean of the values that are there (None where none is)."""
    present = [x for x in xs if x is not None]
    return sum(present) / len(present) if present else None


def budget_series(all_cells: list[Cell]) -> dict[tuple[str, int, str], list[BudgetPoint]]:
    """(config, demos, task) -> the mean over the cell's ``none`` runs of their budget points, by
    step (held-out accuracy averaged over the runs that logged it; validation successes and
    episodes summed), for the picture: one line per cell instead of one per training seed."""
    out: dict[tuple[str, int, str], list[BudgetPoint]] = {}
    for c in sorted(all_cells, key=lambda c: (_order((c.config, c.task, c.setting)), c.demos)):
        if c.setting != HEADLINE_SETTING:
            continue
        by_step: dict[int, list[BudgetPoint]] = {}
        for r in c.runs:
            for p in budget_curve(r):
                by_step.setdefault(p.step, []).append(p)
        points = []
        for step in sorted(by_step):
            ps = by_step[step]
            vals = [p.validation for p in ps if p.validation]
            points.append(
                BudgetPoint(
                    step,
                    _mean([p.acting_within3 for p in ps]),
                    _mean([p.stabilizing_within3 for p in ps]),
                    (sum(v[0] for v in vals), sum(v[1] for v in vals)) if vals else None,
                )
            )
        if points:
            out[(c.config, c.demos, c.task)] = points
    return out


def budget_seeds(all_cells: list[Cell], key: tuple[str, int, str]) -> int:
    """How many ``none`` runs the cell ``key`` (config, demos, task) has."""
    return sum(
        len(c.runs) for c in all_cells if (c.config, c.demos, c.task) == key and c.setting == HEADLINE_SETTING
    )


def _budget_y(p: BudgetPoint, field: str) -> float | None:
    if field == "validation":
        return p.validation[0] / p.validation[1] if p.validation and p.validation[1] else None
    return getattr(p, field)


def _pct(x: float | None) -> str:
    return "—" if x is None else f"{100 * x:.0f} %"


def _order(key: tuple[str, str, str]) -> tuple:
    config, task, setting = key
    return (
        config,
        TASK_ORDER.index(task) if task in TASK_ORDER else 99,
        task,
        setting != HEADLINE_SETTING,
        setting,
    )


def curves_markdown(all_cells: list[Cell]) -> str:
    """The two curves as markdown tables (part of ``docs/results.md``'s generated section)."""
    lines = [
        "### Success against the number of demos",
        "",
        "Pooled test success (every training seed and test seed present) per number of training demos, "
        f"for every config, task and setting tested at two or more. Picture: `{FIGURES[0]}`.",
        "",
    ]
    curves = demos_curves(all_cells)
    if not curves:
        lines.append("No series is tested at two demo counts yet.")
    else:
        lines += ["| config | task | setting | demos | test success, pooled (95 % Wilson) | training seeds |"]
        lines.append("|---|---|---|---|---|---|")
        for key in sorted(curves, key=_order):
            config, task, setting = key
            for p in curves[key]:
                lines.append(
                    f"| {config} | {task} | {_label(setting)} | {p.demos} "
                    f"| {fmt_rate(p.successes, p.episodes)} | {p.training_seeds} |"
                )
    lines += [
        "",
        "### What the checkpoints did against the training budget",
        "",
        "Per run (setting `none`) and checkpoint step: held-out translation within 3 voxels (the 5 "
        "held-out demos; acting / stabilizing) and the validation success (seed 43) of that acting "
        "checkpoint with the last stabilizing one, as the selection's acting sweep measured it. "
        f"Validation figures only, never test seeds. Picture: `{FIGURES[1]}`.",
        "",
        "| run | step | held-out acting within 3 | held-out stabilizing within 3 | validation success |",
        "|---|---|---|---|---|",
    ]
    for c in sorted(all_cells, key=lambda c: (c.config, c.task, c.demos)):
        if c.setting != HEADLINE_SETTING:
            continue
        for r in c.runs:
            for p in budget_curve(r):
                v = f"{p.validation[0]}/{p.validation[1]}" if p.validation else "—"
                lines.append(
                    f"| {r.config}/{r.demos}/{r.task} seed{r.seed} | {p.step} | {_pct(p.acting_within3)} "
                    f"| {_pct(p.stabilizing_within3)} | {v} |"
                )
    return "\n".join(lines)


def plot_curves(all_cells: list[Cell], folder: str | Path) -> list[Path]:
    """Writes the two pictures under ``folder`` (the docs folder); returns their paths."""
    from matplotlib import colormaps
    from matplotlib.figure import Figure  # the object API: no pyplot, no global backend

    folder = Path(folder)
    paths = [folder / f for f in FIGURES]
    for p in paths:
        p.parent.mkdir(parents=True, exist_ok=True)

    fig = Figure(figsize=(6.5, 4.2), dpi=110)
    ax = fig.add_subplot()
    curves = demos_curves(all_cells)
    for key in sorted(curves, key=_order):
        config, task, setting = key
        pts = curves[key]
        x = [p.demos for p in pts]
        y = [100 * p.successes / p.episodes for p in pts]
        lo_hi = [wilson_interval(p.successes, p.episodes) for p in pts]
        err = [
            [yy - 100 * lo for yy, (lo, _) in zip(y, lo_hi, strict=True)],
            [100 * hi - yy for yy, (_, hi) in zip(y, lo_hi, strict=True)],
        ]
        ax.errorbar(x, y, yerr=err, marker="o", capsize=3, label=f"{task} ({config}, {setting})")
    ax.set_xscale("log")
    ax.set_xlabel("training demos")
    ax.set_ylabel("test success, % (95 % Wilson)")
    ax.set_ylim(0, 100)
    ax.set_title("Success against the number of demos")
    if curves:
        ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(paths[0])

    budget = budget_series(all_cells)
    tasks = [t for t in TASK_ORDER if any(k[2] == t for k in budget)]
    fig = Figure(figsize=(4.0 * max(1, len(tasks)), 7.6), dpi=110)
    rows = (
        ("acting_within3", "held-out acting translation within 3 voxels"),
        ("validation", "validation success"),
    )
    for i, task in enumerate(tasks):
        for j, (quantity, what) in enumerate(rows):
            ax = fig.add_subplot(2, len(tasks), j * len(tasks) + i + 1)
            for n, key in enumerate(k for k in budget if k[2] == task):
                config, demos, _ = key
                pts = [(p.step, y) for p in budget[key] if (y := _budget_y(p, quantity)) is not None]
                if pts:
                    seeds = budget_seeds(all_cells, key)
                    ax.plot(
                        *zip(*pts, strict=True),
                        marker="o" if demos >= 100 else ".",
                        ls="-" if demos >= 100 else "--",
                        color=colormaps["tab20"](n % 20),
                        label=f"{config}, {demos} demos ({seeds} seed{'s' if seeds > 1 else ''})",
                    )
            ax.set_ylim(0, 1)
            ax.grid(alpha=0.3)
            if j == 0:
                ax.set_title(task, fontsize=9)
            else:
                ax.set_xlabel("training step (batch 8 per role)")
                if ax.get_legend_handles_labels()[0]:
                    ax.legend(fontsize=6, loc="upper center", bbox_to_anchor=(0.5, -0.22), ncol=1)
            if i == 0:
                ax.set_ylabel(what, fontsize=8)
    fig.suptitle(
        "Against the training budget: the mean over each cell's training seeds at every checkpoint "
        "(validation: that acting checkpoint with the last stabilizing one)",
        fontsize=8,
    )
    fig.tight_layout()
    fig.savefig(paths[1])
    return paths
