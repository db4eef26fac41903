"""where_fusion refuses to start on a missing or bad calibration, naming what is wrong
(a real roscore, started and stopped by the fixture)."""
import shutil
import subprocess

import pytest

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
    assert out.returncode == 2 and "'nearest'" in out.stderr
