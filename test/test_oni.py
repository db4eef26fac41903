"""The .oni writer, the OpenNI2 depth sources and ``where_record_oni``, through the real libOpenNI2.

No mocks: every frame read here is decoded by Debian's libOpenNI2 (its OniFile driver for
files, its DummyDevice for a device). Calls that could hang or crash the interpreter in the
library (the DummyDevice at exit, files the structural check exists to stop) run in a child
interpreter with a timeout.
"""
import math
import os
import re
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest
import yaml

from conftest import ROOT
from where_pkg.depth.camera import Intrinsics
from where_pkg.openni.oni_file import (PIXEL_FORMAT_DEPTH_100_UM, PIXEL_FORMAT_GRAY16,
                                       OniFormatError, OniWriter, read_oni_header, write_oni)
from where_pkg.openni.playback import origins, shared_clock
from where_pkg.openni.source import OpenNIError, open_device, open_oni

SCRIPT = os.path.join(ROOT, "scripts", "where_record_oni")
CHILD_TIMEOUT_S = 30


def depth_frames(n, width, height, seed):
    """Random depth over the whole uint16 range, 0 and 65535 included: bit-exactness shows."""
    rng = np.random.default_rng(seed)
    frames = rng.integers(0, 65536, size=(n, height, width), dtype=np.uint16)
    frames[:, 0, 0], frames[:, 0, 1] = 0, 65535
    return frames


def child(code, env=None, timeout=CHILD_TIMEOUT_S):
    """Run ``code`` in a fresh interpreter that imports where_pkg from this checkout."""
    full_env = dict(os.environ, PYTHONPATH=ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""))
    full_env.update(env or {})
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                          text=True, env=full_env, timeout=timeout)


def child_error(path):
    """The OpenNIError message open_oni gives for ``path``, from a child interpreter."""
    out = child(f"""
        from where_pkg.openni.source import OpenNIError, open_oni
        try:
            open_oni({str(path)!r}).close()
            print("OPENED")
        except OpenNIError as err:
            print("ERROR", err)
        """)
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("ERROR "), out.stdout
    return out.stdout[len("ERROR "):]


@pytest.fixture(scope="module")
def small_oni(tmp_path_factory):
    path = tmp_path_factory.mktemp("oni") / "small.oni"
    frames = depth_frames(6, 320, 240, seed=1)
    write_oni(path, frames)
    return path, frames


# -- round trips through libOpenNI2 -------------------------------------------------------

@pytest.mark.parametrize("width, height", [(640, 480), (320, 240)])
def test_round_trip_is_bit_exact(tmp_path, width, height):
    frames = depth_frames(7, width, height, seed=width)
    stamps = [5, 40_000, 66_000, 100_001, 150_000, 151_000, 2_000_000]   # irregular on purpose
    path = tmp_path / "rt.oni"
    assert write_oni(path, frames, timestamps_us=stamps) == 7
    with open_oni(path) as source:
        assert source.n_frames == 7
        got = list(source.frames())
        assert source.read() is None and source.read() is None
    assert [f.index for f in got] == list(range(7))
    assert [f.timestamp_us for f in got] == stamps
    assert got[3].timestamp == pytest.approx(0.100001)
    for frame, expected in zip(got, frames):
        assert frame.depth.dtype == np.uint16 and frame.depth.shape == (height, width)
        np.testing.assert_array_equal(frame.depth, expected)


def test_frames_are_copies_that_outlive_the_source(small_oni):
    path, frames = small_oni
    with open_oni(path) as source:
        first = source.read()
    first.depth[0, 0] = 7   # writable, and owned by the frame
    np.testing.assert_array_equal(first.depth[1:], frames[0][1:])


def test_loop_reopens_and_plays_again(small_oni):
    path, frames = small_oni
    with open_oni(path, loop=True) as source:
        got = [source.read() for _ in range(15)]
    assert [f.index for f in got] == [0, 1, 2, 3, 4, 5] * 2 + [0, 1, 2]
    assert [f.loop for f in got] == [0] * 6 + [1] * 6 + [2] * 3
    assert [f.timestamp_us for f in got[6:12]] == [f.timestamp_us for f in got[:6]]
    for frame in got:
        np.testing.assert_array_equal(frame.depth, frames[frame.index])


