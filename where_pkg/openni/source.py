"""Depth frames through libOpenNI2: ``.oni`` recordings played frame by frame, and live devices.

The ``openni`` bindings (PyPI ``openni``, ctypes over libOpenNI2) are imported inside the
functions that need them, so ``where_pkg`` imports without them. What was learnt about
Debian's libOpenNI2 2.2 by experiment, and handled here (test/test_oni.py checks it):

- The bindings do not look in Debian's library folder: the library is initialised once per
  process from ``$OPENNI2_REDIST`` or ``/usr/lib/<multiarch>``, and then kept for the life of
  the process (the bindings shut it down at exit; unloading earlier is never needed).
- Playback is deterministic only in manual mode (``set_speed(-1)``: each read decodes one
  frame); seeking is broken (it deadlocks), so a looping source reopens the file at its end.
- With repeat off, a player that has reached the END record spins at 100 % CPU, and closing
  it then segfaults now and then (in 2 of 3 runs of 300 open-play-close cycles). Files play
  with repeat on (the player rewinds and waits for the next read instead), the source counts
  the frames itself, from the file's structure, and closes the file after the last one.
- On a truncated or inconsistent file the player plays what it can and then waits forever,
  or refuses the file with an empty message; files are therefore checked first
  (:func:`where_pkg.openni.oni_file.read_oni_header`), and every read waits with a timeout.
- The DummyDevice's thread outlives ``stop()``: unloading the library within ~33 ms of it
  segfaults. A device is closed :data:`STOP_SETTLE_S` after its stream stops, and sources left
  open are closed that way before the bindings' own exit handler unloads the library.

Every failure is an :class:`OpenNIError` whose message names the file, URI or folder.
"""
from __future__ import annotations

import atexit
import logging
import math
import os
import sysconfig
import threading
import time
import weakref
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from ..depth.camera import Intrinsics
from .oni_file import PIXEL_FORMAT_DEPTH_1_MM, PIXEL_FORMAT_NAMES, OniFormatError, read_oni_header

log = logging.getLogger(__name__)

#: The Debian packages that provide libOpenNI2 (-dev: the unversioned libOpenNI2.so it loads).
DEBIAN_PACKAGES = "libopenni2-0 libopenni2-dev"
LIBRARY_NAME = "libOpenNI2.so"
#: Kinect v1 field of view, degrees, for a device that does not report its own.
DEFAULT_FOV_DEG = (57.0, 43.0)
#: Pause between stopping a live stream and closing its device (see the DummyDevice note).
STOP_SETTLE_S = 0.1
#: How long a read waits for a frame before it gives up.
DEFAULT_TIMEOUT_S = 5.0


class OpenNIError(RuntimeError):
    """libOpenNI2 cannot give the frames asked for; the message says which file, URI or folder.

    A ``RuntimeError``, not a ``ValueError``: most causes are the machine (library, device,
    file contents), and a per-message ``except ValueError`` must never swallow them.
    """


@dataclass(frozen=True)
class DepthFrame:
    """One depth image as libOpenNI2 delivered it.

    ``index`` is the frame's position in the recording (0 first; it starts again when a looping
    source restarts, and ``loop`` counts the restarts) or, for a device, the number of frames
    read before it. ``depth`` is a copy, millimetres along the optical axis, 0 = no reading.
    """

    index: int
    timestamp_us: int
    depth: np.ndarray
    loop: int = 0

    @property
    def timestamp(self) -> float:
        """Capture time, seconds, on the recording's or the device's clock."""
        return self.timestamp_us / 1e6


def library_folder() -> str:
    """Where libOpenNI2 is loaded from: ``$OPENNI2_REDIST``, else Debian's multiarch folder."""
    folder = os.environ.get("OPENNI2_REDIST")
    if folder:
        return folder
    multiarch = sysconfig.get_config_var("MULTIARCH")
    return os.path.join("/usr/lib", multiarch) if multiarch else "/usr/lib"


