"""The demonstration dataset: one HDF5 file per dataset, robomimic-like.

Layout (see ``docs/datasets.md`` for the full table)::

    /                       attrs: format_name, format_version, project_version, created,
                                   dataset_id, segments_folded
    /data                   attrs: num_demos + dataset attributes (task, env_id, ...)
    /data/demo_<i>          attrs: task, env_id, seed, variation, acting_arm, instruction,
                                   success, env_kwargs (JSON), project_version,
                                   format_version, record_every, num_frames, num_steps,
                                   segment_names (JSON), ...
        frames/<field>      (T, ...) per control frame, both arms (left first)
        actions             (K, 18) float32, the keyframe actions sent to the env
        reports/...         (K,) per-step reports (outcomes as strings)
        keyframes/{left,right}  (n,) int32 frame indices (the dataset's keyframe_rule)
        obs/<camera>/{frame_index,rgb,depth,segmentation}   optional camera frames

:class:`DatasetWriter` commits atomically at a cost independent of the dataset's size: each
commit renames a new small *segment* file (``<path>.segments/<seq>.h5``, the same layout
holding only the new demos) into place, and closing the writer folds the segments into the
main file in one atomic compaction (:func:`compact_dataset`). :class:`DemoDataset` validates
the main file and its segments and reads them as one list of demos. Every problem with a file
is a :class:`DatasetError`.
"""

from __future__ import annotations

import contextlib
import glob
import json
import os
import re
import shutil
import stat
import tempfile
import uuid
import warnings
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from types import TracebackType
from typing import Any

import h5py
import numpy as np

from bimanual import _native

FORMAT_NAME: str = "bimanual-demos"
#: ``format_name`` of a segment file (``<path>.segments/<seq>.h5``): the same layout, some demos.
SEGMENT_FORMAT_NAME: str = "bimanual-demos-segment"
#: Suffix of the directory beside a dataset file holding its committed, not yet compacted segments.
SEGMENTS_SUFFIX: str = ".segments"
#: Version of the layout described here; the reader accepts exactly this version.
FORMAT_VERSION: int = 2
#: What to tell a user holding a file of another version.
REGENERATE_HINT: str = (
    "format 2 added the camera intrinsics / extrinsics of every captured frame and the crop "
    "centre that training needs; regenerate the file with this version: "
    "bimanual demos --task TASK --episodes N --seed S --out NEW.h5"
)
ARMS: tuple[str, ...] = tuple(_native.ARMS)
ACTION_DIM: int = int(_native.ACTION_DIM)
#: Known camera names (``obs/<camera>``); others are accepted but not expected.
CAMERAS: tuple[str, ...] = tuple(_native.CAMERAS)

_STR = "str"  # marker: variable-length UTF-8 string dataset
_INT = "int"  # marker: any integer dtype

#: Per-frame fields: name -> (dtype, shape after the leading T).
#: Rust's recorder owns the schema (``env_core::scene::FRAME_FIELDS``).
FRAME_FIELDS: dict[str, tuple[np.dtype, tuple[int, ...]]] = {
    name: (np.dtype(dtype), tuple(int(n) for n in shape)) for name, dtype, shape in _native.FRAME_FIELDS
}

#: Per-step report fields (each of shape (K,)): name -> dtype (or the string marker).
REPORT_FIELDS: dict[str, np.dtype | str] = {
    **{
        f"{arm}/{name}": kind
        for arm in ARMS
        for name, kind in (
            ("outcome", _STR),
            ("detail", _STR),
            ("position_error", np.dtype(np.float64)),
            ("rotation_error", np.dtype(np.float64)),
        )
    },
    "failure": _STR,
    "invalid_action": _STR,
    "physics_steps": np.dtype(np.int64),
    "success": np.dtype(bool),
}

#: Dataset attributes added after the first files were written, with the value those files had:
#: every file without ``keyframe_rule`` was recorded with the PerAct rule.
LEGACY_DATA_ATTRS: dict[str, Any] = {"keyframe_rule": "peract"}

#: Camera datasets: name -> (dtype or marker, shape after the leading M).
OBS_FIELDS: dict[str, tuple[np.dtype | str, tuple[int | None, ...]]] = {
    "rgb": (np.dtype(np.uint8), (None, None, 3)),
    "depth": (np.dtype(np.float32), (None, None)),
    "segmentation": (_INT, (None, None)),
}
#: Camera geometry of every captured frame (required with the images): the pinhole matrix
#: and the world-from-camera transform (OpenCV optical frame), as ``Sim.render_cameras``.
CAMERA_FIELDS: dict[str, tuple[np.dtype, tuple[int, ...]]] = {
    "intrinsics": (np.dtype(np.float64), (3, 3)),
    "extrinsics": (np.dtype(np.float64), (4, 4)),
}

#: Required demo attributes and their Python types.
DEMO_ATTRS: dict[str, type] = {
    "task": str,
    "env_id": str,
    "seed": int,
    "variation": str,
    "acting_arm": str,
    "instruction": str,
    "success": bool,
    "env_kwargs": dict,
    "project_version": str,
    "format_version": int,
    "record_every": int,
    "num_frames": int,
    "num_steps": int,
    "segment_names": list,
    "crop_centre": list,
    "crop_half_width": float,
}
_JSON_ATTRS = frozenset(k for k, t in DEMO_ATTRS.items() if t in (dict, list))
_DEMO_RE = re.compile(r"^demo_(0|[1-9][0-9]*)$")
_SEGMENT_RE = re.compile(r"^([0-9]+)\.h5$")
#: Attempts at opening a dataset whose main file a compaction keeps replacing.
_OPEN_ATTEMPTS = 5


class DatasetError(ValueError):
    """A dataset file (or a demo to be written) is missing parts, malformed or corrupt."""


def _project_version() -> str:
    try:
        from bimanual import __version__
    except ImportError:  # pragma: no cover - the package is always importable in practice
        return "unknown"
    return str(__version__)


