"""The launch files as a user meets them: documented arguments, a configuration error that
ends the launch, and a second launch on the same master that runs exactly its own layout.

The last two start roslaunch against a roscore of this module's own (conftest ``master``);
every process a launch starts carries a tag in its environment, and whatever still has the
tag when a test ends is killed, so that a failing test leaves nothing running.
"""
import contextlib
import os
import re
import shutil
import signal
import subprocess
import tempfile
import time
import uuid
import xml.etree.ElementTree as ET

import pytest
import yaml

from conftest import CONFIG, ROOT, stop_group

pytestmark = pytest.mark.skipif(shutil.which("roslaunch") is None, reason="ROS not installed")

LAUNCH_DIR = os.path.join(ROOT, "launch")
LAUNCH_FILES = sorted(name for name in os.listdir(LAUNCH_DIR) if name.endswith(".launch"))
#: Arguments without a default: nothing sensible can stand in for them.
REQUIRED_ARGS = {"unit.launch": {"sensor"}}
#: The light simulated units: these tests are about the launch, not the detector.
LIGHT = ("sim_mode:=detections",)
EXIT_S = 60.0      # a launch with a fatal error is down in ~5 s; a loaded machine is slower
TAG = "WHERE_TEST_LAUNCH"


def ros_args(name):
    """``roslaunch --ros-args``'s listing of a launch file: {arg: (required, doc)}."""
    out = subprocess.run(["roslaunch", "--ros-args", os.path.join(LAUNCH_DIR, name)],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    args, required = {}, None
    for line in out.stdout.splitlines():
        if line.endswith("Arguments:"):
            required = line.startswith("Required")
            continue
        if required is not None:
            found = re.match(r'  (\w+)(?: \(default ".*"\))?: (.*)$', line)
            assert found, f"{name}: unexpected line {line!r}"
            args[found.group(1)] = (required, found.group(2))
    return args


@pytest.mark.parametrize("name", LAUNCH_FILES)
def test_arguments_documented(name):
    args = ros_args(name)
    assert args, f"{name}: no arguments listed"
    undocumented = sorted(a for a, (_, doc) in args.items() if doc == "undocumented")
    assert not undocumented, f"{name}: arguments without doc=: {undocumented}"
    required = {a for a, (req, _) in args.items() if req}
    assert required == REQUIRED_ARGS.get(name, set()), \
        f"{name}: required arguments {sorted(required)} (an empty default shows as required)"


@pytest.mark.parametrize("name", LAUNCH_FILES)
def test_usage_names_the_arguments(name):
    """The usage line in the file's opening comment names exactly the file's arguments."""
    path = os.path.join(LAUNCH_DIR, name)
    with open(path, encoding="utf-8") as handle:
        usage = re.search(rf"roslaunch where_pkg {re.escape(name)}(.*?)\n\s*\n", handle.read(),
                          re.S)
    assert usage, f"{name}: no usage (roslaunch where_pkg {name} ...) in its opening comment"
    named = set(re.findall(r"\b(\w+):=", usage.group(1)))
    declared = {arg.get("name") for arg in ET.parse(path).getroot().findall("arg")}
    assert named == declared, (f"{name}: usage names {sorted(named - declared)} that are "
                               f"no arguments, misses {sorted(declared - named)}")


def tagged(tag):
    """The pids of the processes whose environment carries ``TAG=tag``."""
    marker = f"{TAG}={tag}".encode()
    pids = []
    for entry in os.listdir("/proc"):
        if entry.isdigit() and int(entry) != os.getpid():
            try:
                with open(f"/proc/{entry}/environ", "rb") as handle:
                    if marker in handle.read().split(b"\0"):
                        pids.append(int(entry))
            except OSError:      # gone, or not ours to read
                pass
    return pids


@contextlib.contextmanager
def launch(env, *args):
    """``roslaunch where_pkg psn.launch ARGS`` in the background: (process, output file).
    On exit it is interrupted if still running, then every process it started is killed."""
    tag = uuid.uuid4().hex
    with tempfile.TemporaryFile("w+") as out:
        proc = subprocess.Popen(["roslaunch", "where_pkg", "psn.launch", *LIGHT, *args],
                                env=dict(env, **{TAG: tag}), stdout=out,
                                stderr=subprocess.STDOUT, text=True, start_new_session=True)
        try:
            yield proc, out
        finally:
            stop_group(proc)
            for pid in tagged(tag):
                with contextlib.suppress(ProcessLookupError):
                    os.kill(pid, signal.SIGKILL)


def output(out):
    out.flush()
    out.seek(0)
    return out.read()


def ended(proc, out, after: str) -> str:
    """The launch's output once it has ended by itself; a failure if it is still running
    EXIT_S seconds ``after`` what should have ended it."""
    try:
        proc.wait(timeout=EXIT_S)
    except subprocess.TimeoutExpired:
        pytest.fail(f"roslaunch still running {EXIT_S:.0f} s after {after}:\n"
                    f"{output(out)[-3000:]}")
    return output(out)


@pytest.mark.parametrize("arg, named", [
    ("method:=nonsense", "method"),                          # where_fusion refuses it
    ("scenario:=/nonexistent/walk.yaml", "walk.yaml"),       # the world and where_units
])
def test_fatal_configuration_error_ends_the_launch(master, arg, named):
    """A node that stops at start on a bad setting is required: roslaunch ends, and the
    output says what was wrong (the message's wording is the node's)."""
    with launch(master, arg) as (proc, out):
        text = ended(proc, out, arg)
    # Not roslaunch's own listing of the parameters (" * /where_fusion/method: nonsense").
    said = [line for line in text.splitlines()
            if named in line and not line.lstrip().startswith("* /")]
    assert said, f"no message names {named!r}:\n{text[-3000:]}"


def test_a_unit_that_cannot_open_its_device_ends_the_launch(master, tmp_path):
    """A unit that refuses to run (exit code 2: here a device URI no device answers) is not
    restarted for ever: where_units stops, and psn.launch with it, the unit's message in
    the output."""
    layout = {"sensors": {"id1": {"position": [0.0, 0.0, 1.0], "orientation": [0, 0, 0],
                                  "device": "no/such@device"}}}
    config = tmp_path / "one.yaml"
    config.write_text(yaml.safe_dump(layout))
    with launch(master, "source:=openni2", f"config:={config}") as (proc, out):
        text = ended(proc, out, "a device that cannot be opened")
    assert "where_units: /id1/where_unit refused to run (exit code 2" in text, text[-3000:]
    assert [line for line in text.splitlines()
            if "no/such@device" in line and "where_unit" in line], text[-3000:]


def psn_param(env):
    out = subprocess.run(["rosparam", "get", "/psn"], env=env, capture_output=True,
                         text=True, timeout=30)
    return yaml.safe_load(out.stdout) if out.returncode == 0 else None


def run_until_loaded(env, config, timeout=30.0):
    """psn.launch with ``config`` until /psn holds it (or ``timeout``); /psn as it was."""
    with open(config, encoding="utf-8") as handle:
        layout = yaml.safe_load(handle)
    with launch(env, f"config:={config}") as (proc, out):
        deadline = time.monotonic() + timeout
        while (psn := psn_param(env)) != layout and time.monotonic() < deadline:
            assert proc.poll() is None, f"psn.launch ended:\n{output(out)[-3000:]}"
            time.sleep(0.5)
    return layout, psn


def test_second_launch_replaces_the_layout(master):
    """paper.yaml (4 sensors, fusion.where settings) then row3.yaml on the same master:
    /psn is row3.yaml alone, nothing of paper.yaml left."""
    first, loaded = run_until_loaded(master, os.path.join(CONFIG, "paper.yaml"))
    assert loaded == first
    second, loaded = run_until_loaded(master, os.path.join(CONFIG, "row3.yaml"))
    assert loaded == second, (f"/psn after row3.yaml: sensors {sorted(loaded['sensors'])}, "
                              f"fusion {loaded.get('fusion')}")
