"""OpenNI2 ``.oni`` depth recordings written in pure Python, and checked before OpenNI reads them.

No sensor is attached on the machines this project is tested on, and OpenNI2's own
``Recorder`` on its DummyDevice writes files its player refuses (no cropping property: every
frame is dropped), so test and simulated recordings are written here, record by record, in the
container layout libOpenNI2's OniFile driver plays (``Source/Drivers/OniFile`` of OpenNI2).
Pixels are stored raw (codec ``NONE``): 2 bytes a pixel, nothing to get wrong, fastest to write.

Reading pixels is left to libOpenNI2 (:mod:`where_pkg.openni.source`). What this module reads
itself is the structure (:func:`read_oni_header`), because libOpenNI2 does not report a bad
file usefully: a recording cut short plays up to the cut and then waits forever, and most
other damage makes it refuse the file with an empty error message. The check walks every
record header (never the pixels), so a bad file gets an error that says what is wrong, where.

All integers in the file are little-endian and packed.
"""
from __future__ import annotations

import itertools
import math
import numbers
import os
import struct
from dataclasses import dataclass, field
from typing import BinaryIO, Iterable, Sequence

import numpy as np

FILE_MAGIC = b"NI10"
#: The file format version libOpenNI2 2.2 writes and the newest it plays.
FILE_VERSION = (1, 0, 1, 0)
#: The oldest version its player accepts; before 1.0.1.0 record positions were 32-bit.
OLDEST_VERSION = (1, 0, 0, 4)
_FIRST_64BIT_VERSION = (1, 0, 1, 0)
RECORD_MAGIC = 0x0052494E  # "NIR\0"

# Record types (DataRecords.h).
NODE_ADDED_1_0_0_4 = 0x02
INT_PROPERTY = 0x03
REAL_PROPERTY = 0x04
STRING_PROPERTY = 0x05
GENERAL_PROPERTY = 0x06
NODE_REMOVED = 0x07
NODE_DATA_BEGIN = 0x08
NODE_STATE_READY = 0x09
NEW_DATA = 0x0A
END = 0x0B
NODE_ADDED_1_0_0_5 = 0x0C
NODE_ADDED = 0x0D
SEEK_TABLE = 0x0E
_NODE_ADDED_TYPES = (NODE_ADDED_1_0_0_4, NODE_ADDED_1_0_0_5, NODE_ADDED)
_PROPERTY_TYPES = (INT_PROPERTY, REAL_PROPERTY, STRING_PROPERTY, GENERAL_PROPERTY)

#: OpenNI 1 production node type of a depth generator.
NODE_TYPE_DEPTH = 2
_GENERATOR_NODE_TYPES = (2, 3, 4)  # depth, image, IR: the nodes that carry frames

# OniPixelFormat values a depth or IR node can declare (OniCEnums.h).
PIXEL_FORMAT_DEPTH_1_MM = 100
PIXEL_FORMAT_DEPTH_100_UM = 101
PIXEL_FORMAT_SHIFT_9_2 = 102
PIXEL_FORMAT_SHIFT_9_3 = 103
PIXEL_FORMAT_GRAY16 = 203
PIXEL_FORMAT_NAMES = {100: "DEPTH_1_MM", 101: "DEPTH_100_UM", 102: "SHIFT_9_2",
                      103: "SHIFT_9_3", 200: "RGB888", 201: "YUV422", 202: "GRAY8",
                      203: "GRAY16", 204: "JPEG", 205: "YUYV"}
_PIXEL_FORMATS_16BIT = (PIXEL_FORMAT_DEPTH_1_MM, PIXEL_FORMAT_DEPTH_100_UM,
                        PIXEL_FORMAT_SHIFT_9_2, PIXEL_FORMAT_SHIFT_9_3, PIXEL_FORMAT_GRAY16)
_XN_PIXEL_FORMAT_GRAY16 = 4          # OpenNI 1's XnPixelFormat for every 16-bit format
_XN_SUPPORTED_GRAY16 = 1 << 3        # its XnSupportedPixelFormats bit field

