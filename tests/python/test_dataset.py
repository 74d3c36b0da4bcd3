"""Tests of the demonstration HDF5 format (bimanual.demos.dataset) and of the dataset
recording loop's retries and resume (bimanual.demos.record.record_dataset), on synthetic demos."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import h5py
import numpy as np
import pytest

from bimanual import __version__
from bimanual.cli import main as cli_main
from bimanual.demos import record as record_mod
from bimanual.demos.dataset import (
    FORMAT_VERSION,
    FRAME_FIELDS,
    REPORT_FIELDS,
    DatasetError,
    DatasetWriter,
    Demo,
    DemoDataset,
)
from bimanual.demos.keyframes import bimanual_keyframes
from bimanual.demos.record import DemoRecordingError, record_dataset

ARMS = ("left", "right")


def synthetic_demo(seed: int, frames: int = 40, steps: int = 3, obs: bool = False) -> Demo:
    """A demo with random contents of the right dtypes and shapes."""
    rng = np.random.default_rng(seed)
    t = frames
    kfi = np.sort(rng.integers(0, steps, size=t)).astype(np.int32)
    kfi[0] = -1
    grip = np.ones((t, 2), bool)
    grip[t // 2 :, 0] = False
    vel = rng.normal(0, 1, (t, 2, 7))
    fr = {
        "time": np.arange(t) * 0.05,
        "joint_positions": rng.normal(size=(t, 2, 7)),
        "joint_velocities": vel,
        "finger_positions": rng.uniform(0, 0.04, (t, 2, 2)),
        "gripper_open": grip,
        "tcp_pose": rng.normal(size=(t, 2, 7)),
        "held_object": np.where(rng.random((t, 2)) < 0.5, -1, 4).astype(np.int32),
        "keyframe_index": kfi,
    }
    reports: dict[str, np.ndarray] = {}
    for arm in ARMS:
        reports[f"{arm}/outcome"] = np.array(["reached"] * steps, dtype=object)
        reports[f"{arm}/detail"] = np.array([""] * (steps - 1) + ["détail ✓"], dtype=object)
        reports[f"{arm}/position_error"] = rng.random(steps)
        reports[f"{arm}/rotation_error"] = rng.random(steps)
    reports["failure"] = np.array([""] * steps, dtype=object)
    reports["invalid_action"] = np.array([""] * steps, dtype=object)
    reports["physics_steps"] = rng.integers(100, 900, steps).astype(np.int64)
    reports["success"] = np.array([False] * (steps - 1) + [True])
    acting = "left" if seed % 2 == 0 else "right"
    cams: dict[str, dict[str, np.ndarray]] = {}
    if obs:
        m = 4
        for cam in ("front", "wrist_left", "wrist_right"):
            cams[cam] = {
                "frame_index": np.array([0, 10, 20, 30], np.int32),
                "rgb": rng.integers(0, 256, (m, 16, 16, 3), dtype=np.uint8),
                "depth": rng.random((m, 16, 16)).astype(np.float32),
                "segmentation": rng.integers(0, 6, (m, 16, 16)).astype(np.uint8),
                "intrinsics": np.tile([[20.0, 0, 7.5], [0, 20.0, 7.5], [0, 0, 1]], (m, 1, 1)),
                "extrinsics": np.tile(np.eye(4), (m, 1, 1)),
            }
    return Demo(
        task="open_jar",
        env_id="BimanualOpenJar-v0",
        seed=seed,
        acting_arm=acting,
        instruction=f"instruction {seed}",
        success=True,
        frames=fr,
        actions=rng.normal(size=(steps, 18)).astype(np.float32),
        reports=reports,
        keyframes=bimanual_keyframes(vel, grip, acting),
        env_kwargs={"obs_mode": "state"},
        record_every=12,
        segment_names=["background", "table", "left_arm", "right_arm", "jar", "lid"],
        obs=cams,
        crop_centre=[0.4, 0.1, 0.2],
        crop_half_width=0.3,
        extra_attrs={"failure_reason": "", "stop_buffers": {"left": 4, "right": 12}},
    )


def write(path: Path, demos: list[Demo], **kw) -> None:
    with DatasetWriter(path, **kw) as w:
        for d in demos:
            w.append(d)


def assert_same_demo(a: Demo, b: Demo) -> None:
    for k in FRAME_FIELDS:
        assert a.frames[k].dtype == b.frames[k].dtype, k
        assert np.array_equal(a.frames[k], b.frames[k]), k
    assert a.actions.dtype == b.actions.dtype == np.float32
    assert np.array_equal(a.actions, b.actions)
    for k in REPORT_FIELDS:
        assert a.reports[k].tolist() == b.reports[k].tolist(), k
    for arm in ARMS:
        assert np.array_equal(a.keyframes[arm], b.keyframes[arm])
    assert set(a.obs) == set(b.obs)
    for cam in a.obs:
        for k in a.obs[cam]:
            assert a.obs[cam][k].dtype == b.obs[cam][k].dtype
            assert np.array_equal(a.obs[cam][k], b.obs[cam][k])
    for f in ("task", "env_id", "seed", "acting_arm", "instruction", "success", "variation"):
        assert getattr(a, f) == getattr(b, f), f
    assert a.env_kwargs == b.env_kwargs and a.segment_names == b.segment_names
    assert a.record_every == b.record_every


# -- round trip -----------------------------------------------------------------------------


def test_round_trip(tmp_path: Path) -> None:
    path = tmp_path / "d.h5"
    demos = [synthetic_demo(0, obs=True), synthetic_demo(1)]
    write(path, demos, attrs={"task": "open_jar", "env_kwargs": {"obs_mode": "state"}})
    with DemoDataset(path) as ds:
        assert len(ds) == 2 and ds.demo_names == ["demo_0", "demo_1"]
        assert ds.attrs["task"] == "open_jar" and json.loads(ds.attrs["env_kwargs"]) == {"obs_mode": "state"}
        assert ds.file_attrs["format_version"] == FORMAT_VERSION
        assert ds.file_attrs["project_version"] == __version__
        for orig, back in zip(demos, ds, strict=True):
            assert_same_demo(orig, back)
        d0 = ds[0]
        assert d0.name == "demo_0" and d0.project_version == __version__
        assert d0.extra_attrs["stop_buffers"] == json.dumps({"left": 4, "right": 12})
        assert ds[-1].seed == 1 and ds["demo_1"].seed == 1
        with pytest.raises(IndexError):
            ds[2]
    with h5py.File(path, "r") as f:
        g = f["data/demo_0"]
        assert g["frames/joint_positions"].compression == "gzip"
        assert g["frames/joint_positions"].chunks is not None
        assert g["obs/front/rgb"].compression == "gzip"
        assert g.attrs["format_version"] == FORMAT_VERSION
        assert g.attrs["project_version"] == __version__
        assert json.loads(g.attrs["env_kwargs"]) == {"obs_mode": "state"}


def test_lzf_and_seed_beyond_int64(tmp_path: Path) -> None:
    path = tmp_path / "d.h5"
    d = synthetic_demo(3)
    d.seed = 2**64 - 5
    write(path, [d], compression="lzf")
    with DemoDataset(path) as ds:
        assert ds[0].seed == 2**64 - 5
    with h5py.File(path, "r") as f:
        assert f["data/demo_0/frames/time"].compression == "lzf"


def test_empty_dataset_and_zero_step_demo(tmp_path: Path) -> None:
    path = tmp_path / "empty.h5"
    with DatasetWriter(path):
        pass
    with DemoDataset(path) as ds:
        assert len(ds) == 0
    d = synthetic_demo(0, frames=1, steps=1)
    d.actions = d.actions[:0]
    d.reports = {k: v[:0] for k, v in d.reports.items()}
    d.frames["keyframe_index"][:] = -1
    write(path, [d])
    with DemoDataset(path) as ds:
        assert ds[0].num_steps == 0 and ds[0].num_frames == 1


def test_invalid_demo_is_not_written(tmp_path: Path) -> None:
    path = tmp_path / "d.h5"
    bad = synthetic_demo(0)
    bad.actions = bad.actions.astype(np.float64)
    with pytest.raises(DatasetError, match="'actions' has dtype float64, expected float32"):
        write(path, [bad])
    bad = synthetic_demo(0)
    bad.frames["tcp_pose"] = bad.frames["tcp_pose"][:, :, :6]
    with pytest.raises(DatasetError, match="frames/tcp_pose"):
        bad.validate()
    bad = synthetic_demo(0)
    del bad.reports["left/outcome"]
    with pytest.raises(DatasetError, match="missing dataset 'reports/left/outcome'"):
        bad.validate()
    bad = synthetic_demo(0)
    bad.keyframes["left"] = np.array([0, 3], np.int32)
    with pytest.raises(DatasetError, match="keyframes/left"):
        bad.validate()
    # Nothing half-valid was left behind: the file is the (empty) new dataset or absent.
    if path.exists():
        with DemoDataset(path) as ds:
            assert len(ds) == 0


# -- atomic writes --------------------------------------------------------------------------


def test_kill_mid_write_leaves_previous_file_intact(tmp_path: Path) -> None:
    path = tmp_path / "d.h5"
    write(path, [synthetic_demo(0), synthetic_demo(1)])
    before = path.read_bytes()
    child = textwrap.dedent(
        f"""
        import os, signal, sys
        sys.path.insert(0, {str(Path(__file__).parent)!r})
        from test_dataset import synthetic_demo
        from bimanual.demos import dataset

        orig = dataset.DatasetWriter._create
        calls = [0]

        def create(self, group, key, value):
            calls[0] += 1
            if calls[0] == 20:  # in the middle of the second new demo
                self._h5.flush()
                os.kill(os.getpid(), signal.SIGKILL)
            return orig(self, group, key, value)

        dataset.DatasetWriter._create = create
        with dataset.DatasetWriter({str(path)!r}) as w:
            w.append(synthetic_demo(2))
            w.append(synthetic_demo(3))
        """
    )
    proc = subprocess.run([sys.executable, "-c", child], capture_output=True, text=True)
    assert proc.returncode == -9, proc.stderr
    assert path.read_bytes() == before
    with DemoDataset(path) as ds:
        assert [d.seed for d in ds] == [0, 1]
    leftovers = [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]
    assert len(leftovers) == 1  # the dead writer's temporary file
    # The next writer removes it (its process is gone) and appends normally.
    write(path, [synthetic_demo(2)])
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]
    with DemoDataset(path) as ds:
        assert [d.seed for d in ds] == [0, 1, 2]


def test_exception_mid_write_keeps_completed_demos_only(tmp_path: Path, monkeypatch) -> None:
    path = tmp_path / "d.h5"
    write(path, [synthetic_demo(0)])
    orig = DatasetWriter._create
    calls = {"n": 0}

    def flaky(self, group, key, value):
        calls["n"] += 1
        if calls["n"] == 30:
            raise KeyboardInterrupt
        return orig(self, group, key, value)

    monkeypatch.setattr(DatasetWriter, "_create", flaky)
    with pytest.raises(KeyboardInterrupt), DatasetWriter(path) as w:
        w.append(synthetic_demo(1))  # completes
        w.append(synthetic_demo(2))  # interrupted half-way
    monkeypatch.undo()
    with DemoDataset(path) as ds:
        assert [d.seed for d in ds] == [0, 1]
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]


def test_abort_and_failed_replace_keep_previous_file(tmp_path: Path, monkeypatch) -> None:
    path = tmp_path / "d.h5"
    write(path, [synthetic_demo(0)])
    before = path.read_bytes()
    w = DatasetWriter(path).open()
    w.append(synthetic_demo(1))
    w.abort()
    assert path.read_bytes() == before
    assert w.num_demos == 1

    def boom(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(OSError, match="disk full"), DatasetWriter(path) as w2:
        w2.append(synthetic_demo(1))
    monkeypatch.undo()
    assert path.read_bytes() == before


def test_commits_in_between(tmp_path: Path) -> None:
    path = tmp_path / "d.h5"
    with DatasetWriter(path) as w:
        w.append(synthetic_demo(0))
        w.commit()
        with DemoDataset(path) as ds:
            assert len(ds) == 1
        w.append(synthetic_demo(1))
        w.commit()
        w.commit()  # nothing pending: no-op
    with DemoDataset(path) as ds:
        assert len(ds) == 2


# -- append / resume ------------------------------------------------------------------------


def test_append_to_existing_file(tmp_path: Path) -> None:
    path = tmp_path / "d.h5"
    attrs = {"task": "open_jar", "start_seed": 0}
    first = [synthetic_demo(0), synthetic_demo(1)]
    write(path, first, attrs=attrs, match=attrs)
    with DatasetWriter(path, attrs=attrs, match=attrs) as w:
        assert w.num_demos == 2 and w.existing_attrs["task"] == "open_jar"
        assert w.append(synthetic_demo(2)) == "demo_2"
        w.set_attrs(next_seed=3)
    with DemoDataset(path) as ds:
        assert len(ds) == 3 and ds.attrs["next_seed"] == 3
        for orig, back in zip(first, ds, strict=False):
            assert_same_demo(orig, back)
    with pytest.raises(DatasetError, match="cannot append.*task='open_jar'.*task='open_drawer'"):
        with DatasetWriter(path, attrs={"task": "open_drawer"}, match=["task"]):
            pass


def _fake_episodes(fail: set[int]):
    calls: list[int] = []

    def episode(seed: int) -> Demo:
        calls.append(seed)
        d = synthetic_demo(seed)
        d.success = seed not in fail
        d.extra_attrs["failure_reason"] = "" if d.success else "lid still on"
        return d

    return episode, calls


def test_record_dataset_retries_with_next_seed(tmp_path: Path, capsys) -> None:
    out = tmp_path / "jar.h5"
    episode, calls = _fake_episodes(fail={1, 2, 5})
    s = record_dataset(out, "open_jar", 4, seed=0, episode_fn=episode, progress=False)
    assert calls == [0, 1, 2, 3, 4, 5, 6]
    assert (s.recorded, s.failed, s.failed_seeds, s.next_seed) == (4, 3, [1, 2, 5], 7)
    with DemoDataset(out) as ds:
        assert [d.seed for d in ds] == [0, 3, 4, 6]
        assert all(d.success for d in ds)
        assert ds.attrs["failed_attempts"] == 3 and json.loads(ds.attrs["failed_seeds"]) == [1, 2, 5]
    text = capsys.readouterr().out
    assert "seed 1, right arm acting: FAILED (lid still on); retrying with seed 2" in text
    assert "demo_3: seed 6" in text and "4/4 open_jar demos" in s.line()


def test_record_dataset_resumes(tmp_path: Path) -> None:
    fail = {2, 5}
    one_go = tmp_path / "one.h5"
    record_dataset(one_go, "open_jar", 6, seed=0, episode_fn=_fake_episodes(fail)[0], progress=False)
    resumed = tmp_path / "resumed.h5"
    record_dataset(resumed, "open_jar", 3, seed=0, episode_fn=_fake_episodes(fail)[0], progress=False)
    episode, calls = _fake_episodes(fail)
    s = record_dataset(resumed, "open_jar", 6, seed=0, episode_fn=episode, progress=False)
    assert calls == [4, 5, 6, 7]  # continues after the last seed tried
    assert (s.existing, s.recorded) == (3, 3)
    with DemoDataset(one_go) as a, DemoDataset(resumed) as b:
        assert [d.seed for d in a] == [d.seed for d in b] == [0, 1, 3, 4, 6, 7]
        assert a.attrs["next_seed"] == b.attrs["next_seed"] == 8
        assert json.loads(b.attrs["failed_seeds"]) == [2, 5] and b.attrs["failed_attempts"] == 2
    # Nothing to do when the file is complete; a different start seed is refused.
    episode, calls = _fake_episodes(fail)
    record_dataset(resumed, "open_jar", 6, seed=0, episode_fn=episode, progress=False)
    assert calls == []
    with pytest.raises(DatasetError, match="start_seed"):
        record_dataset(resumed, "open_jar", 8, seed=100, episode_fn=episode, progress=False)
    with pytest.raises(DatasetError, match="task"):
        record_dataset(resumed, "open_drawer", 8, seed=0, episode_fn=episode, progress=False)


def test_record_dataset_gives_up_and_keeps_what_it_has(tmp_path: Path) -> None:
    out = tmp_path / "jar.h5"
    episode, calls = _fake_episodes(fail=set(range(2, 100)))
    with pytest.raises(DemoRecordingError, match=r"failed 5 consecutive episodes \(seeds 2..6"):
        record_dataset(out, "open_jar", 10, episode_fn=episode, max_consecutive_failures=5, progress=False)
    assert calls == [0, 1, 2, 3, 4, 5, 6]
    with DemoDataset(out) as ds:
        assert [d.seed for d in ds] == [0, 1]


def test_demos_cli(tmp_path: Path, monkeypatch, capsys) -> None:
    real = record_mod.record_dataset

    def fake(*args, **kwargs):
        return real(*args, episode_fn=_fake_episodes({1})[0], **kwargs)

    monkeypatch.setattr(record_mod, "record_dataset", fake)
    out = tmp_path / "cli.h5"
    argv = ["demos", "--task", "open_jar", "--episodes", "3", "--seed", "0", "--out", str(out)]
    assert cli_main([*argv, "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "3/3 open_jar demos" in text and "1 failed expert episode(s)" in text
    assert cli_main([*argv[:-4], "--seed", "5", "--out", str(out), "--no-progress"]) == 1
    assert "error:" in capsys.readouterr().out


# -- rejected files -------------------------------------------------------------------------


@pytest.fixture
def good_file(tmp_path: Path) -> Path:
    path = tmp_path / "good.h5"
    write(path, [synthetic_demo(0, obs=True), synthetic_demo(1)])
    return path


@pytest.mark.parametrize("keep", [0.5, 0.98])
def test_truncated_file_rejected(good_file: Path, keep: float) -> None:
    data = good_file.read_bytes()
    good_file.write_bytes(data[: int(len(data) * keep)])
    with pytest.raises(DatasetError, match="truncated or corrupt") as e:
        DemoDataset(good_file)
    assert str(good_file) in str(e.value)


def test_garbage_file_rejected(tmp_path: Path) -> None:
    path = tmp_path / "noise.h5"
    path.write_bytes(os.urandom(4096))
    with pytest.raises(DatasetError, match="truncated or corrupt"):
        DemoDataset(path)
    with pytest.raises(FileNotFoundError):
        DemoDataset(tmp_path / "missing.h5")


def test_writer_refuses_to_append_to_a_corrupt_file(good_file: Path) -> None:
    data = good_file.read_bytes()[:-100]
    good_file.write_bytes(data)
    with pytest.raises(DatasetError, match="truncated or corrupt"):
        write(good_file, [synthetic_demo(2)])
    assert good_file.read_bytes() == data


def _tamper(path: Path, fn) -> None:
    with h5py.File(path, "r+") as f:
        fn(f)


TAMPERS = {
    "wrong dtype": (
        lambda f: (
            f.__delitem__("data/demo_1/frames/joint_positions"),
            f.create_dataset("data/demo_1/frames/joint_positions", data=np.zeros((40, 2, 7), np.float32)),
        ),
        r"data/demo_1: 'frames/joint_positions' has dtype float32, expected float64",
    ),
    "wrong shape": (
        lambda f: (
            f.__delitem__("data/demo_0/actions"),
            f.create_dataset("data/demo_0/actions", data=np.zeros((3, 17), np.float32)),
        ),
        r"'actions' has shape \(3, 17\), expected \(\*, 18\)",
    ),
    "frame count mismatch": (
        lambda f: (
            f.__delitem__("data/demo_0/frames/held_object"),
            f.create_dataset("data/demo_0/frames/held_object", data=np.zeros((39, 2), np.int32)),
        ),
        r"'frames/held_object' has shape \(39, 2\), expected \(40, 2\)",
    ),
    "missing group": (lambda f: f.__delitem__("data/demo_0/reports"), "missing group 'reports'"),
    "missing nested group": (
        lambda f: f.__delitem__("data/demo_0/reports/right"),
        "missing group 'reports/right'",
    ),
    "missing demo": (lambda f: f.__delitem__("data/demo_0"), "missing group 'data/demo_0'"),
    "missing data": (lambda f: f.__delitem__("data"), "missing group 'data'"),
    "wrong version": (
        lambda f: f.attrs.__setitem__("format_version", 99),
        "unsupported format version 99 .this reader supports 2.; format 2 added the camera intrinsics",
    ),
    "missing version": (lambda f: f.attrs.__delitem__("format_version"), "missing format version"),
    "wrong demo version": (
        lambda f: f["data/demo_1"].attrs.__setitem__("format_version", 1),
        "unsupported format version 1 .this reader supports 2.; .*regenerate the file",
    ),
    "old file version": (
        lambda f: f.attrs.__setitem__("format_version", 1),
        "unsupported format version 1 .this reader supports 2.; .*bimanual demos --task",
    ),
    "missing extrinsics": (
        lambda f: f.__delitem__("data/demo_0/obs/wrist_left/extrinsics"),
        "missing dataset 'obs/wrist_left/extrinsics'",
    ),
    "missing crop": (
        lambda f: f["data/demo_0"].attrs.__delitem__("crop_centre"),
        "missing attribute 'crop_centre'",
    ),
    "missing attribute": (
        lambda f: f["data/demo_0"].attrs.__delitem__("seed"),
        "missing attribute 'seed'",
    ),
    "bad env_kwargs": (
        lambda f: f["data/demo_0"].attrs.__setitem__("env_kwargs", "{not json"),
        "'env_kwargs' is not valid JSON",
    ),
    "bad camera": (
        lambda f: (
            f.__delitem__("data/demo_0/obs/front/rgb"),
            f.create_dataset("data/demo_0/obs/front/rgb", data=np.zeros((4, 16, 16, 3), np.float32)),
        ),
        "'obs/front/rgb' has dtype float32, expected uint8",
    ),
    "keyframe out of range": (
        lambda f: f["data/demo_0/keyframes/left"].__setitem__(0, 40),
        "keyframes/left must be increasing frame indices",
    ),
    "num_demos": (lambda f: f["data"].attrs.__setitem__("num_demos", 5), "num_demos"),
}


@pytest.mark.parametrize("case", sorted(TAMPERS))
def test_tampered_file_rejected(good_file: Path, case: str) -> None:
    fn, message = TAMPERS[case]
    _tamper(good_file, fn)
    with pytest.raises(DatasetError, match=message) as e:
        DemoDataset(good_file)
    assert str(good_file) in str(e.value)
    assert isinstance(e.value, ValueError)


def test_shards_split_the_seeds_and_merge_checks_they_agree(tmp_path, capsys):
    from bimanual.demos.merge import merge_shards
    from bimanual.demos.record import record_dataset

    paths = [tmp_path / f"shard{i}.h5" for i in range(2)]
    for i, p in enumerate(paths):
        s = record_dataset(p, "hand_over_item", 5, seed=40, shard=(i, 2), progress=False, images=False)
        assert s.total == (3 if i == 0 else 2)
    with DemoDataset(paths[0]) as a, DemoDataset(paths[1]) as b:
        seeds = sorted([d.seed for d in a] + [d.seed for d in b])
        assert all(d.seed % 2 == 0 for d in a) and all(d.seed % 2 == 1 for d in b)
        first_of_b = b[0]
    assert seeds == sorted(set(seeds)) and len(seeds) == 5
    # A resumed shard keeps its stride.
    s = record_dataset(paths[1], "hand_over_item", 6, seed=40, shard=(1, 2), progress=False, images=False)
    assert s.recorded == 1
    merged = tmp_path / "merged.h5"
    assert cli_main(["merge", str(merged), str(paths[0]), str(paths[1])]) == 0
    with DemoDataset(merged) as m:
        got = [d.seed for d in m]
        assert got == sorted(got) and len(got) == 6
        same = next(d for d in m if d.seed == first_of_b.seed)
        for key in first_of_b.frames:
            assert np.array_equal(same.frames[key], first_of_b.frames[key]), key
    # They must belong together.
    with pytest.raises(DatasetError, match="given twice"):
        merge_shards(tmp_path / "twice.h5", [paths[0], paths[0]])
    other = tmp_path / "other.h5"
    record_dataset(other, "open_drawer", 1, seed=40, shard=(1, 2), progress=False, images=False)
    with pytest.raises(DatasetError, match="disagree on task"):
        merge_shards(tmp_path / "mixed.h5", [paths[0], other])
    with pytest.raises(DatasetError, match="exists"):
        merge_shards(merged, paths)
    assert (
        cli_main(["demos", "--task", "hand_over_item", "--out", str(tmp_path / "x.h5"), "--shard", "2/2"])
        == 1
    )
    assert "0 <= I < N" in capsys.readouterr().out
