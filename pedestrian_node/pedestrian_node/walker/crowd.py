"""Many biped walkers advanced together over coupling steps (non-dimensional, no ROS).

Each walker lives in its own units (its mass, leg length and ``sqrt(l/g)``);
the arrays hold one column per walker and the stance dynamics of
:mod:`..gait.biped` (the optimizer's equations, translated to numpy code in
:mod:`.stance`) run over all columns at once.  One
coupling step ``[t_k, t_k + h)`` of :meth:`WalkerCrowd.advance`:

1. **The deck it receives.**  The deck state at ``t_k`` replaces the walker's
   own extrapolation; the stance leg is re-imposed against it: ``|r| = 1`` by
   radial projection and zero leg-length rate by a correcting impulse along
   the leg, reported to the bridge like any impulse.  Many heel-strikes in
   the same instant then converge to the joint plastic collision with the
   deck within a coupling step or two, without any walker knowing the
   others or the deck's mass (the deck yields; the next deck state says by
   how much).
2. **Stance** with the deck's acceleration held over the step (one RK4
   step: the coupling step is 0.03 of the walker's time unit), until the
   step clock reaches the step time ``T``.
3. **The step-to-step transition at its exact time** inside the coupling
   step (never on the 10 ms grid): the controller samples the state just
   before push-off (:mod:`.design`), then push-off along the old leg, the
   new foot placed in the deck frame (forward so that the new leg is exactly
   1 long), plastic heel-strike against the deck velocity the walker knows.
4. Stance for the rest of the coupling step.

The answer is the lateral force on the deck: the continuous part from the
change of the body's lateral momentum (gravity is vertical, so the leg
alone changes it) less the impulses, and the impulses / h, separately.

**Realised cost** per stride, from what the walker did: resting, the work
of every impulse ``I (ldot_minus + ldot_plus) / 2`` weighted by the
muscles' efficiencies, ``0.026 int F dt`` and the swing term of
``docs/model.md`` §7.  A heel-strike's and a correction's ``ldot_plus`` is the
true one, which the walker sees at the next coupling step (the deck has
yielded by then): their work is booked then.  Push-off's is booked at once
against the deck velocity the walker knows (the share of it that goes into
the deck's yield, ``mu I^2 e_z^2 / 2``, is not seen by the walker).

**Falls** (:data:`FALLS`): the leg would pull (``F < 0`` in stance, or a
heel-strike would need a pulling impulse), the next foot cannot be placed
(no forward position makes the leg 1 long), or the body leaves the envelope
of walking (:class:`Envelope`, each walker's): lower than its
``min_height``, further than its ``max_lean`` sideways from the stance foot,
or moving backwards.  A fallen walker steps off: it exerts no more force.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from crowdbridge_protocol import topics

from ..gait import cost as metabolic
from ..gait.biped import NX, VX, VY, VZ, ZP, ZPD, J, X, Y, Z
from . import push_off, stance
from .balance import LAWS, BalanceLaw, extrapolated_com
from .cycle import sampled_step, sampled_steps
from .design import Controller

SUBSTEPS = 1
FALLS = ('leg_pull', 'foot_placement', 'envelope')


@dataclass(frozen=True)
class Envelope:
    """Each walker's envelope of walking and the reach of its feedback (leg lengths).

    ``min_height``: lower than this the walker has fallen; ``max_lean``:
    further than this sideways of its stance foot; ``foot_correction``: the
    gait's feedback moves the new foot sideways by at most this from the
    gait's (the biped's parameter table: ``fall_height``, ``fall_lean``,
    ``foot_correction``).
    """

    min_height: np.ndarray
    max_lean: np.ndarray
    foot_correction: np.ndarray


#: statistics of a completed stride, in this order (msgs_doc: /crowd/strides)
STRIDE_FIELDS = topics.STRIDE_FIELDS


@dataclass
class Strides:
    """Strides completed in one coupling step: walker indices and their statistics."""

    walkers: np.ndarray              # indices into the crowd
    values: np.ndarray               # len(walkers) x len(STRIDE_FIELDS), non-dimensional


@dataclass
class StepResult:
    """One coupling step of the crowd (non-dimensional, per walker in its own units)."""

    lateral_momentum: np.ndarray     # continuous part of the momentum given to the deck
    impulse: np.ndarray              # impulsive part (lateral, on the deck)
    phase: np.ndarray                # stride phase at the end of the step, rad
    strides: Strides
    fell: np.ndarray                 # indices of walkers that fell in this step
    fall_reasons: list


class WalkerCrowd:
    """The state of ``n`` walkers, each replaying a nominal gait with its controller."""

    def __init__(self, controllers: list[Controller], gait_index: np.ndarray,
                 first_side: np.ndarray, initial_phase: np.ndarray,
                 balance: list[BalanceLaw] | None = None, margin: np.ndarray | None = None,
                 policy=None, constants: dict[str, np.ndarray] | None = None, *,
                 envelope: Envelope, planned: np.ndarray | None = None):
        """Walkers on their gaits; ``balance`` and ``margin`` their balance laws.

        ``balance``: each walker's law (default ``deck``); ``margin``: each
        walker's margin for a law that has one (leg lengths); ``constants``:
        the laws' other per-walker constants by name (``BalanceLaw.constants``),
        in each walker's units; ``envelope``: each walker's :class:`Envelope`;
        ``planned``: the walkers whose push-off is planned one step ahead
        (:mod:`.push_off`; those whose law places the foot, on fixed-ground gaits).
        ``policy``: what
        acts at every push-off before the controller (the re-optimiser,
        :meth:`.reoptimise.Reoptimiser.at_push_off`): it may switch walkers'
        gaits and returns the walkers whose next step it times, and the times.
        """
        n = len(gait_index)
        self.n = n
        self.controllers = controllers
        self.gait_index = np.asarray(gait_index, dtype=int)
        laws = list(balance) if balance is not None else [LAWS['deck']] * n
        self.laws = sorted(set(laws), key=lambda b: b.name)
        self.law_index = np.array([self.laws.index(b) for b in laws], dtype=int)
        self.owns_lateral = np.array([b.owns_lateral for b in laws], dtype=bool)
        self.owns_step_time = np.array([b.owns_step_time for b in laws], dtype=bool)
        self.margin = np.zeros(n) if margin is None else np.asarray(margin, dtype=float)
        self.steps_early = np.array([b.steps_early for b in laws], dtype=bool)
        self.constants = dict(constants or {})
        self.envelope = envelope
        self.stepped_early = np.zeros(n, dtype=bool)   # the step under way was cut short
        # each walker's nominal step and feedback (padded to 6 states: a still-ground
        # gait has no deck gains), from its gait: see _adopt
        self.step_time, self.push_off, self.deck_mu = np.zeros(n), np.zeros(n), np.zeros(n)
        self.next_foot = np.zeros((2, n))
        self.moving_deck = np.zeros(n, dtype=bool)
        self.gains = np.zeros((n, 2, 6))
        self.fixed_point = np.zeros((n, 6))
        self.planned = (np.zeros(n, dtype=bool) if planned is None
                        else np.asarray(planned, dtype=bool) & self.owns_lateral)
        self.plans = np.zeros(n, dtype=bool)          # planned, on the gait walked now
        self.plan_target = np.zeros((4, n))           # the law's periodic gait, x*_law
        self._adopt(np.arange(n))
        self.pending_gait = np.full(n, -1)          # a gait to switch to at the next push-off
        self.policy = policy
        self.first_side = np.where(np.asarray(first_side) < 0, -1.0, 1.0)
        self.initial_phase = np.mod(np.asarray(initial_phase, dtype=float), 2 * math.pi)
        self.s = np.zeros((NX, n))
        self.foot = np.zeros((2, n))
        self.swing_from = np.zeros((2, n))     # where the swinging foot left the deck
        self.sigma = np.ones(n)
        self.tau = np.zeros(n)
        self.started = np.zeros(n, dtype=bool)
        self.fallen = np.zeros(n, dtype=bool)
        self.fall_reason = [''] * n
        # deferred impulse work: impulse and its ldot_minus, booked at the next step
        self.pending_impulse = np.zeros(n)
        self.pending_ldot = np.zeros(n)
        # the stride under way
        self.stride_open = np.zeros(n, dtype=bool)
        self.stride_t = np.zeros(n)
        self.stride_x = np.zeros(n)
        self.stride_j = np.zeros(n)
        self.work_pos = np.zeros(n)
        self.work_neg = np.zeros(n)
        self.swing = np.zeros(n)
        self.clock = np.zeros(n)               # walker time since joining
        # the canonical steps walkers start from, built now rather than at the first
        # coupling step (a co-simulation's stepping paid ~40 ms per distinct gait there)
        sampled_steps([c.gait for c in controllers])

    def _adopt(self, idx):
        """Walkers ``idx`` take the nominal step and feedback of their ``gait_index``."""
        for i in np.atleast_1d(idx):
            c = self.controllers[self.gait_index[i]]
            g, k = c.gait, c.gains.shape[1]
            self.step_time[i], self.push_off[i] = g.step_time, g.push_off
            self.next_foot[:, i] = g.next_foot
            self.moving_deck[i], self.deck_mu[i] = g.moving_deck, g.platform[2]
            self.gains[i] = 0.0
            self.fixed_point[i] = 0.0
            self.gains[i, :, :k] = self.laws[self.law_index[i]].feedback_gains(c.gains)
            self.fixed_point[i, :k] = c.fixed_point
        idx = np.atleast_1d(idx)
        self.plans[idx] = self.planned[idx] & ~self.moving_deck[idx]
        for g, law, m in self._groups(idx, self.plans[idx]):
            group = idx[m]
            self.plan_target[:, group] = push_off.law_fixed_point(
                self.controllers[g].gait, self.laws[law], self.margin[group])

    def gait_number(self, controller: Controller) -> int:
        """The index of ``controller`` among the crowd's gaits (added if new)."""
        if controller not in self.controllers:
            self.controllers.append(controller)
        return self.controllers.index(controller)

    def switch(self, idx, controller: Controller) -> None:
        """Walkers ``idx`` walk ``controller``'s gait from their next step on.

        The switch takes effect at the next push-off: the controller of the new
        gait chooses that push-off and foot placement, so the walker's first step
        on the new gait is its transition.  (For re-optimising walkers.)
        """
        self.pending_gait[np.atleast_1d(idx)] = self.gait_number(controller)

    def deck_phase_error(self, idx):
        """Deck phase error (rad) of walkers ``idx`` on deck-locked gaits against their gait."""
        idx = np.atleast_1d(idx)
        return self.phase_error(idx, self.gait_index[idx])[0]

    def deck_amplitude(self, idx):
        """The deck's sway amplitude as walkers ``idx`` feel it now: ``|(zp, zp'/w)|``.

        ``w`` is the deck frequency of each walker's (deck-locked) gait; exact for
        a deck swaying as a sine at that frequency, without any history.
        """
        idx = np.atleast_1d(idx)
        omega = np.sqrt([self.controllers[g].gait.platform[0] for g in self.gait_index[idx]])
        return np.hypot(self.s[ZP, idx], self.s[ZPD, idx] / omega)

    def phase_error(self, ev, gaits):
        """Deck phase error of walkers ``ev`` against the gaits ``gaits`` (indices), and w."""
        s, sig = self.s, self.sigma[ev]
        omega = np.array([math.sqrt(self.controllers[g].gait.platform[0]) for g in gaits])
        star = np.array([self.controllers[g].fixed_point[4:6] for g in gaits])
        actual = np.arctan2(omega * sig * s[ZP, ev], sig * s[ZPD, ev])
        wanted = np.arctan2(omega * star[:, 0], star[:, 1])
        return np.angle(np.exp(1j * (actual - wanted))), omega

    # -- starting ---------------------------------------------------------------
    def start(self, idx, zp, zpd):
        """Put walkers ``idx`` on their gait at their initial phase, on the deck state given.

        **Start rule.**  The body's position relative to its stance foot and its
        velocity are the gait's at that point of its stride (mirrored for the
        second step, and for a walker whose first foot is the other one), the
        velocity inertial: a walker steps onto a swaying deck with the lateral
        velocity its gait has (on fixed ground, the one it walked up with), not
        carried along by the deck.  The deck is the deck it finds; the first
        coupling step re-imposes the leg against it.  (Started with the deck's
        velocity added, most walkers fell within four steps on a 70 mm sway at
        1 Hz; this way none did.)
        """
        idx = np.atleast_1d(idx)
        for g in np.unique(self.gait_index[idx]):
            group = idx[self.gait_index[idx] == g]
            gait = self.controllers[g].gait
            t_grid, states = sampled_step(gait)
            frac = self.initial_phase[group] / (2 * np.pi)
            second = frac >= 0.5
            t0 = (frac - np.where(second, 0.5, 0.0)) * gait.stride_time
            body = np.array([np.interp(t0, t_grid, row) for row in states])
            sigma = self.first_side[group] * np.where(second, -1.0, 1.0)
            rz = body[Z] - body[ZP]                   # relative to the foot at the origin
            s = np.zeros((NX, group.size))
            s[X], s[Y], s[VX], s[VY] = body[X], body[Y], body[VX], body[VY]
            s[ZP], s[ZPD] = zp[group], zpd[group]
            s[Z] = s[ZP] + sigma * rz
            # the body's own (inertial) velocity of the gait at that point: a walker steps
            # on from where its gait would carry it, not carried along by the deck
            s[VZ] = sigma * body[VZ]
            self.s[:, group] = s
            self.foot[:, group] = 0.0
            self.swing_from[0, group] = -gait.next_foot[0]
            self.swing_from[1, group] = sigma * gait.next_foot[1]
            self.sigma[group] = sigma
            self.tau[group] = t0
        self.started[idx] = True
        self.stride_open[idx] = False

    # -- one coupling step ------------------------------------------------------
    def advance(self, active, h, zp, zpd, zpdd, deck_phase) -> StepResult:
        """Advance the ``active`` walkers by ``h`` (each its own units) on the deck given.

        ``zp, zpd, zpdd``: the deck's displacement, velocity and acceleration at
        the start of the step, in each walker's units; ``deck_phase``: its phase
        (rad), for the stride statistics.
        """
        n = self.n
        live = active & ~self.fallen
        joining = live & ~self.started
        if joining.any():
            self.start(np.flatnonzero(joining), zp, zpd)
        s = self.s
        impulse_z = np.zeros(n)                 # lateral impulses on the body this step
        strides_w, strides_v = [], []
        fell = []

        # 1. the deck received; the stance leg re-imposed against it
        idx = np.flatnonzero(live)
        if idx.size == n:
            idx = slice(None)                   # everyone: views, not copies
        s[ZP, idx] = zp[idx]
        s[ZPD, idx] = zpd[idx]
        vz0 = s[VZ].copy()
        e, ldot, r_len = stance.unit_leg(s[:, idx], self.foot[:, idx])
        self._book(idx, self.pending_impulse[idx], self.pending_ldot[idx], ldot)
        self.pending_impulse[idx] = 0.0
        s[X, idx] = self.foot[0, idx] + (s[X, idx] - self.foot[0, idx]) / r_len
        s[Y, idx] = s[Y, idx] / r_len
        lat = self.foot[1, idx] + s[ZP, idx]
        s[Z, idx] = lat + (s[Z, idx] - lat) / r_len
        correction = -ldot
        s[VX:ZP, idx] += correction * e
        impulse_z[idx] += correction * e[2]
        self.pending_impulse[idx] = correction
        self.pending_ldot[idx] = ldot

        # 2. stance up to the transition (or the end of the coupling step)
        if self.steps_early.any():
            self._step_early(live)
        to_event = np.maximum(self.step_time - self.tau, 0.0)
        event = live & (to_event < h)
        dt1 = np.where(event, to_event, h) * live
        self._stance(dt1, zpdd, slice(None) if live.all() else idx)

        # 3. the transitions, at their exact time
        ev = np.flatnonzero(event)
        if ev.size:
            reasons = self._transition(ev, impulse_z, strides_w, strides_v, deck_phase)
            for i, why in reasons:
                fell.append(i)
                self.fall_reason[i] = why

        # 4. the rest of the coupling step
        dt2 = np.where(event & ~self.fallen, h - to_event, 0.0)
        if ev.size:
            self._stance(dt2, zpdd, ev)
        self.tau = np.where(event, dt2, self.tau + np.where(live, h, 0.0))
        self.clock += np.where(live, h, 0.0)

        # falls in stance: the leg would pull, or the body left the envelope
        still = live & ~self.fallen
        force = stance.leg_force(s, self.foot, zpdd)
        r, _ = stance.leg(s, self.foot)
        pull = still & (force < 0.0)
        out = still & ~pull & ((s[Y] < self.envelope.min_height)
                               | (np.abs(r[2]) > self.envelope.max_lean) | (s[VX] <= 0.0))
        for mask, why in ((pull, 'leg_pull'), (out, 'envelope')):
            for i in np.flatnonzero(mask):
                self.fallen[i] = True
                self.fall_reason[i] = why
                fell.append(i)

        # on the deck: minus the body's lateral momentum change, less the impulses
        continuous = -np.where(live, (s[VZ] - vz0) - impulse_z, 0.0)
        impulsive = -np.where(live, impulse_z, 0.0)
        gone = self.fallen & live
        if gone.any():
            continuous[gone] = 0.0
            impulsive[gone] = 0.0
        phase = np.mod((self.tau + np.where(self.sigma == self.first_side, 0.0,
                                            self.step_time)) / (2 * self.step_time), 1.0)
        strides = Strides(np.array(strides_w, dtype=int),
                          np.array(strides_v).reshape(-1, len(STRIDE_FIELDS)))
        return StepResult(continuous, impulsive, 2 * math.pi * phase, strides,
                          np.array(sorted(set(fell)), dtype=int),
                          [self.fall_reason[i] for i in sorted(set(fell))])

    # -- pieces -------------------------------------------------------------------

    def _book(self, idx, impulse, ldot_minus, ldot_plus):
        """Book the work of impulses ``I (ldot_minus + ldot_plus) / 2`` of walkers ``idx``."""
        w = impulse * (ldot_minus + ldot_plus) / 2
        self.work_pos[idx] += np.maximum(w, 0.0)
        self.work_neg[idx] += np.minimum(w, 0.0)

    def _stance(self, dt, zpdd, idx=None):
        """Stance over ``dt`` (per walker), the deck acceleration held; ``idx``: only these."""
        if idx is None:
            idx = slice(None)
        s, foot, acc, sub = self.s[:, idx], self.foot[:, idx], zpdd[idx], dt[idx] / SUBSTEPS
        for _ in range(SUBSTEPS):
            s = stance.step(s, foot, acc, sub)
        frozen = self.fallen[idx] | (dt[idx] == 0.0)
        if frozen.any():                       # (the usual step has none: no 10-row where)
            s = np.where(frozen, self.s[:, idx], s)
        self.s[:, idx] = s                     # in place: callers hold self.s

    def _transition(self, ev, impulse_z, strides_w, strides_v, deck_phase):
        """Controller, push-off, foot placement, heel-strike for walkers ``ev``."""
        s = self.s
        falls = []
        retimed, next_step_time = (self.policy.at_push_off(self, ev) if self.policy is not None
                                   else ((), ()))
        switching = ev[self.pending_gait[ev] >= 0]
        if switching.size:
            self.gait_index[switching] = self.pending_gait[switching]
            self.pending_gait[switching] = -1
            self._adopt(switching)
        sig = self.sigma[ev]
        foot = self.foot[:, ev]
        before = s[:, ev]                       # their state just before push-off
        # the controller: mirrored state just before push-off
        rx = before[X] - foot[0]
        rz = sig * (before[Z] - foot[1] - before[ZP])
        vx = before[VX]
        vz = sig * (before[VZ] - before[ZPD])
        deck = np.where(self.moving_deck[ev], 1.0, 0.0)
        x = np.array([rx, rz, vx, vz, deck * sig * before[ZP], deck * sig * before[ZPD]]).T
        du = -np.einsum('nij,nj->ni', self.gains[ev], x - self.fixed_point[ev])
        push = np.maximum(self.push_off[ev] + du[:, 0], 0.0)
        if self.plans[ev].any():
            self._plan_push(ev, x, push)
        bound = self.envelope.foot_correction[ev]
        lateral = self.next_foot[1, ev] + np.clip(du[:, 1], -bound, bound)
        # push-off along the old leg (on the walkers of the transition only)
        se, w, e_z = stance.push_off(before, foot, push)
        impulse_z[ev] += push * e_z
        # the deck yields to the push too (velocity -mu I e_z), which the walker sees only
        # at the next deck state, with its foot gone: that share of the work is booked
        # from the gait's own crowd-to-deck mass ratio mu (0 off a bridge gait)
        w += self.deck_mu[ev] * (push * e_z) ** 2 / 2
        self.work_pos[ev] += np.maximum(w, 0.0)
        self.work_neg[ev] += np.minimum(w, 0.0)
        # the new foot, in the deck frame: the gait's feedback, or the walker's balance law
        zf = foot[1] + sig * lateral
        if self.owns_lateral[ev].any():
            self._place_by_law(ev, se, zf)
        rz_new = se[Z] - zf - se[ZP]
        reach = 1.0 - se[Y] ** 2 - rz_new ** 2
        ok = reach >= 0.0
        xf = se[X] + np.sqrt(np.where(ok, reach, 0.0))
        new_foot = np.array([xf, zf])
        apart = new_foot - self.swing_from[:, ev]
        step = np.sqrt(np.add.reduce(apart * apart, axis=0))    # np.linalg.norm's, axis 0
        self.swing[ev] += metabolic.swing(1.0, 1.0) * (step / self.step_time[ev]) ** 2
        self.swing_from[:, ev] = foot
        self.foot[:, ev] = new_foot
        # plastic heel-strike against the deck velocity the walker knows
        s[:, ev], heel, ldot, e_z = stance.heel_strike(se, new_foot)
        pull = ok & (heel < 0.0)
        heel = np.maximum(heel, 0.0)
        impulse_z[ev] += heel * e_z
        self.pending_impulse[ev] += heel       # booked when the true ldot_plus is seen
        self.pending_ldot[ev] = ldot
        self.sigma[ev] = -sig
        falls = [(i, 'foot_placement') for i in ev[~ok]]
        falls += [(i, 'leg_pull') for i in ev[ok & pull]]
        self.fallen[ev[~ok | pull]] = True
        up = ~self.fallen[ev]                  # still walking, after this transition
        # a stride ends at every heel-strike onto the walker's first side
        done = ev[(-sig == self.first_side[ev]) & up]
        t_now = self.clock[done] + self.step_time[done] - self.tau[done]
        closed = self.stride_open[done]
        if closed.any():
            strides_w.extend(done[closed].tolist())
            strides_v.extend(self._stride_stats(done[closed], t_now[closed], deck_phase))
        self.stride_open[done] = True
        self.stride_t[done] = t_now
        self.stride_x[done] = s[X, done]
        self.stride_j[done] = s[J, done]
        self.work_pos[done] = self.work_neg[done] = self.swing[done] = 0.0
        cut = ev[self.stepped_early[ev]]
        if cut.size:                          # an early step is for one step: the next is
            self.step_time[cut] = [self.controllers[g].gait.step_time   # the gait's again
                                   for g in self.gait_index[cut]]
            self.stepped_early[cut] = False
        timed = ev[self.owns_step_time[ev] & up]
        if timed.size:                        # the step now starting, timed by its law
            self._time_by_law(timed)
        if len(retimed):                      # the step now starting, of a capturing walker
            self.step_time[retimed] = next_step_time   # (the phase capture wins: the lock
            #                                          #  is what a deck gait is for)
        return falls

    def _plan_push(self, ev, x, push):
        """``push`` of the walkers ``ev`` who plan theirs: set to the plan (:mod:`.push_off`)."""
        plans = self.plans[ev]
        for g, law, m in self._groups(ev, plans):
            push[m] = push_off.planned_push(self.controllers[g].gait, self.laws[law],
                                            x[m, :4].T, self.margin[ev[m]],
                                            self.plan_target[:, ev[m]], push[m])

    def _groups(self, idx, mask):
        """``(gait, law, m)`` for each gait and law among walkers ``idx[mask]``: ``m`` theirs."""
        gait, law = self.gait_index[idx], self.law_index[idx]
        g, j = gait[mask], law[mask]
        if not g.size:
            return []
        if (g == g[0]).all() and (j == j[0]).all():       # one gait and law: a crowd's usual
            return [(g[0], j[0], mask)]
        return [(a, b, mask & (gait == a) & (law == b))
                for a, b in sorted(set(zip(g.tolist(), j.tolist(), strict=True)))]

    def _place_by_law(self, ev, se, zf):
        """``zf`` of walkers ``ev`` whose balance law places the foot: set by that law."""
        side = self._new_foot_side(ev)
        for j, rule in enumerate(self.laws):
            m = self.owns_lateral[ev] & (self.law_index[ev] == j)
            if m.any():
                zf[m] = rule.foot_placement(se[Z, m] - se[ZP, m], se[VZ, m] - se[ZPD, m],
                                            side[m], self.margin[ev[m]])

    def _new_foot_side(self, idx):
        """+1 where the new foot of walkers ``idx`` goes to the left of their stance foot.

        The gait's next foot is to the right (<= 0) of a stance foot of side +1 in
        its own mirrored coordinates.
        """
        sig = self.sigma[idx]
        return np.where(self.next_foot[1, idx] <= 0.0, -sig, sig)

    def _step_early(self, live):
        """Walkers whose law steps early and whose step must end now: their step ends now.

        Checked at the start of each coupling step, so an early step comes at
        most one coupling step after the extrapolated centre of mass leaves the
        stepping range, or after the new leg can first reach the deck (a leg of
        length 1 cannot step while the body is high over its stance foot).  It
        wins over the gait's and the phase capture's time.
        """
        idx = np.flatnonzero(live & self.steps_early & self.started)
        if not idx.size:
            return
        s = self.s
        xcom = extrapolated_com(s[Z, idx] - s[ZP, idx], s[VZ, idx] - s[ZPD, idx])
        offset = xcom - self.foot[1, idx]
        # the new foot where the law would put it, sideways of the body: a leg of length 1
        # must reach the deck ahead (the rigid leg cannot step while the body is high)
        rz_new = xcom + self._new_foot_side(idx) * self.margin[idx] - (s[Z, idx] - s[ZP, idx])
        reach = 1.0 - s[Y, idx] ** 2 - rz_new ** 2
        can = reach > 0.0
        for j, rule in enumerate(self.laws):
            m = self.law_index[idx] == j
            if rule.steps_early and m.any():
                i = idx[m]
                now = rule.early_step(offset[m], self.tau[i],
                                      **{name: self.constants[name][i]
                                         for name, _ in rule.constants})
                now &= can[m] & (self.tau[i] < self.step_time[i])
                self.step_time[i[now]] = self.tau[i[now]]
                self.stepped_early[i[now]] = True

    def _time_by_law(self, idx):
        """The time of the step walkers ``idx`` start now, from their balance law."""
        s = self.s
        offset = np.abs(self.foot[1, idx] - (s[Z, idx] - s[ZP, idx]))
        for j, rule in enumerate(self.laws):
            m = self.law_index[idx] == j
            if rule.owns_step_time and m.any():
                i = idx[m]
                nominal = np.array([self.controllers[g].gait.step_time
                                    for g in self.gait_index[i]])
                self.step_time[i] = rule.step_time(nominal, self.next_foot[0, i], offset[m],
                                                   self.margin[i],
                                                   **{name: self.constants[name][i]
                                                      for name, _ in rule.constants})

    def _stride_stats(self, i, t, deck_phase):
        """The STRIDE_FIELDS rows of walkers ``i`` whose strides end at times ``t``."""
        s = self.s
        stride_time = t - self.stride_t[i]
        length = s[X, i] - self.stride_x[i]
        terms = [metabolic.resting(stride_time),
                 metabolic.stance_work(self.work_pos[i], self.work_neg[i]),
                 metabolic.stance_force(s[J, i] - self.stride_j[i]),
                 self.swing[i]]
        width = np.abs(self.foot[1, i] - self.swing_from[1, i])
        cot = sum(terms) / length
        phase = np.full(i.size, deck_phase) if np.ndim(deck_phase) == 0 else deck_phase[i]
        return np.column_stack([stride_time, length, width, cot, *(v / length for v in terms),
                                phase])