def test_many_open_play_close_cycles(tmp_path):
    """Closing a player that has reached the file's END crashed now and then (repeat off):
    hundreds of cycles in one child interpreter must all play every frame, and exit cleanly."""
    path = tmp_path / "cycles.oni"
    write_oni(path, depth_frames(3, 32, 24, seed=2))
    out = child(f"""
        from where_pkg.openni.source import open_oni
        counts = set()
        for _ in range(300):
            with open_oni({str(path)!r}) as source:
                counts.add(sum(1 for _ in source.frames()))
        print(sorted(counts))
        """)
    assert out.returncode == 0, f"exit status {out.returncode} (-11 = segfault): {out.stderr}"
    assert out.stdout.strip() == "[3]"


def test_intrinsics_and_fps_read_back_as_written(tmp_path):
    path = tmp_path / "fov.oni"
    write_oni(path, depth_frames(2, 160, 120, seed=3), fps=25, fov_deg=(60.0, 45.0),
              max_depth_mm=8000)
    header = read_oni_header(path)
    assert (header.width, header.height, header.fps, header.n_frames) == (160, 120, 25, 2)
    assert header.fov_deg == pytest.approx((60.0, 45.0)) and header.max_depth_mm == 8000
    assert [header.first_timestamp_us, header.last_timestamp_us] == [0, 40_000]
    with open_oni(path) as source:
        assert source.fps == 25.0
        expected = Intrinsics.from_fov((60.0, 45.0), (160, 120))
        got = source.intrinsics
        assert (got.width, got.height, got.cx, got.cy) == (160, 120, 80.0, 60.0)
        # libOpenNI2 hands the field of view back as float32 radians.
        assert (got.fx, got.fy) == pytest.approx((expected.fx, expected.fy), rel=1e-6)


def test_default_timestamps_follow_fps(tmp_path):
    path = tmp_path / "fps.oni"
    write_oni(path, depth_frames(4, 32, 24, seed=4), fps=15)
    with open_oni(path) as source:
        assert [f.timestamp_us for f in source.frames()] == [0, 66_667, 133_333, 200_000]


def test_streaming_writer_matches_write_oni(tmp_path, small_oni):
    path, frames = small_oni
    streamed = tmp_path / "streamed.oni"
    with OniWriter(streamed, 320, 240) as writer:
        for k, frame in enumerate(frames):
            assert writer.write(frame) == k
    assert streamed.read_bytes() == path.read_bytes()


# -- the DummyDevice and device errors ------------------------------------------------------

DUMMY = """
    from where_pkg.openni.source import open_device
    source = open_device("Dummy")
    frames = [source.read() for _ in range(3)]
    print(source.intrinsics.size, source.fps,
          [(f.index, f.depth.shape, str(f.depth.dtype), int(f.depth.max())) for f in frames],
          frames[1].timestamp > frames[0].timestamp)
    {close}
    """


@pytest.mark.parametrize("close", ["source.close()", "pass  # left to the exit handler"])
def test_dummy_device_streams_and_exits_cleanly(close):
    out = child(DUMMY.format(close=close))
    assert out.returncode == 0, f"exit status {out.returncode} (-11 = segfault): {out.stderr}"
    assert out.stdout.strip() == ("(320, 240) 30.0 [(0, (240, 320), 'uint16', 2000), "
                                  "(1, (240, 320), 'uint16', 2000), "
                                  "(2, (240, 320), 'uint16', 2000)] True")


def test_close_from_another_thread_while_reading():
    """A shutdown hook closes the source while the main thread waits in read()."""
    out = child("""
        import threading
        from where_pkg.openni.source import open_device
        source = open_device("Dummy")
        closer = threading.Timer(0.2, source.close)
        closer.start()
        reads = 0
        while source.read() is not None:
            reads += 1
        closer.join()
        print(reads > 0, source.read())
        """)
    assert out.returncode == 0, f"exit status {out.returncode} (-11 = segfault): {out.stderr}"
    assert out.stdout.strip() == "True None"


def test_no_device_attached(small_oni):
    with open_oni(small_oni[0]):   # libOpenNI2 lists opened files as devices: not one
        with pytest.raises(OpenNIError, match="no OpenNI2 device found"):
            open_device()


def test_bad_uri():
    with pytest.raises(OpenNIError, match="cannot open OpenNI2 device 'no-such-sensor'"):
        open_device("no-such-sensor")


def test_device_uri_that_is_a_file(small_oni):
    with pytest.raises(OpenNIError, match="is a file, not a device URI"):
        open_device(str(small_oni[0]))


