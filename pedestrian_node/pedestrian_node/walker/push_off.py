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

import functools

import casadi as ca
import numpy as np

from ..gait.biped import VX, VZ, ZP, ZPD, J, X, Y, Z
from ..gait.compiled_code import column_function
from ..gait.errors import GaitError
from ..gait.numpy_code import as_written
from . import stance
from .balance import BalanceLaw
from .cycle import NominalGait
from .design import EPS, nominal_pre_push_off

#: RK4 steps of the planned stance (numerical; the design's fixed points take 60)
PLAN_INTERVALS = 4
#: Gauss-Newton steps of the search, and the push-off step of its derivative (sqrt(g l))
PLAN_ITERATIONS = 1
PUSH_STEP = 1e-4
#: the largest push-off a plan may choose (sqrt(g l); the gaits' own are ~0.1)
MAX_PUSH = 0.5


def law_step_map(gait: NominalGait, law: BalanceLaw, x, push, margin) -> np.ndarray:
    """The next pre-push-off state (4, k) from ``x`` after ``push``, the foot placed by ``law``.

    Columns: ``x`` (4, k) just before push-off, ``push`` and ``margin`` (k,);
    still ground.  NaN in the columns whose new foot cannot be placed (the leg
    cannot reach the deck there).
    """
    side = -1.0 if gait.next_foot[1] <= 0.0 else 1.0     # mirrored: stance side +1
    out, reach = _step_map(law, PLAN_INTERVALS)(x, push, margin, side,
                                                 gait.step_time / PLAN_INTERVALS)
    out[:, ~(reach > 0.0)] = np.nan
    return out


@functools.cache
def _step_map(law: BalanceLaw, intervals: int):
    """``law_step_map`` as one function of columns, compiled where it can be.

    ``(x, push, margin, side, dt) -> (x_next, reach)``: from the mirrored
    state ``x`` just before push-off (the stance foot at the origin, the deck
    still), the push-off along the leg (:func:`.stance.push_off`), the new foot
    where ``law`` puts it on the ``side`` it goes to, the plastic heel-strike
    there (:func:`.stance.heel_strike`), ``intervals`` RK4 steps of ``dt``
    (:func:`.stance.still_deck_steps`) and the mirrored state again, on the new
    foot's side; ``reach`` is the new leg's squared forward reach (the foot
    is placed only where it is positive).  The steps are the walkers' own
    functions and the lines between them are :func:`.cycle.full_state` and
    :func:`.cycle.mirrored` as numpy computes them, composed as written
    (:func:`..gait.numpy_code.as_written`): the same numbers as those steps
    run one after the other, to the last bit, in one call.
    """
    stance.still_deck_steps(intervals)                   # builds (and keeps) its function
    push_off = stance.casadi_function('push_off')
    heel_strike = stance.casadi_function('heel_strike')
    stance_steps = stance.casadi_function(f'still_stance_{intervals}')
    with as_written():
        x = ca.SX.sym('x', 4)
        push, margin, side, dt = (ca.SX.sym(n) for n in ('push', 'margin', 'side', 'dt'))
        rx, rz, vx, vz = (x[j] for j in range(4))
        # cycle.full_state, its stance foot and the deck at 0
        y = ca.sqrt(ca.fmax(1.0 - rx * rx - rz * rz, 0.0))
        s = ca.vertcat(0.0 + rx, y, 0.0 + rz, vx, -(vx * rx + vz * rz) / y, 0.0 + vz,
                       0.0, 0.0, 0.0, 0.0)
        s = push_off(s, ca.DM.zeros(2), push)[0]
        zf = law.foot_placement(s[Z] - s[ZP], s[VZ] - s[ZPD], side, margin)
        ahead = s[Z] - zf - s[ZP]
        reach = 1.0 - s[Y] * s[Y] - ahead * ahead
        foot = ca.vertcat(s[X] + ca.sqrt(ca.fmax(reach, 0.0)), zf)
        s = heel_strike(s, foot)[0]
        s = ca.vertcat(s[:J], 0.0, 0.0)                 # the new stance's costs from 0
        s = stance_steps(s, foot, 0.0, dt)
        # cycle.mirrored on the new foot, whose side is -1
        x_next = ca.vertcat(s[X] - foot[0], -1.0 * (s[Z] - foot[1] - s[ZP]), s[VX],
                            -1.0 * (s[VZ] - s[ZPD]))
        return column_function(ca.Function(f'{law.name}_step_map_{intervals}',
                                           [x, push, margin, side, dt], [x_next, reach]))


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