_sources: "weakref.WeakSet[DepthSource]" = weakref.WeakSet()
_exit_hook_registered = False


def _close_all_sources() -> None:
    """At exit, before the bindings unload the library: close sources still open, safely."""
    for source in list(_sources):
        source.close()


def device_uris() -> list[str]:
    """The URIs of the devices libOpenNI2 finds (not the ``.oni`` files it has opened, which
    it lists too)."""
    openni2 = _openni2()
    try:
        uris = [u.decode("utf-8", "replace") for u in openni2.Device.enumerate_uris()]
    except openni2.OpenNIError as err:
        raise OpenNIError(f"cannot list OpenNI2 devices: {_library_message(err)}") from None
    return [u for u in uris if not os.path.isfile(u)]


def _openni2() -> Any:
    """The ``openni2`` bindings module, with libOpenNI2 initialised (once per process)."""
    global _exit_hook_registered
    try:
        from openni import openni2
    except ImportError as err:
        raise OpenNIError(f"the Python bindings for OpenNI2 are not installed ({err}); "
                          f"install PyPI's 'openni' for this interpreter") from None
    if not _exit_hook_registered:
        # atexit runs handlers last-registered first: this one runs before the bindings'
        # unload, which was registered when openni2 was first imported.
        atexit.register(_close_all_sources)
        _exit_hook_registered = True
    if openni2.is_initialized():
        return openni2
    folder = library_folder()
    library = os.path.join(folder, LIBRARY_NAME)
    if not os.path.isfile(library):
        origin = "$OPENNI2_REDIST" if os.environ.get("OPENNI2_REDIST") else "the default folder"
        raise OpenNIError(f"OpenNI2 library not found: no {LIBRARY_NAME} in {folder} ({origin}); "
                          f"install Debian's {DEBIAN_PACKAGES}, or set OPENNI2_REDIST to the "
                          f"folder that holds {LIBRARY_NAME}")
    try:
        openni2.initialize(folder)
    except Exception as err:  # the bindings raise bare Exceptions from ctypes and the library
        raise OpenNIError(f"cannot initialise OpenNI2 from {library}: {err}") from None
    log.debug("libOpenNI2 %s initialised from %s", openni2.get_version(), folder)
    return openni2


def _library_message(err: Exception) -> str:
    """The text of an error from the bindings (their message is bytes, often empty)."""
    args = getattr(err, "args", ())
    message = args[1] if len(args) > 1 else ""
    if isinstance(message, bytes):
        message = message.decode("utf-8", "replace")
    message = str(message).strip()
    return message or str(args[0] if args else err)