@dataclass
class Demo:
    """One recorded demonstration, as written to and read from ``data/demo_<i>``.

    ``frames`` holds the :data:`FRAME_FIELDS` (leading dimension T, left arm first),
    ``actions`` the ``(K, 18)`` float32 keyframe actions sent, ``reports`` the
    :data:`REPORT_FIELDS` columns (leading dimension K), ``keyframes`` the per-arm
    keyframe indices, ``obs`` optional camera data ``{camera: {"frame_index", "rgb",
    "depth", "segmentation"}}``. ``extra_attrs`` are written as further demo attributes
    (JSON-encoded when they are not scalars or strings).
    """

    task: str
    env_id: str
    seed: int
    acting_arm: str
    instruction: str
    success: bool
    frames: dict[str, np.ndarray]
    actions: np.ndarray
    reports: dict[str, np.ndarray]
    keyframes: dict[str, np.ndarray]
    variation: str = ""
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    record_every: int = 0
    segment_names: list[str] = field(default_factory=list)
    obs: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    #: VoxAct-B's voxel crop of the episode (fixed at reset): centre (x, y, z) and half-width (m).
    crop_centre: list[float] = field(default_factory=list)
    crop_half_width: float = 0.0
    extra_attrs: dict[str, Any] = field(default_factory=dict)
    #: Set when read from a file.
    name: str = ""
    project_version: str = ""
    format_version: int = FORMAT_VERSION

    @property
    def num_frames(self) -> int:
        """T, the number of recorded control frames."""
        return int(np.shape(self.frames["time"])[0])

    @property
    def num_steps(self) -> int:
        """K, the number of env steps (keyframe actions)."""
        return int(np.shape(self.actions)[0])

    @property
    def stabilizing_arm(self) -> str:
        """The arm that is not acting."""
        return "right" if self.acting_arm == "left" else "left"

    def validate(self) -> None:
        """Checks fields, dtypes and shapes; raises :class:`DatasetError`."""
        where = f"demo (task {self.task}, seed {self.seed})"
        arrays: dict[str, Any] = {f"frames/{k}": v for k, v in self.frames.items()}
        arrays["actions"] = self.actions
        arrays.update({f"reports/{k}": v for k, v in self.reports.items()})
        arrays.update({f"keyframes/{k}": v for k, v in self.keyframes.items()})
        for cam, group in self.obs.items():
            arrays.update({f"obs/{cam}/{k}": v for k, v in group.items()})
        _validate_arrays(where, _ArrayView(arrays))
        attrs = self._attrs()
        _validate_attrs(where, attrs)
        _validate_values(where, _ArrayView(arrays), attrs)

    def _attrs(self) -> dict[str, Any]:
        return {
            **self.extra_attrs,
            "task": self.task,
            "env_id": self.env_id,
            "seed": int(self.seed),
            "variation": str(self.variation),
            "acting_arm": self.acting_arm,
            "instruction": self.instruction,
            "success": bool(self.success),
            "env_kwargs": dict(self.env_kwargs),
            "project_version": self.project_version or _project_version(),
            "format_version": FORMAT_VERSION,
            "record_every": int(self.record_every),
            "num_frames": self.num_frames,
            "num_steps": self.num_steps,
            "segment_names": list(self.segment_names),
            "crop_centre": [float(v) for v in self.crop_centre],
            "crop_half_width": float(self.crop_half_width),
        }


# -- validation (shared by the writer's Demo check and the reader) -------------------------


class _ArrayView:
    """Uniform (shape, dtype, values) access to in-memory arrays or an h5py group."""

    def __init__(self, source: Mapping[str, Any] | h5py.Group):
        self._src = source

    def has(self, key: str) -> bool:
        if isinstance(self._src, h5py.Group):
            return key in self._src and isinstance(self._src[key], h5py.Dataset)
        return key in self._src

    def is_group(self, key: str) -> bool:
        if isinstance(self._src, h5py.Group):
            return key in self._src and isinstance(self._src[key], h5py.Group)
        return any(k.startswith(key + "/") for k in self._src)

    def children(self, key: str) -> list[str]:
        if isinstance(self._src, h5py.Group):
            return list(self._src[key].keys()) if self.is_group(key) else []
        prefix = key + "/"
        return sorted({k[len(prefix) :].split("/")[0] for k in self._src if k.startswith(prefix)})

    def shape_dtype(self, key: str) -> tuple[tuple[int, ...], np.dtype]:
        v = self._src[key]
        if isinstance(v, h5py.Dataset):
            return tuple(v.shape), v.dtype
        a = np.asarray(v)
        return a.shape, a.dtype

    def values(self, key: str) -> np.ndarray:
        v = self._src[key]
        return v[()] if isinstance(v, h5py.Dataset) else np.asarray(v)


def _is_str_dtype(dt: np.dtype) -> bool:
    if h5py.check_string_dtype(dt) is not None:
        return True
    return dt.kind in ("U", "O")


def _check(
    where: str,
    view: _ArrayView,
    key: str,
    dtype: np.dtype | str,
    shape: tuple[int | None, ...],
) -> None:
    if not view.has(key):
        parent = key.rsplit("/", 1)[0] if "/" in key else ""
        if parent and not view.is_group(parent):
            raise DatasetError(f"{where}: missing group '{parent}'")
        raise DatasetError(f"{where}: missing dataset '{key}'")
    got_shape, got_dtype = view.shape_dtype(key)
    if dtype == _STR:
        ok = _is_str_dtype(got_dtype)
        want = "variable-length string"
    elif dtype == _INT:
        ok = np.issubdtype(got_dtype, np.integer)
        want = "an integer dtype"
    else:
        ok = got_dtype == dtype
        want = str(dtype)
    if not ok:
        raise DatasetError(f"{where}: '{key}' has dtype {got_dtype}, expected {want}")
    if len(got_shape) != len(shape) or any(
        s is not None and g != s for g, s in zip(got_shape, shape, strict=False)
    ):
        pretty = "(" + ", ".join("*" if s is None else str(s) for s in shape) + ")"
        raise DatasetError(f"{where}: '{key}' has shape {got_shape}, expected {pretty}")