def test_library_not_found_names_folder_and_package(tmp_path):
    out = child("""
        from where_pkg.openni.source import OpenNIError, open_device
        try:
            open_device("Dummy")
        except OpenNIError as err:
            print(err)
        """, env={"OPENNI2_REDIST": str(tmp_path)})
    assert out.returncode == 0, out.stderr
    assert f"no libOpenNI2.so in {tmp_path}" in out.stdout
    assert "libopenni2-dev" in out.stdout and "OPENNI2_REDIST" in out.stdout


def test_core_imports_without_the_bindings(small_oni):
    out = child(f"""
        import sys
        sys.modules["openni"] = None   # as if PyPI's openni were not installed
        import where_pkg.openni.oni_file, where_pkg.openni.source
        from where_pkg.openni.source import OpenNIError, open_oni
        try:
            open_oni({str(small_oni[0])!r})
        except OpenNIError as err:
            print(err)
        """)
    assert out.returncode == 0, out.stderr
    assert "bindings for OpenNI2 are not installed" in out.stdout and "'openni'" in out.stdout


# -- bad files ------------------------------------------------------------------------------

def test_missing_file(tmp_path):
    with pytest.raises(OpenNIError, match="no such .oni file"):
        open_oni(tmp_path / "absent.oni")


def test_not_an_oni_file(tmp_path):
    path = tmp_path / "frames.npy"
    np.save(path, np.zeros((2, 3, 4), np.uint16))
    with pytest.raises(OpenNIError, match=re.escape(r"not an .oni file (magic b'\x93NUM'")):
        open_oni(path)


@pytest.mark.parametrize("cut, expected", [
    (10, "truncated: 10 bytes, shorter than the 24-byte file header"),
    (300, "truncated: the file ends"),                         # inside the property records
    (0.5, "runs past the end of the file"),                    # inside a frame's pixels
    (-28, "without an END record"),                            # at a record boundary
])
def test_truncated_file(tmp_path, small_oni, cut, expected):
    data = small_oni[0].read_bytes()
    path = tmp_path / "cut.oni"
    path.write_bytes(data[:int(len(data) * cut) if isinstance(cut, float) else cut])
    message = child_error(path)
    assert str(path) in message and expected in message


def test_unfinished_recording(tmp_path):
    """A writer that never closed: the header and frame count still say 'unknown', no END."""
    path = tmp_path / "unclosed.oni"
    writer = OniWriter(path, 32, 24)
    for frame in depth_frames(3, 32, 24, seed=5):
        writer.write(frame)
    writer._file.close()   # the process died before close()
    message = child_error(path)
    assert "without an END record" in message


def test_corrupt_record_header(tmp_path, small_oni):
    data = bytearray(small_oni[0].read_bytes())
    offset = data.index(b"NIR\0", 24 + 28)   # the second record's magic
    data[offset:offset + 4] = b"XXXX"
    path = tmp_path / "corrupt.oni"
    path.write_bytes(bytes(data))
    with pytest.raises(OniFormatError, match=rf"corrupt: bad record header .* \(at byte {offset} "):
        read_oni_header(path)


@pytest.mark.parametrize("pixel_format, name", [(PIXEL_FORMAT_DEPTH_100_UM, "DEPTH_100_UM"),
                                                (PIXEL_FORMAT_GRAY16, "GRAY16")])
def test_wrong_pixel_format(tmp_path, pixel_format, name):
    path = tmp_path / "format.oni"
    write_oni(path, depth_frames(2, 32, 24, seed=6), pixel_format=pixel_format)
    assert read_oni_header(path).pixel_format_name == name
    with pytest.raises(OpenNIError, match=f"wrong pixel format: the depth stream is {name}"):
        open_oni(path)


def test_openni2_recorder_file_is_refused_with_the_reason(tmp_path):
    """libOpenNI2's own Recorder (16zT codec, a real foreign writer) omits the cropping
    property, and its player then drops every frame: the check parses the file and says so."""
    path = tmp_path / "recorded.oni"
    out = child(f"""
        import time
        from openni import openni2
        from where_pkg.openni.source import library_folder
        openni2.initialize(library_folder())
        device = openni2.Device(b"Dummy")
        stream = device.create_depth_stream()
        recorder = openni2.Recorder({os.fsencode(path)!r})
        recorder.attach(stream)
        stream.start()
        recorder.start()
        time.sleep(0.5)
        recorder.stop()
        stream.stop()
        time.sleep(0.2)
        recorder.close()
        stream.close()
        device.close()
        time.sleep(0.2)
        """)
    assert out.returncode == 0, out.stderr
    with pytest.raises(OniFormatError, match="no valid 'xnCropping' property"):
        read_oni_header(path)


