"""Tests of where_pkg.evaluation: run metrics on hand-made cases with known answers, suites,
reports, and a tiny suite end to end through the where_eval command."""
import csv
import dataclasses
import math
import os
import subprocess
import sys

import pytest
import yaml

from where_pkg.detections import Detection, FusedHuman
from where_pkg.evaluation.metrics import METRICS, RunScorer
from where_pkg.evaluation.report import base_table, sweep_table
from where_pkg.evaluation.suite import apply_overrides, load_suite
from where_pkg.config import ConfigError
from where_pkg.evaluation.scoring import score_frame
from where_pkg.sim import TruthFrame, TruthPerson

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def person(pid, x, y):
    return TruthPerson(pid, (x, y, 0.0), (x, y, 1.0), ("id1",))


def det(sensor, name):
    return Detection(sensor, name, (0.0, 0.0, 2.0), (0.0, 0.0, 10.0, 20.0))


def human(x, y, name, kept, *merged):
    return FusedHuman(det(*kept), (x, y, 1.0), tuple(det(*m) for m in merged), name=name)


SOURCES = {("id1", "p01"): "h01", ("id1", "p02"): "h02", ("id2", "p01"): "h01",
           ("id2", "p02"): "h02"}


def frame(stamp, a=(0.0, 0.0), b=(2.0, 0.0), sources=SOURCES):
    return TruthFrame(stamp, (person("h01", *a), person("h02", *b)), dict(sources))


def score(frames):
    scorer = RunScorer()
    for fused, truth in frames:
        scorer.add(fused, truth)
    return scorer.result()


def good(stamp, names=("w01", "w02")):
    return ([human(0.0, 0.0, names[0], ("id1", "p01"), ("id2", "p01")),
             human(2.0, 0.0, names[1], ("id1", "p02"), ("id2", "p02"))], frame(stamp))


def test_perfect_run():
    r = score([good(k / 30) for k in range(10)])
    assert (r.count_exact_rate, r.moda, r.mota, r.idf1, r.precision, r.recall) == \
        (1.0, 1.0, 1.0, 1.0, 1.0, 1.0)
    assert (r.false_merges, r.duplicates, r.switches, r.misses, r.false_positives) == \
        (0, 0, 0, 0, 0)


def test_one_miss():
    frames = [good(k / 30) for k in range(9)]
    frames.append(([human(0.0, 0.0, "w01", ("id1", "p01"))], frame(0.3)))
    r = score(frames)
    assert r.misses == 1 and r.false_positives == 0
    assert r.moda == pytest.approx(1 - 1 / 20) and r.mota == pytest.approx(1 - 1 / 20)
    assert r.recall == pytest.approx(19 / 20) and r.precision == 1.0
    assert r.count_exact_rate == pytest.approx(0.9)


def test_one_false_merge():
    """One fused human holding both people's detections: a merge (by provenance) and a miss."""
    frames = [good(k / 30) for k in range(9)]
    frames.append(([human(0.9, 0.0, "w01", ("id1", "p01"), ("id2", "p02"))],
                   frame(0.3, a=(0.7, 0.0), b=(1.1, 0.0))))
    r = score(frames)
    assert r.false_merges == 1 and r.duplicates == 0
    assert r.misses == 1 and r.count_mae == pytest.approx(0.1)


def test_one_duplicate():
    frames = [good(k / 30) for k in range(9)]
    frames.append(([human(0.0, 0.0, "w01", ("id1", "p01")),
                    human(0.6, 0.0, "w03", ("id2", "p01")),
                    human(2.0, 0.0, "w02", ("id1", "p02"), ("id2", "p02"))], frame(0.3)))
    r = score(frames)
    assert r.duplicates == 1 and r.false_merges == 0
    assert r.false_positives == 1 and r.misses == 0
    assert r.precision == pytest.approx(20 / 21)


def test_an_id_switch():
    """The two people swap global names halfway: two switches, IDF1 falls, MODA does not."""
    frames = [good(k / 30) for k in range(10)]
    frames += [good(k / 30, names=("w02", "w01")) for k in range(10, 20)]
    r = score(frames)
    assert r.switches == 2
    assert r.moda == 1.0 and r.mota == pytest.approx(1 - 2 / 40)
    assert r.idf1 == pytest.approx(0.5)
    # Two people for 20 frames of 1/30 s: 40/30 s of people, 1/45 person-minute.
    assert r.person_minutes == pytest.approx(40 / 30 / 60)
    assert r.switches_per_person_min == pytest.approx(2 / (40 / 30 / 60))
    assert math.isnan(score(frames[:1]).switches_per_person_min)      # no time to count


def test_unnamed_humans_are_new_each_frame():
    frames = [([human(0.0, 0.0, "", ("id1", "p01"))],
               TruthFrame(k / 30, (person("h01", 0.0, 0.0),), {("id1", "p01"): "h01"}))
              for k in range(4)]
    r = score(frames)
    assert r.moda == 1.0 and r.switches == 3 and r.idf1 == pytest.approx(0.25)


