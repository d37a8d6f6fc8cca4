"""The push-off planned one step ahead, for walkers whose balance law places the foot.

The gait's feedback (:mod:`.design`) chooses the push-off by its LQR: linear
in the state's deviation from the gait's fixed point, and designed for the
gait's own foot placement.  A walker whose balance law places the foot
(Hof's) walks another periodic gait, with a step width of its own, and far
from it (the foot 0.2 leg lengths sideways on a sway near 1 Hz) the linear
feedback lets the forward speed drain away until the walker falls
(docs/findings.md §8.2).  The walker parameter ``push_off: planned`` chooses
instead, at each transition, the push-off whose next step ends nearest to
the periodic gait the law walks on still ground::

    p = argmin_p |P_law(x, p) - x*_law|^2,   p >= 0

``P_law`` is the walker's model of its next step (the design model's step
map of :mod:`.design` on still ground, mirrored coordinates ``x = (r_x,
r_z, v_x, v_z)`` just before push-off) with the new foot where the law
puts it; ``x*_law`` its fixed point; the weights are the LQR's (``Q = I``).
The minimum is found by Gauss-Newton steps from the feedback's push.
Only fixed-ground gaits are planned (a deck gait's step map carries the
deck's state, which the walker's model of a still deck has not): walkers on
deck gaits keep the feedback's push-off.
"""

from __future__ import annotations

import numpy as np

from ..gait.biped import VZ, ZP, ZPD, X, Y, Z
from ..gait.errors import GaitError
from . import stance
from .balance import BalanceLaw
from .cycle import NominalGait, full_state, mirrored
from .design import EPS, nominal_pre_push_off

#: RK4 steps of the planned stance (numerical; the design's fixed points take 60)
PLAN_INTERVALS = 4
#: Gauss-Newton steps of the search, and the push-off step of its derivative (sqrt(g l))
PLAN_ITERATIONS = 1
PUSH_STEP = 1e-4
#: the largest push-off a plan may choose (sqrt(g l); the gaits' own are ~0.1)
MAX_PUSH = 0.5


def law_transition(gait: NominalGait, law: BalanceLaw, x, push, margin):
    """Push-off ``push`` from ``x``, the new foot placed by ``law``, the plastic heel-strike.

    Columns: ``x`` (4, k) just before push-off, ``push`` and ``margin`` (k,);
    still ground.  Returns the stance state just after heel-strike (10, k) and
    the new foot (2, k); NaN in the columns whose new foot cannot be placed.
    """
    x = np.asarray(x, dtype=float)
    k = x.shape[1]
    s, _, _ = stance.push_off(full_state(*x[:4]), np.zeros((2, k)), push)
    side = np.full(k, -1.0 if gait.next_foot[1] <= 0.0 else 1.0)   # mirrored: stance side +1
    zf = law.foot_placement(s[Z] - s[ZP], s[VZ] - s[ZPD], side, margin)
    reach = 1.0 - s[Y] ** 2 - (s[Z] - zf - s[ZP]) ** 2
    ok = reach > 0.0
    new_foot = np.array([s[X] + np.sqrt(np.where(ok, reach, 0.0)), zf])
    s, _, _, _ = stance.heel_strike(s, new_foot)
    s = np.array(s, dtype=float)
    s[8:] = 0.0
    s[:, ~ok] = np.nan
    return s, new_foot


def law_step_map(gait: NominalGait, law: BalanceLaw, x, push, margin) -> np.ndarray:
    """The next pre-push-off state (4, k) from ``x`` after ``push``, the foot placed by ``law``."""
    s, new_foot = law_transition(gait, law, x, push, margin)
    s = stance.still_deck_steps(PLAN_INTERVALS)(s, new_foot, gait.step_time / PLAN_INTERVALS)
    return mirrored(s, new_foot, -1.0, False)


def law_fixed_point(gait: NominalGait, law: BalanceLaw, margin) -> np.ndarray:
    """The periodic gait ``law`` walks on still ground with the gait's push-off: ``x*`` (4, k).

    One column per margin (Newton's method, all columns at once).
    """
    if gait.moving_deck:
        raise GaitError(f'{gait.name}: only a fixed-ground gait has its push-off planned')
    margin = np.atleast_1d(np.asarray(margin, dtype=float))
    k = margin.size
    x = np.repeat(nominal_pre_push_off(gait)[:4, None], k, axis=1)
    push = np.full(k, gait.push_off)
    d = np.eye(4) * EPS
    for _ in range(30):
        r = law_step_map(gait, law, x, push, margin) - x
        if np.isnan(r).any():
            break
        if np.abs(r).max() < 1e-11:
            return x
        cols = np.concatenate([x[:, :, None] + d[:, None, :], x[:, :, None] - d[:, None, :]],
                              axis=2).reshape(4, -1)              # (4, k * 8), walker-major
        out = law_step_map(gait, law, cols, np.repeat(push, 8), np.repeat(margin, 8))
        out = out.reshape(4, k, 8)
        jac = (out[:, :, :4] - out[:, :, 4:]) / (2 * EPS)         # (4 rows, k, 4 columns)
        a = np.transpose(jac, (1, 0, 2)) - np.eye(4)              # (k, 4, 4): P' - I
        x = x - np.linalg.solve(a, r.T[:, :, None])[:, :, 0].T
    raise GaitError(f'{gait.name}: no periodic gait with the foot placed by {law.name} '
                    f'(margins {margin.min():.4g}-{margin.max():.4g} leg lengths)')


def planned_push(gait: NominalGait, law: BalanceLaw, x, margin, target, push) -> np.ndarray:
    """The push-off (k,) whose next step from ``x`` (4, k) ends nearest to ``target`` (4, k).

    Gauss-Newton on the push-off from ``push`` (the feedback's), the step
    map's derivative by a forward difference.
    """
    x = np.asarray(x, dtype=float)
    k = x.shape[1]
    p = np.clip(np.asarray(push, dtype=float), 0.0, MAX_PUSH)
    for _ in range(PLAN_ITERATIONS):
        out = law_step_map(gait, law, np.tile(x, 2), np.concatenate([p, p + PUSH_STEP]),
                           np.tile(margin, 2))
        miss = out[:, :k] - target
        slope = (out[:, k:] - out[:, :k]) / PUSH_STEP
        with np.errstate(invalid='ignore', divide='ignore'):
            change = -(slope * miss).sum(axis=0) / (slope * slope).sum(axis=0)
        p = np.clip(p + np.where(np.isfinite(change), change, 0.0), 0.0, MAX_PUSH)
    return p
