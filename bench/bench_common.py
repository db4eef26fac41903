"""Shared by the bench scripts: ``--repeats``, medians over runs, waiting for ROS to be up."""
from __future__ import annotations

import argparse
import os
import signal
import statistics
import subprocess
import time
from typing import Callable, Mapping, Sequence

import numpy as np

DEFAULT_REPEATS = 3
START_TIMEOUT_S = 30.0


def add_repeats(parser: argparse.ArgumentParser, what: str = "runs",
                default: int = DEFAULT_REPEATS) -> None:
    """Add ``--repeats N``; each figure the script prints is the median over the N runs.

    One run is noisy on a shared machine: the median of several is what the benchmark page
    reports, so every script takes the same option under the same name.
    """
    parser.add_argument("--repeats", type=_positive_int, default=default, metavar="N",
                        help=f"{what} per figure; the median is printed (default: {default})")


def _positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {text}")
    return value


def spread(ms: Sequence[float]) -> dict[str, float]:
    """Median, 90th and 99th percentile and maximum of per-frame times (one run)."""
    values = np.asarray(ms, dtype=float)
    return {"median": float(np.median(values)), "p90": float(np.percentile(values, 90)),
            "p99": float(np.percentile(values, 99)), "max": float(values.max())}


def median_runs(runs: Sequence[Mapping[str, float]]) -> dict[str, float]:
    """Per key, the median of the runs' figures (every run must have the same keys).

    Medians of per-run statistics (not one statistic over the pooled frames): a run
    disturbed by another process moves one of the values, not the reported figure.
    """
    keys = runs[0].keys()
    return {key: float(statistics.median(run[key] for run in runs)) for key in keys}


def wait_for(ready: Callable[[], object], what: str, timeout: float = START_TIMEOUT_S) -> None:
    """Poll ``ready()`` until true; RuntimeError naming ``what`` after ``timeout`` seconds.

    Instead of a fixed sleep for a master or nodes to come up: as short as the machine
    allows, and a clear error rather than figures from a half-started system.
    """
    deadline = time.monotonic() + timeout
    while not ready():
        if time.monotonic() > deadline:
            raise RuntimeError(f"{what} not ready after {timeout:.0f} s")
        time.sleep(0.1)


def master_up(uri: str) -> bool:
    """Whether a ROS master answers at ``uri``."""
    import rosgraph

    try:
        rosgraph.Master("/bench_probe", master_uri=uri).getPid()
        return True
    except OSError:     # not listening yet
        return False


def stop_launch(launch: subprocess.Popen, timeout: float = 20.0) -> None:
    """Stop a roslaunch started with ``start_new_session=True``, and all it started: Ctrl-C
    to its process group, SIGKILL if it is not gone within ``timeout`` seconds."""
    os.killpg(launch.pid, signal.SIGINT)
    try:
        launch.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(launch.pid, signal.SIGKILL)
        launch.wait()