class DepthSource:
    """Depth frames from one ``.oni`` file or device; make one with :func:`open_oni` or
    :func:`open_device`.

    Attributes
    ----------
    uri
        The file path or the device URI.
    intrinsics
        The stream's pinhole model: its video mode's size and its field of view.
    fps
        The frame rate of the stream's video mode.
    n_frames
        Frames in the recording (``None`` for a device).

    After an error from :meth:`read` the source is closed.
    """

    intrinsics: Intrinsics
    fps: float

    def __init__(self, uri: str, is_file: bool, loop: bool = False,
                 fov_deg: Sequence[float] | None = None,
                 timeout_s: float = DEFAULT_TIMEOUT_S, start: bool = True):
        if not (isinstance(timeout_s, (int, float)) and timeout_s > 0):
            raise ValueError(f"timeout_s must be a positive number of seconds, got "
                             f"{timeout_s!r}")
        self.uri = uri
        self.is_file = is_file
        self.loop = loop
        self.timeout_s = float(timeout_s)
        self.n_frames: int | None = None
        self._fov_fallback = tuple(fov_deg) if fov_deg is not None else None
        self._device: Any = None
        self._stream: Any = None
        self._recorder: Any = None
        self._start_at_open = start     # else start() starts the stream (and a recording)
        self._read = 0          # frames read since the current open
        self._loops = 0
        self._ended = False
        # close() may come from another thread (a shutdown hook) while read() waits on the
        # stream: it waits for that read rather than destroy the stream under it.
        self._lock = threading.RLock()
        self._open()
        _sources.add(self)

    # -- opening and closing -------------------------------------------------------------

    def _open(self) -> None:
        openni2 = _openni2()
        if self.is_file:
            self.n_frames = _checked_header(self.uri).n_frames
        try:
            self._device = openni2.Device(os.fsencode(self.uri))
        except openni2.OpenNIError as err:
            raise self._open_error(err) from None
        try:
            if self.is_file:
                self._device.playback.set_speed(-1.0)       # manual: one frame per read
                self._device.playback.set_repeat_enabled(True)  # never reach EOF (see above)
            self._stream = self._device.create_depth_stream()
            if self._stream is None:
                raise OpenNIError(f"{self.uri}: has no depth stream")
            mode = self._stream.get_video_mode()
            self._check_mode(mode)
            self.fps = float(mode.fps)
            self.intrinsics = Intrinsics.from_fov(self._fov_deg(openni2.OpenNIError),
                                                  (mode.resolutionX, mode.resolutionY))
            if self._start_at_open:
                self._stream.start()
        except openni2.OpenNIError as err:
            self._release()
            raise OpenNIError(f"{self.uri}: {_library_message(err)}") from None
        except BaseException:
            self._release()
            raise
        self._read = 0

    def _open_error(self, err: Exception) -> OpenNIError:
        if self.is_file:
            return OpenNIError(f"{self.uri}: libOpenNI2 cannot play it: "
                               f"{_library_message(err)}")
        found = device_uris()
        return OpenNIError(f"cannot open OpenNI2 device {self.uri!r}: {_library_message(err)} "
                           f"(devices found: {found or 'none'})")

    def _check_mode(self, mode: Any) -> None:
        fmt = int(mode.pixelFormat)
        if fmt != PIXEL_FORMAT_DEPTH_1_MM:
            raise OpenNIError(f"{self.uri}: wrong pixel format: the depth stream is "
                              f"{PIXEL_FORMAT_NAMES.get(fmt, fmt)}, only DEPTH_1_MM "
                              f"(millimetres) is supported")
        if mode.resolutionX <= 0 or mode.resolutionY <= 0:
            raise OpenNIError(f"{self.uri}: the depth stream's frames are "
                              f"{mode.resolutionX}x{mode.resolutionY} (zero-size)")
        if mode.fps <= 0:
            raise OpenNIError(f"{self.uri}: the depth stream's frame rate is {mode.fps}")

    def _fov_deg(self, library_error: type) -> tuple[float, float]:
        # Ask rather than test is_property_supported: the file player answers False there
        # but returns the recorded field of view.
        try:
            fov = (math.degrees(self._stream.get_horizontal_fov()),
                   math.degrees(self._stream.get_vertical_fov()))
        except library_error:
            fov = (0.0, 0.0)
        if all(0 < a < 180 for a in fov):
            return fov
        fallback = self._fov_fallback or DEFAULT_FOV_DEG
        if self._fov_fallback is None:
            log.warning("%s reports no field of view; assuming %s degrees", self.uri, fallback)
        return fallback

    def start(self, record_to: str | os.PathLike | None = None) -> None:
        """Start the stream of a source opened with ``start=False``, first attaching
        libOpenNI2's recorder to it when ``record_to`` names a ``.oni``: every frame the
        stream delivers from its first on is written there with the device's timestamp
        (rebased to the first), until :meth:`stop_recording` or :meth:`close`. Several
        sources opened first and started in turn begin within a few milliseconds."""
        openni2 = _openni2()
        with self._lock:
            if self._stream is None or self._start_at_open:
                raise OpenNIError(f"{self.uri}: not a source waiting to start")
            if record_to is not None:
                try:
                    recorder = openni2.Recorder(os.fsencode(os.fspath(record_to)))
                    recorder.attach(self._stream)
                    recorder.start()
                except openni2.OpenNIError as err:
                    raise OpenNIError(f"{os.fspath(record_to)}: cannot record {self.uri} into "
                                      f"it: {_library_message(err)}") from None
                self._recorder = recorder
            try:
                self._stream.start()
            except openni2.OpenNIError as err:
                raise OpenNIError(f"{self.uri}: {_library_message(err)}") from None
            self._start_at_open = True      # a looping file's reopening starts at once

    def stop_recording(self) -> None:
        """Finish the recording :meth:`start` began, if any: the file is complete."""
        with self._lock:
            recorder, self._recorder = self._recorder, None
            if recorder is not None:
                # The recorder writes in a thread of its own: a frame just read may still be
                # on its way to the file, and a stop at once lost it at times.
                time.sleep(STOP_SETTLE_S)
                recorder.stop()
                recorder.close()

    def _release(self) -> None:
        """Stop and close the recording, the stream and the device, if open."""
        self.stop_recording()
        stream, device = self._stream, self._device
        self._stream = self._device = None
        if stream is not None:
            stream.stop()
            if not self.is_file:
                time.sleep(STOP_SETTLE_S)   # let a device thread notice the stop
            stream.close()
        if device is not None:
            device.close()

    def close(self) -> None:
        """Release the stream and the device; later reads return ``None``. Idempotent, and
        safe from another thread (it waits for a read in progress)."""
        with self._lock:
            self._ended = True
            self._release()

    def __enter__(self) -> "DepthSource":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __repr__(self) -> str:
        kind = f"{self.n_frames}-frame file" if self.is_file else "device"
        return f"DepthSource({self.uri!r}, {kind}, loop={self.loop})"

    # -- reading ---------------------------------------------------------------------------

    def read(self) -> DepthFrame | None:
        """The next frame; ``None`` once a non-looping file has ended or the source is closed.

        Raises
        ------
        OpenNIError
            When no frame arrives within ``timeout_s``, or a frame is not what the stream's
            video mode promised.
        """
        with self._lock:
            return self._read_locked()

    def _read_locked(self) -> DepthFrame | None:
        if self._stream is None:
            if self._ended or not (self.is_file and self.loop):
                return None
            self._loops += 1
            self._open()
        openni2 = _openni2()
        try:
            if openni2.wait_for_any_stream([self._stream], self.timeout_s) is None:
                raise OpenNIError(f"{self.uri}: no frame within {self.timeout_s:g} s "
                                  f"(after {self._read} frames)")
            frame = self._stream.read_frame()
            try:
                depth = self._copy_depth(frame)
                index = frame.frameIndex - 1 if self.is_file else self._read
                stamp = int(frame.timestamp)
            finally:
                frame.close()
        except openni2.OpenNIError as err:
            self.close()
            raise OpenNIError(f"{self.uri}: reading frame {self._read}: "
                              f"{_library_message(err)}") from None
        except OpenNIError:
            self.close()
            raise
        self._read += 1
        if self.is_file and self._read >= self.n_frames:
            self._release()     # the last frame: close; a looping source reopens on next read
            self._ended = not self.loop
        return DepthFrame(index, stamp, depth, self._loops)

    def _copy_depth(self, frame: Any) -> np.ndarray:
        width, height = frame.width, frame.height
        if width <= 0 or height <= 0:
            raise OpenNIError(f"{self.uri}: frame {self._read} is {width}x{height} (zero-size)")
        buffer = np.frombuffer(frame.get_buffer_as_uint16(), np.uint16)
        if buffer.size != width * height:
            raise OpenNIError(f"{self.uri}: frame {self._read} has {buffer.size} pixels, its "
                              f"size {width}x{height} needs {width * height}")
        # The buffer belongs to the frame and is freed with it.
        return buffer.reshape(height, width).copy()

    def frames(self):
        """Iterate :meth:`read` until it returns ``None`` (forever for a looping source)."""
        while (frame := self.read()) is not None:
            yield frame


