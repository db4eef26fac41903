"""Recording a PSN's live OpenNI2 devices into ``.oni`` files that ``psn.launch
source:=openni2`` plays back: libOpenNI2's own recorder on each device's depth stream, every
frame the stream delivers, with its device's timestamp.

libOpenNI2's recorder counts each file's time from its first frame. The devices are all
opened first and then started (each with its recorder attached) on one signal, within a
few milliseconds, so their files share one clock: ``where_units`` plays them together
(``playback.shared_clock``), each frame at its recorded time. Frames are the devices' as
they came, none dropped or re-timed by this package.
"""
from __future__ import annotations

import multiprocessing
import os
import queue
import signal
import time
from dataclasses import dataclass
from typing import Callable, Mapping, Sequence

import yaml

from ..config import ConfigError
from .oni_file import read_oni_header
from .source import DepthSource, OpenNIError, open_device, open_oni


@dataclass(frozen=True)
class RecordedDevice:
    """One device's recording: its sensor id, the device (URI or file), the file written,
    and its frames."""

    sensor: str
    uri: str
    path: str
    frames: int


def parse_devices(texts: Sequence[str]) -> list[tuple[str, str]]:
    """``ID=URI`` arguments as (sensor id, URI) pairs; ConfigError naming the bad one (no
    ``=``, an empty side, an id given twice)."""
    out: list[tuple[str, str]] = []
    for text in texts:
        sid, sep, uri = text.partition("=")
        if not sep or not sid.strip() or not uri.strip():
            raise ConfigError(f"--device: expected ID=URI (a sensor id of the layout and an "
                              f"OpenNI2 device URI or .oni file), got {text!r}")
        if sid.strip() in dict(out):
            raise ConfigError(f"--device: sensor id {sid.strip()!r} given twice")
        out.append((sid.strip(), uri.strip()))
    return out


def open_recordable(uri: str) -> DepthSource:
    """A device by its URI, or a ``.oni`` file played as one (its frames re-recorded with
    their timestamps: a part of a recording cut out, and how the tests record without a
    sensor), opened but not started (DepthSource.start)."""
    return (open_oni(uri, start=False) if os.path.isfile(uri)
            else open_device(uri, start=False))


#: Seconds between progress calls, and the longest wait for a device to open.
PROGRESS_S = 2.0
OPEN_TIMEOUT_S = 30.0


def record_devices(devices: Sequence[tuple[str, str]], folder: str,
                   duration_s: float | None = None, frames: int | None = None,
                   progress: Callable[[Mapping[str, int], float], None] | None = None
                   ) -> list[RecordedDevice]:
    """Record every (sensor id, URI) device into ``folder``/<id>.oni, together, until
    ``duration_s`` seconds have passed, each has ``frames`` frames, or Ctrl-C (the files
    are then finished, not lost); a file played as a device also ends at its last frame.
    ``progress(frames per sensor, seconds)`` is called about every PROGRESS_S.

    Each device records in a process of its own: two libOpenNI2 recorders in one process
    corrupted each other's frames (a part of a frame from another, in 2 runs of 10). All
    open their device first, then start on one signal. OpenNIError naming the device if
    one cannot be opened or recorded; the files begun are then removed."""
    context = multiprocessing.get_context("spawn")   # a fresh libOpenNI2 in each
    paths = {sid: os.path.join(folder, f"{sid}.oni") for sid, _ in devices}
    counts = {sid: context.Value("l", 0) for sid, _ in devices}
    ready, go, stop = context.Queue(), context.Event(), context.Event()
    workers = [context.Process(target=_record_one, name=f"record {sid}", daemon=True,
                               args=(sid, uri, paths[sid], duration_s, frames, ready, go,
                                     stop, counts[sid]))
               for sid, uri in devices]
    started = False
    try:
        for worker in workers:
            worker.start()
        pending = {sid for sid, _ in devices}
        while pending:
            try:
                kind, sid, message = ready.get(timeout=OPEN_TIMEOUT_S)
            except queue.Empty:
                raise OpenNIError(f"no answer from {', '.join(sorted(pending))} within "
                                  f"{OPEN_TIMEOUT_S:g} s of opening") from None
            if kind == "error":
                raise OpenNIError(message)
            pending.discard(sid)
        os.makedirs(folder, exist_ok=True)
        go.set()
        started = True
        _wait(workers, counts, progress)
    except KeyboardInterrupt:
        pass            # the recordings end here and are finished below
    finally:
        stop.set()
        go.set()        # workers still waiting to start see the stop and close
        for worker in workers:
            worker.join(OPEN_TIMEOUT_S)
            if worker.is_alive():
                worker.terminate()
        if not started:
            for path in paths.values():
                if os.path.exists(path):
                    os.unlink(path)
    errors = []
    while not ready.empty():
        kind, sid, message = ready.get()
        if kind == "error":
            errors.append(message)
    if errors:
        raise OpenNIError("; ".join(errors))
    return [RecordedDevice(sid, uri, paths[sid], read_oni_header(paths[sid]).n_frames)
            for sid, uri in devices]


