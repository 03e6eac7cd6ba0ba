"""The state of the operator's grasp request, probe by probe (the rows of thesis Table 6.1)."""

from __future__ import annotations

IDLE = "idle"
SENDING = "sending"
ACTIVE = "active"
CANCELLING = "cancelling"
SUCCEEDED = "succeeded"
FAILED = "failed"
REJECTED = "rejected"
CANCELLED = "cancelled"
FINISHED = (SUCCEEDED, FAILED, REJECTED, CANCELLED)
MAX_ROWS = 500


class GraspProgressError(RuntimeError):
    """A grasp request that does not fit the current state (one at a time)."""


class GraspProgress:
    """One grasp at a time: status, feedback rows and the result; `version` counts changes."""

    def __init__(self):
        self.status = IDLE
        self.rows: list[dict] = []
        self.result: dict | None = None
        self.message = ""
        self.version = 0

    @property
    def busy(self) -> bool:
        return self.status in (SENDING, ACTIVE, CANCELLING)

    def _changed(self) -> None:
        self.version += 1

    def sending(self) -> None:
        if self.busy:
            raise GraspProgressError(f"a grasp is already {self.status}")
        self.status, self.rows, self.result, self.message = SENDING, [], None, ""
        self._changed()

    def accepted(self) -> None:
        self.status = ACTIVE
        self._changed()

    def rejected(self, message: str) -> None:
        self.status, self.message = REJECTED, message
        self._changed()

    def cancelling(self) -> None:
        if self.status != ACTIVE:
            raise GraspProgressError("no grasp is running")
        self.status = CANCELLING
        self._changed()

    def cancel_refused(self) -> None:
        if self.status == CANCELLING:
            self.status = ACTIVE
            self._changed()

    def feedback(self, row: dict) -> None:
        if len(self.rows) < MAX_ROWS:
            self.rows.append(row)
        self._changed()

    def finished(self, outcome: str, result: dict | None, message: str = "") -> None:
        if outcome not in FINISHED:
            raise ValueError(f"unknown grasp outcome {outcome!r}")
        self.status, self.result, self.message = outcome, result, message
        self._changed()

    def as_dict(self) -> dict:
        return {"status": self.status, "rows": self.rows, "result": self.result,
                "message": self.message}
