"""The main job (`make demo`) runs end to end, and the code passes the linter."""
import os
import shutil
import subprocess
import sys

import pytest

from conftest import ROOT


def test_demo_runs_and_reports_every_method(tmp_path):
    env = dict(os.environ, PYTHONPATH=ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""))
    out = subprocess.run([sys.executable, os.path.join(ROOT, "scripts", "where_demo"),
                          "--out", str(tmp_path)], capture_output=True, text=True, env=env,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    for method in ("where", "paper", "distance"):
        assert f"| {method} | 300 |" in out.stdout
        assert (tmp_path / f"where_{method}.jsonl").stat().st_size > 0
    assert "| fig9_crowd | 20 | 16 | 16 | 14 |" in out.stdout


@pytest.mark.skipif(shutil.which("flake8") is None, reason="flake8 not installed")
def test_flake8_is_clean():
    """As ``make lint``: flake8 from the root, its settings and files from setup.cfg."""
    out = subprocess.run([sys.executable, "-m", "flake8"], cwd=ROOT, capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr


@pytest.mark.parametrize("node", ["where_unit", "where_units", "where_fusion",
                                  "where_sim_world", "where_gestures"])
def test_node_help_needs_no_master(node):
    """``--help`` prints the node's parameters and topics and exits, with no master up
    (ROS_MASTER_URI points at a closed port: a node that tried to register would hang)."""
    env = dict(os.environ, ROS_MASTER_URI="http://127.0.0.1:9",
               PYTHONPATH=ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""))
    out = subprocess.run([sys.executable, os.path.join(ROOT, "scripts", node), "--help"],
                         capture_output=True, text=True, env=env, timeout=30)
    assert out.returncode == 0, out.stderr
    assert node in out.stdout and ":ROS Parameters:" in out.stdout
