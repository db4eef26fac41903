"""Runs every speed benchmark (bench/*.py) one after another and writes docs/benchmarks.md.

``make bench`` runs ``tools/env.sh python3 tools/bench.py``. Each section's script runs as a
subprocess with the command line shown in the page, so any figure can be re-measured by
hand; its Markdown output goes into the page verbatim, between fixed text (kept here) that
says what it measures and how to read it. A section that fails is reported as failed in the
page with the end of its stderr; the others still run and the exit code is 1.
"""
from __future__ import annotations

import argparse
import dataclasses
import datetime
import os
import platform
import shlex
import signal
import subprocess
import sys
import time
from typing import Callable, Sequence

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DEFAULT_OUT = os.path.join("docs", "benchmarks.md")
STEP_TIMEOUT_S = 600.0      # one script; the ROS ones could hang on a broken workspace
STDERR_LINES = 15           # of a failed script, in the page
HEARTBEAT_S = 15.0          # progress line while a script runs
MAKE_BENCH = ("tools/env.sh", "python3", "tools/bench.py")
#: From this line on, the page is written by hand (measured changes: before and after, with
#: their commands) and every run keeps it as it is.
KEPT_MARK = "<!-- Before and after: written by hand below this line; make bench keeps it. -->"


@dataclasses.dataclass(frozen=True)
class Step:
    """One bench script with the arguments the page runs it with.

    ``quick`` are tiny settings for ``--quick`` (a check that the benchmarks run, as in the
    tests), not figures to quote.
    """

    script: str
    args: tuple[str, ...]
    quick: tuple[str, ...]


@dataclasses.dataclass(frozen=True)
class Section:
    """A part of the page: fixed text around the output of its steps.

    ``about`` (before the figures) says what is measured and how; ``notes`` (after) the
    targets and how to read the figures. Neither may quote figures: they are not re-measured.
    """

    name: str
    title: str
    about: str
    steps: tuple[Step, ...]
    notes: str = ""


@dataclasses.dataclass
class Outcome:
    """What one step gave: the command line shown in the page, exit code, output, time."""

    step: Step
    args: list[str]
    returncode: int | None      # None: killed after the timeout
    stdout: str
    stderr: str
    seconds: float

    @property
    def ok(self) -> bool:
        return self.returncode == 0

    @property
    def command(self) -> str:
        return shown_command(self.step.script, self.args)


