"""where_unit source openni2 refuses a recording or device it cannot use, naming it, with
exit code 2 (a real roscore, real libOpenNI2)."""
import os
import shutil
import subprocess

import numpy as np
import pytest
import yaml

from where_pkg.openni.oni_file import PIXEL_FORMAT_DEPTH_100_UM, write_oni

from conftest import CONFIG

pytestmark = pytest.mark.skipif(shutil.which("roscore") is None, reason="ROS not installed")


@pytest.fixture(scope="module")
def calibrated(master):
    with open(os.path.join(CONFIG, "paper.yaml"), encoding="utf-8") as handle:
        subprocess.run(["rosparam", "set", "/psn", yaml.safe_dump(yaml.safe_load(handle))],
                       env=master, check=True)
    return master


def unit(env, *args):
    subprocess.run(["rosparam", "delete", "/where_unit"], env=env, capture_output=True)
    return subprocess.run(["rosrun", "where_pkg", "where_unit", "_sensor:=id1",
                           "_source:=openni2", *args], env=env, capture_output=True,
                          text=True, timeout=60)


def frames(n=3, size=(240, 320)):
    return [np.full(size, 1500 + k, np.uint16) for k in range(n)]


def test_missing_recording(calibrated, tmp_path):
    out = unit(calibrated, f"_oni:={tmp_path / 'gone.oni'}")
    assert out.returncode == 2 and "gone.oni" in out.stderr


def test_truncated_recording(calibrated, tmp_path):
    path = tmp_path / "cut.oni"
    write_oni(path, frames())
    data = path.read_bytes()
    path.write_bytes(data[:len(data) // 2])
    out = unit(calibrated, f"_oni:={path}")
    assert out.returncode == 2 and "cut.oni" in out.stderr


def test_wrong_pixel_format(calibrated, tmp_path):
    path = tmp_path / "fine.oni"
    write_oni(path, frames(), pixel_format=PIXEL_FORMAT_DEPTH_100_UM)
    out = unit(calibrated, f"_oni:={path}")
    assert out.returncode == 2 and "fine.oni" in out.stderr and "pixel format" in out.stderr


def test_not_a_recording(calibrated, tmp_path):
    path = tmp_path / "notes.oni"
    path.write_text("not a recording\n")
    out = unit(calibrated, f"_oni:={path}")
    assert out.returncode == 2 and "notes.oni" in out.stderr


def test_no_device(calibrated):
    out = unit(calibrated)     # no ~device, no ~oni, none in the layout: the first device
    assert out.returncode == 2 and "no OpenNI2 device" in out.stderr


def test_bad_device_uri(calibrated):
    out = unit(calibrated, "_device:=usb/nothing@9/9")
    assert out.returncode == 2 and "usb/nothing@9/9" in out.stderr
