"""Named entries of a flat vector, each declared with its bounds.

An NLP's decision vector, its parameter vector and a state vector are flat
(CasADi and IPOPT want one vector each); a :class:`Layout` says once what
sits where, so the problem reads ``w[layout['step_time', 0]]`` -- or
``layout.get(w, 'step_time', 0)`` -- instead of ``w[8]``, and its bounds are
declared beside each variable, as in CasADi's ``direct_multiple_shooting``
example.  Works on CasADi symbols and on numpy arrays alike.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Entry:
    """One named block: where it starts, how long it is, its bounds (scalars or per element)."""

    name: str
    start: int
    size: int
    lower: tuple
    upper: tuple


class Layout:
    """An ordered set of named blocks of a flat vector."""

    def __init__(self):
        self.entries: dict[tuple, Entry] = {}
        self.size = 0

    @classmethod
    def of(cls, names) -> Layout:
        """A layout of unbounded scalars, one per name (a parameter vector)."""
        layout = cls()
        for name in names:
            layout.add(name)
        return layout

    def add(self, name: str, size: int = 1, lower=-math.inf, upper=math.inf,
            index: int | None = None) -> Entry:
        """Append a block (``index``: which one of a repeated block, e.g. the step)."""
        lower = tuple(np.broadcast_to(np.asarray(lower, dtype=float), (size,)).tolist())
        upper = tuple(np.broadcast_to(np.asarray(upper, dtype=float), (size,)).tolist())
        key = (name, index)
        if key in self.entries:
            raise ValueError(f'{name}[{index}] is in the layout already')
        entry = Entry(name, self.size, size, lower, upper)
        self.entries[key] = entry
        self.size += size
        return entry

    def __getitem__(self, key) -> int | slice:
        """``layout['name']`` or ``layout['name', i]``: the index (size 1) or slice of a block."""
        name, index = key if isinstance(key, tuple) else (key, None)
        e = self.entries[(name, index)]
        return e.start if e.size == 1 else slice(e.start, e.start + e.size)

    def get(self, vector, name: str, index: int | None = None):
        """The block ``name`` (of step ``index``) of ``vector``."""
        return vector[self[name, index]]

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds of the whole vector, in layout order."""
        lo = np.concatenate([e.lower for e in self.entries.values()]) if self.entries \
            else np.zeros(0)
        hi = np.concatenate([e.upper for e in self.entries.values()]) if self.entries \
            else np.zeros(0)
        return lo, hi