def _checked_header(path: str):
    """The file's header after the structural check, as an :class:`OpenNIError` if it fails."""
    if not os.path.exists(path):
        raise OpenNIError(f"{path}: no such .oni file")
    try:
        return read_oni_header(path)
    except OniFormatError as err:
        raise OpenNIError(str(err)) from None
    except OSError as err:
        raise OpenNIError(f"{path}: cannot read: {err.strerror}") from None


def open_oni(path: str | os.PathLike, loop: bool = False,
             fov_deg: Sequence[float] | None = None,
             timeout_s: float = DEFAULT_TIMEOUT_S, start: bool = True) -> DepthSource:
    """Play a ``.oni`` recording's depth stream, every frame once, in order.

    Parameters
    ----------
    path
        The recording; checked by :func:`where_pkg.openni.oni_file.read_oni_header` before
        libOpenNI2 sees it.
    loop
        Start again after the last frame (by reopening the file: seeking is broken) instead of
        ending; :attr:`DepthFrame.loop` counts the restarts.
    fov_deg
        Horizontal and vertical field of view, degrees, used if the recording has none
        (default Kinect v1's, with a warning).
    timeout_s
        Longest wait for one frame before :meth:`DepthSource.read` raises.
    """
    return DepthSource(os.fspath(path), is_file=True, loop=loop, fov_deg=fov_deg,
                       timeout_s=timeout_s, start=start)


