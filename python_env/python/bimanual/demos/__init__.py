"""Demonstration datasets: recording expert episodes, PerAct keyframes, HDF5 files, replay.

* :mod:`bimanual.demos.keyframes` - keyframes per arm: the PerAct heuristic or env-step ends (no h5py).
* :mod:`bimanual.demos.dataset` - the HDF5 format: :class:`Demo`, :class:`DatasetWriter`
  (atomic, appendable, a commit costs what it adds), :class:`DemoDataset` (validating reader),
  :func:`compact_dataset`, :class:`DatasetError`.
* :mod:`bimanual.demos.record` - running the expert with the frame recorder,
  :func:`record_dataset` (retries, resume); ``bimanual demos``.
* :mod:`bimanual.demos.replay` - bit-identical replay check; ``bimanual replay``.

The format is described in ``docs/datasets.md``. The dataset modules need ``h5py``
(the ``learn`` extra); they are imported on first attribute access.
"""

from __future__ import annotations

import importlib
from typing import Any

from bimanual.demos.keyframes import (
    ACTING_STOP_BUFFER,
    KEYFRAME_RULES,
    STABILIZING_STOP_BUFFER,
    STOP_VELOCITY,
    bimanual_keyframes,
    demo_keyframes,
    discover_keyframes,
    observation_frames,
    step_keyframes,
)

_LAZY: dict[str, str] = {
    "FORMAT_VERSION": "bimanual.demos.dataset",
    "DatasetError": "bimanual.demos.dataset",
    "DatasetWriter": "bimanual.demos.dataset",
    "Demo": "bimanual.demos.dataset",
    "compact_dataset": "bimanual.demos.dataset",
    "DemoDataset": "bimanual.demos.dataset",
    "DemoRecordingError": "bimanual.demos.record",
    "record_dataset": "bimanual.demos.record",
    "record_episode": "bimanual.demos.record",
    "replay_demo": "bimanual.demos.replay",
    "replay_file": "bimanual.demos.replay",
}

__all__ = [
    "ACTING_STOP_BUFFER",
    "KEYFRAME_RULES",
    "STABILIZING_STOP_BUFFER",
    "STOP_VELOCITY",
    "bimanual_keyframes",
    "demo_keyframes",
    "discover_keyframes",
    "observation_frames",
    "step_keyframes",
    *_LAZY,
]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'bimanual.demos' has no attribute {name!r}")
