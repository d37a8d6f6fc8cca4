"""The co-simulation without ROS: the same objects, stepped in one process.

The nodes carry exactly these pieces (the roster, the deck integrator and
the walker model) over DDS, so a ROS run must reproduce this loop's deck
states bit for bit: the tests check that, and then use this loop for the
long parameter sweeps that would be slow over DDS.
"""

from __future__ import annotations

import math

import numpy as np

from bridge_node.deck import DeckIntegrator
from bridge_node.lockstep import Roster
from pedestrian_node.models import DeckSample, model_class

from .scenario import Scenario, sample_crowd


def simulate(s: Scenario, initial_displacement: float | None = None):
    """Deck states ``(t, y, v, a)`` at the start of every step, and R per step."""
    deck = s.deck_parameters()
    walkers = sample_crowd(s)
    h_ns = round(s.coupling_step * 1e9)
    h = h_ns * 1e-9
    integ = DeckIntegrator(deck, h)
    roster = Roster([w['name'] for w in walkers],
                    [round(w['join_time'] * 1e9) for w in walkers],
                    [2 ** 62 if math.isinf(w['leave_time']) else round(w['leave_time'] * 1e9)
                     for w in walkers])
    cls = model_class(s.model)
    values = {p.name: np.array([w[p.name] for w in walkers]) for p in cls.all_parameters()}
    model = cls(values, deck.natural_frequency)
    join_ns, leave_ns = roster.join_ns, roster.leave_ns
    slots = np.arange(len(walkers))
    n = max(1, round(s.duration / h))
    y = s.deck.get('initial_displacement', 0.0) if initial_displacement is None \
        else initial_displacement
    v = s.deck.get('initial_velocity', 0.0)
    a = integ.acceleration(y, v, 0.0)
    out = np.zeros((n, 4))
    order = np.full(n, np.nan)
    for k in range(n):
        t_ns = k * h_ns
        out[k] = (t_ns * 1e-9, y, v, a)
        roster.begin_step(k, t_ns)
        active = (join_ns <= t_ns) & (t_ns < leave_ns)
        reply = model.step(DeckSample(t_ns * 1e-9, y, v, a), h, active)
        if active.any():
            roster.answer(slots[active], t_ns, reply.continuous[active], reply.impulsive[active])
            order[k] = abs(np.mean(np.exp(1j * reply.phase[active])))
        cont, total = roster.forces()
        y, v = integ.advance(y, v, total)
        a = integ.acceleration(y, v, cont)
    return out, order