def _validate_arrays(where: str, view: _ArrayView) -> None:
    if not view.is_group("frames"):
        raise DatasetError(f"{where}: missing group 'frames'")
    _check(where, view, "frames/time", FRAME_FIELDS["time"][0], (None,))
    t = view.shape_dtype("frames/time")[0][0]
    for name, (dt, tail) in FRAME_FIELDS.items():
        _check(where, view, f"frames/{name}", dt, (t, *tail))
    _check(where, view, "actions", np.dtype(np.float32), (None, ACTION_DIM))
    k = view.shape_dtype("actions")[0][0]
    if not view.is_group("reports"):
        raise DatasetError(f"{where}: missing group 'reports'")
    for name, dt in REPORT_FIELDS.items():
        _check(where, view, f"reports/{name}", dt, (k,))
    if not view.is_group("keyframes"):
        raise DatasetError(f"{where}: missing group 'keyframes'")
    for arm in ARMS:
        _check(where, view, f"keyframes/{arm}", np.dtype(np.int32), (None,))
    for cam in view.children("obs"):
        base = f"obs/{cam}"
        _check(where, view, f"{base}/frame_index", np.dtype(np.int32), (None,))
        m = view.shape_dtype(f"{base}/frame_index")[0][0]
        present = [name for name in OBS_FIELDS if view.has(f"{base}/{name}")]
        if not present:
            raise DatasetError(f"{where}: '{base}' holds none of {', '.join(OBS_FIELDS)}")
        hw: tuple[int, ...] | None = None
        for name in present:
            dt, tail = OBS_FIELDS[name]
            _check(where, view, f"{base}/{name}", dt, (m, *tail))
            shape = view.shape_dtype(f"{base}/{name}")[0]
            if hw is None:
                hw = shape[1:3]
            elif shape[1:3] != hw:
                raise DatasetError(f"{where}: '{base}/{name}' is {shape[1:3]} pixels, other images are {hw}")
        for name, (dt, tail) in CAMERA_FIELDS.items():
            _check(where, view, f"{base}/{name}", dt, (m, *tail))


def _validate_attrs(where: str, attrs: Mapping[str, Any]) -> None:
    for name, typ in DEMO_ATTRS.items():
        if name not in attrs:
            raise DatasetError(f"{where}: missing attribute '{name}'")
        v = attrs[name]
        if typ is int:
            ok = isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_))
        elif typ is bool:
            ok = isinstance(v, (bool, np.bool_))
        else:
            ok = isinstance(v, typ)
        if not ok:
            raise DatasetError(
                f"{where}: attribute '{name}' is {type(v).__name__} {v!r}, expected {typ.__name__}"
            )
    if attrs["format_version"] != FORMAT_VERSION:
        raise DatasetError(
            f"{where}: unsupported format version {attrs['format_version']} "
            f"(this reader supports {FORMAT_VERSION}); {REGENERATE_HINT}"
        )
    if attrs["acting_arm"] not in ARMS:
        raise DatasetError(f"{where}: acting_arm must be 'left' or 'right', got {attrs['acting_arm']!r}")


def _validate_values(where: str, view: _ArrayView, attrs: Mapping[str, Any]) -> None:
    t = view.shape_dtype("frames/time")[0][0]
    k = view.shape_dtype("actions")[0][0]
    if attrs["num_frames"] != t or attrs["num_steps"] != k:
        raise DatasetError(
            f"{where}: attributes say {attrs['num_frames']} frames / {attrs['num_steps']} steps, "
            f"the data has {t} / {k}"
        )
    kfi = view.values("frames/keyframe_index").astype(np.int64)
    if kfi.size and (kfi.min() < -1 or kfi.max() >= k or np.any(np.diff(kfi) < 0)):
        raise DatasetError(f"{where}: frames/keyframe_index must be non-decreasing step indices in [-1, {k})")
    for arm in ARMS:
        kf = view.values(f"keyframes/{arm}").astype(np.int64)
        if kf.size and (kf[0] < 1 or kf[-1] >= t or np.any(np.diff(kf) <= 0)):
            raise DatasetError(f"{where}: keyframes/{arm} must be increasing frame indices in [1, {t})")
    for cam in view.children("obs"):
        fi = view.values(f"obs/{cam}/frame_index").astype(np.int64)
        if fi.size and (fi.min() < 0 or fi.max() >= t):
            raise DatasetError(f"{where}: obs/{cam}/frame_index must lie in [0, {t})")


# -- attribute encoding ---------------------------------------------------------------------


def _encode_attr(v: Any) -> Any:
    if isinstance(v, (bool, np.bool_)):
        return np.bool_(v)
    if isinstance(v, (int, np.integer)):
        return np.uint64(v) if int(v) >= 2**63 else np.int64(v)
    if isinstance(v, (float, np.floating, str)):
        return v
    return json.dumps(v, sort_keys=True)


def _decode_attrs(raw: Mapping[str, Any]) -> dict[str, Any]:
    """Group attributes as Python values (JSON strings stay strings)."""
    out: dict[str, Any] = {}
    for key, v in raw.items():
        if isinstance(v, bytes):
            v = v.decode()
        elif isinstance(v, np.bool_):
            v = bool(v)
        elif isinstance(v, np.integer):
            v = int(v)
        elif isinstance(v, np.floating):
            v = float(v)
        out[key] = v
    return out


def _decode_demo_attrs(raw: Mapping[str, Any]) -> dict[str, Any]:
    """Demo attributes as Python values, with the JSON-encoded ones decoded."""
    out = _decode_attrs(raw)
    for key in _JSON_ATTRS & out.keys():
        if isinstance(out[key], str):
            try:
                out[key] = json.loads(out[key])
            except json.JSONDecodeError as e:
                raise DatasetError(f"attribute '{key}' is not valid JSON: {e}") from e
    return out


# -- segments -------------------------------------------------------------------------------


def segments_dir(path: str | os.PathLike[str]) -> Path:
    """The directory of a dataset's committed, not yet compacted segments: ``<path>.segments``."""
    p = Path(path)
    return p.with_name(p.name + SEGMENTS_SUFFIX)


def _segment_path(path: Path, seq: int) -> Path:
    return segments_dir(path) / f"{seq:08d}.h5"


