"""Rolling history: window, rows since a time, wall clock stepping back."""

import pytest
from ubot5_console.rolling_history import RollingHistory


def test_window_and_since():
    h = RollingHistory(30.0)
    for k in range(100):
        h.append(1000.0 + 0.5 * k, {"f": [k, None]})
    rows = h.since(None)
    assert rows[-1][0] == pytest.approx(1049.5)
    assert rows[0][0] >= 1049.5 - 30.0 and len(rows) == 61
    newer = h.since(1048.0)
    assert [t for t, _ in newer] == [1048.5, 1049.0, 1049.5]
    assert h.since(1049.5) == []


def test_clock_step_back_restarts():
    h = RollingHistory(10.0)
    h.append(100.0, 1)
    h.append(101.0, 2)
    h.append(50.0, 3)
    assert h.since(None) == [(50.0, 3)]
