"""Stance and impulses of many walkers at once: :mod:`..gait.biped`'s equations on numpy columns.

The walker crowd's hot path.  Nothing here is written out again: each
function is the optimizer's own expression from :mod:`..gait.biped` (the
stance step its :func:`..gait.biped.rk4` of the stance equations), built as
a CasADi function and run over columns, one per walker: compiled to C where
a C compiler is (:func:`..gait.compiled_code.column_function`), else
translated into numpy code (:func:`..gait.numpy_code.numpy_function`), the
same numbers to the last bit either way.  (Through biped.py's
CasADi-or-numpy shims the same stance cost ~1.5x more per coupling step at
N = 1000: their stacking was a third of a walker's cost.)
``tests/test_walker.py`` checks the two agree.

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

import functools

import casadi as ca

from ..gait import biped
from ..gait.compiled_code import column_function, compiled_function, is_compiled
from ..gait.numpy_code import numpy_function

#: a platform the walker's impulses cannot move (k, b, mu)
UNMOVED = (0.0, 0.0, 0.0)

#: the CasADi functions the kernels below run, by name (:func:`casadi_function`)
_FUNCTIONS: dict[str, ca.Function] = {}


def casadi_function(name: str) -> ca.Function:
    """The CasADi function kernel ``name`` of this module runs (to compose it into another)."""
    return _FUNCTIONS[name]


def _kept(function: ca.Function) -> ca.Function:
    _FUNCTIONS[function.name()] = function
    return function


def _translated():
    s = ca.SX.sym('s', biped.NX)
    foot = ca.SX.sym('foot', 2)
    acc = ca.SX.sym('zpdd')
    push = ca.SX.sym('push')
    dt = ca.SX.sym('dt')
    platform = ca.SX.sym('platform', len(biped.PLATFORM))    # k, b, mu (the design model)
    r, v_rel = biped.leg(s, foot)
    e = r / biped.norm(r)
    pushed, work = biped.impulse(s, foot, UNMOVED, push)
    heel = biped.heel_strike_impulse(s, foot, UNMOVED)
    struck, _ = biped.impulse(s, foot, UNMOVED, ca.fmax(heel, 0.0))

    # a few dozen instructions, run on the whole crowd: there numpy's translation is as fast
    # as a compiled call or faster (1000 columns: unit_leg 48 us and 49, leg 12 and 22)
    def few(name, inputs, outputs):
        return numpy_function(_kept(ca.Function(name, inputs, outputs)))

    # a hundred and more: compiled where there is a C compiler
    def many(name, inputs, outputs):
        return column_function(_kept(ca.Function(name, inputs, outputs)))

    return (
        few('leg', [s, foot], [r, v_rel]),
        few('leg_force', [s, foot, acc], [biped.constraint_force(s, foot, acc, 0.0)[0]]),
        few('unit_leg', [s, foot], [e, biped.leg_length_rate(s, foot), biped.norm(r)]),
        many('push_off', [s, foot, push], [pushed, work, e[2]]),
        many('heel_strike', [s, foot], [struck, heel, biped.leg_length_rate(s, foot), e[2]]),
        rk4_steps('stance_step', [s, foot, acc, dt],
                  lambda x: biped.prescribed_stance_rhs(x, foot, acc)),
        rk4_steps('platform_stance_step', [s, foot, platform, dt],
                  lambda x: biped.stance_rhs(x, foot, platform)),
    )


def rk4_steps(name, inputs, rhs, count=1):
    """``(s, foot, deck, dt) -> s``: ``count`` :func:`..gait.biped.rk4` steps of ``rhs(s)``.

    Compiled as one function where there is a C compiler; else numpy's
    translation of ``rhs`` stepped by ``biped.rk4`` on whole arrays (a
    translation of the whole step is one numpy call per row and stage, 1.3x
    slower); the same numbers either way.
    """
    s, foot, deck, dt = inputs
    end = s
    for _ in range(count):
        end = biped.rk4(lambda tau, x: rhs(x), end, dt)
    compiled = compiled_function(_kept(ca.Function(name, inputs, [end])))
    if compiled is not None:
        return compiled
    translated = numpy_function(ca.Function(f'{name}_rhs', [s, foot, deck], [rhs(s)]))

    def stepped(s_, foot_, deck_, dt_):
        for _ in range(count):
            s_ = biped.rk4(lambda tau, x: translated(x, foot_, deck_), s_, dt_)
        return s_
    return stepped


@functools.cache
def still_deck_steps(count: int):
    """``(s, foot, dt) -> s``: ``count`` RK4 steps of stance on a deck held still (a plan's)."""
    s = ca.SX.sym('s', biped.NX)
    foot = ca.SX.sym('foot', 2)
    acc = ca.SX.sym('zpdd')
    steps = rk4_steps(f'still_stance_{count}', [s, foot, acc, ca.SX.sym('dt')],
                      lambda x: biped.prescribed_stance_rhs(x, foot, acc), count)
    return lambda s_, foot_, dt_: steps(s_, foot_, 0.0, dt_)


leg, leg_force, unit_leg, push_off, heel_strike, step, platform_step = _translated()
leg.__doc__ = 'Leg vector ``r`` (foot to body) and body velocity relative to the foot, (3, n) each.'
leg_force.__doc__ = 'Constraint force holding the leg at length 1 on a deck of given acceleration.'
unit_leg.__doc__ = 'Unit leg vector (3, n), leg-length rate relative to the deck, and leg length.'
push_off.__doc__ = """Push-off ``push`` along the leg: the state after it, its work and the
leg's lateral direction."""
heel_strike.__doc__ = """Plastic heel-strike on ``foot``: the state after it, the impulse it needs
(negative: the leg would have to pull; then none is applied), the leg-length rate
before it and the leg's lateral direction."""
step.__doc__ = """``step(s, foot, deck_acceleration, dt)``: one classical RK4 step of stance
over ``dt`` (per walker), the deck's acceleration held."""
platform_step.__doc__ = """``platform_step(s, foot, platform, dt)``: one RK4 step of stance on the
platform ``(k, b, mu)`` (the design model's, per column)."""


def kernels() -> str:
    """What the stance runs on, for a bench's or a log's line: ``compiled C`` or ``numpy``."""
    return 'compiled C' if is_compiled(step) else 'numpy'
