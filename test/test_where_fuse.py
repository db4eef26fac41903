"""``where_fuse`` end to end, as a user runs it: good, empty and malformed input."""
import json
import os
import shutil
import subprocess
import sys

import pytest
import yaml

from conftest import CONFIG, FIGURE_SCENES, ROOT
from where_pkg.jsonl import detection_record
from where_pkg.sim.scenes import load_scene

SCRIPT = os.path.join(ROOT, "scripts", "where_fuse")
PAPER = os.path.join(CONFIG, "paper.yaml")


def run(args, stdin=""):
    env = dict(os.environ, PYTHONPATH=ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.run([sys.executable, SCRIPT, *args], input=stdin, capture_output=True,
                          text=True, env=env, timeout=60)


def scene_line(path, stamp=0.0):
    scene = load_scene(path)
    return scene, json.dumps({"stamp": stamp,
                              "detections": [detection_record(d) for d in scene.detections]})


@pytest.mark.skipif(shutil.which("rosrun") is None, reason="rosrun not on PATH")
def test_rosrun_finds_it():
    out = subprocess.run(["rosrun", "where_pkg", "where_fuse", "--help"], capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "usage: where_fuse" in out.stdout


def test_help():
    out = run(["--help"])
    assert out.returncode == 0
    assert "--config" in out.stdout and "--method" in out.stdout


@pytest.mark.parametrize("method, expected", [("paper", 16), ("distance", 14), ("where", 16)])
def test_fuses_a_scene_file(tmp_path, method, expected):
    scene, line = scene_line(os.path.join(os.path.dirname(FIGURE_SCENES[0]), "fig9_crowd.yaml"))
    layout_file = tmp_path / "layout.yaml"   # the scene's layout, as the scene tells where
    layout_file.write_text(yaml.safe_dump(scene.layout.to_dict()))
    src = tmp_path / "in.jsonl"
    src.write_text(line + "\n" + line.replace('"stamp": 0.0', '"stamp": 0.5') + "\n")
    out = run(["--config", str(layout_file), "--method", method, str(src), "-o",
               str(tmp_path / "out.jsonl")])
    assert out.returncode == 0, out.stderr
    frames = [json.loads(x) for x in (tmp_path / "out.jsonl").read_text().splitlines()]
    assert [f["stamp"] for f in frames] == [0.0, 0.5]
    assert all(len(f["humans"]) == expected for f in frames)
    human = frames[0]["humans"][0]
    assert set(human) >= {"name", "sensor", "position", "roi", "merged"}
    assert sum(1 + len(h["merged"]) for h in frames[0]["humans"]) == len(scene.detections)


def test_threshold_changes_the_baseline():
    _, line = scene_line(os.path.join(os.path.dirname(FIGURE_SCENES[0]), "fig7_border.yaml"))
    wide = json.loads(run(["--config", PAPER, "--method", "distance"], line).stdout)
    narrow = json.loads(run(["--config", PAPER, "--method", "distance", "--threshold", "0.2"],
                            line).stdout)
    assert len(wide["humans"]) == 1 and len(narrow["humans"]) == 2


def test_empty_input():
    out = run(["--config", PAPER], "")
    assert out.returncode == 0 and out.stdout == ""
    assert "0 frames" in out.stderr


def test_empty_frame():
    out = run(["--config", PAPER], '{"stamp": 1.5, "detections": []}\n')
    assert json.loads(out.stdout) == {"stamp": 1.5, "humans": []}


def test_malformed_lines_are_reported_and_skipped():
    good = json.dumps({"stamp": 2.0, "detections": [
        {"sensor": "id1", "name": "p01", "position": [0, 0, 2], "roi": [1, 2, 30, 90]}]})
    lines = [
        "{not json",
        '{"stamp": 1.0}',
        '{"stamp": 1.1, "detections": [{"sensor": "id9", "name": "p01", '
        '"position": [0, 0, 2], "roi": [1, 2, 30, 90]}]}',
        '{"stamp": 1.2, "detections": [{"sensor": "id1", "name": "p01", '
        '"position": [NaN, 0, 2], "roi": [1, 2, 30, 90]}]}',
        '{"stamp": 1.3, "detections": [{"sensor": "id1", "name": "p01", '
        '"position": [0, 0, 2], "roi": [1, 2, 0, 90]}]}',
        '{"stamp": "soon", "detections": []}',
        good,
    ]
    out = run(["--config", PAPER], "\n".join(lines) + "\n")
    assert out.returncode == 0
    frames = [json.loads(x) for x in out.stdout.splitlines()]
    assert len(frames) == len(lines)
    for number, frame in enumerate(frames[:-1], start=1):
        assert frame["humans"] == [] and frame["error"].startswith(f"line {number}:")
    assert "'detections'" in frames[1]["error"]
    assert "'id9'" in frames[2]["error"]
    assert "nan" in frames[3]["error"].lower()
    assert "roi" in frames[4]["error"]
    assert frames[1]["stamp"] == 1.0 and frames[5]["stamp"] is None
    assert len(frames[-1]["humans"]) == 1 and "error" not in frames[-1]
    assert "<stdin>:3:" in out.stderr and "6 malformed" in out.stderr


@pytest.mark.parametrize("field, value, words", [
    ("confidence", 2.0, ["detections[0].confidence: 2.0 (need 0..1)"]),
    ("name", "", ["detections[0].name must not be empty"]),
    ("position", [0, 5000.0, 2], ["detections[0].position.y: 5000.0", "within 1000"]),
])
def test_a_detection_is_held_to_what_a_live_unit_message_is(field, value, words):
    """Offline input is checked as where_fusion checks a unit's message (one place:
    detections.detection_problem)."""
    det = {"sensor": "id1", "name": "p01", "position": [0, 0, 2], "roi": [1, 2, 30, 90],
           field: value}
    out = run(["--config", PAPER], json.dumps({"stamp": 1.0, "detections": [det]}) + "\n")
    assert out.returncode == 0
    error = json.loads(out.stdout)["error"]
    for word in words:
        assert word in error, error


@pytest.mark.parametrize("args, words", [
    (["--config", "/nonexistent.yaml"], ["/nonexistent.yaml", "cannot read"]),
    (["--config", PAPER, "/nonexistent.jsonl"], ["/nonexistent.jsonl"]),
    (["--config", PAPER, "--threshold", "-1"], ["distance_threshold", "-1"]),
])
def test_bad_arguments_fail_with_a_message(args, words):
    out = run(args)
    assert out.returncode == 2
    for word in words:
        assert word in out.stderr


def test_reports_what_where_learnt(tmp_path):
    # A simulated walk whose units report the near surface, undeclared: where_fuse says on
    # stderr, and in --report's JSON, what it learnt of each unit.
    det = tmp_path / "det.jsonl"
    sim = subprocess.run(
        [sys.executable, os.path.join(ROOT, "scripts", "where_sim"), "--scenario",
         os.path.join(CONFIG, "scenarios", "paper_crowd.yaml"), "-o", str(det),
         "--duration", "5"],
        capture_output=True, text=True, timeout=120,
        env=dict(os.environ, PYTHONPATH=ROOT + os.pathsep + os.environ.get("PYTHONPATH", "")))
    assert sim.returncode == 0, sim.stderr
    report = tmp_path / "learnt.json"
    out = run(["--config", PAPER, str(det), "-o", str(tmp_path / "out.jsonl"),
               "--report", str(report)])
    assert out.returncode == 0, out.stderr
    learnt = json.loads(report.read_text())
    assert sorted(learnt) == ["id1", "id2", "id3", "id4"]
    for sensor, values in learnt.items():
        assert f"where_fuse: learnt {sensor}: {values['pairs']} pairs" in out.stderr
        assert values["pairs"] > 0
        # The simulator's units report 0.11 m in front of the body centre.
        assert 0.03 < values["bias_m"] < 0.25, values
    bad = run(["--config", PAPER, str(det), "-o", str(tmp_path / "o.jsonl"), "--report",
               str(tmp_path / "no" / "such" / "dir.json")])
    assert bad.returncode == 2 and "cannot write" in bad.stderr


def test_reports_judged_false_are_listed_not_lost(tmp_path):
    # Six wall units, each reporting 0.1 false people a frame: where_fuse lists the reports
    # it judges false, and every input report is a human, merged, or listed rejected.
    from test_where_learning import simulated
    layout, frames = simulated("ring6_crowd.yaml", false_positive_rate=0.1, duration=6.0)
    layout_file = tmp_path / "layout.yaml"
    layout_file.write_text(yaml.safe_dump(layout.to_dict()))
    src = tmp_path / "in.jsonl"
    src.write_text("".join(json.dumps({"stamp": f.stamp, "detections": [
        detection_record(d) for d in f.detections]}) + "\n" for f in frames))
    out = run(["--config", str(layout_file), "--method", "where", str(src), "-o",
               str(tmp_path / "out.jsonl")])
    assert out.returncode == 0, out.stderr
    assert "judged false" in out.stderr
    lines = [json.loads(x) for x in (tmp_path / "out.jsonl").read_text().splitlines()]
    assert sum(len(x.get("rejected", [])) for x in lines) > 0
    for frame, line in zip(frames, lines):
        listed = sorted([(h["sensor"], h["name"]) for h in line["humans"]]
                        + [(m["sensor"], m["name"]) for h in line["humans"] for m in h["merged"]]
                        + [(r["sensor"], r["name"]) for r in line.get("rejected", [])])
        assert listed == sorted((d.sensor, d.name) for d in frame.detections)


def test_config_by_bare_name():
    # A user types the shipped layout's name, with or without its extension.
    for name in ("paper", "paper.yaml"):
        out = run(["--config", name, "--quiet", "-"], stdin="")
        assert out.returncode == 0, out.stderr
    out = run(["--config", "nosuch", "-"], stdin="")
    assert out.returncode == 2 and "nosuch" in out.stderr