def _wait(workers, counts, progress) -> None:
    """Until every worker has ended: progress about every PROGRESS_S."""
    started = last = time.monotonic()
    while any(worker.is_alive() for worker in workers):
        for worker in workers:
            worker.join(0.1)
        now = time.monotonic()
        if progress is not None and now - last >= PROGRESS_S:
            last = now
            progress({sid: count.value for sid, count in counts.items()}, now - started)


def _record_one(sid, uri, path, duration_s, frames, ready, go, stop, count) -> None:
    """A worker: open the device, say so, start recording on ``go``, read until the end;
    ("error", sid, message) on the queue if it fails. Ctrl-C is the parent's to handle."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        source = open_recordable(uri)
    except OpenNIError as err:
        ready.put(("error", sid, f"{sid}: {err}"))
        return
    try:
        ready.put(("ready", sid, ""))
        go.wait()
        if stop.is_set():
            return
        source.start(record_to=path)
        # A file's stream delivers a frame per read: it is read at its frame rate, as a
        # device would deliver it (faster, libOpenNI2's recorder, starting and writing in a
        # thread of its own, lost frames).
        period = 1.0 / source.fps if source.is_file else 0.0
        begun = time.monotonic()
        while not stop.is_set() and (frames is None or count.value < frames):
            if duration_s is not None and time.monotonic() - begun >= duration_s:
                break
            if period:
                wait = begun + (count.value + 1) * period - time.monotonic()
                if wait > 0:
                    time.sleep(wait)
            if source.read() is None:
                break
            count.value += 1
    except OpenNIError as err:
        ready.put(("error", sid, f"{sid}: {err}"))
    finally:
        source.close()


def recording_layout(layout_path: str, sensor_ids: Sequence[str]) -> dict:
    """The layout at ``layout_path`` as its recordings of ``sensor_ids`` will play it: those
    sensors only, without their ``device`` and ``background_oni``; ConfigError naming an id
    it lacks. Checked before anything is recorded; written by :func:`write_recorded_layout`."""
    from ..layout import load_layout

    data = load_layout(layout_path).to_dict()
    unknown = [sid for sid in sensor_ids if sid not in data["sensors"]]
    if unknown:
        raise ConfigError(f"--device: no sensor {', '.join(map(repr, unknown))} in "
                          f"{layout_path} (it has {', '.join(data['sensors'])})")
    data["sensors"] = {sid: {k: v for k, v in data["sensors"][sid].items()
                             if k not in ("device", "background_oni")} for sid in sensor_ids}
    return data


def write_recorded_layout(layout: dict, source: str, recorded: Sequence[RecordedDevice],
                          folder: str) -> str:
    """``folder``/layout.yaml: ``layout`` (:func:`recording_layout` of ``source``) with each
    recorded sensor playing its file (``oni``)."""
    sensors = {item.sensor: {**layout["sensors"][item.sensor],
                             "oni": os.path.basename(item.path)} for item in recorded}
    out = os.path.join(folder, "layout.yaml")
    with open(out, "w", encoding="utf-8") as stream:
        stream.write(f"# {source}: its sensors recorded by where_record_oni --device, "
                     f"each playing its recording.\n")
        yaml.safe_dump({**layout, "sensors": sensors}, stream, sort_keys=False)
    return out


__all__ = ["OpenNIError", "RecordedDevice", "parse_devices", "record_devices",
           "recording_layout", "write_recorded_layout"]
