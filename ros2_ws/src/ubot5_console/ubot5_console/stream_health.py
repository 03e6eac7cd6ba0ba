"""Freshness and validity of an input stream, as the operator must see it: ok, stale, missing
or bad. A value that is not "ok" is never shown as current."""

from __future__ import annotations

import math
from dataclasses import dataclass

OK = "ok"
STALE = "stale"
MISSING = "missing"
BAD = "bad"


@dataclass(frozen=True)
class Health:
    """`state` is one of ok/stale/missing/bad; `age_s` [s] since the last sample (None when
    none arrived); `reason` says why it is not ok."""

    state: str
    age_s: float | None
    reason: str = ""

    def as_dict(self) -> dict:
        age = None if self.age_s is None else round(self.age_s, 3)
        return {"state": self.state, "age_s": age, "reason": self.reason}


class StreamHealth:
    """Tracks one stream. `stale_after_s` [s]: a sample older than this is stale
    (math.inf for latched streams, which go stale only when their publisher disappears)."""

    def __init__(self, name: str, stale_after_s: float):
        if not stale_after_s > 0:
            raise ValueError(f"{name}: stale_after_s must be > 0, not {stale_after_s}")
        self.name = name
        self.stale_after_s = stale_after_s
        self._last_s: float | None = None
        self._bad_reason = ""
        self._source_gone = False

    def received(self, now_s: float) -> None:
        """A good sample arrived at `now_s` [s]."""
        self._last_s = now_s
        self._bad_reason = ""

    def rejected(self, now_s: float, reason: str) -> None:
        """A sample arrived at `now_s` [s] but could not be used (NaN, wrong lengths, ...)."""
        self._last_s = now_s
        self._bad_reason = reason

    def source_present(self, present: bool) -> None:
        """Whether the stream's publisher is still there (for latched streams)."""
        self._source_gone = not present

    @property
    def has_data(self) -> bool:
        return self._last_s is not None

    def status(self, now_s: float) -> Health:
        if self._last_s is None:
            return Health(MISSING, None, f"no {self.name} received yet")
        age = max(0.0, now_s - self._last_s)
        if self._bad_reason:
            return Health(BAD, age, self._bad_reason)
        if self._source_gone:
            return Health(STALE, age, f"the {self.name} publisher is gone")
        if math.isfinite(self.stale_after_s) and age > self.stale_after_s:
            return Health(STALE, age, f"no {self.name} for {age:.1f} s")
        return Health(OK, age)