SECTIONS: tuple[Section, ...] = (
    Section(
        "fusion", "Fusion core speed",
        """\
The fusion rules in the core library, no ROS. *Core* times the rule on a frame already in
array form (positions in psn; the per-frame canonical order is recomputed each call); *incl.
conversion* adds validating the `Detection` objects and mapping them to psn (`Fuser.fuse`).
The 20-detection frame is 16 people spaced ≥ 0.45 m in the paper's layout, each detected by
every unit whose view holds them, cut to 20 detections. The large frames come from a hall of
two facing sensor rows (one pair every 2.5 m), 8.5 people per pair; k is fitted to
time ~ n^k over the whole range. `where` runs its hottest loops compiled (numba, see "How
where's loops are compiled" below); *where (numpy)* is the same rule on its numpy reference
(`WHERE_KERNELS=numpy`), timed in the same run.""",
        (Step("bench/fusion_speed.py", ("--repeats", "5"),
              ("--repeats", "1", "--columns", "2", "4")),),
        """\
Targets (issue 13): `where` at ≥ 10,000 frames/s on the 20-detection frame in the core and
≥ 5,000 with conversion; 1,000 detections in one frame in ≤ 10 ms, time ~ n^k with
k ≤ 1.1. How to read it:
- The bench fuses one frame again and again, so `where` runs its warm-up all along: every
  frame teaches its error model and offsets and is judged in full (false reports), which a
  stream only does every few frames once warmed up (`bench/where_learning.py` times a
  stream).
- **Scaling.** `where` grows about linearly with the detections in a frame; `paper` a
  little faster than linearly (its overlap pairing has no distance bound); `distance` is a
  k-d tree and connected components.
- **Small frames** are `where`'s weak side: a frame still costs about 1,800 Python and numpy
  calls of a few µs each, spread over some 20 functions (the association, the learning,
  the judging of false reports, the memories keyed by unit tracks); the compiled kernels
  took the pair and view arithmetic (about a third of the frame). Reaching the target
  means compiling nearly all of the per-frame path, not one more kernel. At the rate a PSN
  produces sets of frames (30 a second, README "When /where comes") it is a few per cent of
  one core."""),
    Section(
        "kernels", "How where's loops are compiled",
        """\
One of `where`'s hot kernels, the view probability that every candidate pair and every
witness needs, four ways: numpy (the reference, a dozen array operations a call), numba
(what `where` runs), the same loop in C called through ctypes, and plain Python floats.
Each is first checked against the reference.""",
        (Step("bench/kernel_choice.py", ("--repeats", "5"), ("--repeats", "1")),),
        """\
Why numba: at the sizes of a frame (10-100 points a call) it is 3-10 times faster than the
numpy reference, and faster than the others at every size. A C loop through ctypes pays
about 8 µs of argument conversion per call, more than the loop (a CPython extension
would not, but it needs a compiler and a build step on every user's machine, in the devel
and the install space alike); plain Python wins over numpy only below about 20 points.
numba comes from Debian and Ubuntu (`python3-numba`, installed by `make setup`), needs no
build step, and caches what it compiles (`__pycache__` beside the module, or the user's
cache folder where that is read-only). Its costs: importing it and loading the cached
kernels takes about 0.4-0.6 s, paid when a `where` rule is built (never mid-stream: a
kernel compiled at its first call held up `where_fusion`'s first frames for a quarter of
a second), about 10 s the first time they are compiled (`make setup` does it), and about
90 MB of memory. Without numba, or with `WHERE_KERNELS=numpy`, `where` runs its numpy
reference with the same results; `test/test_kernels.py` holds every kernel to it."""),
    Section(
        "where_fuse", "`where_fuse` end to end",
        """\
The offline command as a user runs it: `where_sim` writes the detections of
`config/scenarios/paper_crowd.yaml` (8 walkers, 60 s at 30 Hz), then `where_fuse` is timed
as a whole process for each method (interpreter start-up, reading and parsing the JSON
lines, fusing, writing); its run on an empty input gives its start-up alone, which *less
start-up* takes off (`where`'s includes loading its compiled kernels).""",
        (Step("bench/where_fuse_speed.py", ("--repeats", "3"),
              ("--duration", "2", "--repeats", "1", "--methods", "where", "distance")),),
        """\
Compare the *less start-up* rates with the core's *incl. conversion* rates above: the
difference is reading and writing JSON lines, which weighs most for the cheap rules."""),
    Section(
        "ros_latency", "`where_fusion` under load (real roscore)",
        """\
A driver publishes synthetic detections for each unit at 30 Hz (phases staggered) to a real
`where_fusion` (the WHERE rule and the global tracker), with a roscore of its own on a free
port, started afresh for every run; 4 units = the paper's layout with 8 people, 16 units =
a hall of two facing rows with 32 people, walking at 0.3-1 m/s, each named the same by its
units from frame to frame. The first 11 s are a warm-up, not measured (`where` learns from
every frame of its first 10 s, then from every third). *Node latency* is the node's own
figure in `/diagnostics` at the end of the measured 10 s: from the arrival of the newest
frame fused to the publish of `/where`, p50 and p99 over its last 300 fusions; *end to
end* is the newest capture stamp to `/where` received by the driver; *repeated stamps* the
share of `/where` not stamped later than the one before; CPU is the share of one core. The
*flood* rows add a process publishing the first unit's frame on its topic at 1 kHz, far
beyond `~max_rate` (120 Hz); its cost is the node's CPU with it less without, run in turn.

*Admission*: what a refused message costs in the node's receive thread, without a master
(the node's `take_message` on a fusion core whose unit is over its rate): decoding the
message as the typed subscriber did, then refusing it, against reading the stamp, frame
and sensor off the bytes as the raw subscriber does now.""",
        (Step("bench/ros_latency.py", ("--seconds", "10", "--repeats", "3", "--flood", "1000"),
              ("--seconds", "2", "--warm-up", "0", "--repeats", "1", "--units", "4")),
         Step("bench/admission_speed.py", ("--repeats", "5"),
              ("--messages", "200", "--repeats", "1"))),
        """\
Targets (issue 13, 16 units × 30 Hz × 20 people): ≤ 50 % of one core; frame → `/where` p99
≤ 10 ms; a 1 kHz flood ≤ 10 % of a core.
- `/where` comes once per set of new frames (README, "When /where comes"): at the units'
  30 Hz, whatever their number.
- What the node spends on a flood is mostly rospy's own work per message (reading the
  socket and framing it, in its connection thread) and the frames admitted within
  `~max_rate`, which are fused; a refused message itself is no longer decoded.
- At 16 units the node's p99 is in the frames `where` learns from (every third once warmed
  up) and those on which it solves its error model anew (every 90th): folding in the pairs
  of the frames since costs 2-4 ms. The offsets are solved after `/where` is out (the next
  frame is the first to use them either way); the error model is not, since the frame's own
  judging uses it (deferring it too was measured to cost a little accuracy).
- The node keeps its start-up objects out of the garbage collector (`gc.freeze`): a full
  pass over them took 75-110 ms every second or two, the old p99.
- The 16-unit figures are the first to suffer when the machine is busy: the node then
  competes with the driver (and the flood) for the 2 cores."""),
    Section(
        "psn_cpu", "`psn.launch` on the simulated paper PSN",
        """\
`psn.launch` with `config/scenarios/paper_crowd.yaml` (8 people, 4 depth-simulated units at
30 Hz, 320x240; the fusion node running the WHERE rule and the global tracker), with a
master of its own on a free port. Once every unit and `/where` publish, and a few seconds
more, the script measures over consecutive windows the CPU of every node (from /proc,
through the pid each node reports to the master), each unit's `detector` rate and, for each
`/where` received, the time since its capture stamp. The latency budget comes from the
nodes' own stage times in `/diagnostics` (`where_unit <id>` and `where_fusion: fusion`, each
over its last 300 frames or fusions, the units' the median over the units); the transport
is the fusion node's median arrival less stamp less the unit's stages. Other settings:
`--depth-size 640x480`, `--sim-mode detections` (the light detection-level units, no
images).""",
        (Step("bench/psn_cpu.py", ("--seconds", "10", "--repeats", "3"),
              ("--seconds", "2", "--repeats", "1")),),
        """\
- A unit that cannot keep its 30 Hz on this machine shows first in its detector rate.
- The default is 320x240, the Kinect v1's QVGA depth mode: the detector samples both
  resolutions on the same 80-column grid, so it finds the same people at either, and at
  320x240 a unit spends less on rendering (see the renderer's figures below), headroom for a
  fifth unit or a gesture node.
- A simulated unit takes each world frame as it comes, so the capture age is the world's
  message reaching the four units (which share the 2 cores with it); the set wait is how
  far apart the units' frames of one instant arrive. Target (issue 13): capture to
  `/where` p50 ≤ 20 ms, p99 ≤ 40 ms."""),
    Section(
        "depth", "Depth rendering and detection",
        """\
*Rendering*: `DepthRenderer` on 200 frames of `paper_crowd.yaml` seen by id1 (8 people, not
all in its view); *all in front*: the same 8 bodies moved onto a grid in front of the
sensor, all in view. *render* includes the Kinect noise model, *ideal* is the noiseless
image alone; `BodyPose.many` rebuilds the bodies from their joints, which a unit does for
every `/sim/people` message.

*Detection*: `HumanDetector.detect` on 200 rendered frames of random walkers in front of one
sensor at the paper's mounting (1 m high, level), the whole call (background model,
foreground points, floor grid, pieces, estimates, tracking, background update), BLAS pinned
to one thread: figures for one core. *CPU* is the process's CPU time per frame, less
disturbed by other processes than the wall time.""",
        (Step("bench/depth_render_speed.py", ("--repeats", "3"),
              ("--frames", "20", "--repeats", "1")),
         Step("bench/detector_speed.py", ("--repeats", "3"),
              ("--frames", "20", "--people", "2", "--repeats", "1"))),
        """\
Targets: rendering ≤ 10 ms at 640x480 with 8 people in view; detection ≤ 10 ms at 640x480
and ≤ 3 ms at 320x240 (8 walkers). The detector samples both resolutions on the same
working grid (step 8 at 640x480, 4 at 320x240), so its cost hardly depends on the
resolution: the fixed cost per frame and the people in view dominate. The renderer's cost at
320x240 is numpy's per-call overhead for each of the ~100 body parts in view."""),
    Section(
        "tracking", "Global tracking and gestures",
        """\
*Tracking*: the global tracker (`GlobalTracker.update`, run in `where_fusion`) on the fused
sets of the paper PSN with 20 walkers, one update per unit message (~120 a second); fewer
than 20 are fused at once, the others being in blind strips or hidden (the mean is
printed). *Gestures*: the gesture engine (`GestureEngine.update`, in `where_gestures`) with
20 people, all four built-in evaluators of `config/gestures/default.yaml`, 30 Hz, 3 s
windows, and converting a `/where` message to the engine's records.""",
        (Step("bench/tracking_speed.py", ("--repeats", "3"),
              ("--seconds", "3", "--people", "5", "--repeats", "1")),
         Step("bench/gestures_speed.py", ("--repeats", "3"),
              ("--seconds", "2", "--people", "5", "--repeats", "1"))),
        """\
Target: tracker + gestures ≤ 1 ms p99 per frame with 20 people. What `where_fusion` gains
per frame is the tracker's time; the gestures run in their own node on `/where`, so they add
nothing to the fusion's frame time. The gesture engine's cost is Python overhead per person
and evaluator: going lower would need evaluators that work on all people at once, which the
per-track plug-in interface does not allow. p99 and max are the first figures to move when
the machine is busy."""),
    Section(
        "oni", "OpenNI2 recordings",
        """\
`where_pkg.openni.oni_file.OniWriter` writing 300 random 640x480 frames to a temporary file, the
structural check (`read_oni_header`), and playback through libOpenNI2 (`open_oni`: open,
check, play, copy each frame out), the file in the page cache. Each run writes a new file,
so the write rate includes the temporary folder's disk.""",
        (Step("bench/oni_speed.py", ("--repeats", "3"),
              ("--frames", "10", "--size", "64", "48", "--repeats", "1")),),
        "The rate to compare with is a Kinect's 30 Hz."),
)

