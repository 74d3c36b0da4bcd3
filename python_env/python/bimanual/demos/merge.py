"""``bimanual merge OUT SHARD...``: joins the shards that ``bimanual demos --shard I/N`` wrote on
several machines into one dataset, after checking that they belong together: the same task,
env kwargs, start seed and ``record_every``, shards of the same ``N`` each given once, and no seed
twice. The demos are written in seed order (one atomic commit per ``commit_every`` demos)."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from bimanual.demos.dataset import DatasetError, DatasetWriter, DemoDataset

#: File attributes every shard must share.
AGREE = ("task", "env_id", "env_kwargs", "start_seed", "record_every", "keyframe_rule")


def _seed_list(v: Any) -> list[int]:
    return [int(s) for s in (json.loads(v) if isinstance(v, str) else v)]


def merge_shards(
    out: str | os.PathLike[str], shards: list[str | os.PathLike[str]], *, commit_every: int = 10
) -> int:
    """Writes the demos of ``shards`` into the new dataset ``out``; returns the demo count."""
    out = Path(out)
    if out.exists():
        raise DatasetError(f"{out} exists; merge writes a new file (move or delete it first)")
    if not shards:
        raise DatasetError("no shard files given")
    infos: list[tuple[Path, dict[str, Any]]] = []
    for p in map(Path, shards):
        with DemoDataset(p) as ds:
            infos.append((p, ds.attrs))
    first_path, first = infos[0]
    for p, attrs in infos[1:]:
        for key in AGREE:
            if attrs.get(key) != first.get(key):
                raise DatasetError(
                    f"shards disagree on {key}: {first_path} has {first.get(key)!r}, "
                    f"{p} has {attrs.get(key)!r}"
                )
    counts, seen = set(), {}
    for p, attrs in infos:
        shard = attrs.get("shard")
        if shard is None:
            raise DatasetError(f"{p} is not a shard (no 'shard' attribute; record it with --shard I/N)")
        i, n = (int(v) for v in str(shard).split("/"))
        counts.add(n)
        if i in seen:
            raise DatasetError(f"shard {i}/{n} given twice: {seen[i]} and {p}")
        seen[i] = p
    if len(counts) != 1:
        raise DatasetError(f"shards of different splits: N in {sorted(counts)}")
    demos = []
    for p, _ in infos:
        with DemoDataset(p) as ds:
            demos.extend(ds)
    seeds = [d.seed for d in demos]
    dup = sorted({s for s in seeds if seeds.count(s) > 1})
    if dup:
        raise DatasetError(f"seed(s) {dup} appear in more than one shard")
    demos.sort(key=lambda d: d.seed)
    n_total = counts.pop()
    attrs = {k: first[k] for k in AGREE}
    attrs.update(
        merged_from=[str(p) for p, _ in infos],
        shards=f"{len(infos)} of {n_total}",
        failed_seeds=sorted(s for _, a in infos for s in _seed_list(a.get("failed_seeds", []))),
    )
    with DatasetWriter(out, attrs=attrs) as w:
        for k, d in enumerate(demos, 1):
            w.append(d)
            if k % commit_every == 0:
                w.commit()
    return len(demos)


def merge_command(args: Any) -> int:
    try:
        n = merge_shards(args.out, args.shards)
    except (DatasetError, FileNotFoundError) as e:
        print(f"error: {e}")
        return 1
    print(f"{n} demos from {len(args.shards)} shard(s) in {args.out}")
    return 0
