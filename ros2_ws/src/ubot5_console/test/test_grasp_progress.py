"""Grasp progress: one grasp at a time, rows, outcomes, cancel refused."""

import pytest
from ubot5_console.grasp_progress import (
    ACTIVE,
    CANCELLING,
    SUCCEEDED,
    GraspProgress,
    GraspProgressError,
)


def test_lifecycle_and_versions():
    g = GraspProgress()
    v0 = g.version
    g.sending()
    with pytest.raises(GraspProgressError, match="already"):
        g.sending()
    g.accepted()
    g.feedback({"probe": 1})
    g.feedback({"probe": 2})
    assert g.status == ACTIVE and [r["probe"] for r in g.rows] == [1, 2]
    g.finished(SUCCEEDED, {"success": True}, "")
    assert not g.busy and g.version > v0
    g.sending()  # a new grasp starts with an empty table
    assert g.rows == [] and g.result is None


def test_cancel_only_while_active():
    g = GraspProgress()
    with pytest.raises(GraspProgressError, match="no grasp"):
        g.cancelling()
    g.sending()
    g.accepted()
    g.cancelling()
    assert g.status == CANCELLING
    g.cancel_refused()
    assert g.status == ACTIVE
    with pytest.raises(ValueError):
        g.finished("exploded", None)