# -- writer validation ----------------------------------------------------------------------

@pytest.mark.parametrize("width, height", [(0, 240), (320, 0), (-1, 5)])
def test_writer_refuses_zero_size(tmp_path, width, height):
    with pytest.raises(ValueError, match="frame size must be positive"):
        OniWriter(tmp_path / "z.oni", width, height)
    assert not (tmp_path / "z.oni").exists()


@pytest.mark.parametrize("frame, shown", [
    (np.zeros((24, 32), np.float32), "shape (24, 32) dtype float32"),
    (np.zeros((24, 31), np.uint16), "shape (24, 31) dtype uint16"),
    (np.zeros((1, 24, 32), np.uint16), "shape (1, 24, 32) dtype uint16"),
    ([[0] * 32] * 24, "shape None dtype list"),
])
def test_writer_refuses_bad_frames_by_index(tmp_path, frame, shown):
    with OniWriter(tmp_path / "f.oni", 32, 24) as writer:
        writer.write(np.zeros((24, 32), np.uint16))
        with pytest.raises(ValueError, match=re.escape(
                f"frame 1: expected a (24, 32) uint16 array, got {shown}")):
            writer.write(frame)


def test_writer_refuses_bad_options_and_timestamps(tmp_path):
    for fps in (0, -30, math.nan):
        with pytest.raises(ValueError, match="fps must be a positive number"):
            OniWriter(tmp_path / "o.oni", 32, 24, fps=fps)
    with pytest.raises(ValueError, match="fov_deg"):
        OniWriter(tmp_path / "o.oni", 32, 24, fov_deg=(57.0, 190.0))
    with OniWriter(tmp_path / "o.oni", 32, 24) as writer:
        writer.write(np.zeros((24, 32), np.uint16), 1000)
        with pytest.raises(ValueError, match="frame 1: timestamp 1000 us is not after"):
            writer.write(np.zeros((24, 32), np.uint16), 1000)
    with pytest.raises(ValueError, match="writer is closed"):
        writer.write(np.zeros((24, 32), np.uint16))


def test_write_oni_leaves_no_file_on_error(tmp_path):
    path = tmp_path / "w.oni"
    with pytest.raises(ValueError, match="no frames to write"):
        write_oni(path, [])
    frames = [np.zeros((24, 32), np.uint16)] * 2 + [np.zeros((24, 32), np.int32)]
    with pytest.raises(ValueError, match="frame 2: .* dtype int32"):
        write_oni(path, frames)
    assert not path.exists()


# -- where_record_oni -------------------------------------------------------------------------

