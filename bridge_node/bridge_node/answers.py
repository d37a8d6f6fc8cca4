"""Which answers the bridge takes: the rules of a valid foot force, in one place (no ROS).

rclpy gives a subscriber no publisher identity per message and a name in a
message can be forged, so the rules rest on what the bridge can know:

- **the channel**: a host's walkers answer inside their host's batch on
  ``/crowd/foot_forces``; a foreign walker (``foreign_walkers``) on
  ``/crowd/foot_force`` under its own name.  An answer on the wrong
  channel is *ignored* (counted, an event the first time per walker): it
  is a stranger's, or a mistake, not the walker's;
- **the step**: an answer stamped with another step than the current one
  (a walker that fell behind), or a copy of the answer a foreign walker gave
  last (a TRANSIENT_LOCAL history replayed), is ignored and counted, not
  held against the walker;
- **the answer**: both force parts finite, one answer per step per foreign
  walker (a different second answer rejects it from the next step on),
  and the momentum it gives the deck in one step, ``|F + I / h| h``, within
  ``m (g h + dv)``: the most a walker of mass ``m`` can push sideways, its
  weight for the whole step (a lateral force beyond it slips: friction
  below 1) and an impulse that changes its lateral speed by ``dv``
  (``max_lateral_speed_change``, 3 m/s: people's lateral centre-of-mass
  speed stays below ~0.3 m/s).  ``m`` is the walker's mass where the
  roster knows it (``walker_masses``), else ``foreign_walker_mass``.

An answer that breaks an answer rule *rejects* its walker: its answers are
not used from then on (0 N, the step goes on without waiting for it), an
event says why and what was received.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

G = 9.81

# why an answer rejects its walker
NOT_FINITE = 'not_finite'
MOMENTUM = 'momentum_beyond_bound'
TWICE = 'answered_twice'
# why an answer is ignored (its walker is not held to it)
STALE = 'not_the_current_step'
REPEAT = 'repeated_answer'
NOT_IN_ROSTER = 'not_in_roster'
HOST_WALKER_ALONE = 'host_walker_on_foot_force'
FOREIGN_IN_BATCH = 'foreign_walker_in_a_batch'


@dataclass(frozen=True)
class AnswerRules:
    """Per roster slot: the momentum bound of one step's answer (N s), foreign or not."""

    bound: np.ndarray
    foreign: np.ndarray
    any_foreign: bool = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        object.__setattr__(self, 'any_foreign', bool(np.any(self.foreign)))

    @classmethod
    def of(cls, masses, foreign, h: float, speed_change: float) -> AnswerRules:
        m = np.asarray(masses, dtype=float)
        with np.errstate(over='ignore'):              # a bound switched off is inf
            return cls(m * (G * h + speed_change), np.asarray(foreign, dtype=bool))

    def admits_batch(self, slots: np.ndarray, continuous: np.ndarray, impulsive: np.ndarray,
                     h: float) -> bool:
        """True only if every answer of a host's batch is taken as it is (the common step).

        Every slot a host walker's (none unknown, -1, or foreign), both force
        parts finite and within the momentum bound: ``c + i`` is finite only
        where both parts are, and its momentum is :meth:`broken`'s.  False
        sends the caller to the answer-by-answer rules (an overflowing
        ``c + i`` of finite parts is left to them).  One pass over the batch,
        where the full rules take a dozen: this runs on the lockstep's
        critical path every step.
        """
        if not len(slots) or slots.min() < 0 or (self.any_foreign
                                                 and self.foreign[slots].any()):
            return False
        total = continuous + impulsive
        with np.errstate(over='ignore', invalid='ignore'):
            return bool(np.isfinite(total).all()
                        and (np.abs(total) * h <= self.bound[slots]).all())

    def broken(self, slots: np.ndarray, continuous, impulsive, h: float) -> list[str | None]:
        """The answer rule each answer breaks (None: none), not counting the channel or step."""
        c, i = np.asarray(continuous, dtype=float), np.asarray(impulsive, dtype=float)
        finite = np.isfinite(c) & np.isfinite(i)
        with np.errstate(over='ignore', invalid='ignore'):
            momentum = np.abs(c + i) * h
        over = finite & ~(momentum <= self.bound[slots])
        if not (over.any() or not finite.all()):
            return [None] * len(slots)
        return [NOT_FINITE if not f else MOMENTUM if o else None
                for f, o in zip(finite, over, strict=True)]


def received(continuous: float, impulsive: float) -> dict:
    """What an answer carried, for the event that rejects its walker."""
    return {'continuous_n': repr(float(continuous)), 'impulsive_n': repr(float(impulsive))}


def same(a, b) -> bool:
    """Two answers bit for bit (NaN equal to NaN): a copy, not a second answer."""
    return np.array(a, dtype=float).tobytes() == np.array(b, dtype=float).tobytes()


def finite_state(*values) -> bool:
    """Every value finite (a deck state the run can go on from)."""
    return all(math.isfinite(float(v)) for v in np.ravel(np.asarray(values, dtype=float)))