CODEC_NONE = b"NONE"
#: The largest frame libOpenNI2's player can buffer (PlayerNode::DATA_MAX_SIZE) ...
MAX_FRAME_BYTES = 1600 * 1200 * 3
#: ... after a frame record's fields at their largest (NewDataRecordHeader::MAX_SIZE).
_NEW_DATA_MAX_FIELDS = 28 + 81 + 8 + 4
_MAX_UINT32 = 2 ** 32 - 1
_MAX_UINT64 = 2 ** 64 - 1

_FILE_HEADER = struct.Struct("<4sBBHIQI")           # magic, version, max timestamp, max node id
_RECORD_HEADER = struct.Struct("<IIIIIQ")           # magic, type, node, fields size, payload, undo
_RECORD_HEADER_OLD32 = struct.Struct("<IIIIII")
_SEEK_ENTRY = struct.Struct("<QIQ")                 # timestamp, configuration id, position
_NODE_ID = 1                                        # OpenNI2's recorder numbers streams from 1
_NODE_NAME = "Depth"


class OniFormatError(ValueError):
    """A file that is not a playable ``.oni`` depth recording; the message names file and why."""


@dataclass(frozen=True)
class OniHeader:
    """What a ``.oni`` file says about its depth stream, from its records (not its pixels).

    ``n_frames`` counts the frame records actually present; ``declared_frames`` is what the
    stream's NODE_ADDED record announces (the player refuses frames numbered above it).
    """

    path: str
    version: tuple[int, int, int, int]
    width: int
    height: int
    fps: int
    pixel_format: int
    codec: str
    n_frames: int
    declared_frames: int
    first_timestamp_us: int
    last_timestamp_us: int
    fov_deg: tuple[float, float] | None
    max_depth_mm: int | None

    @property
    def pixel_format_name(self) -> str:
        """``DEPTH_1_MM`` and the like, or the number when OpenNI has no name for it."""
        return PIXEL_FORMAT_NAMES.get(self.pixel_format, str(self.pixel_format))


def _record(record_type: int, fields: bytes, payload_size: int = 0, undo: int = 0,
            node_id: int = _NODE_ID) -> bytes:
    """One record: its 28-byte header and its fields (a payload, if any, follows it)."""
    return _RECORD_HEADER.pack(RECORD_MAGIC, record_type, node_id,
                               _RECORD_HEADER.size + len(fields), payload_size, undo) + fields


def _string(text: str) -> bytes:
    """OpenNI's string field: u32 size including the terminating NUL, then the bytes."""
    data = text.encode("ascii") + b"\0"
    return struct.pack("<I", len(data)) + data


def _int_property(name: str, value: int) -> bytes:
    return _record(INT_PROPERTY, _string(name) + struct.pack("<IQ", 8, value))


def _general_property(name: str, data: bytes) -> bytes:
    return _record(GENERAL_PROPERTY, _string(name) + struct.pack("<I", len(data)) + data)


def _node_added(codec: bytes, n_frames: int, min_ts: int, max_ts: int, seek_pos: int) -> bytes:
    fields = (_string(_NODE_NAME) + struct.pack("<I", NODE_TYPE_DEPTH) + codec
              + struct.pack("<IQQQ", n_frames, min_ts, max_ts, seek_pos))
    return _record(NODE_ADDED, fields)


def _check_size(width: int, height: int) -> tuple[int, int]:
    if isinstance(width, bool) or isinstance(height, bool):
        raise ValueError(f"frame size must be integers, got {width!r}x{height!r}")
    try:
        w, h = int(width), int(height)
    except (TypeError, ValueError):
        raise ValueError(f"frame size must be integers, got {width!r}x{height!r}") from None
    if w != width or h != height:
        raise ValueError(f"frame size must be integers, got {width!r}x{height!r}")
    if w <= 0 or h <= 0:
        raise ValueError(f"frame size must be positive, got {w}x{h}")
    if w > 0xFFFF or h > 0xFFFF or 2 * w * h > MAX_FRAME_BYTES:
        raise ValueError(f"frame size {w}x{h} is too large for libOpenNI2's player "
                         f"(at most {MAX_FRAME_BYTES} bytes a frame)")
    return w, h


