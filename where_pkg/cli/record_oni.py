"""``where_record_oni``: write uint16 depth frames (.npy stack or PNG files) to an OpenNI2 .oni."""
from __future__ import annotations

import argparse
import os
import sys
import time
from typing import Iterable, Iterator, Sequence

import numpy as np

from ..config import refused
from ..openni.oni_file import OniWriter

PROGRESS_EVERY_S = 2.0
PNG_SUFFIX = ".png"
#: PIL modes of a 16-bit grayscale PNG ("I" is how Pillow < 10 opens one).
_PNG_16BIT_MODES = ("I;16", "I;16B", "I;16L", "I")


class InputError(ValueError):
    """An input that holds no usable uint16 depth frames; the message names the file."""


def positive(text: str) -> float:
    """An argparse type: a finite number above 0."""
    value = float(text)
    if not (np.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text}")
    return value


def non_negative_int(text: str) -> int:
    """An argparse type: a whole number >= 0."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number >= 0, got {text}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be a whole number >= 0, got {text}")
    return value


def build_parser() -> argparse.ArgumentParser:
    """The command line of ``where_record_oni``."""
    parser = argparse.ArgumentParser(
        prog="where_record_oni",
        description="Write uint16 depth frames, millimetres (0 = no reading), into an OpenNI2 "
                    ".oni recording that libOpenNI2 plays (raw frames, codec NONE), e.g. to "
                    "feed a where_unit or a test without a sensor.",
        epilog="INPUT is a .npy file holding an (N, H, W) uint16 array, or a directory of "
               "16-bit grayscale PNG files, one frame each, taken in file-name order (other "
               "files are ignored); all frames must have the same size. Frame k is stamped "
               "k / FPS seconds. Exit status: 0 written, 2 bad input or unwritable output "
               "(then no output file is left).")
    parser.add_argument("input", metavar="INPUT", nargs="?",
                        help=".npy file or directory of PNG files (not with --scenario)")
    parser.add_argument("-o", "--output", required=True, metavar="OUT",
                        help="the .oni file to write (overwritten); with --scenario, the "
                             "folder to record into")
    parser.add_argument("--scenario", metavar="FILE",
                        help="record a simulated scene instead: every sensor of the scenario's "
                             "layout, rendered from its true pose for the scenario's duration, "
                             "into OUT/<sensor>.oni, with OUT/truth.jsonl (who is in view of "
                             "whom, per frame) and OUT/layout.yaml (the calibration, each "
                             "sensor playing its file: psn.launch source:=openni2 "
                             "config:=OUT/layout.yaml oni_dir:=OUT)")
    parser.add_argument("--device", action="append", default=[], metavar="ID=URI",
                        help="record a live OpenNI2 device instead, as sensor ID (repeat for "
                             "every unit of the PSN; all start together): its depth stream, "
                             "every frame with the device's timestamp, into OUT/<ID>.oni. "
                             "URI as libOpenNI2 lists it, or a .oni file played as a device "
                             "(re-recorded frame by frame). Until --duration, --frames or "
                             "Ctrl-C")
    parser.add_argument("--frames", type=non_negative_int, metavar="N",
                        help="--device: stop each device after N frames")
    parser.add_argument("--config", metavar="LAYOUT",
                        help="--device: the PSN's layout; OUT/layout.yaml is written from it "
                             "with the recorded sensors, each playing its file (psn.launch "
                             "source:=openni2 config:=OUT/layout.yaml oni_dir:=OUT)")
    parser.add_argument("--size", default="320x240", metavar="WxH",
                        help="--scenario: capture resolution (default: 320x240)")
    parser.add_argument("--duration", type=positive, metavar="S",
                        help="--scenario: seconds to record (default: the scenario's); "
                             "--device: seconds to record")
    parser.add_argument("--empty-frames", type=non_negative_int, default=30, metavar="N",
                        help="--scenario: frames of the empty room per sensor, into "
                             "OUT/<sensor>.empty.oni, named in OUT/layout.yaml as the "
                             "sensor's background_oni (the unit learns its background from "
                             "them); 0: none (default: 30)")
    parser.add_argument("--fps", type=positive, default=30.0,
                        help="frame rate, frames/s (default: 30)")
    parser.add_argument("--fov", type=float, nargs=2, default=(57.0, 43.0), metavar=("H", "V"),
                        help="horizontal and vertical field of view, degrees, stored for the "
                             "reader's intrinsics (default: Kinect v1, 57 43)")
    parser.add_argument("--max-depth", type=int, default=10000, metavar="MM",
                        help="the stream's declared maximum depth, mm (default: 10000)")
    parser.add_argument("--quiet", action="store_true", help="no progress or summary on stderr")
    return parser


def npy_frames(path: str) -> tuple[int, Iterator[np.ndarray]]:
    """The frames of an (N, H, W) uint16 ``.npy`` file, memory-mapped: (N, iterator)."""
    try:
        stack = np.load(path, mmap_mode="r", allow_pickle=False)
    except (OSError, ValueError) as err:
        raise InputError(f"{path}: not a readable .npy array ({err})") from None
    if stack.ndim != 3 or stack.dtype != np.uint16:
        raise InputError(f"{path}: expected an (N, H, W) uint16 array, got shape {stack.shape} "
                         f"dtype {stack.dtype}")
    return len(stack), (np.asarray(frame) for frame in stack)


def png_frames(folder: str) -> tuple[int, Iterator[np.ndarray]]:
    """The 16-bit grayscale PNG files of ``folder``, in name order: (count, iterator)."""
    names = sorted(n for n in os.listdir(folder) if n.lower().endswith(PNG_SUFFIX))
    return len(names), _same_size(os.path.join(folder, n) for n in names)


def _same_size(paths: Iterable[str]) -> Iterator[np.ndarray]:
    """The PNG files' pixels, each file checked to be the size of the first (named if not)."""
    size = None
    for path in paths:
        pixels = read_png(path)
        size = size or pixels.shape
        if pixels.shape != size:
            raise InputError(f"{path}: {pixels.shape[1]}x{pixels.shape[0]} pixels, the first "
                             f"frame has {size[1]}x{size[0]}")
        yield pixels


