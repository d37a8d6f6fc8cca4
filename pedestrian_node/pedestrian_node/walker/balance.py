"""Balance laws: what owns a walker's lateral foot placement at each heel-strike.

The energy-optimal gait gives a walker its nominal motion (step time,
push-off, where the next foot goes) and the step-to-step feedback designed
on it (:mod:`.design`, one LQR over the whole mirrored state).  A *balance
law* decides what of that feedback the walker keeps and where its next foot
goes sideways.  It is chosen per walker (``balance``; shares of a crowd as
for ``gait_mode``) and works with every ``gait_mode``: it only acts at the
walker's transitions, whatever gait the walker is on.

Laws (:data:`LAWS`, by the name the ``balance`` parameter uses):

- ``deck``: the gait's own LQR, designed with a feed-forward on the deck's
  sway (a fixed-ground gait is re-designed for the sway frequency,
  :func:`.design.on_swaying_deck`);
- ``body``: the gait's own LQR, designed on the body's state alone (still
  ground);
- ``hof``: Hof's constant-margin law (Hof et al. 2007; the law of the
  pedestrian models of Macdonald 2009 and Belykh et al. 2021): the new
  foot is placed a margin ``b`` beyond the extrapolated centre of mass,
  ``z_foot = z + v_z / w0 + side * b`` in the deck frame (``z``, ``v_z``
  the body's lateral position and velocity relative to the deck, ``w0 =
  sqrt(g / l)``: 1 in the walker's own units), ``side`` the side of the new
  foot.  It replaces the gait's lateral placement *and* the lateral part of
  the push-off feedback (the push-off keeps the gait's sagittal gains); the
  step time stays the gait's (or the phase capture's, under ``reoptimise``);
- ``hof_timing``: ``hof``, and the step time adapted at heel-strike so that
  the leg keeps its forward reach (a law of our own, :class:`MarginAndTiming`);
- ``hof_stepping``: ``hof`` within the limits of the human stepping strategy
  (Hof et al. 2010): where the extrapolated centre of mass gets further than
  the stepping range from the stance foot, the walker takes its next step at
  once, no sooner than the stepping latency after its last heel-strike and
  once its new leg can reach the deck (:class:`SteppingStrategy`).  The early
  step is for that one step; the next starts on the gait's time again.  Where
  the walker also re-optimises, the early step wins over the phase capture's
  step time: it only acts where the walker would otherwise fall.

A new law is a subclass of :class:`BalanceLaw` added to :data:`LAWS` and,
if it has a per-walker constant, a row in the biped's parameter table named in
its :attr:`~BalanceLaw.constants` (``docs/model.md`` §12 says how).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

#: the mirrored-state components (``design.Controller.fixed_point``) that are sagittal
SAGITTAL = (0, 2)        # rx (forward distance to the stance foot), vx


@dataclass(frozen=True)
class BalanceLaw:
    """A balance law: how it designs the gait's feedback and where it puts the next foot."""

    name: ClassVar[str]
    description: ClassVar[str]
    #: the gait's feedback carries the deck's sway (a feed-forward) for this law
    designs_for_sway: ClassVar[bool] = False
    #: the law places the foot sideways itself (else the gait's LQR does)
    owns_lateral: ClassVar[bool] = False
    #: the law sets the time of the step it starts (else the gait, or the phase capture)
    owns_step_time: ClassVar[bool] = False
    #: the law may end a step early, in stance (:meth:`early_step`)
    steps_early: ClassVar[bool] = False
    #: the per-walker constants the law reads, ``(parameter, 'length' | 'time' | 'ratio')``:
    #: rows of the biped's parameter table, handed to the crowd in each walker's own units
    constants: ClassVar[tuple[tuple[str, str], ...]] = ()

    def feedback_gains(self, gains: np.ndarray) -> np.ndarray:
        """The gait's feedback gains (``2 x n``: push-off, lateral foot) this law walks with."""
        return gains

    def foot_placement(self, lateral: np.ndarray, velocity: np.ndarray, side: np.ndarray,
                       margin: np.ndarray, omega: float | np.ndarray = 1.0) -> np.ndarray:
        """Lateral position of the new foot, deck frame, for a law that owns it.

        ``lateral`` and ``velocity``: the centre of mass's lateral position and
        velocity relative to the deck at the instant the foot is placed;
        ``side`` +1 where the new foot goes to the left of the old one, -1 to
        the right; ``margin`` each walker's margin; ``omega`` the pendulum's
        ``sqrt(g / l)`` (1 in a walker's own units).  Any consistent units.
        """
        raise NotImplementedError(f'balance law {self.name!r} leaves the foot to the gait')