class OniWriter:
    """Writes 16-bit depth frames into a ``.oni`` file that libOpenNI2 plays, one at a time.

    The file is valid only once :meth:`close` has run (or the ``with`` block has ended, also
    through an exception: the frames written so far are kept); close rewrites the file header,
    the stream's NODE_ADDED and DATA_BEGIN records with the true frame count and timestamps,
    and appends the seek table and the END record, as OpenNI2's recorder does.

    Parameters
    ----------
    path
        The file to create (overwritten).
    width, height
        Frame size, pixels; every frame must have shape ``(height, width)``.
    fps
        The stream's frame rate. OpenNI stores it as a whole number in the video mode, so it
        is rounded there; default timestamps use the exact value.
    fov_deg
        Horizontal and vertical field of view, degrees (stored as radians, as OpenNI does):
        what a reader's intrinsics are computed from. Kinect v1 by default.
    max_depth_mm
        The stream's maximum value (``xnDeviceMaxDepth``), metadata for readers; pixel values
        are not checked against it.
    pixel_format
        The OniPixelFormat the stream declares: :data:`PIXEL_FORMAT_DEPTH_1_MM` (what
        :mod:`where_pkg.openni.source` reads) or another 16-bit format such as
        :data:`PIXEL_FORMAT_DEPTH_100_UM`.
    """

    def __init__(self, path: str | os.PathLike, width: int, height: int, fps: float = 30.0,
                 fov_deg: Sequence[float] = (57.0, 43.0), max_depth_mm: int = 10000,
                 pixel_format: int = PIXEL_FORMAT_DEPTH_1_MM):
        self.width, self.height = _check_size(width, height)
        if isinstance(fps, bool) or not (isinstance(fps, numbers.Real) and math.isfinite(fps)
                                         and fps > 0):
            raise ValueError(f"fps must be a positive number, got {fps!r}")
        if len(fov_deg) != 2 or not all(isinstance(a, numbers.Real) and 0 < a < 180
                                        for a in fov_deg):
            raise ValueError(f"fov_deg must be (horizontal, vertical) degrees in (0, 180), "
                             f"got {fov_deg!r}")
        if not (isinstance(max_depth_mm, numbers.Integral) and 0 < max_depth_mm <= 0xFFFF):
            raise ValueError(f"max_depth_mm must be an integer in 1..65535, got "
                             f"{max_depth_mm!r}")
        if pixel_format not in _PIXEL_FORMATS_16BIT:
            raise ValueError(f"pixel_format must be a 16-bit OniPixelFormat "
                             f"{list(_PIXEL_FORMATS_16BIT)}, got {pixel_format!r}")
        self.path = os.fspath(path)
        self.fps = float(fps)
        self.fov_deg = (float(fov_deg[0]), float(fov_deg[1]))
        self.max_depth_mm = int(max_depth_mm)
        self.pixel_format = pixel_format
        self.frame_bytes = 2 * self.width * self.height
        self.n_frames = 0
        self._timestamps: list[int] = []
        self._positions: list[int] = []
        self._file: BinaryIO | None = open(self.path, "wb")
        try:
            self._write_head()
        except BaseException:
            self._file.close()
            self._file = None
            raise

    @property
    def mode_fps(self) -> int:
        """The whole frame rate stored in the stream's video mode."""
        return max(1, round(self.fps))

    def _write_head(self) -> None:
        f = self._file
        # Until close rewrites it, the header says "any timestamp", as OpenNI's recorder does.
        f.write(_FILE_HEADER.pack(FILE_MAGIC, *FILE_VERSION, _MAX_UINT64, _NODE_ID))
        self._node_added_pos = f.tell()
        f.write(_node_added(CODEC_NONE, _MAX_UINT32, 0, _MAX_UINT64, 0))
        mode = struct.pack("<III", self.width, self.height, self.mode_fps)
        fov = struct.pack("<dd", *(math.radians(a) for a in self.fov_deg))
        # Cropping off; the player drops every frame of a stream without this property.
        cropping = struct.pack("<iHHHH", 0, 0, 0, self.width, self.height)
        # The order is OpenNI2's recorder's: the output mode before the pixel formats, which
        # the player applies on top of it.
        f.write(b"".join([
            _int_property("oniRequiredFrameSize", self.frame_bytes),
            _int_property("xnIsGenerating", 1),
            _int_property("xnDeviceMaxDepth", self.max_depth_mm),
            _int_property("xnSupportedMapOutputModesCount", 1),
            _general_property("xnSupportedMapOutputModes", mode),
            _general_property("xnMapOutputMode", mode),
            _general_property("xnSupportedPixelFormats", struct.pack("<I", _XN_SUPPORTED_GRAY16)),
            _int_property("xnPixelFormat", _XN_PIXEL_FORMAT_GRAY16),
            _int_property("oniPixelFormat", self.pixel_format),
            _general_property("xnFOV", fov),
            _int_property("Cropping", 1),
            _general_property("xnCropping", cropping),
            _int_property("Mirror", 1),
            _int_property("xnMirror", 0),
            _record(NODE_STATE_READY, b""),
        ]))
        self._data_begin_pos = f.tell()
        f.write(_record(NODE_DATA_BEGIN, struct.pack("<IQ", _MAX_UINT32, _MAX_UINT64)))

    def write(self, depth: np.ndarray, timestamp_us: int | None = None) -> int:
        """Append one frame; returns its index (0 for the first).

        Parameters
        ----------
        depth
            ``(height, width)`` uint16 array, millimetres for a DEPTH_1_MM stream, 0 = none.
        timestamp_us
            Capture time, microseconds, greater than the previous frame's; by default
            ``index * 1e6 / fps`` (the first frame at 0, as OpenNI's recorder does).
        """
        if self._file is None:
            raise ValueError(f"{self.path}: writer is closed")
        index = self.n_frames
        if not isinstance(depth, np.ndarray) or depth.dtype != np.uint16 or depth.ndim != 2 \
                or depth.shape != (self.height, self.width):
            shape = getattr(depth, "shape", None)
            dtype = getattr(depth, "dtype", type(depth).__name__)
            raise ValueError(f"frame {index}: expected a ({self.height}, {self.width}) uint16 "
                             f"array, got shape {shape} dtype {dtype}")
        if timestamp_us is None:
            timestamp_us = round(index * 1e6 / self.fps)
        elif isinstance(timestamp_us, bool) or not isinstance(timestamp_us, numbers.Integral):
            raise ValueError(f"frame {index}: timestamp_us must be an integer, got "
                             f"{timestamp_us!r}")
        timestamp_us = int(timestamp_us)
        if not 0 <= timestamp_us < _MAX_UINT64:
            raise ValueError(f"frame {index}: timestamp_us {timestamp_us} out of range")
        if self._timestamps and timestamp_us <= self._timestamps[-1]:
            raise ValueError(f"frame {index}: timestamp {timestamp_us} us is not after the "
                             f"previous frame's {self._timestamps[-1]} us")
        f = self._file
        position = f.tell()
        undo = self._positions[-1] if self._positions else 0
        f.write(_record(NEW_DATA, struct.pack("<QI", timestamp_us, index + 1),
                        payload_size=self.frame_bytes, undo=undo))
        f.write(memoryview(np.ascontiguousarray(depth, dtype="<u2")))
        self._positions.append(position)
        self._timestamps.append(timestamp_us)
        self.n_frames += 1
        return index

    def close(self) -> None:
        """Finish the file (seek table, END, true counts in the header records). Idempotent."""
        f = self._file
        if f is None:
            return
        self._file = None
        try:
            n = self.n_frames
            first = self._timestamps[0] if n else 0
            last = self._timestamps[-1] if n else 0
            f.write(_record(NODE_REMOVED, b"", undo=self._node_added_pos))
            seek_pos = f.tell()
            table = [_SEEK_ENTRY.pack(0, 0, 0)]
            table += [_SEEK_ENTRY.pack(ts, 0, pos)
                      for ts, pos in zip(self._timestamps, self._positions)]
            f.write(_record(SEEK_TABLE, b"", payload_size=len(table) * _SEEK_ENTRY.size))
            f.write(b"".join(table))
            f.write(_record(END, b"", node_id=0))
            f.seek(0)
            f.write(_FILE_HEADER.pack(FILE_MAGIC, *FILE_VERSION, last, _NODE_ID))
            f.seek(self._node_added_pos)
            # The player reads the frame count (and finds the seek table) here.
            f.write(_node_added(CODEC_NONE, n, first, last, seek_pos))
            f.seek(self._data_begin_pos)
            f.write(_record(NODE_DATA_BEGIN, struct.pack("<IQ", n, last)))
        finally:
            f.close()

    def __enter__(self) -> "OniWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def write_oni(path: str | os.PathLike, frames: Iterable[np.ndarray],
              timestamps_us: Iterable[int] | None = None, fps: float = 30.0,
              fov_deg: Sequence[float] = (57.0, 43.0), max_depth_mm: int = 10000,
              pixel_format: int = PIXEL_FORMAT_DEPTH_1_MM) -> int:
    """Write ``frames`` (an (N, H, W) uint16 array or an iterable of (H, W) ones) to ``path``.

    The size comes from the first frame. ``timestamps_us`` (one per frame) defaults to
    ``index * 1e6 / fps``. Returns the number of frames written; raises ``ValueError`` for no
    frames (libOpenNI2 cannot play an empty recording) or a bad frame, and then leaves no file.
    """
    iterator = iter(frames)
    stamps = iter(timestamps_us) if timestamps_us is not None else None
    first = next(iterator, None)
    if first is None:
        raise ValueError(f"{os.fspath(path)}: no frames to write")
    shape = getattr(first, "shape", ())
    if len(shape) != 2:
        raise ValueError(f"frame 0: expected a 2-D uint16 array, got shape {shape or None} "
                         f"dtype {getattr(first, 'dtype', type(first).__name__)}")
    writer = OniWriter(path, shape[1], shape[0], fps, fov_deg, max_depth_mm, pixel_format)
    try:
        with writer:
            for frame in itertools.chain([first], iterator):
                stamp = None
                if stamps is not None:
                    stamp = next(stamps, None)
                    if stamp is None:
                        raise ValueError(f"frame {writer.n_frames}: no timestamp for it "
                                         f"(fewer timestamps than frames)")
                writer.write(frame, stamp)
    except BaseException:
        os.unlink(writer.path)
        raise
    return writer.n_frames


