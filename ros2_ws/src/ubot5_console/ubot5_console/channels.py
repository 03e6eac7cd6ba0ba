"""Latest-only delivery to the page: each channel keeps only its newest message, and a client
that is still busy receiving gets the newest of every channel when it is ready, never a
backlog. This is what keeps a slow browser from falling behind."""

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


class ClientCursor:
    """What one client has been sent, and whether a send is still in flight."""

    def __init__(self):
        self.seen: dict[str, int] = {}
        self.in_flight = 0
        self.sent_messages = 0
        self.skipped_publishes = 0
        self.behind = False

    def take_due(self, board: ChannelBoard) -> list[tuple[str, str]]:
        """The messages to send now: nothing while a send is in flight (counted as skipped),
        else the newest of every channel the client has not seen, marked as seen."""
        if self.in_flight:
            self.skipped_publishes += 1
            self.behind = True
            return []
        self.behind = False
        due = board.newer_than(self.seen)
        for name, version, _ in due:
            self.seen[name] = version
        self.sent_messages += len(due)
        return [(name, text) for name, _, text in due]