def _list_segments(path: Path) -> list[tuple[int, Path]]:
    """``(seq, file)`` of every segment file beside ``path``, by sequence number."""
    d = segments_dir(path)
    try:
        entries = os.listdir(d)
    except (FileNotFoundError, NotADirectoryError):
        return []
    found = []
    for entry in entries:
        m = _SEGMENT_RE.match(entry)
        if m:
            found.append((int(m.group(1)), d / entry))
    return sorted(found)


def _identity(raw: Mapping[str, Any]) -> str:
    """What ties segments to their main file: its ``dataset_id`` (or, in older files, ``created``)."""
    v = raw.get("dataset_id") or raw.get("created") or ""
    return v.decode() if isinstance(v, bytes) else str(v)


def _stat_key(path: Path) -> tuple[int, ...] | None:
    try:
        st = os.stat(path)
    except OSError:
        return None
    return (st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns)


class _ChainChanged(Exception):
    """The main file was replaced (compacted) while its segments were being opened: retry."""


# -- reader ---------------------------------------------------------------------------------


def _corrupt(path: Path, err: BaseException) -> DatasetError:
    return DatasetError(f"{path}: truncated or corrupt HDF5 file ({err})")


@dataclass
class _Part:
    """One HDF5 file of a dataset: the main file (``seq`` 0) or a segment."""

    path: Path
    h5: h5py.File
    names: list[str]
    seq: int = 0


def _check_part(f: h5py.File, path: Path, *, first: int = 0, segment: bool = False) -> list[str]:
    """Checks a file's version, name and ``data`` layout; returns its demo names in order.

    A main file holds ``demo_0 .. demo_<n-1>``, a segment ``demo_<first> ..``; ``num_demos`` is the
    count of the dataset up to and including the file.
    """
    if "format_version" not in f.attrs:
        raise DatasetError(
            f"{path}: missing format version (root attribute 'format_version'); not a {FORMAT_NAME} file"
        )
    version = f.attrs["format_version"]
    if not isinstance(version, np.integer) or int(version) != FORMAT_VERSION:
        shown = int(version) if isinstance(version, np.integer) else repr(version)
        raise DatasetError(
            f"{path}: unsupported format version {shown} (this reader supports {FORMAT_VERSION}); "
            f"{REGENERATE_HINT}"
        )
    name = f.attrs.get("format_name")
    if isinstance(name, bytes):
        name = name.decode()
    want = SEGMENT_FORMAT_NAME if segment else FORMAT_NAME
    if name != want:
        raise DatasetError(f"{path}: format_name is {name!r}, expected {want!r}")
    if "data" not in f or not isinstance(f["data"], h5py.Group):
        raise DatasetError(f"{path}: missing group 'data'")
    names = list(f["data"].keys())
    bad = [n for n in names if not _DEMO_RE.match(n)]
    if bad:
        raise DatasetError(f"{path}: unexpected entries in 'data': {', '.join(bad)}")
    names.sort(key=lambda n: int(n.split("_")[1]))
    have = {int(n.split("_")[1]) for n in names}
    expected = set(range(first, first + len(names)))
    if have != expected:
        missing = sorted(expected - have)
        raise DatasetError(f"{path}: missing group 'data/demo_{missing[0]}'")
    recorded = f["data"].attrs.get("num_demos")
    if recorded is not None and int(recorded) != first + len(names):
        raise DatasetError(
            f"{path}: data.attrs['num_demos'] is {int(recorded)}, but {first + len(names)} demos are stored"
        )
    return names


def _open_part(path: Path, *, first: int = 0, seq: int = 0, identity: str = "") -> _Part:
    """Opens and checks the layout of one file of a dataset (a segment when ``seq`` > 0)."""
    try:
        f = h5py.File(path, "r")
    except OSError as e:
        if not path.exists():
            raise FileNotFoundError(f"no dataset file at {path}") from e
        raise _corrupt(path, e) from e
    try:
        names = _check_part(f, path, first=first, segment=seq > 0)
        if seq:
            raw = _decode_attrs(f.attrs)
            if raw.get("segment") != seq or raw.get("first_demo") != first:
                raise DatasetError(
                    f"{path}: segment attributes say segment {raw.get('segment')!r} starting at demo "
                    f"{raw.get('first_demo')!r}, expected segment {seq} starting at demo {first}"
                )
            if _identity(raw) != identity:
                raise DatasetError(
                    f"{path}: this segment belongs to another dataset than the main file beside it "
                    f"(dataset_id {_identity(raw)!r}, not {identity!r}); move {path.parent} away"
                )
    except BaseException as e:
        with contextlib.suppress(Exception):
            f.close()
        if isinstance(e, (OSError, KeyError, RuntimeError)):
            raise _corrupt(path, e) from e
        raise
    return _Part(path, f, names, seq)


def _validate_group(where: str, g: Any) -> None:
    if not isinstance(g, h5py.Group):
        raise DatasetError(f"{where} is not a group")
    view = _ArrayView(g)
    _validate_arrays(where, view)
    try:
        attrs = _decode_demo_attrs(g.attrs)
    except DatasetError as e:
        raise DatasetError(f"{where}: {e}") from None
    _validate_attrs(where, attrs)
    _validate_values(where, view, attrs)


