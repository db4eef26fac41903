"""where_fusion refuses to start on a missing or bad calibration, naming what is wrong
(a real roscore, started and stopped by the fixture)."""
import shutil
import subprocess

import pytest

from conftest import stop_group

pytestmark = pytest.mark.skipif(shutil.which("roscore") is None, reason="ROS not installed")


def fusion(env, *args):
    # Private parameters given as _key:=value stay on the server: start clean each time.
    subprocess.run(["rosparam", "delete", "/where_fusion"], env=env, capture_output=True)
    return subprocess.run(["rosrun", "where_pkg", "where_fusion", *args], env=env,
                          capture_output=True, text=True, timeout=60)


def test_no_calibration(master):
    subprocess.run(["rosparam", "delete", "/psn"], env=master, capture_output=True)
    out = fusion(master)
    assert out.returncode == 2
    assert "no calibration at '/psn'" in out.stderr


def test_invalid_calibration_names_the_key(master):
    subprocess.run(["rosparam", "set", "/psn", "{sensors: {id1: {position: [0, 0]}}}"],
                   env=master, check=True)
    out = fusion(master)
    assert out.returncode == 2
    assert "sensors.id1" in out.stderr and "orientation" in out.stderr


def test_bad_parameter_names_it(master):
    subprocess.run(["rosparam", "set", "/psn",
                    "{sensors: {id1: {position: [0, 0, 1], orientation: [0, 0, 0]}}}"],
                   env=master, check=True)
    out = fusion(master, "_max_age:=-1")
    assert out.returncode == 2 and "~max_age" in out.stderr
    out = fusion(master, "_method:=nearest")
    assert out.returncode == 2 and "~method" in out.stderr and "'nearest'" in out.stderr
    assert "/psn" not in out.stderr   # the value came from ~method, not the calibration


def test_a_mistyped_parameter_is_ignored_with_a_warning_and_does_not_lock_out(master):
    """``_max_agee:=1.0`` stays on the parameter server after the run; the next run without
    it must still start, and both say how to clear it."""
    subprocess.run(["rosparam", "delete", "/where_fusion"], env=master, capture_output=True)
    subprocess.run(["rosparam", "set", "/psn",
                    "{sensors: {id1: {position: [0, 0, 1], orientation: [0, 0, 0]}}}"],
                   env=master, check=True)
    for args in (["_max_agee:=1.0"], []):   # the second run finds it still set
        node = subprocess.Popen(["rosrun", "where_pkg", "where_fusion", *args], env=master,
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                start_new_session=True)
        try:
            lines = []
            for line in node.stdout:
                lines.append(line)
                if "where_fusion: 1 units" in line:
                    break
            text = "".join(lines)
            assert node.poll() is None, text
            assert "ignoring unknown parameter(s) ~max_agee (did you mean ~max_age?)" in text
            assert "rosparam delete /where_fusion/max_agee" in text
        finally:
            stop_group(node, settle=1.0)
    subprocess.run(["rosparam", "delete", "/where_fusion"], env=master, capture_output=True)
