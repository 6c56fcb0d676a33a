"""Results remembered by the identity of immutable inputs (a frozen Machine with read-only
arrays, a built-in Cycle): a benchmark, a Monte Carlo or a controller loop calls simulate()
again and again with the same objects, and hashing their contents costs more than the lookup."""

from __future__ import annotations

__all__ = ["by_identity"]


def by_identity(table: dict, objects: tuple, extra, compute, size: int = 16):
    """compute(), remembered in `table` under the identities of `objects` and the hashable
    `extra`. The objects are kept alive with the entry, so their ids stay theirs; the oldest of
    more than `size` entries is dropped."""
    key = (*map(id, objects), extra)
    hit = table.pop(key, None)
    value = compute() if hit is None else hit[1]
    table[key] = (objects, value)  # most recent last
    while len(table) > size:
        del table[next(iter(table))]
    return value
