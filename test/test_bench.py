"""tools/bench.py (make bench): its page, failed and hung sections, on cheap scripts only.

The ROS sections are not run here (the rostests cover the nodes); one cheap real section
runs end to end with its tiny settings.
"""
import importlib.util
import os
import subprocess
import sys

import pytest

from conftest import ROOT

BENCH = os.path.join(ROOT, "tools", "bench.py")


@pytest.fixture(scope="module")
def bench():
    spec = importlib.util.spec_from_file_location("where_bench", BENCH)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module         # dataclasses look their module up there
    spec.loader.exec_module(module)
    yield module
    del sys.modules[spec.name]


def run_bench(*args, timeout=120):
    return subprocess.run([sys.executable, BENCH, *args], cwd=ROOT, capture_output=True,
                          text=True, timeout=timeout)


def test_help_and_list_name_every_section(bench):
    out = run_bench("--help")
    assert out.returncode == 0, out.stderr
    listed = run_bench("--list", "--repeats", "4")
    assert listed.returncode == 0, listed.stderr
    for section in bench.SECTIONS:
        assert section.name in out.stdout
        for step in section.steps:
            assert f"tools/env.sh python3 {step.script} " in listed.stdout
    assert "--repeats 4" in listed.stdout and "--repeats 3" not in listed.stdout


def test_repeats_replace_or_join_the_arguments(bench):
    step = bench.Step("bench/x.py", ("--seconds", "8", "--repeats", "3"), ("--seconds", "1"))
    assert bench.step_args(step) == ["--seconds", "8", "--repeats", "3"]
    assert bench.step_args(step, repeats=5) == ["--seconds", "8", "--repeats", "5"]
    assert bench.step_args(step, quick=True, repeats=2) == ["--seconds", "1", "--repeats", "2"]
    assert bench.step_args(step, quick=True) == ["--seconds", "1"]


def test_one_real_section_end_to_end(tmp_path):
    page_file = tmp_path / "bench.md"
    out = run_bench("--only", "oni", "--quick", "--out", str(page_file))
    assert out.returncode == 0, out.stderr
    assert "[1/1] oni" in out.stderr
    page = page_file.read_text()
    assert page.startswith("# Benchmarks\n")
    assert "\n## OpenNI2 recordings\n" in page
    assert "\n## Fusion core speed\n" not in page          # only what --only asked
    assert ("Command: `tools/env.sh python3 bench/oni_speed.py --frames 10 --size 64 48 "
            "--repeats 1`") in page
    assert "| write (`OniWriter`) |" in page               # the script's table, verbatim
    assert f", {os.cpu_count()} cores; RAM " in page and "\n- CPU: " in page
    assert "\n- date: 20" in page and " UTC; total time " in page
    assert "\n- commit: " in page and "Quick settings" in page
    assert "**Failed" not in page


def test_the_hand_written_part_of_the_page_is_kept(bench, tmp_path):
    page_file = tmp_path / "bench.md"
    kept = f"{bench.KEPT_MARK}\n\n## Before and after\n\n| x | before | after |\n"
    page_file.write_text("# Benchmarks\n\nold figures\n\n" + kept)
    out = run_bench("--only", "oni", "--quick", "--out", str(page_file))
    assert out.returncode == 0, out.stderr
    page = page_file.read_text()
    assert "old figures" not in page and "\n## OpenNI2 recordings\n" in page
    assert page.endswith(kept) and page.count(bench.KEPT_MARK) == 1


def test_a_failing_section_is_reported_and_the_others_still_run(bench, tmp_path, monkeypatch):
    failing = tmp_path / "fails.py"
    failing.write_text("import sys\nprint('| partial |')\n"
                       "print('first line', file=sys.stderr)\n"
                       "print('ValueError: bad --frames', file=sys.stderr)\nsys.exit(3)\n")
    fine = tmp_path / "fine.py"
    fine.write_text("import sys\nprint('| a | b |')\nprint('|---|---|')\n"
                    "print('| ' + ' '.join(sys.argv[1:]) + ' | 2 |')\n")
    monkeypatch.setattr(bench, "SECTIONS", (
        bench.Section("bad", "Bad section", "About bad.", (bench.Step(str(failing), (), ()),)),
        bench.Section("good", "Good section", "About good.",
                      (bench.Step(str(fine), ("--repeats", "3"), ()),), "Notes on good.")))
    page_file = tmp_path / "page.md"
    assert bench.main(["--out", str(page_file), "--repeats", "4"]) == 1
    page = page_file.read_text()
    assert "**Failed sections**: Bad section" in page
    bad, good = page.split("## Bad section")[1].split("## Good section")
    assert "**Failed** (exit code 3)" in bad and "ValueError: bad --frames" in bad
    assert "| partial |" not in bad                         # a failed run's output is not shown
    assert "| --repeats 4 | 2 |" in good and "Notes on good." in good
    assert "**Failed" not in good


def test_a_hung_script_is_interrupted_so_its_cleanup_runs(bench, tmp_path):
    marker = tmp_path / "cleaned"
    hangs = tmp_path / "hangs.py"
    hangs.write_text("import time\ntry:\n    time.sleep(60)\nfinally:\n"
                     f"    open({str(marker)!r}, 'w').close()\n")
    outcome = bench.run_step(bench.Step(str(hangs), (), ()), [], timeout=1.0)
    assert outcome.returncode is None and not outcome.ok
    assert "timeout" in outcome.stderr
    assert marker.exists()                                  # SIGINT, not a kill
    assert outcome.seconds < 30