class _Reader:
    """Positioned reads of one file, each failing with the file name and the offset."""

    def __init__(self, path: str, f: BinaryIO, size: int):
        self.path, self.f, self.size = path, f, size

    def error(self, offset: int, what: str) -> OniFormatError:
        return OniFormatError(f"{self.path}: {what} (at byte {offset} of {self.size})")

    def read(self, offset: int, n: int, what: str) -> bytes:
        if offset + n > self.size:
            raise self.error(offset, f"truncated: the file ends {self.size - offset} bytes "
                                     f"into a {n}-byte {what}")
        self.f.seek(offset)
        return self.f.read(n)


def _unpack_string(fields: bytes, at: int) -> tuple[str, int]:
    (n,) = struct.unpack_from("<I", fields, at)
    raw = fields[at + 4: at + 4 + n]
    if len(raw) != n:
        raise ValueError("a string runs past the end of its record")
    return raw.split(b"\0", 1)[0].decode("latin-1"), at + 4 + n


@dataclass
class _Node:
    """What the check learns about one generator node while walking the records."""

    node_type: int
    codec: bytes
    declared_frames: int
    seek_table_pos: int
    properties: dict[str, bytes] = field(default_factory=dict)
    frames: int = 0
    first_ts: int = -1
    last_ts: int = -1
    frame_payloads: set[int] = field(default_factory=set)


