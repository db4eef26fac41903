"""Pieces every fusion rule shares: canonical order, keep-the-biggest-ROI, options parsing."""
from __future__ import annotations

import dataclasses
import math
from typing import Any, Mapping

import numpy as np

from ..detections import DetectionBatch
from ..layout import ConfigError


def canonical_order(batch: DetectionBatch) -> np.ndarray:
    """Detection indices, biggest ROI first; ties by sensor, name, then position.

    Rules walk detections in this order so that their result never depends on the order
    in which the units' detections arrived.
    """
    if len(batch) == 0:
        return np.zeros(0, dtype=np.intp)
    names = np.array([d.name for d in batch.detections])
    keys = (batch.roi[:, 1], batch.roi[:, 0], batch.position[:, 2], batch.position[:, 1], batch.position[:, 0], names,
            batch.sensor, -batch.roi_size)
    return np.lexsort(keys)


def rank_of(order: np.ndarray) -> np.ndarray:
    """Inverse permutation: rank[i] is detection i's place in ``order``."""
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    return rank


def sorted_by_rank(indices: np.ndarray, rank: np.ndarray) -> np.ndarray:
    """``indices`` reordered by canonical rank."""
    return indices[np.argsort(rank[indices], kind="stable")]


def owners_from_labels(labels: np.ndarray, rank: np.ndarray) -> np.ndarray:
    """For group labels (N,), the index of each group's best-ranked member, per detection.

    That member is the one the paper keeps: the biggest ROI.
    """
    n = len(labels)
    if n == 0:
        return np.zeros(0, dtype=np.intp)
    best_rank = np.full(labels.max() + 1, n, dtype=np.intp)
    np.minimum.at(best_rank, labels, rank)
    by_rank = np.argsort(rank)
    return by_rank[best_rank[labels]]


def options_from_mapping(cls, raw: Mapping[str, Any], where: str):
    """Build an options dataclass from a mapping; unknown keys and non-numbers are errors.

    Nested dataclass fields take nested mappings. The dataclass's ``validate(where)``
    checks ranges.
    """
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = set(raw) - set(fields)
    if unknown:
        raise ConfigError(f"{where}: unknown option(s) {sorted(unknown)} (known: {sorted(fields)})")
    values = {}
    for key, value in raw.items():
        default = getattr(cls(), key)
        if dataclasses.is_dataclass(default):
            if not isinstance(value, Mapping):
                raise ConfigError(f"{where}.{key}: must be a mapping, got {value!r}")
            values[key] = options_from_mapping(type(default), value, f"{where}.{key}")
        elif isinstance(default, bool):
            if not isinstance(value, bool):
                raise ConfigError(f"{where}.{key}: must be true or false, got {value!r}")
            values[key] = value
        elif isinstance(default, (int, float)):
            if (isinstance(value, bool) or not isinstance(value, (int, float))
                    or not math.isfinite(value)):
                raise ConfigError(f"{where}.{key}: must be a finite number, got {value!r}")
            if isinstance(default, int) and not float(value).is_integer():
                raise ConfigError(f"{where}.{key}: must be a whole number, got {value!r}")
            values[key] = int(value) if isinstance(default, int) else float(value)
        else:
            values[key] = value
    options = cls(**values)
    validate = getattr(options, "validate", None)
    if validate is not None:
        validate(where)
    return options


def require(condition: bool, where: str, key: str, value: Any, expectation: str) -> None:
    """Raise ConfigError naming key and value unless ``condition``."""
    if not condition:
        raise ConfigError(f"{where}.{key}: {expectation}, got {value!r}")
