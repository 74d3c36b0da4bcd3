"""Tests of the segment design of bimanual.demos.dataset: a commit writes only its own demos (a
segment renamed into place), closing compacts atomically, and a kill at any point of a commit or
of a compaction leaves the previous or the new dataset, validated, never a partial demo."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path
from typing import Any

import h5py
import numpy as np
import pytest
from test_dataset import assert_same_demo, synthetic_demo, write

from bimanual.demos import dataset as dataset_mod
from bimanual.demos.dataset import (
    SEGMENT_FORMAT_NAME,
    DatasetError,
    DatasetWriter,
    Demo,
    DemoDataset,
    compact_dataset,
    segments_dir,
)

PROC_IO = Path("/proc/self/io")


def bytes_written() -> int:
    """Bytes this process has passed to write-type system calls (Linux I/O accounting)."""
    for line in PROC_IO.read_text().splitlines():
        if line.startswith("wchar:"):
            return int(line.split()[1])
    raise RuntimeError("no wchar in /proc/self/io")


def stat_key(path: Path) -> tuple[int, int, int]:
    st = path.stat()
    return st.st_ino, st.st_size, st.st_mtime_ns


def fingerprint(demo: Demo) -> dict[str, Any]:
    """Every array of a demo as (dtype, shape, raw bytes), strings as lists, plus its attributes."""
    out: dict[str, Any] = {}
    groups = {"frames": demo.frames, "reports": demo.reports, "keyframes": demo.keyframes}
    groups.update({f"obs/{cam}": fields for cam, fields in demo.obs.items()})
    groups["actions"] = {"": demo.actions}
    for prefix, fields in groups.items():
        for key, value in fields.items():
            a = np.asarray(value)
            if a.dtype.kind in ("O", "U"):
                out[f"{prefix}/{key}"] = ("str", a.shape, [str(s) for s in a.reshape(-1)])
            else:
                out[f"{prefix}/{key}"] = (a.dtype.str, a.shape, a.tobytes())
    for f in ("task", "env_id", "seed", "acting_arm", "instruction", "success", "variation", "name"):
        out[f] = getattr(demo, f)
    out["attrs"] = (demo.env_kwargs, demo.segment_names, demo.crop_centre, demo.crop_half_width)
    out["extra"] = demo.extra_attrs
    return out


def seeds(path: Path) -> list[int]:
    with DemoDataset(path) as ds:
        return [d.seed for d in ds]


# -- (1) the cost of a commit ---------------------------------------------------------------


@pytest.mark.skipif(not PROC_IO.exists(), reason="needs Linux I/O accounting (/proc/self/io)")
def test_commit_cost_is_independent_of_dataset_size(tmp_path: Path) -> None:
    path = tmp_path / "d.h5"
    n = 50
    demos = [synthetic_demo(s, obs=True) for s in range(n)]
    written: list[int] = []
    with DatasetWriter(path) as w:
        for k, demo in enumerate(demos):
            before = bytes_written()
            w.append(demo)
            w.commit()
            written.append(bytes_written() - before)
            if k == 1:
                main_after_first_segment = stat_key(path)
        # Segment commits never touch the main file: it is the file of the first commit.
        assert stat_key(path) == main_after_first_segment
        segs = sorted(segments_dir(path).iterdir())
        assert [p.name for p in segs] == [f"{i:08d}.h5" for i in range(1, n)]
        sizes = [p.stat().st_size for p in segs]
        stored = path.stat().st_size + sum(sizes)
    first, last = written[0], written[-1]
    print(f"bytes written by commit 1: {first}, commit {n}: {last}; dataset {stored} bytes")
    assert last <= 1.5 * first and first <= 1.5 * last, (first, last)
    # The whole-file copy of the former design wrote at least the dataset at every commit.
    assert last < stored / 10, (last, stored)
    assert max(sizes) <= 1.2 * min(sizes)
    # Closing compacted once: one plain HDF5 file holding every demo.
    assert not segments_dir(path).exists()
    with h5py.File(path, "r") as f:
        assert len(f["data"]) == n and f.attrs["segments_folded"] == n - 1
    with DemoDataset(path) as ds:
        assert not ds.segment_paths
        for orig, back in zip(demos, ds, strict=True):
            assert_same_demo(orig, back)


# -- (3) reading back is bit-identical ------------------------------------------------------


def test_read_back_is_bit_identical_from_segments_and_after_compaction(tmp_path: Path) -> None:
    demos = [synthetic_demo(s, obs=s % 2 == 0) for s in range(6)]
    demos[3].seed = 2**64 - 5
    one = tmp_path / "one.h5"
    write(one, demos)  # one commit: everything in the main file
    seg = tmp_path / "seg.h5"
    with DatasetWriter(seg, compact=False) as w:
        for d in demos:
            w.append(d)
            w.commit()
    with DemoDataset(one) as a:
        want = [fingerprint(d) for d in a]
        assert not a.segment_paths
    with DemoDataset(seg) as b:
        assert len(b.segment_paths) == 5 and b.demo_names == [f"demo_{i}" for i in range(6)]
        assert [fingerprint(d) for d in b] == want
    # h5py alone sees only the main file's demos until compaction.
    with h5py.File(seg, "r") as f:
        assert list(f["data"]) == ["demo_0"]
    assert compact_dataset(seg) == 5
    assert compact_dataset(seg) == 0
    assert not segments_dir(seg).exists()
    for _ in range(2):  # reopened, twice
        with DemoDataset(seg) as c:
            assert [fingerprint(d) for d in c] == want
            for orig, back in zip(demos, c, strict=True):
                assert_same_demo(orig, back)
    with h5py.File(seg, "r") as f:
        assert len(f["data"]) == 6
        g = f["data/demo_2"]
        assert g["frames/joint_positions"].compression == "gzip"
        assert g["obs/front/rgb"].compression == "gzip" and g["obs/front/rgb"].chunks is not None


# -- segments, attributes, compaction -------------------------------------------------------


def test_attrs_and_appends_through_segments(tmp_path: Path) -> None:
    path = tmp_path / "d.h5"
    attrs = {"task": "open_jar", "start_seed": 0, "next_seed": 0, "failed_seeds": []}
    write(path, [synthetic_demo(0)], attrs=attrs, match=["task"])
    mode = path.stat().st_mode
    with DatasetWriter(path, attrs=attrs, match=["task"], compact=False) as w:
        assert w.num_demos == 1
        w.append(synthetic_demo(1))
        w.set_attrs(next_seed=2)
        w.commit()
        w.set_attrs(failed_seeds=[2], next_seed=3)  # a commit with no demo
        w.commit()
        w.append(synthetic_demo(3))
        w.set_attrs(next_seed=99)
        w.abort()  # drops the demo and the attribute
        assert w.num_demos == 2
        w.append(synthetic_demo(4))
        w.set_attrs(next_seed=5)
    with DemoDataset(path) as ds:
        assert [d.seed for d in ds] == [0, 1, 4]
        assert ds.attrs["next_seed"] == 5 and json.loads(ds.attrs["failed_seeds"]) == [2]
        assert ds.attrs["num_demos"] == 3 and ds.attrs["task"] == "open_jar"
        assert [p.name for p in ds.segment_paths] == ["00000001.h5", "00000002.h5", "00000003.h5"]
        with h5py.File(ds.segment_paths[0], "r") as f:
            assert f.attrs["format_name"] == SEGMENT_FORMAT_NAME and f.attrs["first_demo"] == 1
            assert f.attrs["dataset_id"] == ds.file_attrs["dataset_id"]
    # A segment is not a dataset by itself.
    with pytest.raises(DatasetError, match="format_name is 'bimanual-demos-segment'"):
        DemoDataset(segments_dir(path) / "00000001.h5")
    # The next writer goes on numbering after the segments and compacts them all.
    with DatasetWriter(path) as w:
        assert w.num_demos == 3 and w.existing_attrs["next_seed"] == 5
        assert w.append(synthetic_demo(6)) == "demo_3"
    assert not segments_dir(path).exists()
    assert path.stat().st_mode == mode
    with DemoDataset(path) as ds:
        assert [d.seed for d in ds] == [0, 1, 4, 6] and ds.attrs["next_seed"] == 5
        assert ds.file_attrs["segments_folded"] == 4


def test_files_of_before_segments_are_read_and_appended(tmp_path: Path) -> None:
    path = tmp_path / "old.h5"
    write(path, [synthetic_demo(0), synthetic_demo(1)])
    with h5py.File(path, "r+") as f:  # as the former writer left them
        del f.attrs["dataset_id"], f.attrs["segments_folded"]
        created = f.attrs["created"]
    with DatasetWriter(path, compact=False) as w:
        w.append(synthetic_demo(2))
    with DemoDataset(path) as ds:
        assert [d.seed for d in ds] == [0, 1, 2] and len(ds.segment_paths) == 1
        with h5py.File(ds.segment_paths[0], "r") as f:
            assert f.attrs["dataset_id"] == created  # tied to the old file by its creation time
    write(path, [synthetic_demo(3)])
    assert seeds(path) == [0, 1, 2, 3]
    with h5py.File(path, "r") as f:
        assert f.attrs["created"] == created and "dataset_id" not in f.attrs
        assert f.attrs["segments_folded"] == 2


def test_failed_segment_rename_commits_nothing(tmp_path: Path, monkeypatch) -> None:
    path = tmp_path / "d.h5"
    write(path, [synthetic_demo(0)])
    before = path.read_bytes()
    real = os.replace

    def full(src, dst):
        if Path(dst).parent == segments_dir(path):
            raise OSError("disk full")
        return real(src, dst)

    w = DatasetWriter(path).open()
    w.append(synthetic_demo(1))
    monkeypatch.setattr(os, "replace", full)
    with pytest.raises(OSError, match="disk full"):
        w.commit()
    with pytest.raises(DatasetError, match="unusable after a failed write"):
        w.append(synthetic_demo(2))
    w.close()
    monkeypatch.undo()
    assert path.read_bytes() == before and seeds(path) == [0]
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]


def test_failed_compaction_warns_and_keeps_the_segments(tmp_path: Path, monkeypatch) -> None:
    path = tmp_path / "d.h5"
    write(path, [synthetic_demo(0)])
    before = path.read_bytes()

    def full(src, dst):
        raise OSError("disk full")

    with pytest.warns(UserWarning, match="could not compact .*disk full.*every demo is committed"):
        with DatasetWriter(path) as w:
            w.append(synthetic_demo(1))
            w.commit()
            monkeypatch.setattr(dataset_mod.shutil, "copyfile", full)
    monkeypatch.undo()
    assert path.read_bytes() == before
    with DemoDataset(path) as ds:
        assert [d.seed for d in ds] == [0, 1] and len(ds.segment_paths) == 1
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]
    assert compact_dataset(path) == 1 and seeds(path) == [0, 1]


def _segmented(tmp_path: Path, n: int = 4) -> Path:
    path = tmp_path / "d.h5"
    with DatasetWriter(path, compact=False) as w:
        for s in range(n):
            w.append(synthetic_demo(s))
            w.commit()
    return path


def test_broken_segment_chains_are_rejected(tmp_path: Path) -> None:
    path = _segmented(tmp_path)
    segs = sorted(segments_dir(path).iterdir())
    hidden = segs[1].with_name("hidden")
    segs[1].rename(hidden)
    with pytest.raises(DatasetError, match="00000003.h5 follows segment 1, but 00000002.h5 is missing"):
        DemoDataset(path)
    hidden.rename(segs[1])
    # A segment of another dataset, e.g. the main file replaced by another one.
    other = tmp_path / "other" / "d.h5"
    other.parent.mkdir()
    write(other, [synthetic_demo(9)])
    os.replace(other, path)
    with pytest.raises(DatasetError, match="belongs to another dataset"):
        DemoDataset(path)
    with pytest.raises(DatasetError, match="belongs to another dataset"):
        write(path, [synthetic_demo(5)])
    # Segments whose main file is gone are not adopted by a new dataset.
    path.unlink()
    with pytest.raises(DatasetError, match="main file .* is missing"):
        write(path, [synthetic_demo(5)])
    assert not path.exists()


def test_tampered_and_truncated_segments_are_rejected(tmp_path: Path) -> None:
    path = _segmented(tmp_path)
    seg = segments_dir(path) / "00000002.h5"
    with h5py.File(seg, "r+") as f:
        f["data/demo_2"].attrs["seed"] = "x"
    with pytest.raises(DatasetError, match=r"00000002.h5: data/demo_2: attribute 'seed' is str"):
        DemoDataset(path)
    with pytest.raises(DatasetError, match="attribute 'seed'"):
        compact_dataset(path)
    data = seg.read_bytes()
    seg.write_bytes(data[: len(data) // 2])
    with pytest.raises(DatasetError, match="00000002.h5: truncated or corrupt"):
        DemoDataset(path)
    with pytest.raises(DatasetError, match="truncated or corrupt"):
        write(path, [synthetic_demo(7)])


def test_reader_retries_when_a_compaction_replaces_the_file(tmp_path: Path, monkeypatch) -> None:
    path = _segmented(tmp_path)
    real = dataset_mod._list_segments
    calls = {"n": 0}

    def listing_then_compaction(p: Path):
        calls["n"] += 1
        found = real(p)
        if calls["n"] == 1:  # another process compacts between the reader's listing and its opens
            monkeypatch.setattr(dataset_mod, "_list_segments", real)
            compact_dataset(path)
            monkeypatch.setattr(dataset_mod, "_list_segments", listing_then_compaction)
        return found

    monkeypatch.setattr(dataset_mod, "_list_segments", listing_then_compaction)
    with DemoDataset(path) as ds:
        assert [d.seed for d in ds] == [0, 1, 2, 3] and not ds.segment_paths
    assert calls["n"] == 2


def test_merge_reads_shards_left_with_segments(tmp_path: Path) -> None:
    from bimanual.demos.merge import merge_shards

    base = {"task": "open_jar", "env_id": "BimanualOpenJar-v0", "env_kwargs": {}, "start_seed": 0}
    base["record_every"] = 12
    shards = []
    for i in range(2):
        p = tmp_path / f"s{i}.h5"
        with DatasetWriter(p, attrs={**base, "shard": f"{i}/2"}, compact=False) as w:
            for s in range(i, 8, 2):
                w.append(synthetic_demo(s))
                w.commit()
        assert segments_dir(p).is_dir()
        shards.append(p)
    out = tmp_path / "merged.h5"
    assert merge_shards(out, shards, commit_every=3) == 8
    assert not segments_dir(out).exists()
    assert seeds(out) == list(range(8))


# -- (2) kills at every point of a commit and of a compaction -------------------------------

CHILD = """
import os, pathlib, signal, sys
sys.path.insert(0, {tests!r})
import h5py
from test_dataset import synthetic_demo
from bimanual.demos import dataset

