"""The 3D inverted-pendulum biped on a lateral platform (non-dimensional).

State of one stance phase (``STATE``)::

    x, y, z, vx, vy, vz   body position and velocity (x forward, y up, z lateral)
    zp, zpd               platform lateral displacement and velocity
    J                     integral of the leg force (stance-force cost)
    D                     integral of zpd^2 (energy dissipated by the deck's damper / b)

The stance foot is fixed to the platform at ``(xf, 0, zf + zp)``.  With the
leg length held at 1 (IP stance) the leg force follows from the constraint
(``shared/docs/model.md`` section 4); on a bridge the deck acceleration depends on
that force, so the two are solved together:

    F  = (y - |v_rel|^2 + r_z (-b zpd - k zp)) / (1 + mu r_z^2)
    zp'' = -b zpd - k zp - mu F r_z

Everything is a CasADi expression, so the same functions run numerically (a
test, an agent) and symbolically (the optimizer).
"""

from __future__ import annotations

import casadi as ca

STATE = ('x', 'y', 'z', 'vx', 'vy', 'vz', 'zp', 'zpd', 'J', 'D')
NX = len(STATE)


def _leg(s, foot):
    """Leg vector from the foot to the body, and body velocity relative to the foot."""
    r = ca.vertcat(s[0] - foot[0], s[1], s[2] - foot[1] - s[6])
    v_rel = ca.vertcat(s[3], s[4], s[5] - s[7])
    return r, v_rel


def leg_force(s, foot, platform):
    """IP leg force (leg length 1) and the platform acceleration, both at state ``s``."""
    k, b, mu = platform[0], platform[1], platform[2]
    r, v_rel = _leg(s, foot)
    free = -b * s[7] - k * s[6]
    force = (s[1] - ca.dot(v_rel, v_rel) + r[2] * free) / (1 + mu * r[2] ** 2)
    return force, free - mu * force * r[2]


def stance_rhs(s, foot, platform):
    """Time derivative of the stance state."""
    force, zpdd = leg_force(s, foot, platform)
    r, _ = _leg(s, foot)
    acc = force * r / ca.norm_2(r) - ca.vertcat(0, 1, 0)
    return ca.vertcat(s[3], s[4], s[5], acc, s[7], zpdd, force, s[7] ** 2)


def leg_length_rate(s, foot):
    r, v_rel = _leg(s, foot)
    return ca.dot(v_rel, r) / ca.norm_2(r)


def impulse(s, foot, platform, magnitude):
    """State after an impulse of ``magnitude`` along the leg on ``foot``, and its work.

    Body ``dv = I e``; platform ``dzpd = -mu I e_z``.  The work is the leg's
    own, ``I (ldot_minus + ldot_plus) / 2`` (equal to the change of kinetic
    energy of body plus platform).
    """
    mu = platform[2]
    r, _ = _leg(s, foot)
    e = r / ca.norm_2(r)
    before = leg_length_rate(s, foot)
    after_s = ca.vertcat(s[0:3], s[3:6] + magnitude * e, s[6], s[7] - mu * magnitude * e[2],
                         s[8:])
    after = leg_length_rate(after_s, foot)
    return after_s, magnitude * (before + after) / 2


def heel_strike_impulse(s, foot, platform):
    """Plastic heel-strike: the impulse that makes the new leg's length rate zero."""
    mu = platform[2]
    r, _ = _leg(s, foot)
    e_z = r[2] / ca.norm_2(r)
    return -leg_length_rate(s, foot) / (1 + mu * e_z ** 2)


def rk4_step(s, foot, platform, dt):
    k1 = stance_rhs(s, foot, platform)
    k2 = stance_rhs(s + dt / 2 * k1, foot, platform)
    k3 = stance_rhs(s + dt / 2 * k2, foot, platform)
    k4 = stance_rhs(s + dt * k3, foot, platform)
    return s + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def _functions():
    s = ca.SX.sym('s', NX)
    foot = ca.SX.sym('foot', 2)          # xf, zf (platform frame)
    plat = ca.SX.sym('platform', 3)      # k, b, mu
    dt = ca.SX.sym('dt')
    mag = ca.SX.sym('I')
    force, zpdd = leg_force(s, foot, plat)
    after, work = impulse(s, foot, plat, mag)
    return {
        'rk4': ca.Function('rk4', [s, foot, plat, dt], [rk4_step(s, foot, plat, dt)]),
        'force': ca.Function('force', [s, foot, plat], [force, zpdd]),
        'impulse': ca.Function('impulse', [s, foot, plat, mag], [after, work]),
        'heel_strike': ca.Function('heel_strike', [s, foot, plat],
                                   [heel_strike_impulse(s, foot, plat)]),
        'ldot': ca.Function('ldot', [s, foot], [leg_length_rate(s, foot)]),
        'rhs': ca.Function('rhs', [s, foot, plat], [stance_rhs(s, foot, plat)]),
    }


F = _functions()
