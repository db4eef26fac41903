"""Ctrl-C ends psn.launch quietly (a real roscore, psn.launch): the units go down with it,
and where_units does not take their end for a crash to report and restart."""
import subprocess
import time

from conftest import stop_group


def test_ctrl_c_ends_the_psn_without_a_unit_reported_dead(master):
    launch = subprocess.Popen(
        ["roslaunch", "where_pkg", "psn.launch", "sim_mode:=detections"], env=master,
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        heard = None
        while time.monotonic() < deadline and launch.poll() is None:
            heard = subprocess.run(["timeout", "5", "rostopic", "echo", "-n", "1",
                                    "/id1/detector/header/stamp"], env=master,
                                   capture_output=True, text=True)
            if heard.returncode == 0:
                break
            time.sleep(0.5)
        assert heard is not None and heard.returncode == 0, "no frame from id1"
    finally:
        stop_group(launch)      # Ctrl-C to the whole launch, as a terminal sends it
    output = launch.stdout.read()
    assert "stopping 4 units" in output, output[-3000:]
    assert "died" not in output and "restarting" not in output, output[-3000:]