def read_png(path: str) -> np.ndarray:
    """One 16-bit grayscale PNG as an (H, W) uint16 array."""
    from PIL import Image, UnidentifiedImageError
    try:
        with Image.open(path) as image:
            mode = image.mode
            pixels = np.asarray(image)
    except (OSError, UnidentifiedImageError) as err:
        raise InputError(f"{path}: not a readable PNG ({err})") from None
    if mode not in _PNG_16BIT_MODES or pixels.ndim != 2:
        raise InputError(f"{path}: not a 16-bit grayscale PNG (PIL mode {mode}, shape "
                         f"{pixels.shape})")
    if pixels.size and (pixels.min() < 0 or pixels.max() > 0xFFFF):
        raise InputError(f"{path}: values outside 0..65535")
    return pixels.astype(np.uint16, copy=False)


def input_frames(path: str) -> tuple[int, Iterator[np.ndarray]]:
    """The frames of INPUT, a ``.npy`` file or a folder of PNG files: (count, iterator)."""
    if os.path.isdir(path):
        return png_frames(path)
    if not os.path.exists(path):
        raise InputError(f"{path}: no such file or directory")
    if path.lower().endswith(".npy"):
        return npy_frames(path)
    raise InputError(f"{path}: neither a .npy file nor a directory of PNG files")


def record(frames: Iterable[np.ndarray], output: str, fps: float = 30.0,
           fov_deg: Sequence[float] = (57.0, 43.0), max_depth_mm: int = 10000,
           total: int | None = None, quiet: bool = True) -> int:
    """Write ``frames`` (any iterator of (H, W) uint16 arrays) to ``output``; the frame count.

    The frame size is the first frame's. Progress goes to stderr every
    :data:`PROGRESS_EVERY_S` seconds when it is a terminal and ``quiet`` is false. On any
    error the partial output is removed and the error re-raised (``ValueError`` naming the
    frame for a bad frame).
    """
    iterator = iter(frames)
    first = next(iterator, None)
    if first is None:
        raise ValueError("no frames to record")
    if getattr(first, "ndim", None) != 2:
        raise ValueError(f"frame 0: expected an (H, W) uint16 array, got shape "
                         f"{getattr(first, 'shape', None)}")
    writer = OniWriter(output, first.shape[1], first.shape[0], fps, fov_deg, max_depth_mm)
    last_report = time.monotonic()
    try:
        with writer:
            writer.write(first)
            for frame in iterator:
                writer.write(frame)
                if not quiet and sys.stderr.isatty() \
                        and time.monotonic() - last_report > PROGRESS_EVERY_S:
                    last_report = time.monotonic()
                    print(f"where_record_oni: {writer.n_frames}/{total or '?'} frames ...",
                          file=sys.stderr)
    except BaseException:
        os.unlink(output)
        raise
    return writer.n_frames


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``where_record_oni``; 0 on success, 2 on bad input or an unwritable output."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not all(0 < a < 180 for a in args.fov):
        parser.error(f"--fov: angles must be in (0, 180) degrees, got {args.fov}")
    if not 0 < args.max_depth <= 0xFFFF:
        parser.error(f"--max-depth: must be in 1..65535 mm, got {args.max_depth}")
    if sum((args.input is not None, args.scenario is not None, bool(args.device))) != 1:
        parser.error("give INPUT (frames to write), --scenario FILE (a scene to record) or "
                     "--device ID=URI (devices to record), one of them")
    if not args.device and (args.frames is not None or args.config is not None):
        parser.error("--frames and --config go with --device")
    try:
        if args.device:
            return record_devices_main(args)
        if args.scenario is not None:
            return record_scenario_main(args, parser)
        return record_frames_main(args)
    except OSError as err:
        return refused("where_record_oni", f"{err.filename or args.output}: {err.strerror}")