def open_device(uri: str | None = None, fov_deg: Sequence[float] | None = None,
                timeout_s: float = DEFAULT_TIMEOUT_S, start: bool = True) -> DepthSource:
    """Stream depth from a live OpenNI2 device.

    Parameters
    ----------
    uri
        The device's URI (as ``enumerate_uris`` lists them; ``"Dummy"`` is libOpenNI2's test
        device); ``None`` opens the first device found.
    fov_deg
        Horizontal and vertical field of view, degrees, used if the device reports none
        (default Kinect v1's, with a warning).
    timeout_s
        Longest wait for one frame before :meth:`DepthSource.read` raises.
    """
    if uri == "":
        raise OpenNIError("empty OpenNI2 device URI (None opens the first device found)")
    if uri is not None and os.path.isfile(uri):
        raise OpenNIError(f"{uri} is a file, not a device URI: play it with open_oni")
    if uri is None:
        found = device_uris()
        if not found:
            drivers = os.path.join(library_folder(), "OpenNI2", "Drivers")
            raise OpenNIError(f"no OpenNI2 device found: is a sensor connected, and is its "
                              f"driver in {drivers}?")
        uri = found[0]
    return DepthSource(uri, is_file=False, fov_deg=fov_deg, timeout_s=timeout_s, start=start)


#: Most frames of an empty-room recording a unit learns its background from (10 s at 30 Hz).
EMPTY_ROOM_MAX_FRAMES = 300


def empty_room_frames(path: str | os.PathLike, size: Sequence[int],
                      limit: int = EMPTY_ROOM_MAX_FRAMES) -> list[np.ndarray]:
    """The depth frames (uint16 mm) of a recording of the empty room, at most ``limit``,
    for a unit capturing at ``size`` (width, height); OpenNIError naming the file if it
    cannot be played, holds no frame, or is of another size."""
    with open_oni(path) as source:
        if tuple(source.intrinsics.size) != tuple(size):
            raise OpenNIError(f"{os.fspath(path)}: an empty room of "
                              f"{source.intrinsics.width}x{source.intrinsics.height}, but the "
                              f"unit captures {size[0]}x{size[1]}")
        return first_frames(source, limit, "of the empty room in it")


def first_frames(source: DepthSource, limit: int, what: str) -> list[np.ndarray]:
    """The depth images (each its own copy) of the next ``limit`` frames of ``source``, or
    as many as it has; OpenNIError naming the source and ``what`` was wanted if none."""
    frames = []
    while len(frames) < limit and (frame := source.read()) is not None:
        frames.append(frame.depth)
    if not frames:
        raise OpenNIError(f"{source.uri}: no frame {what}")
    return frames
