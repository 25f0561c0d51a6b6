"""The ``bem`` criterion's evaluators, cached by shape index in a cache bounded in bytes
(docs/breakage.md 6c).

An evaluator (:class:`~pybsem.breakage.criteria.BemEvaluator`) holds its solver's dense
set-up and the stress operators of its evaluation points: 29.2 MB for an octagon of
the 1D compression scene at 1 mm elements (232 elements, 753 coarse points). Nearly every
fragment is a new shape, so a packing run builds one per fragment evaluated; without a
bound the 196-grain ``bem`` run held over 13 GB. :class:`EvaluatorCache` keeps them least
recently used first and evicts from the front while the bytes held exceed ``max_bytes``;
an evicted evaluator is rebuilt on demand (an evaluator is a pure function of its shape
and options, so a rebuilt one gives the same bits). The evaluator in use is never evicted:
alone above the bound, it is the only one kept.

Public API::

    DEFAULT_CACHE_BYTES = 2 GiB           # per rank
    held_bytes(obj) -> int                # bytes of the numpy arrays reachable from obj
    EvaluatorCache(max_bytes)
        .get(index) -> entry or None;  .put(index, evaluator) -> entry;  .measure(index)
        .bytes, .peak, .evicted, len()
"""

from __future__ import annotations

from collections import OrderedDict

import numpy as np

__all__ = ["DEFAULT_CACHE_BYTES", "held_bytes", "EvaluatorCache", "check_cache_bytes"]

#: default bound of one rank's evaluators (bytes): ~70 octagon evaluators of 29 MB
DEFAULT_CACHE_BYTES = 2.0 * 2 ** 30


def check_cache_bytes(value) -> float:
    """The bound in bytes (> 0; ``inf``: no bound), or a ValueError naming the value."""
    v = float(value)
    if not v > 0:                     # nan fails too
        raise ValueError(f"the evaluator cache bound must be > 0 bytes (inf: no bound), "
                         f"got {value!r}")
    return v


def held_bytes(obj) -> int:
    """Bytes of the numpy arrays reachable from ``obj``: through dicts, lists, tuples and
    the attributes of pybsem's own objects; each array once, a view counted by its base
    array (once). For an evaluator after its first solves this agrees with
    ``tracemalloc``'s count of its allocations to 0.1 % (tests/test_crush_evaluators.py).
    """
    seen, total, stack = set(), 0, [obj]
    while stack:
        o = stack.pop()
        if id(o) in seen:
            continue
        seen.add(id(o))
        if isinstance(o, np.ndarray):
            base = o
            while isinstance(base.base, np.ndarray):
                base = base.base
            if base is not o:
                if id(base) in seen:
                    continue
                seen.add(id(base))
            total += base.nbytes
        elif isinstance(o, dict):
            stack.extend(o.values())
        elif isinstance(o, (list, tuple)):
            stack.extend(o)
        elif type(o).__module__.startswith("pybsem."):
            stack.extend(vars(o).values())
    return total


class EvaluatorCache:
    """Evaluators by shape index, least recently used first, at most ``max_bytes`` held
    (``inf``: no bound). An entry is a list ``[evaluator, used, bytes]`` (``used``: it has
    solved once, so its lazy operators exist). ``bytes`` the bytes held now, ``peak`` the
    most held after any :meth:`measure`, ``evicted`` the evaluators evicted so far."""

    def __init__(self, max_bytes=DEFAULT_CACHE_BYTES):
        self.max_bytes = check_cache_bytes(max_bytes)
        self._entries = OrderedDict()
        self.bytes = 0
        self.peak = 0
        self.evicted = 0

    def __len__(self):
        return len(self._entries)

    def __contains__(self, index):
        return index in self._entries

    def get(self, index):
        """The entry of shape ``index`` (now the most recently used), or None."""
        got = self._entries.get(index)
        if got is not None:
            self._entries.move_to_end(index)
        return got

    def put(self, index, evaluator):
        """Add the evaluator of shape ``index`` (not used yet); returns its entry."""
        if index in self._entries:
            raise ValueError(f"shape {index} already has an evaluator in the cache")
        entry = self._entries[index] = [evaluator, False, 0]
        self.measure(index)
        return entry

    def measure(self, index):
        """Count the bytes of shape ``index``'s evaluator again (it grows at its first
        solves: operators at its points) and evict the least recently used others while
        the bytes held exceed the bound."""
        entry = self._entries[index]
        new = held_bytes(entry[0])
        self.bytes += new - entry[2]
        entry[2] = new
        while self.bytes > self.max_bytes and len(self._entries) > 1:
            old = next(iter(self._entries))
            if old == index:                      # the one in use: never evicted
                self._entries.move_to_end(old)
                old = next(iter(self._entries))
            self.bytes -= self._entries.pop(old)[2]
            self.evicted += 1
        self.peak = max(self.peak, self.bytes)
