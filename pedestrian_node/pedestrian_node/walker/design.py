"""Step-to-step feedback around a nominal gait, designed on the gait's own model.

Open-loop replay of an inverted-pendulum optimum diverges (step-map
eigenvalues ~5 for the planar gait).  A walker corrects each step at one
instant, **just before push-off**, acting at once on two controls: the
push-off impulse and the lateral placement of the next foot (the step time
stays the gait's).  The controller is designed here:

1. the *step map* ``x_{k+1} = P(x_k, u_k)`` from one pre-push-off state to the
   next, in mirrored coordinates (:mod:`.cycle`), is the optimizer's own
   model (:mod:`..gait.biped`) with the gait's platform ``(k, b, mu)``: still
   ground, the shaken treadmill, or the lumped crowd on the bridge, whose
   deck state is then part of ``x`` (a crowd in step that ignored the deck
   it moves makes the deck mode unstable);
2. its fixed point with the nominal controls is found by Newton's method
   (the design model's RK4 mesh is not the optimizer's, so the fixed point
   moves by ~1e-6);
3. ``P`` is linearised by central differences and the gains ``K`` are the
   discrete LQR with ``Q = I``, ``R = I``, on the system discounted by
   ``0.98`` per step (a treadmill's deck is an undamped oscillator the walker
   cannot change: its modes sit on the unit circle, where the undiscounted
   Riccati equation has no stabilising solution).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import scipy.linalg

from ..gait import biped
from ..gait.biped import ZP, X, Y, Z
from ..gait.errors import GaitError
from .cycle import NominalGait, full_state, integrate_stance, mirrored

DISCOUNT = 0.98
EPS = 1e-6


@dataclass(frozen=True)
class Controller:
    """Feedback around a nominal gait: ``u = u* - K (x - x*)``, ``u = (push-off, foot offset)``."""

    gait: NominalGait
    fixed_point: np.ndarray      # x* (mirrored pre-push-off state)
    gains: np.ndarray            # K, 2 x len(x*)
    open_loop: np.ndarray        # eigenvalues of the linearised step map
    closed_loop: np.ndarray      # eigenvalues with the feedback

    @property
    def moving_deck(self) -> bool:
        return self.gait.moving_deck


def step_map(gait: NominalGait, x, u):
    """The next pre-push-off mirrored state from ``x`` with controls ``u`` (deviations).

    On one ``x``, ``u``, or on columns of them (many perturbations at once).
    Raises :class:`GaitError` if the next foot cannot be placed.
    """
    x, u = np.asarray(x, dtype=float), np.asarray(u, dtype=float)
    single = x.ndim == 1
    x, u = (x[:, None], u[:, None]) if single else (x, u)
    k = x.shape[1]
    deck = x[4:6] if gait.moving_deck else np.zeros((2, k))
    plat = gait.platform
    s = full_state(*x[:4], *deck)
    foot = np.zeros((2, k))
    # push-off along the old leg, the new foot 1 long away, plastic heel-strike
    s, _ = biped.impulse(s, foot, plat, gait.push_off + u[0])
    zf = gait.next_foot[1] + u[1]
    reach = 1.0 - s[Y] ** 2 - (s[Z] - zf - s[ZP]) ** 2
    if (reach < 0.0).any():
        raise GaitError('the next foot cannot be placed')
    new_foot = np.array([s[X] + np.sqrt(reach), zf])
    s, _ = biped.impulse(s, new_foot, plat, biped.heel_strike_impulse(s, new_foot, plat))
    s[8:] = 0.0
    s = integrate_stance(s, new_foot, plat, gait.step_time)
    out = mirrored(s, new_foot, -1.0, gait.moving_deck)
    return out[:, 0] if single else out


def nominal_pre_push_off(gait: NominalGait) -> np.ndarray:
    """The gait's own pre-push-off state (integrated from its start)."""
    s = np.concatenate([gait.start, [0.0, 0.0]])
    s = integrate_stance(s, np.zeros(2), gait.platform, gait.step_time)
    return mirrored(s, np.zeros(2), 1.0, gait.moving_deck)


def jacobians(gait, x, u):
    """``dP/dx`` and ``dP/du`` by central differences: every perturbation in one batch."""
    n, m = len(x), len(u)
    dx = np.hstack([np.eye(n + m), -np.eye(n + m)]) * EPS
    xs = x[:, None] + dx[:n]
    us = u[:, None] + dx[n:]
    out = step_map(gait, xs, us)
    diff = (out[:, :n + m] - out[:, n + m:]) / (2 * EPS)
    return diff[:, :n], diff[:, n:]


def on_swaying_deck(gait: NominalGait, angular_frequency: float) -> NominalGait:
    """A fixed-ground gait walked on a deck that sways at ``angular_frequency`` (non-dim).

    The design model then carries the deck as a known oscillator at that
    frequency (a treadmill of zero nominal amplitude): the gait is the same,
    and the controller gains a feed-forward on the deck's displacement and
    velocity.  Without it, a walker balancing on the body state alone falls
    on a deck swaying by ~10 mm at 1-1.5 Hz.
    """
    if gait.kind != 'ground':
        raise GaitError(f'{gait.name}: only a fixed-ground gait is re-designed for a sway')
    return replace(gait, name=f'{gait.name}@{angular_frequency:.4f}', kind='treadmill',
                   platform=np.array([angular_frequency ** 2, 0.0, 0.0]))


def design(gait: NominalGait) -> Controller:
    """Fixed point, linearised step map and LQR gains of ``gait``."""
    x = nominal_pre_push_off(gait)
    u0 = np.zeros(2)
    # Newton on x = P(x, 0).  A prescribed deck (treadmill: mu = 0) moves as it
    # moves whatever the walker does, and an undamped deck (b = 0) has a periodic
    # motion of every amplitude (the fixed point is not isolated in the deck's
    # coordinates): there only the body's coordinates are solved for.
    k, b, mu = gait.platform
    free = slice(0, 4) if mu == 0.0 or b == 0.0 else slice(0, len(x))
    for _ in range(8):
        r = step_map(gait, x, u0) - x
        if np.abs(r).max() < 1e-11:
            break
        a, _ = jacobians(gait, x, u0)
        x[free] -= np.linalg.solve(a[free, free] - np.eye(len(x))[free, free], r[free])
    a, b = jacobians(gait, x, u0)
    ad, bd = DISCOUNT * a, DISCOUNT * b
    q, r = np.eye(len(x)), np.eye(2)
    p = scipy.linalg.solve_discrete_are(ad, bd, q, r)
    k = np.linalg.solve(r + bd.T @ p @ bd, bd.T @ p @ ad)
    return Controller(gait, x, k, np.linalg.eigvals(a), np.linalg.eigvals(a - b @ k))