path = pathlib.Path({path!r})
point, nth = {point!r}, {nth!r}
segdir = dataset.segments_dir(path)
counts = {{}}


def hit(name):
    counts[name] = counts.get(name, 0) + 1
    if name == point and counts[name] == nth:
        os.kill(os.getpid(), signal.SIGKILL)


real_replace = os.replace


def replace(src, dst):
    kind = "segment" if pathlib.Path(dst).parent == segdir else "main"
    hit(kind + "-before-rename")
    real_replace(src, dst)
    hit(kind + "-after-rename")


real_copy = h5py.Group.copy


def copy(self, *a, **k):
    hit("compaction-copy")
    return real_copy(self, *a, **k)


real_unlink = pathlib.Path.unlink


def unlink(self, *a, **k):
    if self.parent == segdir:
        hit("compaction-cleanup")
    return real_unlink(self, *a, **k)


real_validate = dataset._validate_group


def validate(where, g):
    hit("validate")
    return real_validate(where, g)


real_open_part = dataset._open_part


def open_part(path, **k):
    hit("open-part")
    return real_open_part(path, **k)


real_create = dataset.DatasetWriter._create


def create(self, group, key, value):
    hit("create")
    return real_create(self, group, key, value)


os.replace = replace
h5py.Group.copy = copy
pathlib.Path.unlink = unlink
dataset._validate_group = validate
dataset._open_part = open_part
dataset.DatasetWriter._create = create
with dataset.DatasetWriter(path) as w:
    for seed in (2, 3, 4):
        w.append(synthetic_demo(seed, obs=True))
        w.commit()