def run_cli(*args):
    env = dict(os.environ, PYTHONPATH=ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.run([sys.executable, SCRIPT, *map(str, args)], capture_output=True,
                          text=True, env=env, timeout=60)


def test_cli_help():
    out = run_cli("--help")
    assert out.returncode == 0, out.stderr
    for word in ("usage: where_record_oni", "INPUT", "--output", "--fps", "--fov", "PNG",
                 ".npy", "Exit status"):
        assert word in out.stdout


def test_cli_npy_input(tmp_path):
    frames = depth_frames(5, 64, 48, seed=7)
    np.save(tmp_path / "in.npy", frames)
    out = run_cli(tmp_path / "in.npy", "-o", tmp_path / "out.oni", "--fps", "15",
                  "--fov", "58.5", "45.6")
    assert out.returncode == 0, out.stderr
    assert "5 frames" in out.stderr
    with open_oni(tmp_path / "out.oni") as source:
        assert source.fps == 15.0
        assert source.intrinsics.fov == pytest.approx((58.5, 45.6))
        got = list(source.frames())
    assert [f.timestamp_us for f in got] == [0, 66_667, 133_333, 200_000, 266_667]
    np.testing.assert_array_equal(np.stack([f.depth for f in got]), frames)


def test_cli_png_input_in_name_order(tmp_path):
    from PIL import Image
    frames = depth_frames(3, 40, 30, seed=8)
    folder = tmp_path / "pngs"
    folder.mkdir()
    for name, k in [("b_002.png", 1), ("a_001.png", 0), ("c_003.png", 2)]:
        Image.fromarray(frames[k]).save(folder / name)
    (folder / "notes.txt").write_text("not a frame")
    out = run_cli(folder, "-o", tmp_path / "out.oni", "--quiet")
    assert out.returncode == 0, out.stderr
    assert out.stderr == ""
    with open_oni(tmp_path / "out.oni") as source:
        np.testing.assert_array_equal(np.stack([f.depth for f in source.frames()]), frames)


def test_cli_bad_inputs_exit_2(tmp_path):
    from PIL import Image
    np.save(tmp_path / "float.npy", np.zeros((2, 4, 4), np.float32))
    eight = tmp_path / "eight"
    eight.mkdir()
    Image.fromarray(np.zeros((4, 4), np.uint8)).save(eight / "f.png")
    mixed = tmp_path / "mixed"
    mixed.mkdir()
    Image.fromarray(np.zeros((4, 4), np.uint16)).save(mixed / "a.png")
    Image.fromarray(np.zeros((5, 4), np.uint16)).save(mixed / "b.png")
    (tmp_path / "empty").mkdir()
    (tmp_path / "frames.txt").write_text("1 2 3")
    cases = [
        (tmp_path / "absent.npy", "no such file or directory"),
        (tmp_path / "float.npy", "expected an (N, H, W) uint16 array, got shape (2, 4, 4) "
                                 "dtype float32"),
        (eight, f"{eight / 'f.png'}: not a 16-bit grayscale PNG (PIL mode L"),
        (mixed, f"{mixed / 'b.png'}: 4x5 pixels, the first frame has 4x4"),
        (tmp_path / "empty", "no frames to record"),
        (tmp_path / "frames.txt", "neither a .npy file nor a directory of PNG files"),
    ]
    output = tmp_path / "out.oni"
    for source, message in cases:
        out = run_cli(source, "-o", output)
        assert out.returncode == 2, (source, out.stderr)
        assert str(source) in out.stderr and message in out.stderr, out.stderr
        assert not output.exists(), source
    out = run_cli(tmp_path / "float.npy", "-o", output, "--fps", "0")
    assert out.returncode == 2 and "--fps: must be a positive number" in out.stderr


def test_cli_unwritable_output(tmp_path):
    np.save(tmp_path / "in.npy", depth_frames(1, 8, 6, seed=9))
    target = tmp_path / "no" / "dir" / "out.oni"
    out = run_cli(tmp_path / "in.npy", "-o", target)
    assert out.returncode == 2
    assert f"{target}: No such file or directory" in out.stderr


# -- where_record_oni --device: libOpenNI2's recorder on live streams ------------------------
# No sensor is attached here: a .oni file played as a device stands in for one, through the
# same libOpenNI2 stream and recorder a device uses.

def room_depth(n, width, height, seed):
    """Depth as a device gives it: a sloping floor and wall, a moving box, holes (0). The
    recorder libOpenNI2 writes with compresses; random values over the whole range (as
    depth_frames makes) do not survive it, a real image does."""
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:height, 0:width]
    frames = np.empty((n, height, width), dtype=np.uint16)
    for k in range(n):
        depth = 3000 + 8 * x + 15 * y + rng.integers(-6, 7, (height, width))
        left = (3 * k + 7 * seed) % (width - 20)
        depth[height // 4:, left:left + 15] = 1800 + 20 * k
        depth[rng.random((height, width)) < 0.03] = 0
        frames[k] = depth
    return frames


def played(path):
    """(depth frames, timestamps µs) of a recording, through libOpenNI2."""
    with open_oni(path) as source:
        frames = list(source.frames())
    return np.array([f.depth for f in frames]), [f.timestamp_us for f in frames]


def test_cli_records_devices_with_their_timestamps_and_a_layout(tmp_path):
    """Two units recorded together: each file holds the device's first N frames, pixel for
    pixel, their spacing in time kept, and the written layout plays them on one clock."""
    sources = {}
    for k, sid in enumerate(("left", "right")):
        sources[sid] = tmp_path / f"{sid}-device.oni"
        write_oni(sources[sid], room_depth(20, 80, 60, seed=k), fps=30.0,
                  timestamps_us=[1_000_000 * k + 33_333 * i for i in range(20)])
    layout = tmp_path / "psn.yaml"
    layout.write_text(textwrap.dedent("""\
        sensors:
          left: {position: [0, 0, 1], orientation: [0, 0, 0], image_size: [80, 60]}
          right: {position: [4, 0, 1], orientation: [0, 0, 180], image_size: [80, 60]}
          spare: {position: [2, 2, 1], orientation: [0, 0, -90]}
        """))
    out = tmp_path / "take"
    run = run_cli("--device", f"left={sources['left']}", "--device",
                  f"right={sources['right']}", "--frames", 12, "--config", layout, "-o", out)
    assert run.returncode == 0, run.stderr
    assert "left 12 frames, right 12 frames" in run.stderr
    headers = []
    for sid, source in sources.items():
        want_frames, want_stamps = played(source)
        got_frames, got_stamps = played(out / f"{sid}.oni")
        np.testing.assert_array_equal(got_frames, want_frames[:12])
        # The recorder counts each device's time from the first frame it recorded.
        assert got_stamps == [t - want_stamps[0] for t in want_stamps[:12]]
        headers.append(read_oni_header(out / f"{sid}.oni"))
    written = yaml.safe_load((out / "layout.yaml").read_text())
    assert {sid: entry["oni"] for sid, entry in written["sensors"].items()} == \
        {"left": "left.oni", "right": "right.oni"}
    # The devices' clocks were 1 s apart; recorded together, they play on one clock.
    assert shared_clock(headers)
    assert origins(headers) == [0.0, 0.0]


def test_cli_device_recording_ends_with_a_played_file(tmp_path, small_oni):
    small_oni, _ = small_oni
    run = run_cli("--device", f"id1={small_oni}", "--duration", 60, "-o", tmp_path / "take",
                  "--quiet")
    assert run.returncode == 0, run.stderr
    assert read_oni_header(tmp_path / "take" / "id1.oni").n_frames == \
        read_oni_header(small_oni).n_frames


def test_cli_device_errors_name_the_device_and_leave_nothing(tmp_path, small_oni):
    small_oni, _ = small_oni
    layout = tmp_path / "psn.yaml"
    layout.write_text("sensors:\n  id1: {position: [0, 0, 1], orientation: [0, 0, 0]}\n")
    cases = [
        (("--device", "id1=no-such-device"), "'no-such-device'"),
        (("--device", f"id1={small_oni}", "--device", "id2=no-such-device"), "no-such-device"),
        (("--device", f"id7={small_oni}", "--config", layout), "no sensor 'id7'"),
        (("--device", "id1"), "expected ID=URI"),
        (("--device", f"id1={small_oni}", "--device", f"id1={small_oni}"), "given twice"),
    ]
    for args, message in cases:
        out = tmp_path / "take"
        run = run_cli(*args, "--frames", 3, "-o", out)
        assert run.returncode == 2, (args, run.stderr)
        assert message in run.stderr, (args, run.stderr)
        assert not out.exists(), args
    run = run_cli("--device", f"id1={small_oni}", "--scenario", "paper_walk.yaml", "-o", out)
    assert run.returncode == 2 and "one of them" in run.stderr
    run = run_cli(small_oni, "--frames", 3, "-o", tmp_path / "x.oni")
    assert run.returncode == 2 and "go with --device" in run.stderr


def test_cli_device_recording_ends_on_ctrl_c_with_the_files_finished(tmp_path):
    source = tmp_path / "long.oni"
    write_oni(source, room_depth(300, 64, 48, seed=5), fps=30.0)   # 10 s at its rate
    env = dict(os.environ, PYTHONPATH=ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""))
    recording = subprocess.Popen(
        [sys.executable, SCRIPT, "--device", f"id1={source}", "-o", tmp_path / "take"],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 30
        while not (tmp_path / "take" / "id1.oni").exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        time.sleep(1.0)
        recording.send_signal(signal.SIGINT)
        _, err = recording.communicate(timeout=30)
    finally:
        if recording.poll() is None:
            recording.kill()
    assert recording.returncode == 0, err
    frames = read_oni_header(tmp_path / "take" / "id1.oni").n_frames
    assert 10 <= frames < 300, err
    assert f"id1 {frames} frames" in err
    got, _ = played(tmp_path / "take" / "id1.oni")
    np.testing.assert_array_equal(got, room_depth(300, 64, 48, seed=5)[:frames])