INTRO = """\
Speed of every part of where_pkg, from the fusion core to the whole simulated PSN. Each
figure is the median of several runs of its script (the count is in the script's output).
The machines are shared and noisy: compare ratios within one run rather than absolute
figures across days (the load average at the start and the end of the run is given below).

Accuracy is not measured here: `where_eval` measures it (scenario suites, calibration-error
sweeps, recorded data; results in [docs/results.md](results.md)), and the accuracy probes
`bench/depth_crowd.py`, `bench/unit_names.py`, `bench/self_calibration.py` and
`bench/playback_vs_live.py` are left out of `make bench`."""


def shown_command(script: str, args: Sequence[str]) -> str:
    """The command line as a reader re-runs it from the repository root."""
    return shlex.join(["tools/env.sh", "python3", script, *args])


def step_args(step: Step, quick: bool = False, repeats: int | None = None) -> list[str]:
    """The step's arguments (or its quick ones), with ``--repeats`` set when given."""
    args = list(step.quick if quick else step.args)
    if repeats is not None:
        if "--repeats" in args:
            args[args.index("--repeats") + 1] = str(repeats)
        else:
            args += ["--repeats", str(repeats)]
    return args


def run_step(step: Step, args: list[str], timeout: float = STEP_TIMEOUT_S,
             progress: Callable[[float], None] | None = None) -> Outcome:
    """Run one bench script in its own session; SIGINT it (its cleanup runs) on timeout.

    The ROS scripts start roscore or roslaunch: SIGINT lets their ``finally`` stop those,
    where a kill would leave a master behind.
    """
    start = time.monotonic()
    process = subprocess.Popen([sys.executable, os.path.join(ROOT, step.script), *args],
                               cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True, start_new_session=True,
                               preexec_fn=_interruptible)
    try:
        while True:
            left = timeout - (time.monotonic() - start)
            try:
                stdout, stderr = process.communicate(timeout=max(min(HEARTBEAT_S, left), 0.1))
                returncode = process.returncode
                break
            except subprocess.TimeoutExpired:
                if time.monotonic() - start >= timeout:
                    stdout, stderr = _interrupt(process)
                    stderr += f"\n(tools/bench.py: stopped after the {timeout:.0f} s timeout)"
                    returncode = None
                    break
                if progress:
                    progress(time.monotonic() - start)
    except KeyboardInterrupt:
        _interrupt(process)
        raise
    return Outcome(step, args, returncode, stdout, stderr, time.monotonic() - start)


