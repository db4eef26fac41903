"""How long each stage of a live pipeline takes: the last few hundred times per stage, and
their median and 99th percentile, as a node reports them in /diagnostics (the latency
budget of docs/benchmarks.md). ROS-free."""
from __future__ import annotations

import collections
from typing import Iterable

import numpy as np

#: Times kept per stage: ten seconds of a 30 Hz stage.
STAGE_WINDOW = 300


class StageTimes:
    """The last ``window`` durations (seconds) of each of ``stages``, in the order given."""

    def __init__(self, stages: Iterable[str], window: int = STAGE_WINDOW):
        self.stages = tuple(stages)
        if not self.stages or len(set(self.stages)) != len(self.stages):
            raise ValueError(f"stages: need distinct names, got {self.stages!r}")
        if window < 1:
            raise ValueError(f"window: must be >= 1, got {window!r}")
        self._times = {s: collections.deque(maxlen=window) for s in self.stages}

    def record(self, **seconds: float) -> None:
        """One pass's durations, some or all of the stages (a stage it skipped is left
        out); ValueError naming a stage it does not know."""
        unknown = set(seconds) - set(self._times)
        if unknown:
            raise ValueError(f"unknown stage(s) {sorted(unknown)} (known: {list(self.stages)})")
        for stage, value in seconds.items():
            self._times[stage].append(float(value))

    def count(self, stage: str) -> int:
        """How many times of ``stage`` are kept (at most the window)."""
        return len(self._times[stage])

    def percentiles(self) -> dict[str, tuple[float, float]]:
        """Per stage with a time: (median, 99th percentile), milliseconds."""
        out = {}
        for stage in self.stages:
            times = self._times[stage]
            if times:
                ms = np.fromiter(times, dtype=float, count=len(times)) * 1000.0
                out[stage] = (float(np.median(ms)), float(np.percentile(ms, 99)))
        return out

    def diagnostic_values(self) -> dict[str, str]:
        """``{stage}_p50_ms`` and ``{stage}_p99_ms`` of every stage with a time, as text."""
        out = {}
        for stage, (p50, p99) in self.percentiles().items():
            out[f"{stage}_p50_ms"] = f"{p50:.3f}"
            out[f"{stage}_p99_ms"] = f"{p99:.3f}"
        return out
