"""Bounded memo tables with hit and miss counts, made in a `CacheSet` and cleared together.

Every cache over a world's answers (`kitchen_sim.sim.cached_world`, and an env's transitions) is a
`BoundedCache` made by the world's `CacheSet`, so one call, `CacheSet.clear` (which
`KitchenWorld.invalidate_caches` makes), forgets them all, and `CacheSet.stats` reports them all.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Hashable, Iterator
from dataclasses import dataclass
from typing import Any

_MISSING = object()


@dataclass(frozen=True)
class CacheStats:
    """One cache's counts since it was made.

    Attributes:
        size: Entries held now.
        limit: The most entries it holds.
        hits: Look-ups answered.
        misses: Look-ups not answered.
        evictions: Entries dropped to stay within the limit.
    """

    size: int
    limit: int
    hits: int
    misses: int
    evictions: int

    @property
    def hit_rate(self) -> float:
        """Hits over look-ups, 0 before any look-up."""
        asked = self.hits + self.misses
        return self.hits / asked if asked else 0.0


class BoundedCache:
    """A map that holds at most ``limit`` entries, dropping the oldest one to take another.

    Oldest first, not least recently used: a hit then costs one dictionary look-up and a count, and the
    env's transition table is hit on most steps.

    A limit of 0 stores nothing, so every look-up misses: how a benchmark measures what a cache is worth
    (`resize`).

    Args:
        limit: The most entries held.

    Attributes:
        limit: The most entries held.
        hits: Look-ups answered.
        misses: Look-ups not answered.
        evictions: Entries dropped to stay within the limit.
    """

    __slots__ = ("limit", "hits", "misses", "evictions", "_data")

    def __init__(self, limit: int) -> None:
        if limit < 0:
            raise ValueError(f"a cache's limit must be at least 0, got {limit}")
        self.limit = limit
        self.hits = self.misses = self.evictions = 0
        self._data: OrderedDict[Hashable, Any] = OrderedDict()

    def get(self, key: Hashable, default: Any = None) -> Any:
        """Return the value stored under a key, or ``default``, counting a hit or a miss.

        Args:
            key: The key.
            default: What a miss returns.

        Returns:
            The value, or ``default``.
        """
        value = self._data.get(key, _MISSING)
        if value is _MISSING:
            self.misses += 1
            return default
        self.hits += 1
        return value

    def put(self, key: Hashable, value: Any) -> Any:
        """Store a value under a key, evicting the oldest entry beyond the limit.

        Args:
            key: The key.
            value: The value.

        Returns:
            The value, so a miss can store and return in one expression.
        """
        data = self._data
        data[key] = value
        if len(data) > self.limit:
            data.popitem(last=False)
            self.evictions += 1
        return value

    def resize(self, limit: int) -> None:
        """Change the limit, evicting the oldest entries beyond it.

        Args:
            limit: The most entries held from now on; 0 switches the cache off.
        """
        if limit < 0:
            raise ValueError(f"a cache's limit must be at least 0, got {limit}")
        self.limit = limit
        while len(self._data) > limit:
            self._data.popitem(last=False)
            self.evictions += 1

    def __len__(self) -> int:
        """Return the number of entries held."""
        return len(self._data)

    def __contains__(self, key: Hashable) -> bool:
        """Return whether a key is stored, without counting a look-up."""
        return key in self._data

    def clear(self) -> None:
        """Forget every entry (the counts stay)."""
        self._data.clear()

    def stats(self) -> CacheStats:
        """Return the counts."""
        return CacheStats(len(self._data), self.limit, self.hits, self.misses, self.evictions)


class CacheSet:
    """Named caches made together and cleared together."""

    def __init__(self) -> None:
        self._caches: dict[str, BoundedCache] = {}

    def new(self, name: str, limit: int) -> BoundedCache:
        """Make a cache, or return the one of that name made before.

        Args:
            name: Its name, unique in the set.
            limit: The most entries it holds.

        Returns:
            The cache.
        """
        if name not in self._caches:
            self._caches[name] = BoundedCache(limit)
        return self._caches[name]

    def clear(self) -> None:
        """Forget every entry of every cache."""
        for cache in self._caches.values():
            cache.clear()

    def stats(self) -> dict[str, CacheStats]:
        """Return each cache's counts, by name."""
        return {name: cache.stats() for name, cache in self._caches.items()}

    def __getitem__(self, name: str) -> BoundedCache:
        """Return a cache by name."""
        return self._caches[name]

    def __iter__(self) -> Iterator[str]:
        """Iterate over the names."""
        return iter(self._caches)
