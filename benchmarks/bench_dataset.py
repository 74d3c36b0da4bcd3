"""Cost of a dataset commit as the dataset grows (a benchmark, not a test).

Appends small synthetic demos to a new dataset with ``DatasetWriter``, one commit per demo, and
prints the wall time and the bytes written (Linux I/O accounting, ``wchar`` of
``/proc/self/io``: what the process passed to write calls, copies included) of commits #1, #10,
#100, then of the close (the one compaction). With segments a commit writes its own demo only,
so its bytes stay flat; the former writer copied the whole file at every commit.
``--before REV`` runs the same workload on ``dataset.py`` as of git revision ``REV`` too
(e.g. ``006c12b``, the last whole-file-copy version), in the same process, for the comparison.

    python benchmarks/bench_dataset.py [--commits 100] [--frames 40] [--image-size 32] [--before REV]
"""

from __future__ import annotations

import argparse
import importlib.util
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from bimanual.demos import dataset as after_module
from bimanual.demos.keyframes import bimanual_keyframes

REPO = Path(__file__).resolve().parents[1]
MODULE_PATH = "python_env/python/bimanual/demos/dataset.py"
PROC_IO = Path("/proc/self/io")


def bytes_written() -> int | None:
    if not PROC_IO.exists():
        return None
    for line in PROC_IO.read_text().splitlines():
        if line.startswith("wchar:"):
            return int(line.split()[1])
    return None


def dir_bytes(d: Path) -> int:
    return sum(p.stat().st_size for p in d.rglob("*") if p.is_file())


def synthetic_demo(mod: ModuleType, seed: int, frames: int, image_size: int) -> Any:
    """A demo with random contents of the right dtypes and shapes (as tests/python/test_dataset.py)."""
    rng = np.random.default_rng(seed)
    t, steps = frames, 3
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
    for arm in ("left", "right"):
        reports[f"{arm}/outcome"] = np.array(["reached"] * steps, dtype=object)
        reports[f"{arm}/detail"] = np.array([""] * steps, dtype=object)
        reports[f"{arm}/position_error"] = rng.random(steps)
        reports[f"{arm}/rotation_error"] = rng.random(steps)
    reports["failure"] = np.array([""] * steps, dtype=object)
    reports["invalid_action"] = np.array([""] * steps, dtype=object)
    reports["physics_steps"] = rng.integers(100, 900, steps).astype(np.int64)
    reports["success"] = np.array([False] * (steps - 1) + [True])
    acting = "left" if seed % 2 == 0 else "right"
    obs: dict[str, dict[str, np.ndarray]] = {}
    if image_size:
        fi = np.arange(0, t, 10, dtype=np.int32)
        m, s = len(fi), image_size
        for cam in ("front", "wrist_left", "wrist_right"):
            obs[cam] = {
                "frame_index": fi,
                "rgb": rng.integers(0, 256, (m, s, s, 3), dtype=np.uint8),
                "depth": rng.random((m, s, s)).astype(np.float32),
                "segmentation": rng.integers(0, 6, (m, s, s)).astype(np.uint8),
                "intrinsics": np.tile([[20.0, 0, s / 2], [0, 20.0, s / 2], [0, 0, 1]], (m, 1, 1)),
                "extrinsics": np.tile(np.eye(4), (m, 1, 1)),
            }
    return mod.Demo(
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
        record_every=12,
        segment_names=["background", "table", "left_arm", "right_arm", "jar", "lid"],
        obs=obs,
        crop_centre=[0.4, 0.1, 0.2],
        crop_half_width=0.3,
    )


