"""Shared fixtures: the repository's layouts, the paper-figure scenes, a ROS master."""
import glob
import os
import signal
import subprocess
import time

import pytest

from where_pkg.layout import load_layout

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CONFIG = os.path.join(ROOT, "config")
SCENARIOS = os.path.join(ROOT, "test", "scenarios")
FIGURE_SCENES = sorted(glob.glob(os.path.join(SCENARIOS, "fig*.yaml")))
METHODS = ("paper", "where", "distance")


#: The tiers, one per test (setup.cfg describes them).
TIERS = ("core", "master", "netns")


def pytest_collection_modifyitems(items):
    """Every test gets its tier: netns or master where it says so, master where it uses
    the ``master`` fixture, else core."""
    for item in items:
        if not any(item.get_closest_marker(tier) for tier in TIERS):
            item.add_marker("master" if "master" in item.fixturenames else "core")


@pytest.fixture
def paper_layout():
    return load_layout(os.path.join(CONFIG, "paper.yaml"))


@pytest.fixture(scope="module")
def master():
    """A roscore of the test module's own on a free port; the environment to reach it."""
    from where_pkg.ros.common import free_port

    port = free_port()
    env = dict(os.environ, ROS_MASTER_URI=f"http://127.0.0.1:{port}")
    core = subprocess.Popen(["roscore", "-p", str(port)], env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + 20
        while subprocess.run(["rosparam", "list"], env=env, capture_output=True).returncode:
            assert time.monotonic() < deadline, "roscore did not start"
            time.sleep(0.3)
        yield env
    finally:
        core.terminate()
        core.wait(timeout=20)


def stop_group(process: subprocess.Popen, settle: float = 0.0) -> None:
    """Stop a process started with ``start_new_session=True`` and all it started: Ctrl-C,
    then SIGKILL if it hangs. ``settle``: seconds to wait first, for a ROS node that may be
    talking to the master (rospy can deadlock when SIGINT lands mid-call: its shutdown
    waits for the same proxy lock). Whatever of the group is left then is killed."""
    if process.poll() is None:
        time.sleep(settle)
        os.killpg(process.pid, signal.SIGINT)
        try:
            process.wait(timeout=30)
        except subprocess.TimeoutExpired:
            pass
    # What the group's leader started may outlive it (a node stuck as above, under a
    # launch that has exited): nothing of the group stays behind.
    try:
        os.killpg(process.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    process.wait(timeout=30)