def _interruptible() -> None:
    """In the script's process, before it starts: SIGINT back to its default. A job a
    non-interactive shell puts in the background inherits SIGINT ignored, and Python then
    never raises KeyboardInterrupt: the timeout's SIGINT would leave the script's roscore
    behind."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _interrupt(process: subprocess.Popen) -> tuple[str, str]:
    """SIGINT the script's process group, then SIGKILL it if it is still there after 30 s."""
    try:
        os.killpg(process.pid, signal.SIGINT)
        return process.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        return process.communicate()
    except ProcessLookupError:      # ended meanwhile
        return process.communicate()


def machine_lines() -> list[str]:
    """CPU, cores, RAM, OS, Python and numpy versions, commit: the page's machine block."""
    import numpy

    cpu = _first_field("/proc/cpuinfo", "model name", ":") or platform.processor() or "?"
    mem_kb = _first_field("/proc/meminfo", "MemTotal", ":")
    ram = f"{int(mem_kb.split()[0]) / 2 ** 20:.1f} GiB" if mem_kb else "?"
    os_name = _first_field("/etc/os-release", "PRETTY_NAME", "=") or platform.system()
    return [f"CPU: {cpu}, {os.cpu_count()} cores; RAM {ram}",
            f"OS: {os_name.strip(chr(34))}, kernel {platform.release()}",
            f"Python {platform.python_version()}, numpy {numpy.__version__}",
            f"commit: {git_commit()}"]


