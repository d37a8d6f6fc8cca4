"""The walkers' order parameter, as ``/crowd/order`` carries it: the one definition.

``R = |mean_i exp(i phase_i)|`` over the walkers on the deck (Strogatz et
al. 2005): 1 when every gait phase is the same, ~N^-1/2 for random phases.
The bridge accumulates it over the batches of a step, the in-process
reference loop over its hosts' replies and the report over a recording's
phases, all with :class:`PhaseSum`.  Plain numpy: no ROS.
"""

from __future__ import annotations

import math

import numpy as np


class PhaseSum:
    """``sum exp(i phase)`` and the count, added batch by batch.

    The sum is taken when it is asked for (:attr:`total`), batch by batch in
    the order they were added: the bridge, which publishes R only with its
    scene frames, pays for the exponentials then and not in its coupling
    step (~50-70 us for 1000 walkers, on the lockstep's critical path).
    """

    __slots__ = ('_batches', '_total', 'count')

    def __init__(self):
        self._batches = []
        self._total = 0j
        self.count = 0

    def add(self, phases) -> None:
        """Add a batch of phases (rad); the array is kept, not copied: do not change it."""
        phases = np.asarray(phases, dtype=float)
        self._batches.append(phases)
        self.count += phases.size

    @property
    def total(self) -> complex:
        """``sum exp(i phase)`` over the phases added."""
        for phases in self._batches:
            self._total += complex(np.exp(1j * phases).sum())
        self._batches.clear()
        return self._total

    @property
    def order_parameter(self) -> float:
        """R of the phases added (nan for none)."""
        return abs(self.total) / self.count if self.count else math.nan


def order_parameter(phases) -> float:
    """R of one set of phases (rad)."""
    ps = PhaseSum()
    ps.add(phases)
    return ps.order_parameter