class DemoDataset:
    """Read access to a dataset; validated on open.

    A dataset is its main file ``path`` plus the segments committed since the last compaction
    (``<path>.segments/<seq>.h5``, see :class:`DatasetWriter`); they read as one list of demos
    ``demo_0 .. demo_<n-1>``, and :attr:`attrs` are the newest ones. After a writer has closed
    normally there are no segments: the dataset is the one file.

    Raises :class:`DatasetError` (with the path) when a file is truncated or corrupt, lacks or
    has a wrong format version, a demo has a missing group/dataset/attribute, a wrong dtype or a
    wrong shape, or a segment is missing or belongs to another file. ``FileNotFoundError`` when
    there is no file.

    Usage::

        with DemoDataset("data/open_jar_10.h5") as ds:
            for demo in ds:
                demo.frames["joint_positions"]  # (T, 2, 7)
    """

    def __init__(self, path: str | os.PathLike[str], *, validate: bool = True):
        self.path = Path(path)
        if not self.path.exists():
            raise FileNotFoundError(f"no dataset file at {self.path}")
        self._h5: h5py.File | None = None
        self._parts: list[_Part] = []
        self._names: list[str] = []
        self._where: dict[str, h5py.File] = {}
        self._folded = 0
        self._last_seq = 0
        self._identity = ""
        self._stale: list[Path] = []
        try:
            for attempt in range(_OPEN_ATTEMPTS):
                try:
                    self._open_chain()
                    break
                except _ChainChanged:
                    self.close()
                    if attempt == _OPEN_ATTEMPTS - 1:
                        raise DatasetError(
                            f"{self.path}: the file was replaced {_OPEN_ATTEMPTS} times while its "
                            "segments were being opened (a writer compacting it?); try again"
                        ) from None
            if validate:
                self.validate()
        except BaseException as e:
            self.close()
            if isinstance(e, (OSError, KeyError, RuntimeError)):
                raise _corrupt(self.path, e) from e
            raise

    def _open_chain(self) -> None:
        """Opens the main file, then the segments that follow it (``segments_folded`` + 1, + 2, ...)."""
        before = _stat_key(self.path)
        main = _open_part(self.path)
        self._parts = [main]
        self._h5 = main.h5
        folded = main.h5.attrs.get("segments_folded", 0)
        if not isinstance(folded, (int, np.integer)) or int(folded) < 0:
            raise DatasetError(f"{self.path}: root attribute 'segments_folded' is {folded!r}")
        folded = int(folded)
        identity = _identity(_decode_attrs(main.h5.attrs))
        count, expected, stale = len(main.names), folded + 1, []
        for seq, seg in _list_segments(self.path):
            if seq <= folded:  # already in the main file (a compaction stopped before deleting it)
                stale.append(seg)
                continue
            if seq != expected:
                if _stat_key(self.path) != before:
                    raise _ChainChanged
                raise DatasetError(
                    f"{self.path}: segment {seg.name} follows segment {expected - 1}, "
                    f"but {_segment_path(self.path, expected).name} is missing"
                )
            try:
                part = _open_part(seg, first=count, seq=seq, identity=identity)
            except (FileNotFoundError, DatasetError):
                if _stat_key(self.path) != before:
                    raise _ChainChanged from None
                raise
            self._parts.append(part)
            count += len(part.names)
            expected += 1
        self._folded, self._last_seq, self._identity, self._stale = folded, expected - 1, identity, stale
        self._names = [n for p in self._parts for n in p.names]
        self._where = {n: p.h5 for p in self._parts for n in p.names}

    # -- structure

    @property
    def h5(self) -> h5py.File:
        """The open h5py main file (read-only); the demos of :attr:`segment_paths` are not in it."""
        if self._h5 is None:
            raise DatasetError(f"{self.path}: dataset is closed")
        return self._h5

    @property
    def segment_paths(self) -> list[Path]:
        """The committed segments not yet compacted into the main file (empty after a normal close)."""
        return [p.path for p in self._parts[1:]]

    def validate(self) -> None:
        """Validates every demo (groups, dtypes, shapes, attributes, index ranges)."""
        for part in self._parts:
            for name in part.names:
                _validate_group(f"{part.path}: data/{name}", part.h5["data"][name])

    # -- access

    @property
    def attrs(self) -> dict[str, Any]:
        """The ``data`` group's attributes (dataset-level metadata), as of the newest commit;
        an attribute that files of older versions lack has its value of then
        (:data:`LEGACY_DATA_ATTRS`)."""
        return {**LEGACY_DATA_ATTRS, **_decode_attrs(self._raw_data_attrs())}

    def _raw_data_attrs(self) -> dict[str, Any]:
        if not self._parts:
            raise DatasetError(f"{self.path}: dataset is closed")
        return dict(self._parts[-1].h5["data"].attrs)

    @property
    def file_attrs(self) -> dict[str, Any]:
        """The main file's root attributes (format name/version, project version, creation time)."""
        return _decode_attrs(self.h5.attrs)

    @property
    def demo_names(self) -> list[str]:
        """``demo_0 .. demo_<n-1>`` in order."""
        return list(self._names)

    def __len__(self) -> int:
        return len(self._names)

    def __iter__(self) -> Iterator[Demo]:
        for i in range(len(self)):
            yield self[i]

    def __getitem__(self, index: int | str) -> Demo:
        return self.demo(index)

    def demo(self, index: int | str) -> Demo:
        """Reads a demo by position (negative counts from the end) or name ``demo_<i>``."""
        if isinstance(index, str):
            if index not in self._names:
                raise KeyError(f"{self.path}: no demo '{index}' ({len(self)} demos)")
            name = index
        else:
            n = len(self._names)
            if not -n <= index < n:
                raise IndexError(f"{self.path}: demo index {index} out of range ({n} demos)")
            name = self._names[index]
        try:
            return self._read(name)
        except OSError as e:
            raise _corrupt(self.path, e) from e

    def _read(self, name: str) -> Demo:
        if self._h5 is None:
            raise DatasetError(f"{self.path}: dataset is closed")
        g = self._where[name]["data"][name]

        def read(path: str) -> np.ndarray:
            ds = g[path]
            if h5py.check_string_dtype(ds.dtype) is not None:
                return np.asarray(ds.asstr()[()], dtype=object)
            return ds[()]

        attrs = _decode_demo_attrs(g.attrs)
        obs = {
            cam: {k: read(f"obs/{cam}/{k}") for k in g["obs"][cam].keys()}
            for cam in (g["obs"].keys() if "obs" in g else [])
        }
        known = set(DEMO_ATTRS)
        return Demo(
            task=attrs["task"],
            env_id=attrs["env_id"],
            seed=attrs["seed"],
            acting_arm=attrs["acting_arm"],
            instruction=attrs["instruction"],
            success=attrs["success"],
            frames={k: read(f"frames/{k}") for k in FRAME_FIELDS},
            actions=read("actions"),
            reports={k: read(f"reports/{k}") for k in REPORT_FIELDS},
            keyframes={arm: read(f"keyframes/{arm}") for arm in ARMS},
            variation=attrs["variation"],
            env_kwargs=attrs["env_kwargs"],
            record_every=attrs["record_every"],
            segment_names=list(attrs["segment_names"]),
            obs=obs,
            crop_centre=[float(v) for v in attrs["crop_centre"]],
            crop_half_width=float(attrs["crop_half_width"]),
            extra_attrs={k: v for k, v in attrs.items() if k not in known},
            name=name,
            project_version=attrs["project_version"],
            format_version=attrs["format_version"],
        )

    def close(self) -> None:
        """Closes the files (idempotent)."""
        for part in self._parts:
            with contextlib.suppress(Exception):
                part.h5.close()
        if self._h5 is not None:
            with contextlib.suppress(Exception):
                self._h5.close()
        self._parts = []
        self._h5 = None

    def __enter__(self) -> DemoDataset:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


