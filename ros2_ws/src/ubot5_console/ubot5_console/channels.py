"""Latest-only delivery to the page: each channel keeps only its newest message, and a client
that is still busy receiving gets the newest of every channel when it is ready, never a
backlog. This is what keeps a slow browser from falling behind.

A client is busy while a write to it is in flight, and, once it acknowledges state messages
(the page does, as it handles each one), while `max_unacked` states are unacknowledged: the
socket buffers between server and browser are large, so without acknowledgements a starved
browser would still collect a queue there."""

from __future__ import annotations

import threading


class ChannelBoard:
    """Named channels, each holding its newest serialized message and a version number.
    Thread-safe: the node writes, the web server reads."""

    def __init__(self):
        self._lock = threading.Lock()
        self._channels: dict[str, tuple[int, str]] = {}
        self._order: list[str] = []

    def set(self, name: str, text: str) -> int:
        """Replace the channel's message; returns its new version."""
        with self._lock:
            version = self._channels.get(name, (0, ""))[0] + 1
            if name not in self._channels:
                self._order.append(name)
            self._channels[name] = (version, text)
            return version

    def version(self, name: str) -> int:
        with self._lock:
            return self._channels.get(name, (0, ""))[0]

    def newer_than(self, seen: dict[str, int]) -> list[tuple[str, int, str]]:
        """(name, version, text) of every channel newer than `seen[name]`, in the order the
        channels were first set (so the map geometry goes before what is drawn on it)."""
        with self._lock:
            return [(name, *self._channels[name]) for name in self._order
                    if self._channels[name][0] > seen.get(name, 0)]


STATE = "state"


class ClientCursor:
    """What one client has been sent, and whether it is busy (see the module docstring)."""

    def __init__(self, max_unacked: int = 2):
        self.seen: dict[str, int] = {}
        self.in_flight = 0
        self.max_unacked = max_unacked
        self.acks_enabled = False
        self.unacked = 0
        self.sent_messages = 0
        self.skipped_publishes = 0
        self.behind = False

    @property
    def busy(self) -> bool:
        return bool(self.in_flight) or (self.acks_enabled
                                        and self.unacked >= self.max_unacked)

    def acknowledged(self) -> None:
        """The client handled one state message (and so asks for flow control)."""
        self.acks_enabled = True
        self.unacked = max(0, self.unacked - 1)

    def take_due(self, board: ChannelBoard) -> list[tuple[str, str]]:
        """The messages to send now: nothing while busy (counted as skipped), else the newest
        of every channel the client has not seen, marked as seen."""
        if self.busy:
            self.skipped_publishes += 1
            self.behind = True
            return []
        self.behind = False
        due = board.newer_than(self.seen)
        for name, version, _ in due:
            self.seen[name] = version
            if name == STATE:
                self.unacked += 1
        self.sent_messages += len(due)
        return [(name, text) for name, _, text in due]