def load_revision(rev: str, into: Path) -> ModuleType:
    """``dataset.py`` as of git revision ``rev``, imported as a separate module."""
    src = subprocess.run(
        ["git", "-C", str(REPO), "show", f"{rev}:{MODULE_PATH}"], check=True, capture_output=True, text=True
    ).stdout
    path = into / f"dataset_{rev}.py"
    path.write_text(src)
    spec = importlib.util.spec_from_file_location(f"bench_dataset_{rev}", path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


def run(mod: ModuleType, work: Path, commits: int, frames: int, image_size: int) -> dict[str, Any]:
    """One demo per commit; the time and bytes of every commit, and of the close."""
    work.mkdir(parents=True)
    path = work / "bench.h5"
    demos = [synthetic_demo(mod, s, frames, image_size) for s in range(commits)]
    times, written, sizes = [], [], []
    w = mod.DatasetWriter(path).open()
    for demo in demos:
        b0, t0 = bytes_written(), time.perf_counter()
        w.append(demo)
        w.commit()
        t1, b1 = time.perf_counter(), bytes_written()
        times.append(t1 - t0)
        written.append(None if b0 is None or b1 is None else b1 - b0)
        sizes.append(dir_bytes(work))
    b0, t0 = bytes_written(), time.perf_counter()
    w.close()
    close_s, b1 = time.perf_counter() - t0, bytes_written()
    with after_module.DemoDataset(path) as ds:
        assert len(ds) == commits
    return {
        "times": times,
        "written": written,
        "sizes": sizes,
        "close_s": close_s,
        "close_written": None if b0 is None or b1 is None else b1 - b0,
        "total_s": sum(times) + close_s,
        "total_written": None if None in written else sum(written) + (b1 - b0 if b0 and b1 else 0),
    }


def report(label: str, r: dict[str, Any], marks: list[int]) -> None:
    print(f"\n{label}")
    print(f"  {'commit':>8} {'time ms':>9} {'bytes written':>14} {'dataset bytes':>14}")
    for k in marks:
        w = r["written"][k - 1]
        shown = "n/a" if w is None else f"{w:,}"
        print(f"  {'#' + str(k):>8} {1e3 * r['times'][k - 1]:>9.1f} {shown:>14} {r['sizes'][k - 1]:>14,}")
    cw = r["close_written"]
    print(f"  {'close':>8} {1e3 * r['close_s']:>9.1f} {'n/a' if cw is None else f'{cw:,}':>14}")
    tw = r["total_written"]
    shown = "n/a" if tw is None else f"{tw:,}"
    print(f"  all {len(r['times'])} commits + close: {r['total_s']:.2f} s, {shown} bytes")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--commits", type=int, default=100)
    ap.add_argument("--frames", type=int, default=40, help="frames per synthetic demo")
    ap.add_argument("--image-size", type=int, default=32, help="camera images (0: none)")
    ap.add_argument("--before", metavar="REV", help="also run dataset.py as of this git revision")
    args = ap.parse_args(argv)
    marks = [k for k in (1, 10, 100) if k <= args.commits] or [args.commits]
    if args.commits not in marks:
        marks.append(args.commits)
    print(
        f"{args.commits} commits of one synthetic demo each ({args.frames} frames, "
        f"{'no images' if not args.image_size else f'{args.image_size}x{args.image_size} images'}); "
        f"bytes written: {'/proc/self/io wchar' if PROC_IO.exists() else 'unavailable (not Linux)'}"
    )
    with tempfile.TemporaryDirectory() as tmp:
        after = run(after_module, Path(tmp) / "after", args.commits, args.frames, args.image_size)
        report("after (segments; commit writes its demo only, close compacts once)", after, marks)
        if args.before:
            before_mod = load_revision(args.before, Path(tmp))
            before = run(before_mod, Path(tmp) / "before", args.commits, args.frames, args.image_size)
            report(f"before ({args.before}: whole-file copy per commit)", before, marks)
            last = marks[-1] - 1
            if after["written"][last] and before["written"][last]:
                ratio = before["written"][last] / after["written"][last]
                print(f"\ncommit #{marks[-1]}: {ratio:.0f}x fewer bytes written after than before")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
