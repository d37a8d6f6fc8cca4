"""The deck master: the bridge's side of one coupling step, without ROS.

The lockstep sequence exists here once.  The ``/bridge`` node only moves
bytes between DDS and a :class:`DeckMaster`; the in-process reference loop
(``crowdbridge_bringup.reference``) wires the same object to
:class:`pedestrian_node.crowd_host.CrowdHost` objects directly, so "the
reference loop equals the ROS run" is a property of one implementation.

Step ``k`` of a :class:`DeckMaster`:

1. :meth:`begin_step` -- the roster decides who is on the deck at ``t_k``
   (joins and leaves become events) and the deck state at ``t_k`` is what
   the walkers are sent;
2. :meth:`answer` -- replies arrive, in any order and batching;
3. :meth:`complete_step` -- once every active walker has answered, the deck
   is advanced exactly under the summed force (roster order), and the next
   step begins, unless the run is over.

On a span with modes (``crowdbridge_protocol.span``) the deck state is the
modal coordinates (arrays over the modes) and each walker's force enters
every mode through the mean of the mode's shape along the path the walker
covers in the step; a span of one ``uniform`` mode is the point deck and
steps exactly as it.

:meth:`declare_lost` drops walkers that stopped answering (the node decides
when, on wall-clock time; the core has no clock).  :meth:`answer_batch` and
:meth:`answer_single` take the two channels' answers through the answer
rules of :mod:`.answers`: an answer that breaks one rejects its walker, an
answer on the wrong channel or for another step is ignored and counted.  A
deck that would become non-finite stops the run (:attr:`DeckMaster.failure`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from crowdbridge_protocol import topics
from crowdbridge_protocol.deck_motion import DeckSample
from crowdbridge_protocol.parameters import ParameterError
from crowdbridge_protocol.span import Crossings, PathWeights, Span

from . import answers
from .answers import AnswerRules
from .deck import DeckIntegrator, DeckParameters, ModalIntegrator
from .lockstep import Roster
from .parameters import BRIDGE_PARAMETERS, MOTIONS


@dataclass(frozen=True)
class SineMotion:
    """A prescribed deck motion ``y = A sin(2 pi f t + phase)`` (a shaking treadmill, SI)."""

    amplitude: float     # m
    frequency: float     # Hz
    phase: float = 0.0   # rad

    def __post_init__(self):
        if not (math.isfinite(self.amplitude) and self.amplitude >= 0.0):
            raise ValueError(f'the treadmill amplitude must be >= 0 m, got {self.amplitude!r}')
        if not (math.isfinite(self.frequency) and self.frequency > 0.0):
            raise ValueError(f'the treadmill frequency must be > 0 Hz, got {self.frequency!r}')

    def state(self, t: float) -> tuple[float, float, float]:
        """Displacement, velocity and acceleration at ``t`` (s)."""
        w = 2 * math.pi * self.frequency
        arg = w * t + self.phase
        a_sin, a_cos = self.amplitude * math.sin(arg), self.amplitude * math.cos(arg)
        return a_sin, w * a_cos, -w * w * a_sin


@dataclass(frozen=True)
class Event:
    """Something that happened to a walker or the run, for ``/crowd/events``."""

    who: str             # '/bridge' or '/crowd/<walker>'
    kind: str            # topics.EVENT_*
    values: dict = field(default_factory=dict)


class DeckMaster:
    """Roster, exact deck integrator and the step sequence of one run."""

    def __init__(self, deck: DeckParameters, coupling_step_ns: int, steps: int, roster: Roster,
                 initial_displacement: float = 0.0, initial_velocity: float = 0.0,
                 motion: SineMotion | None = None, span: Span | None = None,
                 crossings: Crossings | None = None, initial_mode: int = 0,
                 rules: AnswerRules | None = None):
        if coupling_step_ns <= 0:
            raise ValueError(f'coupling step must be > 0 ns, got {coupling_step_ns!r}')
        self.span = span if span is not None and not span.is_point else None
        if self.span is not None and motion is not None:
            raise ParameterError('a prescribed deck motion (a treadmill) has no span: leave out '
                                 'modes or the motion')
        if self.span is not None and (crossings is None or len(crossings.position)
                                      != len(roster)):
            raise ParameterError('a span needs every roster walker\'s position, direction, '
                                 'speed and lane')
        self.crossings = crossings
        self.deck = deck
        self.h_ns = int(coupling_step_ns)
        self.h = self.h_ns * 1e-9
        self.integrator = DeckIntegrator(deck, self.h)
        self.roster = roster
        self.steps = max(1, int(steps))
        self.step = 0
        self.motion = motion
        self.y = float(initial_displacement)
        self.v = float(initial_velocity)
        self.a = self.integrator.acceleration(self.y, self.v, 0.0)
        if motion is not None:
            self.y, self.v, self.a = motion.state(0.0)
        self.peak = abs(self.y)
        self.on_deck_peak = 0            # the most walkers on the deck in one step
        if self.span is not None:
            self._paths = PathWeights(self.span, crossings)
            self.modal = ModalIntegrator(
                [DeckParameters(m.mass, m.damping, m.stiffness) for m in self.span.modes], self.h)
            n = len(self.span.modes)
            if not 0 <= initial_mode < n:
                raise ParameterError(f'initial_mode {initial_mode} of a span of {n} mode(s)')
            # the initial displacement and velocity are those of one mode, the first by default
            self.q, self.qd = np.zeros(n), np.zeros(n)
            self.q[initial_mode], self.qd[initial_mode] = self.y, self.v
            self.qdd = self.modal.acceleration(self.q, self.qd, np.zeros(n))
            self.mode_peaks = np.abs(self.q)
        self.done = False
        self.stop_requested = False
        self.rules = rules if rules is not None else AnswerRules.of(
            np.full(len(roster), DEFAULT_MASS), np.zeros(len(roster), dtype=bool), self.h,
            DEFAULT_SPEED_CHANGE)
        self.ignored: dict[str, int] = {}      # answers not used, by reason
        self._ignored_told: set = set()         # (walker, reason) already evented
        self.failure: str | None = None         # why the run stopped, if the deck could not go on
        self._last_single: dict[int, tuple] = {}   # foreign slot -> (t_ns, continuous, impulsive)
        self._reject_next: dict[int, tuple] = {}   # rejected from the next step on

    @property
    def t_ns(self) -> int:
        return self.step * self.h_ns

    @property
    def complete(self) -> bool:
        """Every active walker has answered the current step."""
        return self.roster.complete

    def started_event(self) -> Event:
        return Event('/bridge', topics.EVENT_STARTED, {
            'walkers': str(len(self.roster)), 'coupling_step_s': repr(self.h),
            'duration_s': repr(self.steps * self.h),
            'deck_natural_frequency_rad_s': repr(self.deck.natural_frequency),
            'motion': 'free' if self.motion is None else
            f'sine {self.motion.amplitude!r} m {self.motion.frequency!r} Hz'})

    def begin_step(self) -> tuple[DeckSample, list[Event]]:
        """Start the current step: who is on the deck, and the state they are sent."""
        for slot in self._reject_next:         # answered twice in the last step
            self.roster.reject(slot)
        self._reject_next.clear()
        outcome = self.roster.begin_step(self.step, self.t_ns)
        self.on_deck_peak = max(self.on_deck_peak, self.roster.pending)
        events = [Event(f'/crowd/{n}', topics.EVENT_JOINED) for n in outcome.joined]
        events += [Event(f'/crowd/{n}', topics.EVENT_LEFT) for n in outcome.left]
        if self.span is not None:            # the modal coordinates, mode by mode
            return DeckSample(self.t_ns, self.q.copy(), self.qd.copy(), self.qdd.copy()), events
        return DeckSample(self.t_ns, self.y, self.v, self.a), events

    def answer(self, slots, t_ns: int, continuous, impulsive) -> bool:
        """Replies of the walkers in roster ``slots`` for ``t_ns``; True once the step is complete.

        No answer rules: for a caller that checked them (:meth:`answer_batch`).
        Replies for another step, from walkers not on the deck, lost, or
        answering twice are ignored (see :meth:`Roster.answer`).
        """
        self.roster.answer(slots, t_ns, continuous, impulsive)
        return self.roster.complete

    # -- the two channels, through the answer rules ---------------------------------------
    def _ignore(self, reason: str, count: int, who: str | None = None) -> list[Event]:
        self.ignored[reason] = self.ignored.get(reason, 0) + count
        if who is None or (who, reason) in self._ignored_told:
            return []
        self._ignored_told.add((who, reason))
        return [Event(f'/crowd/{who}', topics.EVENT_IGNORED, {'reason': reason})]

    def _rejection_event(self, slot: int, reason: str, continuous: float,
                         impulsive: float) -> Event:
        return Event(f'/crowd/{self.roster.names[slot]}', topics.EVENT_REJECTED, {
            'reason': reason, **answers.received(continuous, impulsive),
            'momentum_bound_n_s': repr(float(self.rules.bound[slot]))})

    def _reject(self, slot: int, reason: str, continuous: float, impulsive: float) -> Event:
        self.roster.reject(slot)
        return self._rejection_event(slot, reason, continuous, impulsive)

    def answer_batch(self, slots: np.ndarray, t_ns: int, continuous, impulsive,
                     host: str = '') -> list[Event]:
        """A host's batch of answers (roster ``slots``, -1 for unknown names): its events."""
        if t_ns != self.roster.step_ns:
            return self._ignore(answers.STALE, len(slots))
        continuous = np.asarray(continuous, dtype=float)
        impulsive = np.asarray(impulsive, dtype=float)
        if self.rules.admits_batch(slots, continuous, impulsive, self.h):
            self.roster.answer(slots, t_ns, continuous, impulsive)
            return []
        events = []
        keep = slots >= 0
        if not keep.all():
            events += self._ignore(answers.NOT_IN_ROSTER, int((~keep).sum()), host or None)
        foreign = keep.copy()
        foreign[keep] = self.rules.foreign[slots[keep]]
        if foreign.any():
            for k in np.flatnonzero(foreign):
                events += self._ignore(answers.FOREIGN_IN_BATCH, 1, self.roster.names[slots[k]])
            keep &= ~foreign
        if not keep.all():
            slots, continuous, impulsive = slots[keep], continuous[keep], impulsive[keep]
        broken = self.rules.broken(slots, continuous, impulsive, self.h)
        if any(broken):
            ok = np.array([b is None for b in broken])
            for k in np.flatnonzero(~ok):
                if self.roster.active[slots[k]]:
                    events.append(self._reject(int(slots[k]), broken[k], continuous[k],
                                               impulsive[k]))
            slots, continuous, impulsive = slots[ok], continuous[ok], impulsive[ok]
        self.roster.answer(slots, t_ns, continuous, impulsive)
        return events

    def answer_single(self, name: str, t_ns: int, continuous: float,
                      impulsive: float) -> list[Event]:
        """One walker's answer on ``/crowd/foot_force``: its events.

        A copy of the answer the walker gave last (its step and values, a
        TRANSIENT_LOCAL history replayed) is ignored and counted; a different
        answer for that step rejects the walker from the next step on (its
        first answer stands).  The second answer reaches the bridge before the
        walker's next one (one writer, in order), so that step is the same
        whatever the timing: the run stays deterministic.
        """
        slot = self.roster.index.get(name)
        if slot is None:
            return self._ignore(answers.NOT_IN_ROSTER, 1, name)
        if not self.rules.foreign[slot]:
            return self._ignore(answers.HOST_WALKER_ALONE, 1, name)
        r = self.roster
        last = self._last_single.get(slot)
        if last is not None and last[0] == t_ns:
            if answers.same(last[1:], (continuous, impulsive)):
                return self._ignore(answers.REPEAT, 1)
            if not r.active[slot]:
                return []
            if t_ns == r.step_ns:              # its first answer stands for this step
                self._reject_next[slot] = (continuous, impulsive)
                return [self._rejection_event(slot, answers.TWICE, continuous, impulsive)]
            return [self._reject(slot, answers.TWICE, continuous, impulsive)]
        if t_ns != r.step_ns:
            return self._ignore(answers.STALE, 1)
        if not r.active[slot] or slot in self._reject_next:   # off the deck, lost, rejected
            return []
        broken = self.rules.broken(np.array([slot]), [continuous], [impulsive], self.h)[0]
        if broken is not None:
            return [self._reject(slot, broken, continuous, impulsive)]
        self._last_single[slot] = (t_ns, continuous, impulsive)
        r.answer(np.array([slot]), t_ns, [continuous], [impulsive])
        return []

    def complete_step(self) -> None:
        """Advance the deck exactly under the step's summed force; then the next step."""
        with np.errstate(over='ignore', invalid='ignore'):   # a deck gone non-finite: _fail
            if self.span is not None:
                self._complete_modal_step()
            else:
                self._complete_point_step()
        if self.failure is not None:
            self.done = True
            return
        self.step += 1
        if self.step >= self.steps or self.stop_requested:
            self.done = True

    def modal_forces(self) -> tuple[np.ndarray, np.ndarray]:
        """(continuous, total) modal force of each mode in this step, N.

        Each walker's force times the mean of the mode's shape along the path
        it covers in the step (``Span.weights``), summed over the roster array.
        """
        r = self.roster
        on = np.flatnonzero(r.active)          # the others' forces are 0: no shapes for them
        w = self._paths.step(self.t_ns, self.h_ns, on)
        return w @ r.continuous[on], w @ (r.continuous[on] + r.impulsive[on])

    def _complete_modal_step(self) -> None:
        continuous, total = self.modal_forces()
        q, qd = self.modal.advance(self.q, self.qd, total)
        qdd = self.modal.acceleration(q, qd, continuous)
        if not answers.finite_state(q, qd, qdd):
            return self._fail(total)
        self.q, self.qd, self.qdd = q, qd, qdd
        self.mode_peaks = np.maximum(self.mode_peaks, np.abs(self.q))
        self.y, self.v, self.a = float(self.q[0]), float(self.qd[0]), float(self.qdd[0])
        self.peak = float(self.mode_peaks.max())

    def _complete_point_step(self) -> None:
        continuous, total = self.roster.forces()
        if self.motion is not None:            # prescribed: the forces move nothing
            self.y, self.v, self.a = self.motion.state((self.step + 1) * self.h_ns * 1e-9)
        else:
            y, v = self.integrator.advance(self.y, self.v, total)
            # The acceleration sent for t_{k+1} uses the continuous force only:
            # an impulse is a spike in the interval, not a force at t_{k+1}.
            a = self.integrator.acceleration(y, v, continuous)
            if not answers.finite_state(y, v, a):
                return self._fail(total)
            self.y, self.v, self.a = y, v, a
        self.peak = max(self.peak, abs(self.y))

    def _fail(self, force) -> None:
        """The deck would become non-finite: the run stops here, its last state kept."""
        self.failure = (f'the deck would become non-finite in step {self.step} '
                        f'(t = {self.t_ns * 1e-9:g} s) under a summed force of '
                        f'{np.ravel(force).tolist()} N; the run stops here')
        self.stop_requested = True

    def declare_lost(self, timeout_s: float) -> list[Event]:
        """Drop every active walker that has not answered the current step."""
        missing = self.roster.missing()
        self.roster.declare_lost(missing)
        return [Event(f'/crowd/{n}', topics.EVENT_LOST, {'timeout_s': repr(timeout_s)})
                for n in missing]

    def finished_event(self) -> Event:
        lost = self.roster.lost_names
        return Event('/bridge', topics.EVENT_FINISHED, {
            'steps': str(self.step), 'walkers_lost': str(len(lost)),
            'walkers_rejected': str(len(self.roster.rejected_names)),
            'stopped_early': str(self.step < self.steps)})

    def summary(self) -> dict:
        """The physics of the run so far (the node adds its wall-clock figures)."""
        return {
            'steps': self.step,
            'steps_planned': self.steps,
            'simulated_seconds': self.step * self.h,
            'stopped_early': self.step < self.steps,
            'walkers': len(self.roster),
            'walkers_lost': self.roster.lost_names,
            'walkers_rejected': self.roster.rejected_names,
            'answers_ignored': dict(sorted(self.ignored.items())),
            'failure': self.failure,
            'walkers_on_deck_peak': self.on_deck_peak,
            'deck_peak_m': self.peak,
            'final_deck': {'position_m': self.y, 'velocity_m_s': self.v},
            'deck_natural_frequency_hz': self.deck.natural_frequency / (2 * math.pi),
            **({} if self.span is None else {
                'mode_peaks_m': [float(p) for p in self.mode_peaks],
                'mode_frequencies_hz': [m.frequency for m in self.span.modes]}),
        }


