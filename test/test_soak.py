"""bench/soak.py end to end on a small PSN: it runs, and reports every figure it promises.

One short run (4 units, a 3 s flood of one of them) with its own roscore on a free port; no
latency is asserted (speed is the benchmark's to print, not a test's to judge).
"""
import json
import math
import os
import subprocess
import sys

import pytest

from conftest import ROOT

SOAK = os.path.join(ROOT, "bench", "soak.py")
sys.path.insert(0, os.path.join(ROOT, "bench"))

import soak  # noqa: E402


def test_the_flooding_unit_gets_a_process_of_its_own():
    ids = ["a00", "a01", "b00", "b01"]
    config = soak.SoakConfig(units=4, publishers=2, burst=True)
    groups = soak.split_units(ids, config)
    assert groups == [(["a01", "b01"], None), (["b00"], None), (["a00"], "a00")]
    assert soak.split_units(ids, soak.SoakConfig(units=4)) == [(ids, None)]


def test_the_burst_is_centred_in_the_measured_stretch_unless_placed():
    config = soak.SoakConfig(seconds=60, warmup=10, burst=True, burst_seconds=10)
    assert config.burst_window == (35.0, 45.0)
    placed = soak.SoakConfig(seconds=60, warmup=10, burst=True, burst_seconds=10, burst_at=55)
    assert placed.burst_window == (65.0, 70.0)      # cut at the end of the load
    assert soak.SoakConfig().burst_window is None


def test_bad_arguments_are_refused_naming_the_option():
    out = subprocess.run([sys.executable, SOAK, "--units", "3"], capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 2 and "--units" in out.stderr and "3" in out.stderr


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    path = tmp_path_factory.mktemp("soak") / "soak.json"
    out = subprocess.run([sys.executable, SOAK, "--units", "4", "--people", "4", "--seconds",
                          "6", "--warmup", "2", "--rss-every", "3", "--burst",
                          "--burst-seconds", "3", "--json", str(path)],
                         capture_output=True, text=True, timeout=180)
    assert out.returncode == 0, out.stderr[-3000:]
    return out, json.loads(path.read_text())


@pytest.mark.master
def test_a_small_soak_reports_every_figure(small_run):
    out, figures = small_run
    for key in ("where_hz", "markers_hz", "image_hz", "latency_p50_ms", "latency_p99_ms",
                "latency_max_ms", "age_p50_ms", "age_p99_ms", "age_max_ms", "node_p50_ms",
                "node_p99_ms", "rss_growth_pct", "cpu_node", "cpu_machine"):
        assert math.isfinite(figures[key]), key
    assert figures["where_hz"] > 0 and figures["latency_p50_ms"] <= figures["latency_max_ms"]
    # Nearly every frame of the three units that did not flood was timed (30 Hz, 6 s).
    assert figures["frames_timed"] > 0.8 * 3 * 30 * 6
    # After the warm-up, every 3 s of the 6 measured, and at the end.
    assert [t for t, _ in figures["rss_mib"]] == [0.0, 3.0, 6.0]
    assert all(mib > 10 for _, mib in figures["rss_mib"])
    assert figures["published"] > 0 and figures["fused"] > 0
    assert figures["published"] == figures["fused"] + figures["dropped"] + figures["lost"]
    assert figures["dropped"] == sum(figures["dropped_by_reason"].values())
    for row in ("/where rate", "/where/markers and /where/image rates",
                "frame -> /where latency p50 / p99 / max", "/where age", "node latency",
                "where_fusion RSS start / end / growth",
                "messages published / fused / dropped / lost", "dropped by reason",
                "CPU: node / units / whole machine", "load average"):
        assert f"| {row}" in out.stdout, row
    assert "soak: t+    3 s: RSS" in out.stderr        # progress, on stderr


@pytest.mark.master
def test_the_burst_is_reported(small_run):
    out, figures = small_run
    burst = figures["burst"]
    assert burst["unit"] == "a00" and burst["seconds"] == pytest.approx(3.0)
    # It really flooded: far beyond the 30 Hz of a unit (1 kHz asked for).
    assert burst["rate_sent"] > 200 and burst["published"] > 600
    assert math.isfinite(burst["others_age_max_s"])
    assert math.isfinite(burst["others_latency_p99_ms"])
    assert math.isfinite(burst["others_rate_min_hz"])
    assert sum(burst["flood_levels"].values()) >= 1 and burst["flood_values"]
    assert "Burst: unit a00 floods for 3 s" in out.stdout
    assert "| flood unit's diagnostics (levels" in out.stdout
