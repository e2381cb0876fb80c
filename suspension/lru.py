"""A mapping of bounded size that lets the entry used least recently go first.

The toolkit keeps what is costly to make and often asked for again: Jacobians at
rest, loaded libraries, a study worker's trucks, roads and designs.  Each keeps at
most so many entries; when full, the one used least recently goes (emptying it all
would build again, for nearly every run, what a study cycles through).
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable, Hashable
from typing import Generic, TypeVar

V = TypeVar("V")

_MISSING = object()


class LeastRecentlyUsed(Generic[V]):
    """At most ``max_size`` (>= 1) entries; a read or a write makes its entry the newest."""

    def __init__(self, max_size: int) -> None:
        self.max_size = max(int(max_size), 1)
        self._entries: OrderedDict[Hashable, V] = OrderedDict()

    def __len__(self) -> int:
        return len(self._entries)

    def __contains__(self, key: Hashable) -> bool:
        return key in self._entries

    def get(self, key: Hashable, default=None):
        """The entry of ``key`` (now the newest), or ``default``."""
        value = self._entries.get(key, _MISSING)
        if value is _MISSING:
            return default
        self._entries.move_to_end(key)
        return value

    def put(self, key: Hashable, value: V) -> V:
        """Keep ``value`` under ``key`` as the newest entry, the oldest going if full."""
        self._entries[key] = value
        self._entries.move_to_end(key)
        while len(self._entries) > self.max_size:
            self._entries.popitem(last=False)
        return value

    def pop(self, key: Hashable, default=None):
        """Take the entry of ``key`` out, or ``default``."""
        return self._entries.pop(key, default)

    def get_or_make(self, key: Hashable, make: Callable[[], V]) -> V:
        """The entry of ``key``, made by ``make()`` and kept if there is none."""
        value = self.get(key, _MISSING)
        return self.put(key, make()) if value is _MISSING else value