def test_a_track_is_one_identity_before_and_after_its_name():
    """Two unnamed frames of a tentative track, then its name: one identity throughout; a
    track that starts afresh is someone else (a switch)."""
    def frames(tracks_and_names):
        return [([dataclasses.replace(human(0.0, 0.0, name, ("id1", "p01")), track=track)],
                 TruthFrame(k / 30, (person("h01", 0.0, 0.0),), {("id1", "p01"): "h01"}))
                for k, (track, name) in enumerate(tracks_and_names)]
    born = score(frames([(5, ""), (5, ""), (5, "w01"), (5, "w01")]))
    assert born.switches == 0 and born.idf1 == pytest.approx(1.0)
    broken = score(frames([(5, ""), (5, ""), (6, ""), (6, ""), (6, "w01"), (6, "w01")]))
    assert broken.switches == 1 and broken.idf1 == pytest.approx(4 / 6)


def test_geometric_merges_and_duplicates_without_provenance():
    """A recorded ROS run has no provenance: merges and duplicates are judged by position."""
    fused = [human(0.2, 0.0, "w01", ("id1", "a")), human(0.5, 0.0, "w02", ("id2", "b"))]
    truth = TruthFrame(0.0, (person("h01", 0.1, 0.0), person("h02", 3.0, 0.0)), {})
    assert (score_frame(fused, truth).duplicates, score_frame(fused, truth).false_merges) == \
        (1, 0)
    merged = TruthFrame(0.0, (person("h01", 0.0, 0.0), person("h02", 0.4, 0.0)), {})
    one = [human(0.1, 0.0, "w01", ("id1", "a"))]
    assert score_frame(one, merged).false_merges == 1


def test_empty_run_is_nan_not_an_error():
    r = RunScorer().result()
    assert r.frames == 0 and math.isnan(r.moda) and math.isnan(r.count_exact_rate)


def test_bad_gate_is_named():
    with pytest.raises(ValueError, match="gate"):
        RunScorer(gate=-1)


def test_overrides_follow_dotted_paths():
    data = {"calibration_error": {"translation": 0.05}, "people": 8}
    out = apply_overrides(data, {"calibration_error.rotation": 2.0, "people": 3,
                                 "room.x": [0, 1]})
    assert out == {"calibration_error": {"translation": 0.05, "rotation": 2.0}, "people": 3,
                   "room": {"x": [0, 1]}}
    assert data == {"calibration_error": {"translation": 0.05}, "people": 8}


def write_suite(tmp_path, **changes):
    suite = {"description": "tiny", "methods": ["where", "paper", "distance"], "seeds": [1],
             "duration": 1.0,
             "scenarios": {"walk": "paper_walk.yaml",
                           "crowd": {"scenario": "paper_crowd.yaml", "set": {"people": 3}}},
             "sweeps": [{"name": "skew", "key": "clock_skew", "values": [0.0, 0.1],
                         "scenarios": ["crowd"], "label": "skew (s)"}]}
    suite.update(changes)
    path = tmp_path / "tiny.yaml"
    path.write_text(yaml.safe_dump(suite, sort_keys=False))
    return str(path)


def test_suite_expands_into_runs(tmp_path):
    suite = load_suite(write_suite(tmp_path, seeds=[1, 2]))
    assert suite.cases == ("walk", "crowd")
    assert [(r.group, r.case, r.x, r.seed) for r in suite.runs] == [
        ("base", "walk", None, 1), ("base", "walk", None, 2), ("base", "crowd", None, 1),
        ("base", "crowd", None, 2), ("skew", "crowd", 0.0, 1), ("skew", "crowd", 0.0, 2),
        ("skew", "crowd", 0.1, 1), ("skew", "crowd", 0.1, 2)]
    assert suite.runs[-1].scenario().clock_skew == 0.1
    assert suite.runs[-1].scenario().n_people == 3


@pytest.mark.parametrize("changes, named", [
    ({"methods": ["where", "nope"]}, "nope"),
    ({"seeds": [-1]}, "seeds"),
    ({"scenarios": {"x": "no_such_file.yaml"}, "sweeps": []}, "no_such_file"),
    ({"scenarios": {"x": {"scenario": "paper_walk.yaml", "set": {"miss_rate": 2}}},
      "sweeps": []}, "miss_rate"),
    ({"sweeps": [{"name": "s", "key": "people", "values": [1], "scenarios": ["zz"]}]}, "zz"),
    ({"sweeps": [{"name": "s", "key": "people"}]}, "values"),
    ({"gate": 0}, "gate"),
    ({"gate": float("inf")}, "gate: must be a finite number, got inf"),
    ({"duration": True}, "duration: must be a finite number, got True"),
    ({"seeds": [1, 2.5]}, "seeds: must be a whole number >= 0, got 2.5"),
    ({"colour": "red"}, "colour"),
])
def test_bad_suites_name_the_problem(tmp_path, changes, named):
    with pytest.raises(ConfigError, match=named):
        load_suite(write_suite(tmp_path, **changes))


