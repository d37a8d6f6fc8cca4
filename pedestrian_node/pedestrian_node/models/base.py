"""The walker-model interface that every pedestrian model implements.

A host process runs many walkers of one model, so a model holds *all* its
walkers' state as arrays and advances them together; each walker keeps its
own parameters (one entry per array slot).  Pure physics, no ROS: the same
model runs in a test, in the in-process reference co-simulation and in a
node.

Units at this interface are SI and REP 103: the deck's lateral displacement
``y`` (m, positive left) and the mean lateral force of each foot *on the
deck* over the coupling interval (N).  A model that works non-dimensionally
(the energy-optimal biped of ``docs/model.md``) converts here, once.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar

import numpy as np


@dataclass(frozen=True)
class DeckSample:
    """The deck state the walkers feel at the start of a coupling step (SI)."""

    time: float          # s
    position: float      # m
    velocity: float      # m/s
    acceleration: float  # m/s^2


@dataclass
class CrowdReply:
    """What the walkers of one host answer for one coupling step.

    ``continuous`` is the mean of the continuous part of each foot's lateral
    force on the deck over the step, ``impulsive`` the impulses of the step
    (heel-strike, push-off) divided by the step length: both in N.  Their sum
    times ``h`` is exactly the momentum each walker gives the deck.
    ``phase`` is each walker's gait phase at the end of the step (rad).
    """

    phase: np.ndarray
    continuous: np.ndarray
    impulsive: np.ndarray


@dataclass(frozen=True)
class WalkerParameter:
    """A per-walker parameter: its name, unit, default and the values allowed."""

    name: str
    unit: str
    default: float | None   # None: the scenario or the model must give it
    minimum: float = -math.inf
    minimum_inclusive: bool = True
    description: str = ''

    def check(self, value: float, who: str = 'walker') -> float:
        value = float(value)
        if not math.isfinite(value):
            raise ValueError(f'{who}: {self.name} must be finite, got {value!r}')
        bad = value < self.minimum if self.minimum_inclusive else value <= self.minimum
        if bad:
            op = '>=' if self.minimum_inclusive else '>'
            raise ValueError(f'{who}: {self.name} must be {op} {self.minimum:g} {self.unit},'
                             f' got {value!r}')
        return value


# Parameters every model has, whatever its dynamics.
COMMON_PARAMETERS = (
    WalkerParameter('mass', 'kg', 70.0, 0.0, False, 'body mass'),
    WalkerParameter('join_time', 's', 0.0, 0.0, True, 'simulation time the walker steps on'),
    WalkerParameter('leave_time', 's', math.inf, 0.0, False,
                    'simulation time the walker steps off (inf: stays)'),
    WalkerParameter('seed', '1', 0.0, 0.0, True, "the walker's own random seed"),
)


class CrowdModel(ABC):
    """Base class: the walkers of one host, advanced together."""

    #: name used by the ``model`` parameter and ``--model``
    name: ClassVar[str]
    #: model-specific per-walker parameters
    parameters: ClassVar[tuple[WalkerParameter, ...]]

    def __init__(self, walkers: dict[str, np.ndarray], deck_natural_frequency: float):
        """``walkers`` maps each parameter name to an array, one entry per walker."""
        self.count = len(next(iter(walkers.values()))) if walkers else 0
        self.walkers = walkers
        self.deck_natural_frequency = float(deck_natural_frequency)

    @classmethod
    def all_parameters(cls) -> tuple[WalkerParameter, ...]:
        return COMMON_PARAMETERS + cls.parameters

    @abstractmethod
    def step(self, deck: DeckSample, h: float, active: np.ndarray) -> CrowdReply:
        """Advance the active walkers over ``[t, t + h)`` against ``deck``."""