def _first_field(path: str, key: str, separator: str) -> str | None:
    """The value of the first ``key<separator>value`` line of a text file, if any."""
    try:
        with open(path) as handle:
            for line in handle:
                name, sep, value = line.partition(separator)
                if sep and name.strip() == key:
                    return value.strip()
    except OSError:
        return None
    return None


def git_commit() -> str:
    """The checkout's commit, marked when tracked files differ from it (read only)."""
    def git(*args: str) -> str:
        return subprocess.run(["git", "--no-optional-locks", *args], cwd=ROOT,
                              capture_output=True, text=True, check=True).stdout.strip()
    try:
        commit = git("rev-parse", "--short", "HEAD")
        changed = git("status", "--porcelain", "--untracked-files=no")
    except (OSError, subprocess.CalledProcessError):
        return "unknown (no git checkout)"
    return commit + (" with uncommitted changes" if changed else "")


def duration(seconds: float) -> str:
    minutes, rest = divmod(round(seconds), 60)
    return f"{minutes} min {rest} s" if minutes else f"{rest} s"


def render_page(sections: Sequence[Section], outcomes: dict[str, list[Outcome]],
                machine: Sequence[str], started: datetime.datetime, seconds: float,
                loads: tuple[str, str], invocation: str, quick: bool = False,
                kept: str = "") -> str:
    """The Markdown page: header, machine, then each section's text, commands and output,
    then ``kept`` (the hand-written part of the page it replaces, from KEPT_MARK on)."""
    lines = ["# Benchmarks", "",
             "<!-- Generated by tools/bench.py (make bench): edit the text there, not here. -->",
             "", INTRO, "",
             f"Generated by `{invocation}`; `make bench` runs `{shlex.join(MAKE_BENCH)}`.",
             "",
             *[f"- {line}" for line in machine],
             f"- date: {started.strftime('%Y-%m-%d %H:%M')} UTC; total time "
             f"{duration(seconds)}",
             f"- load average (1 min) at the start: {loads[0]}, at the end: {loads[1]}", ""]
    if quick:
        lines += ["**Quick settings (`--quick`)**: tiny runs that check the benchmarks work; "
                  "these are not figures to quote.", ""]
    failed = [s.title for s in sections if not all(o.ok for o in outcomes.get(s.name, []))]
    if failed:
        lines += [f"**Failed sections**: {', '.join(failed)} (see each).", ""]
    for section in sections:
        lines += [f"## {section.title}", "", section.about, ""]
        for outcome in outcomes.get(section.name, []):
            lines += [f"Command: `{outcome.command}` ({duration(outcome.seconds)})", ""]
            if outcome.ok:
                lines += [outcome.stdout.rstrip(), ""]
            else:
                status = ("stopped at the timeout" if outcome.returncode is None
                          else f"exit code {outcome.returncode}")
                tail = outcome.stderr.rstrip().splitlines()[-STDERR_LINES:]
                lines += [f"**Failed** ({status}); the last lines of its stderr:", "", "```",
                          *tail, "```", ""]
        if section.notes:
            lines += [section.notes, ""]
    if kept:
        lines += [kept.rstrip()]
    return "\n".join(lines).rstrip() + "\n"


