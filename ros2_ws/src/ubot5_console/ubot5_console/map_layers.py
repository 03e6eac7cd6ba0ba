"""The planner's map layers as the page draws them: occupancy grid, potential heat map and
streamline, checked and packed compactly (base64 cells, one byte each)."""

from __future__ import annotations

import base64
import math
from dataclasses import dataclass

import numpy as np

# Occupancy values of the planner's grid (contract: ubot5_planner).
FREE = 0
SENSED_OBSTACLE = 70
KNOWN_OBSTACLE = 100
UNKNOWN = -1
# Potential heat-map bytes: 0 = no value (non-finite), 1..255 = low..high.
NO_VALUE = 0


class MapLayerError(ValueError):
    """A map layer that cannot be drawn (inconsistent sizes, non-finite geometry, ...)."""


@dataclass(frozen=True)
class GridGeometry:
    """Cells `width` x `height`, `resolution_m` [m/cell], lower-left corner `origin_x_m`,
    `origin_y_m` [m] and `origin_yaw_rad` [rad] in `frame_id`. Row 0 is the bottom row."""

    width: int
    height: int
    resolution_m: float
    origin_x_m: float
    origin_y_m: float
    origin_yaw_rad: float
    frame_id: str

    def check(self, max_cells: int) -> None:
        if self.width <= 0 or self.height <= 0:
            raise MapLayerError(f"empty grid ({self.width} x {self.height} cells)")
        if self.width * self.height > max_cells:
            raise MapLayerError(f"grid of {self.width} x {self.height} cells exceeds the "
                                f"console's limit of {max_cells} cells")
        values = (self.resolution_m, self.origin_x_m, self.origin_y_m, self.origin_yaw_rad)
        if not all(math.isfinite(v) for v in values):
            raise MapLayerError("non-finite grid resolution or origin")
        if self.resolution_m <= 0:
            raise MapLayerError(f"grid resolution {self.resolution_m} m is not positive")

    def as_dict(self) -> dict:
        return {"width": self.width, "height": self.height, "resolution_m": self.resolution_m,
                "origin": [self.origin_x_m, self.origin_y_m, self.origin_yaw_rad],
                "frame_id": self.frame_id}


def yaw_from_quaternion(x: float, y: float, z: float, w: float) -> float:
    """Rotation about z [rad] of a quaternion (normalised here); MapLayerError if degenerate."""
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if not math.isfinite(norm) or norm < 1e-9:
        raise MapLayerError("degenerate or non-finite orientation quaternion")
    x, y, z, w = x / norm, y / norm, z / norm, w / norm
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def grid_payload(geometry: GridGeometry, cells, max_cells: int) -> dict:
    """The occupancy grid for the page: geometry plus the cells (row-major, row 0 at the
    bottom) as base64 bytes, -1 (unknown) as 255."""
    geometry.check(max_cells)
    data = np.asarray(cells)
    if data.size != geometry.width * geometry.height:
        raise MapLayerError(f"grid has {data.size} cells but {geometry.width} x "
                            f"{geometry.height} = {geometry.width * geometry.height} expected")
    data = data.astype(np.int16, copy=False)
    if data.size and (data.min() < -1 or data.max() > 100):
        raise MapLayerError("grid values outside -1..100")
    packed = data.astype(np.int8).view(np.uint8)
    counts = {"free": int(np.count_nonzero(data == FREE)),
              "known_obstacle": int(np.count_nonzero(data == KNOWN_OBSTACLE)),
              "sensed_obstacle": int(np.count_nonzero(data == SENSED_OBSTACLE))}
    return {**geometry.as_dict(), "cells": base64.b64encode(packed.tobytes()).decode("ascii"),
            "counts": counts}


def image_32fc1(width: int, height: int, step: int, encoding: str, is_bigendian: bool,
                data: bytes) -> np.ndarray:
    """A sensor_msgs/Image with encoding 32FC1 as a (height, width) float32 array."""
    if encoding.lower() != "32fc1":
        raise MapLayerError(f"potential image encoding '{encoding}', expected 32FC1")
    if width <= 0 or height <= 0:
        raise MapLayerError(f"empty potential image ({width} x {height})")
    if step < 4 * width or len(data) < step * (height - 1) + 4 * width:
        raise MapLayerError(f"potential image of {len(data)} bytes is too short for "
                            f"{width} x {height} at step {step}")
    dtype = np.dtype(">f4" if is_bigendian else "<f4")
    if step % 4 == 0 and len(data) >= step * height:
        return np.frombuffer(data, dtype=dtype, count=height * step // 4).reshape(
            height, step // 4)[:, :width].astype(np.float32)
    rows = [np.frombuffer(data, dtype=dtype, count=width, offset=r * step) for r in range(height)]
    return np.vstack(rows).astype(np.float32)


def potential_payload(values: np.ndarray, geometry: GridGeometry | None) -> dict:
    """The potential as a heat map: bytes 1..255 spread linearly over its finite range
    (0 where the value is NaN or infinite), with the range for the colour bar. The potential
    must have the grid's shape when a grid is known."""
    values = np.asarray(values, dtype=np.float64)
    if values.ndim != 2:
        raise MapLayerError("potential must be a 2-D array")
    height, width = values.shape
    if geometry is not None and (width, height) != (geometry.width, geometry.height):
        raise MapLayerError(f"potential is {width} x {height} but the grid is "
                            f"{geometry.width} x {geometry.height}")
    finite = np.isfinite(values)
    if not finite.any():
        raise MapLayerError("potential has no finite value")
    low = float(values[finite].min())
    high = float(values[finite].max())
    span = high - low
    scaled = np.zeros(values.shape, dtype=np.uint8)
    if span > 0:
        scaled[finite] = (1 + np.round((values[finite] - low) / span * 254)).astype(np.uint8)
    else:
        scaled[finite] = 128
    return {"width": width, "height": height, "min": low, "max": high,
            "finite_fraction": float(finite.mean()),
            "cells": base64.b64encode(scaled.tobytes()).decode("ascii")}


def path_payload(points_xy, max_points: int) -> list[list[float]]:
    """The streamline as [[x, y], ...] [m], thinned evenly to at most `max_points` (the
    first and last point kept)."""
    points = np.asarray(points_xy, dtype=np.float64).reshape(-1, 2)
    if not np.all(np.isfinite(points)):
        raise MapLayerError("non-finite point in the path")
    if len(points) > max_points >= 2:
        keep = np.unique(np.round(np.linspace(0, len(points) - 1, max_points)).astype(int))
        points = points[keep]
    return np.round(points, 4).tolist()