def test_tiny_suite_end_to_end(tmp_path):
    """where_eval run: the table has every method and metric, CSV and plot are written."""
    out = tmp_path / "out"
    proc = subprocess.run(
        [sys.executable, "-m", "where_pkg.cli.eval", "run", write_suite(tmp_path),
         "--out", str(out), "--jobs", "2"], capture_output=True, text=True, cwd=ROOT,
        timeout=300)
    assert proc.returncode == 0, proc.stderr
    table = proc.stdout
    for method in ("where", "paper", "distance"):
        assert f"| walk | {method} |" in table and f"| crowd | {method} |" in table
    for _, title in METRICS:
        assert title in table
    assert "Sweep `skew`" in table and "100.0 %" in table
    assert "tiny: 4 runs" in proc.stderr          # the progress bar
    with open(out / "tiny.csv") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 4 * 3 and {r["method"] for r in rows} == {"where", "paper", "distance"}
    assert (out / "tiny_skew.png").stat().st_size > 1000
    assert (out / "tiny.md").read_text() == table


def test_where_eval_bad_suite_exits_2(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "where_pkg.cli.eval", "run",
                           write_suite(tmp_path, seeds=["x"])], capture_output=True, text=True,
                          cwd=ROOT, timeout=60)
    assert proc.returncode == 2 and "seeds" in proc.stderr and "Traceback" not in proc.stderr


def test_tables_aggregate_over_seeds():
    values = [0.0, 1.0, 1.0, 1.0, 1.0, 1.0, 2, 1, 0.05, 3, 0.25]     # all but count exact
    rows = [{"group": "base", "case": "c", "x": None, "seed": s, "method": "where",
             **dict(zip([m for m, _ in METRICS], [exact] + values)), "frames": 10}
            for s, exact in ((1, 0.5), (2, 1.0))]
    table = base_table(rows)
    assert "| c | where | 50.0 % / 75.0 % |" in table and "| 4 | 2 | 0.050 | 6 | 0.250 |" in table
    sweep = [{**r, "group": "s", "x": 0.1} for r in rows]
    assert "| c | 0.1 | 75.0 % | 1.0000 |" in sweep_table(sweep, "s", "x")


def where_eval(*args, timeout=120):
    return subprocess.run([sys.executable, "-m", "where_pkg.cli.eval", *args],
                          capture_output=True, text=True, cwd=ROOT, timeout=timeout)


def test_where_eval_kinectmultitrack_fixture(tmp_path):
    proc = where_eval("kinectmultitrack", "test/data/kinectmultitrack", "--by-scenario",
                      "--out", str(tmp_path))
    assert proc.returncode == 0, proc.stderr
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("| Study_")]
    assert len(lines) == 4          # Study_0 (scenarios 1, 2 and both), Study_23 (one)
    assert "where exact / MAE" in proc.stdout and "distance exact / MAE" in proc.stdout
    with open(tmp_path / "kinectmultitrack.csv") as handle:
        assert len(list(csv.DictReader(handle))) == 4 * 3


def test_where_eval_wildtrack_fixture(tmp_path):
    """A dataset written in the Wildtrack format from the simulator, read and scored."""
    from where_pkg.sim.wildtrack_export import write_wildtrack
    from where_pkg.sim import load_scenario
    write_wildtrack(tmp_path / "wt", load_scenario("config/scenarios/paper_walk.yaml"),
                    unit="cm", frames=12)
    proc = where_eval("wildtrack", str(tmp_path / "wt"), "--out", str(tmp_path / "out"))
    assert proc.returncode == 0, proc.stderr
    assert "| wt | where |" in proc.stdout and "12 frames" in proc.stderr
    assert (tmp_path / "out" / "wt.csv").exists()


@pytest.mark.parametrize("args, named", [
    (("kinectmultitrack", "/no/such.csv"), "/no/such.csv"),
    (("wildtrack", "/no/such/dataset"), "/no/such/dataset"),
    (("bag", "/no/such.bag", "--layout", "paper.yaml"), "/no/such.bag"),
    (("run", "--jobs", "0"), "--jobs"),
])
def test_where_eval_bad_input_exits_2(args, named):
    proc = where_eval(*args)
    assert proc.returncode == 2 and named in proc.stderr and "Traceback" not in proc.stderr


def test_every_where_eval_command_has_help():
    for command in ("run", "bag", "live", "kinectmultitrack", "wildtrack"):
        proc = where_eval(command, "--help")
        assert proc.returncode == 0 and "usage: where_eval " + command in proc.stdout
