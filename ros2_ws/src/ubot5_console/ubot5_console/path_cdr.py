"""The points of a serialized nav_msgs/Path, read straight from its CDR bytes.

rclpy turns a Path into one Python object per pose: 21 ms for 400 poses on this project's
machine, too slow for a console that must not fall behind a replanning planner. The console
needs only the frame and the x, y of each pose; reading them from the bytes takes about a
millisecond. Layout (little-endian XCDR1, as rmw_fastrtps serializes): the encapsulation
header 00 01 00 00, then, each aligned to its size counted from the end of that header,
Header {int32 sec, uint32 nanosec, string frame_id}, uint32 pose count, and per
PoseStamped: Header, Point {float64 x, y, z}, Quaternion {float64 x, y, z, w}. Other
encodings raise PathCdrError (the caller then deserializes the usual way).
"""

from __future__ import annotations

import struct

import numpy as np


class PathCdrError(ValueError):
    """Bytes that are not a serialized nav_msgs/Path."""


class _Reader:
    def __init__(self, data: bytes):
        if len(data) < 4 or data[:2] != b"\x00\x01":
            raise PathCdrError("not little-endian CDR")
        self.data = data
        self.pos = 4

    def _align(self, size: int) -> None:
        self.pos += (-(self.pos - 4)) % size

    def _need(self, size: int) -> None:
        if self.pos + size > len(self.data):
            raise PathCdrError("truncated Path message")

    def uint32(self) -> int:
        self._align(4)
        self._need(4)
        value = struct.unpack_from("<I", self.data, self.pos)[0]
        self.pos += 4
        return value

    def string(self) -> str:
        length = self.uint32()
        self._need(length)
        raw = self.data[self.pos:self.pos + length]
        self.pos += length
        return raw.rstrip(b"\0").decode("utf-8", errors="replace")

    def header(self) -> str:
        self.uint32()  # stamp.sec
        self.uint32()  # stamp.nanosec
        return self.string()

    def doubles(self, count: int) -> tuple[float, ...]:
        self._align(8)
        self._need(8 * count)
        values = struct.unpack_from(f"<{count}d", self.data, self.pos)
        self.pos += 8 * count
        return values


def path_points(data: bytes, max_poses: int = 1_000_000) -> tuple[str, np.ndarray]:
    """(frame_id, (n, 2) array of pose x, y [m]) of a serialized nav_msgs/Path."""
    reader = _Reader(bytes(data))
    frame_id = reader.header()
    count = reader.uint32()
    if count > max_poses or count * 64 > len(data):
        raise PathCdrError(f"implausible pose count {count}")
    points = np.empty((count, 2))
    for k in range(count):
        reader.header()
        x, y, _z, _qx, _qy, _qz, _qw = reader.doubles(7)
        points[k] = (x, y)
    return frame_id, points