# -- writer ---------------------------------------------------------------------------------


def _fsync_path(path: Path, directory: bool = False) -> None:
    flags = os.O_RDONLY | (getattr(os, "O_DIRECTORY", 0) if directory else 0)
    try:
        fd = os.open(path, flags)
    except OSError:  # e.g. directories on some platforms
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _temp_beside(path: Path) -> Path:
    """A new empty ``.<name>.<pid>.<random>.tmp`` in ``path``'s directory."""
    fd, name = tempfile.mkstemp(prefix=f".{path.name}.{os.getpid()}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    return Path(name)


def _default_mode() -> int:
    # mkstemp makes files private (0600); a committed file gets the mode a plain open() would.
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def _remove_segments(path: Path, upto: int) -> None:
    """Deletes the segments ``<= upto`` (already in the main file), then the directory if empty."""
    for seq, seg in _list_segments(path):
        if seq <= upto:
            with contextlib.suppress(FileNotFoundError):
                seg.unlink()
    with contextlib.suppress(OSError):
        segments_dir(path).rmdir()


def compact_dataset(path: str | os.PathLike[str], *, validate: bool = True) -> int:
    """Folds a dataset's committed segments into its main file, atomically; returns how many.

    The main file is copied to a temporary file beside it, the segments' demo groups are copied
    in (``H5Ocopy``: same values, dtypes, chunking and compression) with the newest attributes and
    ``segments_folded``, the result is checked and fsynced, and it replaces the main file with
    ``os.replace``. Only then are the segments deleted; a segment left over by a kill at that
    point has a number ``<= segments_folded`` and is ignored by readers and deleted by the next
    writer. A kill at any point leaves either the old main file and all the segments or the new
    main file: the same demos either way. It costs one copy of the dataset, so a writer does it
    once, when it closes. ``validate`` checks every demo before and the folded ones after
    (else the layout only: a writer has validated every segment when it committed it).
    """
    path = Path(path)
    with DemoDataset(path, validate=validate) as ds:
        parts, last_seq, stale = ds._parts[1:], ds._last_seq, ds._stale
        if not parts:
            if stale:
                _remove_segments(path, ds._folded)
            elif segments_dir(path).is_dir():
                with contextlib.suppress(OSError):
                    segments_dir(path).rmdir()
            return 0
        new_names = [n for p in parts for n in p.names]
        raw_attrs = ds._raw_data_attrs()
        mode = stat.S_IMODE(os.stat(path).st_mode)
        tmp = _temp_beside(path)
        try:
            shutil.copyfile(path, tmp)
            with h5py.File(tmp, "r+") as f:
                data = f["data"]
                for part in parts:
                    src = part.h5["data"]
                    for name in part.names:
                        src.copy(src[name], data, name=name)
                for key, value in raw_attrs.items():
                    data.attrs[key] = value
                f.attrs["segments_folded"] = np.int64(last_seq)
            main = _open_part(tmp)  # the layout of all demos (and, with validate, the new ones in full)
            try:
                if main.names != ds.demo_names:
                    raise DatasetError(f"{tmp}: compacted file holds {len(main.names)} demos, not {len(ds)}")
                for name in new_names if validate else ():
                    _validate_group(f"{tmp}: data/{name}", main.h5["data"][name])
            finally:
                main.h5.close()
            _fsync_path(tmp)
            os.chmod(tmp, mode)
            os.replace(tmp, path)
        except BaseException:
            with contextlib.suppress(OSError):
                tmp.unlink()
            raise
    _fsync_path(path.parent, directory=True)
    _remove_segments(path, last_seq)
    return len(parts)


class DatasetWriter:
    """Appendable writer of a dataset whose commits are atomic and cost the size of what they add.

    **How a commit works.** A dataset is a main HDF5 file ``path`` plus, while a writer is
    working, *segments*: small HDF5 files ``<path>.segments/00000001.h5``, ``00000002.h5``, ...
    Everything written since the last commit goes to a temporary file beside the target
    (``.<name>.<pid>.<random>.tmp``). :meth:`commit` writes the dataset attributes into it,
    validates it, fsyncs it and renames it into place with ``os.replace``: as the main file when
    the dataset is new, else as the next segment (number ``segments_folded`` + 1, + 2, ..., its
    demos numbered on from the demos before it). The rename is the commit point, so a process
    killed at any moment leaves the dataset either as it was or with the new demos complete;
    no file that readers read is ever written in place. A commit writes only its own demos:
    its cost does not depend on the size of the dataset (the former design, a copy of the whole
    file per commit, made N demos cost O(N^2)).

    **Compaction.** :meth:`close` (``compact=True``, the default) then folds the segments into
    the main file with :func:`compact_dataset`, itself atomic (a new main file replaces the old
    one; the segments are deleted afterwards and ignored once folded). That is one copy of the
    file per writer, not per commit, and it leaves one self-contained HDF5 file, readable by
    h5py alone and by older versions of this reader. ``compact=False`` leaves the segments (the
    next writer or :func:`compact_dataset` folds them); :class:`DemoDataset` reads them either
    way. Why not the alternatives: HDF5 is not crash-safe when modified in place (a kill during
    a write can leave its metadata unreadable), so appending to the one file needs a copy; and
    one file per demo with a manifest would break the one-file ``data/x.h5`` that users copy
    and open with h5py.

    An existing target is validated and then appended to (``data/demo_<n>``,
    ``demo_<n+1>``, ...); the keys in ``match`` of ``attrs`` must equal the existing file's
    dataset attributes. Use one writer per dataset at a time.

    Used as a context manager: leaving the block normally commits and compacts; leaving it with
    an exception commits the demos completed since the last commit, if any (a demo is written
    all or nothing), compacts and re-raises. A killed process leaves its temporary file
    behind (removed by the next writer of the same target once that process is gone) and
    possibly committed segments (read as part of the dataset, folded by the next writer).

    Args:
        path: the dataset file.
        attrs: dataset attributes (``data`` group) for a new file; values that are not
            scalars or strings are stored as JSON.
        match: keys of ``attrs`` that an existing file must agree with.
        compression: ``"gzip"`` (default) or ``"lzf"`` for the numeric datasets.
        compression_opts: gzip level (default 4).
        compact: fold the segments into the main file when closing (default).
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        attrs: Mapping[str, Any] | None = None,
        match: Iterable[str] = (),
        compression: str = "gzip",
        compression_opts: int | None = 4,
        compact: bool = True,
    ):
        if compression not in ("gzip", "lzf"):
            raise ValueError(f"compression must be 'gzip' or 'lzf', got {compression!r}")
        self.path = Path(path)
        self._attrs = dict(attrs or {})
        self._match = tuple(match)
        missing = [k for k in self._match if k not in self._attrs]
        if missing:
            raise ValueError(f"match keys {missing} are not in attrs")
        self._compression = compression
        self._compression_opts = compression_opts if compression == "gzip" else None
        self._compact_on_close = compact
        self._h5: h5py.File | None = None
        self._tmp: Path | None = None
        self._num_demos = 0
        self._existing_attrs: dict[str, Any] = {}
        #: The ``data`` attributes (h5py values) as of now, and as of the last commit.
        self._data_attrs: dict[str, Any] = {}
        self._committed_attrs: dict[str, Any] = {}
        self._identity = ""
        self._main_exists = False
        self._seq = 1  # the number of the next segment
        self._dirty = False
        self._pending_demos = 0
        self._poisoned = False
        self._opened = False

    # -- lifecycle

    def open(self) -> DatasetWriter:
        """Validates an existing target (and checks ``match``); a new one starts a new main file."""
        if self._opened:
            return self
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._remove_stale_temps()
        if self.path.exists():
            with DemoDataset(self.path) as ds:
                self._num_demos = len(ds)
                self._existing_attrs = ds.attrs
                self._data_attrs = ds._raw_data_attrs()
                self._identity = ds._identity
                self._seq = ds._last_seq + 1
                folded, stale = ds._folded, ds._stale
            for key in self._match:
                want = _decode_attrs({key: _encode_attr(self._attrs[key])})[key]
                have = self._existing_attrs.get(key)
                if have != want:
                    raise DatasetError(
                        f"{self.path}: cannot append, the existing file has {key}={have!r} "
                        f"but this run has {key}={want!r}; use another output file"
                    )
            if stale:
                _remove_segments(self.path, folded)
            self._main_exists = True
        else:
            orphans = _list_segments(self.path)
            if orphans:
                raise DatasetError(
                    f"{segments_dir(self.path)} holds {len(orphans)} segment(s) of a dataset whose main "
                    f"file {self.path} is missing; restore the file or move the directory away"
                )
            self._existing_attrs = {}
            self._data_attrs = {key: _encode_attr(value) for key, value in self._attrs.items()}
            self._identity = uuid.uuid4().hex
            self._main_exists = False
            self._seq = 1
            self._begin()  # a new file is written even if no demo follows
            self._dirty = True
        self._committed_attrs = dict(self._data_attrs)
        self._opened = True
        return self

    def _remove_stale_temps(self) -> None:
        prefix = f".{self.path.name}."
        for p in self.path.parent.glob(f"{glob.escape(prefix)}*.tmp"):
            pid_part = p.name[len(prefix) :].split(".", 1)[0]
            if pid_part.isdigit() and int(pid_part) != os.getpid() and not _pid_alive(int(pid_part)):
                with contextlib.suppress(OSError):
                    p.unlink()

    def _begin(self) -> h5py.File:
        """Opens the temporary file of the next commit: a new segment, or a new main file."""
        if self._h5 is not None:
            return self._h5
        if self._poisoned:
            raise DatasetError(f"{self.path}: writer is unusable after a failed write")
        tmp = _temp_beside(self.path)
        self._tmp = tmp
        try:
            self._h5 = h5py.File(tmp, "w")
            root = self._h5.attrs
            root["format_name"] = SEGMENT_FORMAT_NAME if self._main_exists else FORMAT_NAME
            root["format_version"] = np.int64(FORMAT_VERSION)
            root["project_version"] = _project_version()
            root["created"] = datetime.now(timezone.utc).isoformat()
            root["dataset_id"] = self._identity
            if self._main_exists:
                root["segment"] = np.int64(self._seq)
                root["first_demo"] = np.int64(self._num_demos)
            else:
                root["segments_folded"] = np.int64(0)
            self._h5.create_group("data")
        except BaseException:
            self._discard_temp()
            raise
        return self._h5

    @property
    def num_demos(self) -> int:
        """Demos in the file so far (existing + appended)."""
        return self._num_demos

    @property
    def pending_demos(self) -> int:
        """Demos appended since the last commit."""
        return self._pending_demos

    @property
    def existing_attrs(self) -> dict[str, Any]:
        """The ``data`` attributes of the target as it was when opened (empty if new)."""
        return dict(self._existing_attrs)

    def set_attrs(self, **attrs: Any) -> None:
        """Sets dataset (``data`` group) attributes; committed with the next :meth:`commit`."""
        self._require_open()
        self._begin()
        for key, value in attrs.items():
            self._data_attrs[key] = _encode_attr(value)
        self._dirty = True

    def append(self, demo: Demo) -> str:
        """Validates and writes ``demo`` as ``data/demo_<n>``; returns that name.

        All or nothing: if writing fails (or is interrupted by an exception), the partial
        group is removed before the exception propagates.
        """
        self._require_open()
        demo.validate()
        data = self._begin()["data"]
        name = f"demo_{self._num_demos}"
        try:
            self._write_demo(data, name, demo)
        except BaseException:
            try:
                if name in data:
                    del data[name]
            except BaseException:
                self._poisoned = True
            raise
        self._num_demos += 1
        self._pending_demos += 1
        self._dirty = True
        return name

    def _create(self, group: h5py.Group, key: str, value: np.ndarray) -> None:
        arr = np.asarray(value)
        if arr.dtype.kind in ("U", "O"):
            strings = np.asarray([str(s) for s in arr.reshape(-1)], dtype=object)
            group.create_dataset(key, data=strings.reshape(arr.shape), dtype=h5py.string_dtype("utf-8"))
            return
        if arr.size == 0 or arr.ndim == 0:
            group.create_dataset(key, data=arr)
            return
        group.create_dataset(
            key,
            data=arr,
            chunks=True,
            compression=self._compression,
            compression_opts=self._compression_opts,
            shuffle=arr.dtype.itemsize > 1,
        )

    def _write_demo(self, data: h5py.Group, name: str, demo: Demo) -> None:
        g = data.create_group(name)
        for key, value in demo._attrs().items():
            g.attrs[key] = _encode_attr(value)
        for key in FRAME_FIELDS:
            self._create(g, f"frames/{key}", demo.frames[key])
        self._create(g, "actions", demo.actions)
        for key in REPORT_FIELDS:
            self._create(g, f"reports/{key}", demo.reports[key])
        for arm in ARMS:
            self._create(g, f"keyframes/{arm}", demo.keyframes[arm])
        for cam, fields in demo.obs.items():
            for key, value in fields.items():
                self._create(g, f"obs/{cam}/{key}", value)

    def commit(self) -> None:
        """Makes everything written so far durable: validate the temp file, then rename it into place.

        Writes the demos appended since the last commit and the dataset attributes, nothing else.
        """
        self._require_open()
        if self._poisoned:
            raise DatasetError(f"{self.path}: not committing after a failed write")
        if self._h5 is None or self._tmp is None:
            return  # nothing written since the last commit
        data = self._h5["data"]
        for key, value in self._data_attrs.items():
            data.attrs[key] = value
        data.attrs["num_demos"] = np.int64(self._num_demos)
        self._h5.flush()
        self._h5.close()
        self._h5 = None
        tmp = self._tmp
        first = self._num_demos - self._pending_demos
        try:
            if self._main_exists:
                part = _open_part(tmp, first=first, seq=self._seq, identity=self._identity)
            else:
                part = _open_part(tmp)
            try:
                for name in part.names:
                    _validate_group(f"{tmp}: data/{name}", part.h5["data"][name])
            finally:
                part.h5.close()
        except DatasetError as e:
            self._poisoned = True
            self._discard_temp()
            raise DatasetError(f"{self.path}: refusing to commit an invalid file: {e}") from e
        try:
            _fsync_path(tmp)
            os.chmod(tmp, _default_mode())
            if self._main_exists:
                seg = _segment_path(self.path, self._seq)
                if not seg.parent.is_dir():
                    seg.parent.mkdir(exist_ok=True)
                    _fsync_path(self.path.parent, directory=True)
                if seg.exists():
                    raise DatasetError(f"{seg} exists: another writer is appending to {self.path}")
                os.replace(tmp, seg)  # the commit point
                self._tmp = None
                _fsync_path(seg.parent, directory=True)
                self._seq += 1
            else:
                os.replace(tmp, self.path)  # the commit point
                self._tmp = None
                _fsync_path(self.path.parent, directory=True)
                self._main_exists = True
        except BaseException:
            if self._tmp is not None:  # not committed: the pending demos are lost with the temp file
                self._poisoned = True
                self._discard_temp()
            raise
        self._committed_attrs = dict(self._data_attrs)
        self._dirty = False
        self._pending_demos = 0

    def compact(self) -> int:
        """Folds the committed segments into the main file (:func:`compact_dataset`); returns how many.

        Demos appended but not committed stay pending. Costs one copy of the dataset.
        """
        self._require_open()
        if not self._main_exists or self._poisoned:
            return 0
        if not _list_segments(self.path) and not segments_dir(self.path).exists():
            return 0
        # Every segment was validated when it was committed, the main file when the writer opened.
        return compact_dataset(self.path, validate=False)

    def abort(self) -> None:
        """Discards everything not yet committed; the target stays as it was."""
        self._discard_temp()
        self._num_demos -= self._pending_demos
        self._pending_demos = 0
        self._data_attrs = dict(self._committed_attrs)
        self._dirty = False

    def close(self) -> None:
        """Commits pending changes, compacts (unless ``compact=False``) and closes.

        A failed commit raises; a failed compaction only warns: everything is committed, and
        the segments stay part of the dataset until a later compaction folds them.
        """
        try:
            if self._opened and self._dirty and not self._poisoned:
                self.commit()
            if self._opened and self._compact_on_close:
                try:
                    self.compact()
                except Exception as e:
                    warnings.warn(
                        f"{self.path}: could not compact ({e}); every demo is committed, the "
                        f"segments stay in {segments_dir(self.path)}",
                        stacklevel=2,
                    )
        finally:
            self._discard_temp()
            self._opened = False

    def _discard_temp(self) -> None:
        if self._h5 is not None:
            with contextlib.suppress(Exception):
                self._h5.close()
            self._h5 = None
        if self._tmp is not None:
            with contextlib.suppress(OSError):
                self._tmp.unlink()
            self._tmp = None

    def _require_open(self) -> None:
        if not self._opened:
            raise DatasetError(f"{self.path}: writer is not open (use it as a context manager)")

    def __enter__(self) -> DatasetWriter:
        return self.open()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc_type is None:
            self.close()
            return
        # Keep the demos completed before the exception; never commit a half-written one.
        try:
            if self._opened and self._pending_demos and not self._poisoned:
                self.commit()
            if self._opened and self._compact_on_close:
                self.compact()
        except Exception as commit_error:  # keep the original exception
            warnings.warn(f"could not commit or compact {self.path}: {commit_error}", stacklevel=2)
        finally:
            self._discard_temp()
            self._opened = False