@dataclass(frozen=True)
class DeckFeedForward(BalanceLaw):
    name = 'deck'
    description = ("the gait's LQR with a feed-forward on the deck's sway (fixed-ground "
                   'gaits are re-designed for the sway frequency)')
    designs_for_sway = True


@dataclass(frozen=True)
class BodyFeedback(BalanceLaw):
    name = 'body'
    description = "the gait's LQR on the body's own state only (designed for still ground)"


@dataclass(frozen=True)
class ConstantMargin(BalanceLaw):
    """Hof's law: the next foot a margin beyond the extrapolated centre of mass."""

    name = 'hof'
    description = ("Hof's constant margin: the new foot a margin b beyond the extrapolated "
                   'centre of mass z + v/w0 (deck frame); push-off keeps its sagittal feedback')
    owns_lateral = True

    def feedback_gains(self, gains):
        # the push-off keeps its sagittal gains; the lateral foot is the law's own
        kept = np.zeros_like(gains)
        kept[0, list(SAGITTAL)] = gains[0, list(SAGITTAL)]
        return kept

    def foot_placement(self, lateral, velocity, side, margin, omega=1.0):
        return extrapolated_com(lateral, velocity, omega) + side * margin


@dataclass(frozen=True)
class MarginAndTiming(ConstantMargin):
    """Hof's law with the step time adapted so that the leg's reach stays the same."""

    name = 'hof_timing'
    description = ("hof, and the step time adapted: a step whose new foot lands further "
                   'sideways from the centre of mass than on still ground comes earlier')
    owns_step_time = True
    constants = (('step_time_bound', 'ratio'),)

    def step_time(self, nominal: np.ndarray, step_length: np.ndarray, offset: np.ndarray,
                  margin: np.ndarray, step_time_bound: np.ndarray) -> np.ndarray:
        """The time of the step now starting (walker units), within a share of ``nominal``.

        ``step_time_bound``: that share, each walker's (the law's constant).

        On still ground the linear pendulum under Hof's law places the new foot
        ``w = b (1 + e^{T}) / 2`` sideways of the centre of mass (half its step
        width).  A foot ``offset`` sideways instead leaves a forward reach
        ``sqrt(l^2 + w^2 - offset^2)`` for the same leg: the step ends
        ``(w^2 - offset^2) / (2 l)`` earlier in distance, ``T (w^2 - offset^2) /
        (2 l^2)`` in time (speed ``l / T``).
        """
        w = margin * (1.0 + np.exp(nominal)) / 2.0
        change = (w ** 2 - offset ** 2) / (2.0 * step_length ** 2)
        return nominal * (1.0 + np.clip(change, -step_time_bound, step_time_bound))


@dataclass(frozen=True)
class SteppingStrategy(ConstantMargin):
    """Hof's law within the stepping strategy's range: a step taken early, not a wider one."""

    name = 'hof_stepping'
    description = ("hof, and a step taken at once where the extrapolated centre of mass gets "
                   'further than the stepping range from the stance foot (no sooner than the '
                   'stepping latency after heel-strike; Hof et al. 2010)')
    steps_early = True
    constants = (('stepping_range', 'length'), ('stepping_latency', 'time'))

    def early_step(self, offset: np.ndarray, since_heel_strike: np.ndarray,
                   stepping_range: np.ndarray, stepping_latency: np.ndarray) -> np.ndarray:
        """Which walkers take their next step now.

        ``offset``: the extrapolated centre of mass sideways of the stance foot
        (deck frame); ``since_heel_strike``: the time the step has lasted;
        ``stepping_range`` and ``stepping_latency``: each walker's, by the names
        of :attr:`constants` (consistent units).
        """
        return (np.abs(offset) > stepping_range) & (since_heel_strike >= stepping_latency)


def extrapolated_com(lateral, velocity, omega=1.0):
    """Hof's extrapolated centre of mass ``z + v_z / w0`` (Hof et al. 2005), sideways.

    ``lateral``, ``velocity``: the centre of mass relative to the deck;
    ``w0 = sqrt(g / l)``, 1 in a walker's own units (leg length, ``sqrt(l/g)``).
    """
    return lateral + velocity / omega


#: the laws by the name the ``balance`` parameter uses
LAWS: dict[str, BalanceLaw] = {law.name: law for law in (DeckFeedForward(), BodyFeedback(),
                                                          ConstantMargin(), MarginAndTiming(),
                                                          SteppingStrategy())}


def law(name: str) -> BalanceLaw:
    """The balance law called ``name``, or a ValueError that lists the known ones."""
    try:
        return LAWS[name]
    except KeyError:
        raise ValueError(f'unknown balance law {name!r}; known: {", ".join(LAWS)}') from None