def record_frames_main(args: argparse.Namespace) -> int:
    """INPUT: write the frames of a .npy file or a folder of PNG files to OUT."""
    started = time.monotonic()
    try:
        total, frames = input_frames(args.input)
        count = record(frames, args.output, args.fps, args.fov, args.max_depth, total,
                       args.quiet)
    except InputError as err:
        return refused("where_record_oni", err)
    except ValueError as err:   # no frames, or a frame the writer refused: say which input
        return refused("where_record_oni", f"{args.input}: {err}")
    if not args.quiet:
        size = os.path.getsize(args.output)
        print(f"where_record_oni: {count} frames of {args.input} to {args.output} "
              f"({size / 1e6:.1f} MB) in {time.monotonic() - started:.1f} s", file=sys.stderr)
    return 0


def record_scenario_main(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """``--scenario``: record every sensor of a simulated scene into the folder OUT."""
    from ..depth.recording import record_scenario
    from ..config import ConfigError
    from ..sim.single import load_named_scenario

    try:
        width, height = (int(v) for v in args.size.lower().split("x"))
        if width <= 0 or height <= 0:
            raise ValueError
    except ValueError:
        parser.error(f"--size: must be WIDTHxHEIGHT in pixels, e.g. 320x240, got {args.size!r}")
    started = time.monotonic()

    def progress(done: int, total: int) -> None:
        if not args.quiet:
            print(f"where_record_oni: {done}/{total} frames of every sensor", file=sys.stderr)

    try:
        scenario = load_named_scenario(args.scenario, "--scenario")
        if args.duration is not None:
            scenario = scenario.with_overrides(duration=args.duration)
        files = record_scenario(scenario, args.output, (width, height), progress,
                                args.empty_frames)
    except ConfigError as err:
        return refused("where_record_oni", err)
    if not args.quiet:
        print(f"where_record_oni: {scenario.n_frames} frames of "
              f"{len(scenario.layout.sensor_ids)} sensors "
              f"({width}x{height}) of {args.scenario} in {time.monotonic() - started:.1f} s: "
              f"{', '.join(files)}", file=sys.stderr)
    return 0


def record_devices_main(args: argparse.Namespace) -> int:
    """``--device``: record live devices (or .oni files played as devices) into OUT."""
    from ..config import ConfigError
    from ..openni.device_recorder import (parse_devices, record_devices, recording_layout,
                                          write_recorded_layout)
    from ..openni.source import OpenNIError

    started = time.monotonic()

    def progress(counts, seconds: float) -> None:
        if not args.quiet:
            print(f"where_record_oni: {seconds:.0f} s, frames "
                  + ", ".join(f"{sid} {n}" for sid, n in counts.items()), file=sys.stderr)

    try:
        devices = parse_devices(args.device)
        # A wrong id is refused before anything is recorded.
        layout = (None if args.config is None
                  else recording_layout(args.config, [sid for sid, _ in devices]))
        if not args.quiet:
            print(f"where_record_oni: recording {', '.join(sid for sid, _ in devices)} into "
                  f"{args.output} (Ctrl-C ends it)", file=sys.stderr)
        recorded = record_devices(devices, args.output, args.duration, args.frames, progress)
        written = [r.path for r in recorded]
        if layout is not None:
            written.append(write_recorded_layout(layout, args.config, recorded, args.output))
    except (ConfigError, OpenNIError) as err:
        return refused("where_record_oni", err)
    if not args.quiet:
        print("where_record_oni: "
              + ", ".join(f"{r.sensor} {r.frames} frames" for r in recorded)
              + f" in {time.monotonic() - started:.1f} s: {', '.join(written)}",
              file=sys.stderr)
    return 0
