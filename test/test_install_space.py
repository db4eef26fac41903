"""The package as a ROS user installs it: built and installed (``catkin_make install``) into a
workspace of its own, then run from the install space only, with a python3 first on PATH
that has no rospy (the scripts must not pick it up).

Slow-ish (a build, about 25 s, and a launch); one workspace serves every test of the module.
"""
import os
import shutil
import subprocess
import time
from pathlib import Path

import pytest

from conftest import stop_group

ROOT = Path(__file__).resolve().parent.parent
pytestmark = pytest.mark.skipif(shutil.which("catkin_make") is None,
                                reason="catkin not installed")
#: Entries of the checkout that are not the package (the workspace would find the package
#: a second time inside .ws).
NOT_PACKAGE = {".ws", ".git", "out", "eval_out", "__pycache__", ".pytest_cache"}


def clean_env(tmp: Path) -> dict:
    """The environment of a user who has sourced nothing of this checkout: no devel space,
    and a python3 without rospy first on PATH."""
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(("ROS_", "CMAKE_PREFIX", "PYTHONPATH", "PKG_CONFIG",
                                "LD_LIBRARY_PATH", "CATKIN"))}
    wrong = tmp / "wrong_python"
    wrong.mkdir(exist_ok=True)
    fake = wrong / "python3"
    fake.write_text("#!/bin/sh\necho 'wrong python3 on PATH' >&2\nexit 97\n")
    fake.chmod(0o755)
    env["PATH"] = f"{wrong}:{env.get('PATH', '/usr/bin:/bin')}"
    return env


def in_install(ws: Path, command: str) -> str:
    """``command`` for bash, run with only the install space sourced."""
    noetic = "source /opt/ros/noetic/setup.bash && " if Path(
        "/opt/ros/noetic/setup.bash").exists() else ""
    return f"{noetic}source {ws}/install/setup.bash && {command}"


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("install_ws")
    ws = tmp / "ws"
    package = ws / "src" / "where_pkg"
    package.mkdir(parents=True)
    for entry in ROOT.iterdir():
        if entry.name not in NOT_PACKAGE:
            (package / entry.name).symlink_to(entry)
    env = clean_env(tmp)
    noetic = "source /opt/ros/noetic/setup.bash && " if Path(
        "/opt/ros/noetic/setup.bash").exists() else ""
    build = subprocess.run(
        ["bash", "-c", f"{noetic}export PATH=/usr/bin:$PATH && catkin_make -C {ws} install "
                       f"-DPYTHON_EXECUTABLE=/usr/bin/python3"],
        env=env, capture_output=True, text=True, timeout=600)
    assert build.returncode == 0, build.stdout[-3000:] + build.stderr[-3000:]
    return ws, env, tmp


def test_installed_scripts_name_the_ros_interpreter(installed):
    ws, _, _ = installed
    scripts = sorted((ws / "install" / "lib" / "where_pkg").iterdir())
    assert scripts
    for script in scripts:
        first = script.read_text().splitlines()[0]
        assert first == "#!/usr/bin/python3", (script.name, first)


def test_where_sim_and_where_fuse_from_the_install_space_with_short_names(installed):
    ws, env, tmp = installed
    detections, fused = tmp / "detections.jsonl", tmp / "fused.jsonl"
    run = subprocess.run(
        ["bash", "-c", in_install(
            ws, f"rosrun where_pkg where_sim --scenario paper_walk.yaml -o {detections} && "
                f"rosrun where_pkg where_fuse --config paper.yaml {detections} -o {fused}")],
        env=env, capture_output=True, text=True, timeout=300, cwd=tmp)
    assert run.returncode == 0, run.stderr[-3000:]
    assert "wrong python3" not in run.stderr
    lines = fused.read_text().splitlines()
    assert len(lines) == len(detections.read_text().splitlines()) > 100
    assert all('"humans"' in line for line in lines)


def test_where_demo_from_the_install_space(installed):
    ws, env, tmp = installed
    run = subprocess.run(["bash", "-c", in_install(ws, "rosrun where_pkg where_demo")],
                         env=env, capture_output=True, text=True, timeout=300, cwd=tmp)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-3000:]
    assert f"{ws}/install/share/where_pkg/test/scenarios" in run.stdout
    assert (tmp / "out" / "demo" / "where_where.jsonl").is_file()


@pytest.mark.master
def test_psn_launch_from_the_install_space_publishes_where(installed):
    ws, env, tmp = installed
    from where_pkg.ros.common import free_port

    port = free_port()
    env = dict(env, ROS_MASTER_URI=f"http://127.0.0.1:{port}")
    launch = subprocess.Popen(
        ["bash", "-c", in_install(ws, f"exec roslaunch -p {port} where_pkg psn.launch")],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        start_new_session=True, cwd=tmp)
    try:
        deadline = time.monotonic() + 90
        echo = None
        while time.monotonic() < deadline and launch.poll() is None:
            echo = subprocess.run(
                ["bash", "-c", in_install(ws, "timeout 10 rostopic echo -n 1 /where/method")],
                env=env, capture_output=True, text=True, timeout=60)
            if echo.returncode == 0 and "where" in echo.stdout:
                break
            time.sleep(1.0)
        assert launch.poll() is None, launch.stdout.read()[-3000:]
        assert echo is not None and "where" in echo.stdout, echo.stderr if echo else ""
    finally:
        stop_group(launch)
