"""Which ContactEvent sources a node takes as bumps (its `contact_sources` parameter). ROS-free.

The parameter is a comma-separated list of sources (e.g. "deflection,stall"); empty takes
every source.
"""

from __future__ import annotations


class ContactSources:
    """The sources parsed once from the parameter's text."""

    def __init__(self, text: str):
        self.names = frozenset(s.strip() for s in text.split(",") if s.strip())

    def takes(self, source: str) -> bool:
        """Whether an event of `source` counts (every source when the list is empty)."""
        return not self.names or source in self.names
