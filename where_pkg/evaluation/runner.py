"""Runs a suite: simulate each run once, fuse the same frames with every method, score.

Every method's fused humans go through the same global tracker (where_fusion's), so MOTA,
IDF1 and switches compare the fusion rules, not trackers. Runs are independent and go to a
pool of worker processes.
"""
from __future__ import annotations

import multiprocessing
import os
import sys
import time
from typing import Callable, Mapping, Sequence

from ..fusion import Fuser
from ..tracking.global_tracker import GlobalTracker, GlobalTrackerConfig
from ..config import ConfigError
from ..layout import Layout
from ..sim import Scenario, SimFrame, Simulation
from .metrics import RunScorer
from .oracle import ORACLE, oracle_layout
from .suite import Run, Suite


def score_run(run: Run, methods: Sequence[str], gate: float,
              tracking: GlobalTrackerConfig) -> list[dict]:
    """One row per method: the run's identity and its figures."""
    scenario = run.scenario()
    identity = {"group": run.group, "case": run.case, "x": run.x, "seed": run.seed,
                "people": scenario.n_people}
    return score_frames(scenario.layout, Simulation(scenario).run(), methods, gate, tracking,
                        identity, scenario)


def fusion_layout(layout: Layout, method: str, scenario: Scenario | None = None) -> Layout:
    """The layout a method fuses with: ``layout`` with that rule, or for ``where_oracle``
    the scenario's true error model (ConfigError without a scenario)."""
    if method == ORACLE:
        if scenario is None:
            raise ConfigError(f"method {ORACLE!r}: needs the simulated scenario's error model; "
                              f"only 'where_eval run' has one")
        return oracle_layout(scenario)
    return layout.with_fusion(method)


def score_frames(layout: Layout, frames: Sequence[SimFrame], methods: Sequence[str],
                 gate: float, tracking: GlobalTrackerConfig = GlobalTrackerConfig(),
                 identity: Mapping | None = None,
                 scenario: Scenario | None = None) -> list[dict]:
    """Fuse, name and score the same frames with each method: one row per method, the
    ``identity`` fields first. ``scenario`` (the frames' simulation) is needed by
    ``where_oracle`` only."""
    rows = []
    for method in methods:
        fuser = Fuser(fusion_layout(layout, method, scenario))
        tracker = GlobalTracker(tracking)
        scorer = RunScorer(gate)
        for frame in frames:
            fused = fuser.fuse(frame.detections, stamp=frame.stamp)
            scorer.add(tracker.update(frame.stamp, fused), frame)
        rows.append({**(identity or {}), "method": method, "sensors": len(layout.sensor_ids),
                     **scorer.result().to_dict(), "name_revisions": tracker.revisions})
    return rows


def _score(args) -> list[dict]:
    return score_run(*args)


def run_suite(suite: Suite, jobs: int | None = None,
              progress: Callable[[int, int], None] | None = None) -> list[dict]:
    """Every run of the suite, in the suite's order; ``progress(done, total)`` after each."""
    work = [(run, suite.methods, suite.gate, suite.tracking) for run in suite.runs]
    jobs = max(1, min(jobs or os.cpu_count() or 1, len(work)))
    rows: list[dict] = []
    if jobs == 1:
        for k, item in enumerate(work):
            rows += _score(item)
            if progress:
                progress(k + 1, len(work))
        return rows
    with multiprocessing.get_context("fork").Pool(jobs) as pool:
        for k, result in enumerate(pool.imap(_score, work)):
            rows += result
            if progress:
                progress(k + 1, len(work))
    return rows


class ProgressBar:
    """A one-line progress bar on stderr: redrawn in place on a terminal, else a line every
    tenth of the way (logs stay short)."""

    WIDTH = 30

    def __init__(self, what: str, stream=None):
        self.what, self.stream = what, stream or sys.stderr
        self.started = time.monotonic()
        self.tty = self.stream.isatty()
        self.last_tenth = -1

    def __call__(self, done: int, total: int) -> None:
        elapsed = time.monotonic() - self.started
        left = elapsed / done * (total - done) if done else float("nan")
        filled = int(self.WIDTH * done / total) if total else self.WIDTH
        line = (f"{self.what} [{'#' * filled}{'.' * (self.WIDTH - filled)}] {done}/{total}, "
                f"{elapsed:.0f} s, ~{left:.0f} s left")
        if self.tty:
            self.stream.write("\r" + line + ("\n" if done == total else ""))
        elif done * 10 // max(total, 1) > self.last_tenth or done == total:
            self.last_tenth = done * 10 // max(total, 1)
            self.stream.write(line + "\n")
        self.stream.flush()