def read_oni_header(path: str | os.PathLike) -> OniHeader:
    """Check that ``path`` is a complete ``.oni`` file with a depth stream; describe the stream.

    Walks every record header from the file header to the END record (reading fields, never
    pixels), so it finds what would make libOpenNI2 hang or refuse the file without a reason:
    wrong magic, an unsupported version, a file cut short anywhere (no END record), broken
    record headers, frames numbered past the declared count or stamped past the header's
    maximum, a seek table that does not fit, raw frames of the wrong size, a depth stream
    without the video mode or cropping properties the player needs, or no depth frames.

    Raises
    ------
    OniFormatError
        Naming the file, what is wrong and where (byte offset).
    OSError
        If the file cannot be opened.
    """
    path = os.fspath(path)
    with open(path, "rb") as f:
        size = os.fstat(f.fileno()).st_size
        reader = _Reader(path, f, size)
        head = f.read(_FILE_HEADER.size)
        if head[:4] != FILE_MAGIC:
            raise OniFormatError(f"{path}: not an .oni file (magic {head[:4]!r}, expected "
                                 f"{FILE_MAGIC!r})")
        if len(head) < _FILE_HEADER.size:
            raise reader.error(0, f"truncated: {size} bytes, shorter than the "
                                  f"{_FILE_HEADER.size}-byte file header")
        _, major, minor, maint, build, max_ts, max_node = _FILE_HEADER.unpack(head)
        version = (major, minor, maint, build)
        if not OLDEST_VERSION <= version <= FILE_VERSION:
            raise reader.error(4, "unsupported .oni version {} (libOpenNI2 plays {} to {})".format(
                *(".".join(map(str, v)) for v in (version, OLDEST_VERSION, FILE_VERSION))))
        walk = _RecordWalk(reader, version < _FIRST_64BIT_VERSION, max_ts, max_node)
        walk.run(_FILE_HEADER.size)
    return _depth_header(reader, walk.nodes, version)