#: the answer rules' defaults (the /bridge table's, for a DeckMaster made without rules)
DEFAULT_MASS = BRIDGE_PARAMETERS['foreign_walker_mass'].default
DEFAULT_SPEED_CHANGE = BRIDGE_PARAMETERS['max_lateral_speed_change'].default


def rules_from(parameters: dict, roster: Roster, h: float) -> AnswerRules:
    """The answer rules of a ``/bridge`` section: masses, foreign walkers, the speed bound."""
    n = len(roster)
    masses = parameters.get('walker_masses') or [parameters.get('foreign_walker_mass',
                                                                 DEFAULT_MASS)] * n
    if len(masses) != n:
        raise ParameterError(f'walker_masses has {len(masses)} entries, the roster {n}')
    foreign = np.zeros(n, dtype=bool)
    for name in parameters.get('foreign_walkers') or []:
        if name in roster.index:
            foreign[roster.index[name]] = True
    masses = np.where(foreign, parameters.get('foreign_walker_mass', DEFAULT_MASS), masses)
    return AnswerRules.of(masses, foreign, h,
                          parameters.get('max_lateral_speed_change', DEFAULT_SPEED_CHANGE))


def roster_from(names, join_times, leave_times) -> Roster:
    """A roster from parameter-file values (s; leave ``topics.STAYS`` or inf: stays)."""
    return Roster(names, [topics.to_ns(t) for t in join_times],
                  [topics.leave_ns(t) for t in leave_times])


def motion_from(parameters: dict) -> SineMotion | None:
    """The deck's prescribed motion from bridge parameters (None: it moves freely)."""
    kind = parameters.get('motion', 'free')
    if kind not in MOTIONS:
        raise ParameterError(f'motion must be one of {", ".join(MOTIONS)}, got {kind!r}')
    if kind == 'free':
        return None
    try:
        return SineMotion(parameters.get('motion_amplitude', 0.0),
                          parameters.get('motion_frequency', 1.0),
                          parameters.get('motion_phase', 0.0))
    except ValueError as exc:
        raise ParameterError(str(exc)) from None
