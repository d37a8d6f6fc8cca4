"""Stance and impulses of many walkers at once: :mod:`..gait.biped`'s equations on numpy columns.

The walker crowd's hot path.  Nothing here is written out again: each
function is the optimizer's own expression from :mod:`..gait.biped`, built
as a CasADi function and translated into numpy code over columns, one per
walker (:func:`..gait.numpy_code.numpy_function`), and the integrator is
:func:`..gait.biped.rk4` itself.  (Through biped.py's CasADi-or-numpy shims the
same stance cost ~1.5x more per coupling step at N = 1000: their stacking was a
third of a walker's cost.)  ``tests/test_walker.py`` checks both agree.

A walker in a coupling step holds the deck acceleration it was sent and
cannot know how much the deck yields to it, so its leg force is the
constraint force with the deck's acceleration known, and its impulses are
those on a platform it cannot move (``mu = 0`` in the optimizer's terms; the
deck's yield arrives with the next deck state)::

    r = (x - xf, y, z - zf - zp),  v_rel = (vx, vy, vz - zpd)
    F = y - |v_rel|^2 + r_z zpdd
    body'' = F r / |r| - (0, 1, 0)
"""

from __future__ import annotations

import casadi as ca

from ..gait import biped
from ..gait.numpy_code import numpy_function

#: a platform the walker's impulses cannot move (k, b, mu)
_UNMOVED = (0.0, 0.0, 0.0)


def _translated():
    s = ca.SX.sym('s', biped.NX)
    foot = ca.SX.sym('foot', 2)
    acc = ca.SX.sym('zpdd')
    push = ca.SX.sym('push')
    platform = ca.SX.sym('platform', len(biped.PLATFORM))    # k, b, mu (the design model)
    r, v_rel = biped.leg(s, foot)
    e = r / biped.norm(r)
    pushed, work = biped.impulse(s, foot, _UNMOVED, push)
    heel = biped.heel_strike_impulse(s, foot, _UNMOVED)
    struck, _ = biped.impulse(s, foot, _UNMOVED, ca.fmax(heel, 0.0))

    def fn(name, inputs, outputs):
        return numpy_function(ca.Function(name, inputs, outputs))

    return (
        fn('leg', [s, foot], [r, v_rel]),
        fn('leg_force', [s, foot, acc], [biped.constraint_force(s, foot, acc, 0.0)[0]]),
        fn('unit_leg', [s, foot], [e, biped.leg_length_rate(s, foot), biped.norm(r)]),
        fn('push_off', [s, foot, push], [pushed, work, e[2]]),
        fn('heel_strike', [s, foot], [struck, heel, biped.leg_length_rate(s, foot), e[2]]),
        fn('stance_rhs', [s, foot, acc], [biped.prescribed_stance_rhs(s, foot, acc)]),
        fn('platform_stance_rhs', [s, foot, platform], [biped.stance_rhs(s, foot, platform)]),
    )


leg, leg_force, unit_leg, push_off, heel_strike, _rhs, _platform_rhs = _translated()
leg.__doc__ = 'Leg vector ``r`` (foot to body) and body velocity relative to the foot, (3, n) each.'
leg_force.__doc__ = 'Constraint force holding the leg at length 1 on a deck of given acceleration.'
unit_leg.__doc__ = 'Unit leg vector (3, n), leg-length rate relative to the deck, and leg length.'
push_off.__doc__ = """Push-off ``push`` along the leg: the state after it, its work and the
leg's lateral direction."""
heel_strike.__doc__ = """Plastic heel-strike on ``foot``: the state after it, the impulse it needs
(negative: the leg would have to pull; then none is applied), the leg-length rate
before it and the leg's lateral direction."""


def platform_step(s, foot, platform, dt):
    """One RK4 step of stance on the platform ``(k, b, mu)`` (the design model's, per column)."""
    return biped.rk4(lambda tau, x: _platform_rhs(x, foot, platform), s, dt)


def step(s, foot, deck_acceleration, dt):
    """One classical RK4 step of stance over ``dt`` (per walker), the acceleration held."""
    return biped.rk4(lambda tau, x: _rhs(x, foot, deck_acceleration), s, dt)
