"""The saliency channel of the voxel grid (the seed paper's attention channel), per camera pixel.

* ``none``: no channel (VoxAct-B's 10-channel grid).
* ``dinov2``: DINOv2 attention maps of the stored RGB images, by the env's own featuriser
  (:func:`bimanual.perception.attention.shared_featuriser`), computed once per dataset and cached on
  disk beside it (``<data>.cache/attention-<key>.h5``), keyed by the weights (source and a
  fingerprint of the files), heads, input size and precision: changing the heads needs no new
  demos, and a second run with the same settings reads the cache.
* ``oracle``: the ground-truth mask of the task objects (every segment but background, table and
  the arms) from the stored segmentation images: the upper bound of what a saliency channel can
  give, always labelled ``oracle``.
"""

from __future__ import annotations

import hashlib
import json
import logging
from pathlib import Path

import h5py
import numpy as np

logger = logging.getLogger(__name__)

NON_TASK_SEGMENTS: frozenset[str] = frozenset({"background", "table", "left_arm", "right_arm"})


def _fingerprint(source: str) -> str:
    """Identity of the weights: the id for hub ids and random-init, size + SHA-256 of local files."""
    path = Path(source).expanduser()
    files = (
        [path]
        if path.is_file()
        else sorted(p for p in path.rglob("*") if p.is_file())
        if path.is_dir()
        else []
    )
    h = hashlib.sha256(source.encode())
    for f in files:
        h.update(f.name.encode())
        with f.open("rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
    return h.hexdigest()[:16]


def task_object_mask(segmentation: np.ndarray, segment_names: list[str]) -> np.ndarray:
    """The oracle channel: 1.0 where a pixel shows a task object (any segment but background, table,
    arms), (..., 1, H, W) float32 from segmentation ids (..., H, W)."""
    ids = [i for i, n in enumerate(segment_names) if n not in NON_TASK_SEGMENTS]
    return np.isin(segmentation, ids).astype(np.float32)[..., None, :, :]


class SaliencySource:
    kind: str = "none"
    channels: int = 0

    def maps(self, ds, demo, rgb: np.ndarray, segmentation: np.ndarray | None) -> np.ndarray | None:
        """(M, cameras, k, H, W) float32 for a demo's captured frames, or None (no channel)."""
        return None

    def describe(self) -> str:
        return "none (VoxAct-B's 10-channel grid)"


class OracleSaliency(SaliencySource):
    kind = "oracle"
    channels = 1

    def maps(self, ds, demo, rgb, segmentation):
        if segmentation is None:
            raise ValueError(f"{demo.name}: the oracle saliency needs the stored segmentation images")
        return task_object_mask(segmentation, demo.segment_names)

    def describe(self) -> str:
        return "oracle (ground-truth task-object masks: an upper bound, not a learned saliency)"


class DinoSaliency(SaliencySource):
    kind = "dinov2"

    def __init__(self, source: str, heads: tuple[int, ...], input_size: int = 224, precision: str = "auto"):
        from bimanual.perception.attention import RANDOM_INIT, resolve_precision

        self.source, self.heads, self.input_size = str(source), tuple(heads), int(input_size)
        self.precision = resolve_precision(precision)
        self.channels = len(self.heads)
        self.random = self.source == RANDOM_INIT
        self._featuriser = None
        key = json.dumps(
            {
                "weights": _fingerprint(self.source),
                "source": self.source,
                "heads": self.heads,
                "input_size": self.input_size,
                "precision": self.precision,
            },
            sort_keys=True,
        )
        self.key = hashlib.sha256(key.encode()).hexdigest()[:16]

    def featuriser(self):
        if self._featuriser is None:
            from bimanual.perception.attention import shared_featuriser

            self._featuriser = shared_featuriser(self.source, self.heads, self.input_size, self.precision)
        return self._featuriser

    def cache_path(self, data_path: Path) -> Path:
        return data_path.with_name(data_path.name + ".cache") / f"attention-{self.key}.h5"

    def maps(self, ds, demo, rgb, segmentation):
        path = self.cache_path(Path(ds.path))
        name = f"{demo.name}_seed{demo.seed}"
        if path.is_file():
            with h5py.File(path, "r") as f:
                if name in f and f[name].shape[0] == rgb.shape[0]:
                    return f[name][()]
        feat = self.featuriser()
        out = np.stack([feat(rgb[m]) for m in range(rgb.shape[0])]).astype(np.float32)
        path.parent.mkdir(parents=True, exist_ok=True)
        with h5py.File(path, "a") as f:
            if name in f:
                del f[name]
            f.create_dataset(name, data=out, compression="gzip", compression_opts=1, shuffle=True)
            f.attrs["settings"] = json.dumps(
                {
                    "source": self.source,
                    "heads": self.heads,
                    "input_size": self.input_size,
                    "precision": self.precision,
                }
            )
        logger.info("attention maps of %s cached in %s", name, path)
        return out

    def describe(self) -> str:
        w = (
            "RANDOM-INIT weights (a control: the maps carry no pretrained information)"
            if self.random
            else self.source
        )
        return f"dinov2 heads {list(self.heads)}, {w}, input {self.input_size} px, {self.precision}"


def make_saliency(
    kind: str, heads: tuple[int, ...] = (), dinov2: str = "", input_size: int = 224, precision: str = "auto"
) -> SaliencySource:
    if kind == "none":
        return SaliencySource()
    if kind == "oracle":
        return OracleSaliency()
    if kind == "dinov2":
        return DinoSaliency(dinov2, heads, input_size, precision)
    raise ValueError(f"unknown saliency {kind!r}: use none, dinov2 or oracle")
