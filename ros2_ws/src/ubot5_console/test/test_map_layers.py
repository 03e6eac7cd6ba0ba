"""Map layers: grid packing, potential heat map, image decoding, path thinning, errors."""

import base64
import math
import struct

import numpy as np
import pytest
from ubot5_console.map_layers import (
    GridGeometry,
    MapLayerError,
    grid_payload,
    image_32fc1,
    path_payload,
    potential_payload,
    yaw_from_quaternion,
)

GEOMETRY = GridGeometry(4, 3, 0.5, -1.0, -0.75, 0.0, "odom")


def test_grid_payload_bytes_and_counts():
    cells = [0, 100, 70, -1, 0, 0, 0, 0, 100, 100, 0, 0]
    payload = grid_payload(GEOMETRY, cells, max_cells=100)
    raw = base64.b64decode(payload["cells"])
    assert list(raw) == [0, 100, 70, 255, 0, 0, 0, 0, 100, 100, 0, 0]
    assert payload["counts"] == {"free": 7, "known_obstacle": 3, "sensed_obstacle": 1}
    assert payload["origin"] == [-1.0, -0.75, 0.0] and payload["frame_id"] == "odom"


@pytest.mark.parametrize("cells, match", [
    ([0] * 11, "11 cells"),
    ([0] * 11 + [101], "outside"),
])
def test_grid_payload_rejects_bad_cells(cells, match):
    with pytest.raises(MapLayerError, match=match):
        grid_payload(GEOMETRY, cells, max_cells=100)


def test_grid_geometry_limits():
    with pytest.raises(MapLayerError, match="limit"):
        grid_payload(GEOMETRY, [0] * 12, max_cells=10)
    bad = GridGeometry(4, 3, 0.0, 0.0, 0.0, 0.0, "odom")
    with pytest.raises(MapLayerError, match="not positive"):
        grid_payload(bad, [0] * 12, max_cells=100)
    nan = GridGeometry(4, 3, 0.5, math.nan, 0.0, 0.0, "odom")
    with pytest.raises(MapLayerError, match="non-finite"):
        grid_payload(nan, [0] * 12, max_cells=100)


def test_potential_scaling_and_no_value():
    values = np.array([[-3.0, -2.0, -1.0, 0.0], [np.nan, -np.inf, -1.5, -0.5],
                       [-3.0, -3.0, -3.0, -3.0]])
    payload = potential_payload(values, GEOMETRY)
    raw = np.frombuffer(base64.b64decode(payload["cells"]), dtype=np.uint8).reshape(3, 4)
    assert payload["min"] == -3.0 and payload["max"] == 0.0
    assert raw[0, 0] == 1 and raw[0, 3] == 255 and raw[1, 0] == 0 and raw[1, 1] == 0
    assert np.all(np.diff(raw[0].astype(int)) > 0)  # monotone in the value
    assert payload["finite_fraction"] == pytest.approx(10 / 12)


def test_potential_shape_must_match_grid():
    with pytest.raises(MapLayerError, match="5 x 3 but the grid is 4 x 3"):
        potential_payload(np.zeros((3, 5)), GEOMETRY)
    with pytest.raises(MapLayerError, match="no finite"):
        potential_payload(np.full((3, 4), np.nan), GEOMETRY)


def test_image_32fc1_decoding_with_padding_and_endianness():
    rows = [[1.0, 2.0], [3.0, 4.0]]
    little = b"".join(struct.pack("<2f", *r) + b"\0\0\0\0" for r in rows)
    np.testing.assert_array_equal(image_32fc1(2, 2, 12, "32FC1", False, little), rows)
    big = b"".join(struct.pack(">2f", *r) for r in rows)
    np.testing.assert_array_equal(image_32fc1(2, 2, 8, "32FC1", True, big), rows)
    with pytest.raises(MapLayerError, match="encoding"):
        image_32fc1(2, 2, 8, "mono8", False, big)
    with pytest.raises(MapLayerError, match="too short"):
        image_32fc1(2, 2, 8, "32FC1", False, big[:10])


def test_path_thinning_keeps_ends():
    points = np.column_stack([np.linspace(0, 1, 1001), np.zeros(1001)])
    thinned = path_payload(points, 50)
    assert len(thinned) == 50
    assert thinned[0] == [0.0, 0.0] and thinned[-1] == [1.0, 0.0]
    with pytest.raises(MapLayerError, match="non-finite"):
        path_payload([[0.0, math.nan]], 50)


def test_yaw_from_quaternion():
    half = math.radians(30.0)
    assert yaw_from_quaternion(0.0, 0.0, 2 * math.sin(half), 2 * math.cos(half)) == \
        pytest.approx(math.radians(60.0))
    with pytest.raises(MapLayerError):
        yaw_from_quaternion(0.0, 0.0, 0.0, 0.0)