def kept_part(path: str) -> str:
    """The hand-written part of the page at ``path`` (KEPT_MARK and after), "" if none."""
    try:
        with open(path, encoding="utf-8") as handle:
            page = handle.read()
    except FileNotFoundError:
        return ""
    at = page.find(KEPT_MARK)
    return page[at:] if at >= 0 else ""


def load_average() -> str:
    return f"{os.getloadavg()[0]:.2f}"


def main(argv: Sequence[str] | None = None) -> int:
    names = [s.name for s in SECTIONS]
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0],
        epilog=f"Sections, in order: {', '.join(names)}. A full run writes "
               f"{DEFAULT_OUT}; with --only or --quick the page goes to stdout unless --out "
               "is given (so a partial run does not replace the page).")
    parser.add_argument("--out", help=f"page to write (full run: {DEFAULT_OUT}; '-': stdout)")
    parser.add_argument("--only", nargs="+", metavar="NAME", choices=names,
                        help="run these sections only")
    parser.add_argument("--list", action="store_true",
                        help="list the sections and their commands, run nothing")
    parser.add_argument("--repeats", type=int, metavar="N",
                        help="runs per figure in every script (default: each section's own)")
    parser.add_argument("--quick", action="store_true",
                        help="tiny settings: checks that the scripts run, figures meaningless")
    parser.add_argument("--timeout", type=float, default=STEP_TIMEOUT_S, metavar="S",
                        help=f"seconds one script may take (default: {STEP_TIMEOUT_S:.0f})")
    args = parser.parse_args(argv)
    if args.repeats is not None and args.repeats < 1:
        parser.error(f"--repeats must be >= 1, got {args.repeats}")
    sections = [s for s in SECTIONS if not args.only or s.name in args.only]
    plan = [(s, step, step_args(step, args.quick, args.repeats))
            for s in sections for step in s.steps]
    if args.list:
        for section, step, step_argv in plan:
            print(f"{section.name:12s} {shown_command(step.script, step_argv)}")
        return 0
    out = args.out or ("-" if args.only or args.quick else os.path.join(ROOT, DEFAULT_OUT))

    started, clock = datetime.datetime.now(datetime.timezone.utc), time.monotonic()
    load_start = load_average()
    outcomes: dict[str, list[Outcome]] = {}
    for k, (section, step, step_argv) in enumerate(plan, 1):
        label = f"[{k}/{len(plan)}] {section.name}"
        print(f"{label}: {shown_command(step.script, step_argv)}", file=sys.stderr, flush=True)

        def progress(elapsed: float, label: str = label) -> None:
            print(f"{label}: running, {duration(elapsed)} (total "
                  f"{duration(time.monotonic() - clock)})", file=sys.stderr, flush=True)

        outcome = run_step(step, step_argv, args.timeout, progress)
        outcomes.setdefault(section.name, []).append(outcome)
        verdict = "done" if outcome.ok else "FAILED"
        print(f"{label}: {verdict} in {duration(outcome.seconds)} (total "
              f"{duration(time.monotonic() - clock)})", file=sys.stderr, flush=True)
        if not outcome.ok:
            print("\n".join(outcome.stderr.rstrip().splitlines()[-STDERR_LINES:]),
                  file=sys.stderr)
    total = time.monotonic() - clock
    invocation = shlex.join([*MAKE_BENCH, *(argv if argv is not None else sys.argv[1:])])
    kept = kept_part(out if out != "-" else os.path.join(ROOT, DEFAULT_OUT))
    page = render_page(sections, outcomes, machine_lines(), started, total,
                       (load_start, load_average()), invocation, args.quick, kept)
    if out == "-":
        sys.stdout.write(page)
    else:
        with open(out, "w") as handle:
            handle.write(page)
        shown = os.path.relpath(out, ROOT) if out.startswith(ROOT + os.sep) else out
        print(f"wrote {shown} in {duration(total)}", file=sys.stderr)
    return 0 if all(o.ok for runs in outcomes.values() for o in runs) else 1


if __name__ == "__main__":
    sys.exit(main())
