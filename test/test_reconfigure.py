"""where_fusion's live tuning: the core's retune (no master), and the node's
dynamic_reconfigure server driven by dynparam on a real master."""
import ast
import os
import shutil
import subprocess
import time
from pathlib import Path

import pytest

from where_pkg.fusion import RULES
from where_pkg.config import ConfigError
from where_pkg.layout import load_layout
from where_pkg.live.admission import LiveConfig
from where_pkg.live.core import FusionCore

from conftest import CONFIG, stop_group

ROOT = Path(__file__).resolve().parent.parent


def test_retune_changes_the_rule_and_max_age_and_refuses_bad_values_naming_them():
    core = FusionCore(load_layout(os.path.join(CONFIG, "paper.yaml")), LiveConfig())
    assert core.tuning() == {"method": "where", "threshold": 0.5, "gate": 0.95,
                             "max_age": 0.5}
    before = core.live.fuser
    core.retune("paper", 0.7, 0.9, 1.0)
    assert core.tuning() == {"method": "paper", "threshold": 0.7, "gate": 0.9, "max_age": 1.0}
    assert core.live.fuser is not before and core.live.config.max_age == 1.0
    for bad, named in [(("nearest", 0.5, 0.95, 0.5), "fusion.method: unknown method 'nearest'"),
                       (("where", 0.5, 1.5, 0.5), "fusion.where.gate"),
                       (("where", 0.5, 0.95, 0.0), "max_age")]:
        with pytest.raises(ConfigError, match=named):
            core.retune(*bad)
        assert core.tuning()["method"] == "paper"   # the old settings stay


def test_max_age_alone_keeps_what_the_rule_learnt():
    core = FusionCore(load_layout(os.path.join(CONFIG, "paper.yaml")), LiveConfig())
    before = core.live.fuser
    core.retune("where", 0.5, 0.95, 2.0)
    assert core.live.fuser is before and core.live.config.max_age == 2.0


def test_the_cfg_offers_every_rule():
    """cfg/Fusion.cfg runs at build time without the package: its method enum is written
    out, so it must follow the rules the package has."""
    tree = ast.parse((ROOT / "cfg" / "Fusion.cfg").read_text())
    names = next(node for node in ast.walk(tree) if isinstance(node, ast.Tuple)
                 and all(isinstance(e, ast.Constant) and e.value in RULES for e in node.elts))
    assert sorted(e.value for e in names.elts) == sorted(RULES)


pytestmark_ros = pytest.mark.skipif(shutil.which("roscore") is None, reason="ROS not installed")


def dynparam(env, *args):
    return subprocess.run(["rosrun", "dynamic_reconfigure", "dynparam", *args], env=env,
                          capture_output=True, text=True, timeout=60)


@pytestmark_ros
def test_dynparam_retunes_the_running_node_and_a_bad_value_keeps_the_old(master):
    subprocess.run(["rosparam", "delete", "/where_fusion"], env=master, capture_output=True)
    subprocess.run(["rosparam", "set", "/psn",
                    "{sensors: {id1: {position: [0, 0, 1], orientation: [0, 0, 0]}}}"],
                   env=master, check=True)
    node = subprocess.Popen(["rosrun", "where_pkg", "where_fusion"], env=master,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    server = "/where_fusion/reconfigure"
    try:
        deadline = time.monotonic() + 30
        while "method" not in (got := dynparam(master, "get", server)).stdout:
            assert time.monotonic() < deadline and node.poll() is None, got.stderr
            time.sleep(0.5)
        assert "'method': 'where'" in got.stdout and "'max_age': 0.5" in got.stdout
        assert dynparam(master, "set", server, "method", "paper").returncode == 0
        assert dynparam(master, "set", server, "max_age", "1.5").returncode == 0
        dynparam(master, "set", server, "method", "nearest")
        got = dynparam(master, "get", server).stdout
        assert "'method': 'paper'" in got and "'max_age': 1.5" in got
        assert node.poll() is None
    finally:
        stop_group(node, settle=1.0)