print("no kill")
"""

#: point, nth hit, the demos after the kill, whether the main file is still the original one.
KILLS = {
    "mid demo": ("create", 61, [0, 1, 2], True),  # 41 datasets a demo: the 2nd one half written
    "validating a segment": ("validate", 4, [0, 1, 2], True),
    "segment before rename": ("segment-before-rename", 2, [0, 1, 2], True),
    "segment after rename": ("segment-after-rename", 2, [0, 1, 2, 3], True),
    "compaction copying": ("compaction-copy", 2, [0, 1, 2, 3, 4], True),
    # _open_part: the main file and the 3 segment temp files, then the compaction's 4 + 1 (the result)
    "compaction checking its file": ("open-part", 9, [0, 1, 2, 3, 4], True),
    "compaction before rename": ("main-before-rename", 1, [0, 1, 2, 3, 4], True),
    "compaction after rename": ("main-after-rename", 1, [0, 1, 2, 3, 4], False),
    "compaction cleaning up": ("compaction-cleanup", 2, [0, 1, 2, 3, 4], False),
}


@pytest.mark.parametrize("case", list(KILLS))
def test_kill_at_any_point_leaves_the_previous_or_the_new_dataset(tmp_path: Path, case: str) -> None:
    point, nth, expected, main_untouched = KILLS[case]
    path = tmp_path / "d.h5"
    write(path, [synthetic_demo(0, obs=True), synthetic_demo(1, obs=True)])
    before = path.read_bytes()
    child = CHILD.format(tests=str(Path(__file__).parent), path=str(path), point=point, nth=nth)
    proc = subprocess.run([sys.executable, "-c", textwrap.dedent(child)], capture_output=True, text=True)
    assert proc.returncode == -9, proc.stdout + proc.stderr
    assert (path.read_bytes() == before) == main_untouched
    with DemoDataset(path) as ds:  # validated: no partial demo, nothing corrupt
        assert [d.seed for d in ds] == expected
        for d in ds:
            assert_same_demo(synthetic_demo(d.seed, obs=True), d)
        if case == "compaction after rename":
            assert not ds.segment_paths and len(list(segments_dir(path).iterdir())) == 3
    # The next writer cleans up and goes on: one plain file, no temporary file left.
    write(path, [synthetic_demo(9)])
    assert seeds(path) == [*expected, 9]
    assert not segments_dir(path).exists()
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]
    with h5py.File(path, "r") as f:
        assert len(f["data"]) == len(expected) + 1
