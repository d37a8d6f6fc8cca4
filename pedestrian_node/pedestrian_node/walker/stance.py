"""Stance of many walkers at once, in plain numpy: the walker crowd's hot path.

The same equations as :mod:`..gait.biped` (the optimizer's, written once for
CasADi and numpy), evaluated row by row into preallocated arrays instead of
through its CasADi-or-numpy shims: ~4x cheaper per coupling step at
N = 1000, where the shims' stacking was a third of a walker's cost.
``tests/test_walker.py`` checks both agree to rounding.

A walker in a coupling step holds the deck acceleration it was sent, so its
leg force is the constraint force with the deck's acceleration known
(``mu = 0`` in the optimizer's terms)::

    r = (x - xf, y, z - zf - zp),  v_rel = (vx, vy, vz - zpd)
    F = y - |v_rel|^2 + r_z zpdd
    body'' = F r / |r| - (0, 1, 0)
"""

from __future__ import annotations

import numpy as np

from ..gait.biped import NX, VX, VY, VZ, ZP, ZPD, D, J, X, Y, Z


def leg(s, foot):
    """Leg vector ``r`` (foot to body) and body velocity relative to the foot, (3, n) each."""
    r = np.empty((3, s.shape[1]))
    r[0] = s[X] - foot[0]
    r[1] = s[Y]
    r[2] = s[Z] - foot[1] - s[ZP]
    v = np.empty_like(r)
    v[0] = s[VX]
    v[1] = s[VY]
    v[2] = s[VZ] - s[ZPD]
    return r, v


def leg_force(s, foot, deck_acceleration):
    """Constraint force holding the leg at length 1 on a deck of given acceleration."""
    r, v = leg(s, foot)
    return s[Y] - (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) + r[2] * deck_acceleration


def _rhs(s, foot, zpdd, out):
    rx = s[X] - foot[0]
    ry = s[Y]
    rz = s[Z] - foot[1] - s[ZP]
    vz = s[VZ] - s[ZPD]
    force = ry - (s[VX] * s[VX] + s[VY] * s[VY] + vz * vz) + rz * zpdd
    scale = force / np.sqrt(rx * rx + ry * ry + rz * rz)
    out[X], out[Y], out[Z] = s[VX], s[VY], s[VZ]
    out[VX] = scale * rx
    out[VY] = scale * ry - 1.0
    out[VZ] = scale * rz
    out[ZP] = s[ZPD]
    out[ZPD] = zpdd
    out[J] = force                        # the leg force's integral
    out[D] = s[ZPD] * s[ZPD]              # the deck speed's square's integral
    return out


def step(s, foot, deck_acceleration, dt):
    """One classical RK4 step of stance over ``dt`` (per walker), the acceleration held."""
    assert s.shape[0] == NX
    k1, k2, k3, k4 = (np.empty_like(s) for _ in range(4))
    _rhs(s, foot, deck_acceleration, k1)
    _rhs(s + (dt / 2) * k1, foot, deck_acceleration, k2)
    _rhs(s + (dt / 2) * k2, foot, deck_acceleration, k3)
    _rhs(s + dt * k3, foot, deck_acceleration, k4)
    k2 += k3
    k2 *= 2
    k1 += k2
    k1 += k4
    return s + (dt / 6) * k1