class _RecordWalk:
    """One pass over the records, from the file header to END, checking as libOpenNI2 reads."""

    def __init__(self, reader: _Reader, old32: bool, max_ts: int, max_node: int):
        self.reader = reader
        self.old32 = old32
        self.header = _RECORD_HEADER_OLD32 if old32 else _RECORD_HEADER
        self.seek_entry_size = 16 if old32 else _SEEK_ENTRY.size     # u32 positions before
        self.max_ts = max_ts
        self.max_node = max_node
        self.nodes: dict[int, _Node] = {}
        self.seek_tables: dict[int, tuple[int, int]] = {}   # position: (node id, payload size)

    def run(self, pos: int) -> None:
        reader, header = self.reader, self.header
        while True:
            if pos == reader.size:
                raise reader.error(pos, "truncated: the file ends without an END record (cut "
                                        "at a record boundary, or a recording never closed)")
            raw = reader.read(pos, header.size, "record header")
            magic, rtype, node_id, fields_size, payload_size, _undo = header.unpack(raw)
            if magic != RECORD_MAGIC or fields_size < header.size:
                raise reader.error(pos, f"corrupt: bad record header (magic {magic:#010x}, "
                                        f"fields size {fields_size})")
            if rtype == END:
                break
            if pos + fields_size + payload_size > reader.size:
                raise reader.error(pos, f"truncated: a {fields_size + payload_size}-byte record "
                                        f"(type {rtype:#04x}) runs past the end of the file")
            if node_id > self.max_node:
                raise reader.error(pos, f"corrupt: node id {node_id} above the header's "
                                        f"maximum {self.max_node}")
            fields = reader.read(pos + header.size, fields_size - header.size, "record")
            try:
                self.take(pos, rtype, node_id, fields, payload_size)
            except (struct.error, ValueError) as err:
                raise reader.error(pos, f"corrupt record of type {rtype:#04x}: {err}") from None
            pos += fields_size + payload_size
        for node_id, node in self.nodes.items():
            self.check_seek_table(node_id, node)

    def take(self, pos: int, rtype: int, node_id: int, fields: bytes, payload_size: int) -> None:
        """Learn from one record (its fields, without the payload)."""
        if rtype in _NODE_ADDED_TYPES:
            _name, at = _unpack_string(fields, 0)
            node_type, codec = struct.unpack_from("<I4s", fields, at)
            declared, seek_pos = _MAX_UINT32, 0   # 1.0.0.4 files say it in DATA_BEGIN
            if rtype != NODE_ADDED_1_0_0_4:
                declared = struct.unpack_from("<I", fields, at + 8)[0]
            if rtype == NODE_ADDED:
                seek_pos = struct.unpack_from("<I" if self.old32 else "<Q", fields, at + 28)[0]
            if node_type in _GENERATOR_NODE_TYPES:
                self.nodes[node_id] = _Node(node_type, codec, declared, seek_pos)
            return
        if rtype == SEEK_TABLE:
            self.seek_tables[pos] = (node_id, payload_size)
        node = self.nodes.get(node_id)
        if node is None:
            return
        if rtype in _PROPERTY_TYPES:
            name, at = _unpack_string(fields, 0)
            (n,) = struct.unpack_from("<I", fields, at)
            data = fields[at + 4: at + 4 + n]
            if len(data) != n:
                raise ValueError(f"property {name!r} runs past the end of its record")
            node.properties[name] = data
        elif rtype == NEW_DATA:
            timestamp, frame_id = struct.unpack_from("<QI", fields)
            if frame_id > node.declared_frames:
                raise ValueError(f"frame number {frame_id} beyond the {node.declared_frames} "
                                 f"frames the stream declares")
            if timestamp > self.max_ts:
                raise ValueError(f"frame timestamp {timestamp} us beyond the file's maximum "
                                 f"{self.max_ts} us")
            if len(fields) + self.header.size + payload_size > _NEW_DATA_MAX_FIELDS \
                    + MAX_FRAME_BYTES:
                raise ValueError(f"a {payload_size}-byte frame, larger than libOpenNI2's "
                                 f"player can buffer")
            node.frames += 1
            if node.first_ts < 0:
                node.first_ts = timestamp
            node.last_ts = timestamp
            node.frame_payloads.add(payload_size)

    def check_seek_table(self, node_id: int, node: _Node) -> None:
        """The player reads the seek table NODE_ADDED points to, and fails if it does not fit."""
        if node.declared_frames == 0 or node.seek_table_pos == 0:
            return
        table = self.seek_tables.get(node.seek_table_pos)
        expected = (node.declared_frames + 1) * self.seek_entry_size
        if table != (node_id, expected):
            raise self.reader.error(node.seek_table_pos, f"corrupt: no {expected}-byte seek "
                                                         f"table of node {node_id} here, where "
                                                         f"its NODE_ADDED record points")


def _depth_header(reader: _Reader, nodes: dict[int, _Node],
                  version: tuple[int, int, int, int]) -> OniHeader:
    """The first depth node's description, after checking it can be played."""
    depth = [n for n in nodes.values() if n.node_type == NODE_TYPE_DEPTH]
    if not depth:
        raise OniFormatError(f"{reader.path}: no depth stream in this .oni file")
    node = depth[0]
    props = node.properties

    def need(name: str, size: int, why: str) -> bytes:
        data = props.get(name)
        if data is None or len(data) != size:
            raise OniFormatError(f"{reader.path}: the depth stream has no valid {name!r} "
                                 f"property ({why})")
        return data

    width, height, fps = struct.unpack("<III", need("xnMapOutputMode", 12, "its frame size"))
    need("xnCropping", 12, "libOpenNI2's player drops every frame without it")
    if "oniPixelFormat" in props:
        pixel_format = struct.unpack("<Q", need("oniPixelFormat", 8, "its pixel format"))[0]
    else:  # OpenNI 1 recordings: a depth node's frames are 1 mm depth
        pixel_format = PIXEL_FORMAT_DEPTH_1_MM
    fov = None
    if len(props.get("xnFOV", b"")) == 16:
        fov = tuple(math.degrees(a) for a in struct.unpack("<dd", props["xnFOV"]))
    max_depth = None
    if len(props.get("xnDeviceMaxDepth", b"")) == 8:
        max_depth = struct.unpack("<Q", props["xnDeviceMaxDepth"])[0]
    if node.frames == 0:
        raise OniFormatError(f"{reader.path}: the depth stream has no frames")
    if width <= 0 or height <= 0:
        raise OniFormatError(f"{reader.path}: the depth stream's frames are {width}x{height} "
                             f"(zero-size)")
    expected = 2 * width * height
    if node.codec == CODEC_NONE and node.frame_payloads != {expected}:
        raise OniFormatError(f"{reader.path}: raw {width}x{height} frames must be {expected} "
                             f"bytes, found frames of {sorted(node.frame_payloads)} bytes")
    return OniHeader(
        path=reader.path, version=version, width=width, height=height, fps=fps,
        pixel_format=int(pixel_format), codec=node.codec.decode("latin-1"),
        n_frames=node.frames,
        declared_frames=node.declared_frames, first_timestamp_us=node.first_ts,
        last_timestamp_us=node.last_ts, fov_deg=fov, max_depth_mm=max_depth)
