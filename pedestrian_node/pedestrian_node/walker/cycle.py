"""A periodic optimal gait as the walker replays it: one canonical step, mirrored.

The optimizer's gaits are strides of two steps that are mirror images of each
other (checked to ~1e-6 and better for every shipped gait): step 2 is step 1
reflected in the walking direction, lateral quantities (body, foot, deck
displacement and velocity) with their sign flipped.  A walker therefore
keeps one canonical step and the side ``sigma`` of the step it is in:
``sigma = +1`` in steps like the gait's step 1, ``-1`` in the mirrored ones.

*Mirrored coordinates* of a stance state are taken relative to the stance
foot in the deck frame, lateral components times ``sigma``::

    r_x = x - xf,  r_z = sigma (z - zf - zp),  v_x,  v_z = sigma (vz - zpd),
    zp_m = sigma zp,  zpd_m = sigma zpd

(with ``|r| = 1`` and zero leg-length rate the height and the vertical
velocity follow).  In them every step of the nominal gait looks the same.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..gait.biped import PLATFORM, VX, VY, VZ, ZP, ZPD, X, Y, Z
from ..gait.biped import F as BIPED
from ..gait.errors import GaitError
from ..gait.ip_problem import Solution, unpack
from .stance import platform_step

#: substeps of the design model's RK4 per step (the optimizer's mesh is 30)
DESIGN_INTERVALS = 60


@dataclass(frozen=True)
class NominalGait:
    """One canonical step of a periodic IP gait (non-dimensional).

    ``start`` is the state just after heel-strike (foot at the origin of the
    deck frame), ``step_time`` and ``push_off`` the step's time and push-off
    impulse, ``next_foot`` the next foot's position relative to this one in
    the deck frame (forward, lateral: the step length and the signed step
    width), ``platform`` the gait's own ``(k, b, mu)`` (the design model of its
    deck), ``kind`` ground, treadmill or bridge.
    """

    name: str
    kind: str
    start: np.ndarray
    step_time: float
    push_off: float
    next_foot: np.ndarray
    stride_length: float
    platform: np.ndarray
    cost_of_transport: float
    summary: dict

    @property
    def moving_deck(self) -> bool:
        """The gait is walked on a moving deck (treadmill or bridge)."""
        return self.kind != 'ground'

    @property
    def stride_time(self) -> float:
        return 2.0 * self.step_time

    @property
    def speed(self) -> float:
        return self.stride_length / self.stride_time


def from_solution(sol: Solution, name: str = '') -> NominalGait:
    """The canonical step of an optimizer :class:`Solution` (refused if not mirror-symmetric)."""
    if not sol.success:
        raise GaitError(f'gait {name!r} is not an optimum (solver: {sol.status})')
    steps, xf2, zf2, stride = unpack(sol.w)
    s1 = np.asarray(steps[0]['s0'], dtype=float)
    s2 = np.asarray(steps[1]['s0'], dtype=float)
    mirrored = s2.copy()
    mirrored[X] -= float(xf2)
    mirrored[Z] = -(mirrored[Z] - float(zf2))
    for i in (VZ, ZP, ZPD):
        mirrored[i] = -mirrored[i]
    t1, t2 = float(steps[0]['T']), float(steps[1]['T'])
    if np.abs(mirrored - s1).max() > 1e-4 or abs(t1 - t2) > 1e-4:
        raise GaitError(f'gait {name!r}: its two steps are not mirror images of each other '
                        '(a walker replays symmetric gaits only)')
    kind = sol.structure.kind
    return NominalGait(name=name, kind=kind, start=s1, step_time=0.5 * (t1 + t2),
                       push_off=float(steps[0]['I']),
                       next_foot=np.array([float(xf2), float(zf2)]),
                       stride_length=float(stride),
                       platform=np.array([sol.parameters[p] for p in PLATFORM], dtype=float),
                       cost_of_transport=float(sol.summary['cost_of_transport']),
                       summary=dict(sol.summary))


def full_state(rx, rz, vx, vz, zp=0.0, zpd=0.0, sigma=1.0, foot=(0.0, 0.0)) -> np.ndarray:
    """The stance state (``biped.STATE``) of mirrored coordinates, foot at ``foot`` (deck frame).

    Height from ``|r| = 1`` and vertical velocity from zero leg-length rate.  On
    arrays of coordinates: one state column each.
    """
    rx, rz, vx, vz = (np.asarray(v, dtype=float) for v in (rx, rz, vx, vz))
    y = np.sqrt(np.maximum(1.0 - rx * rx - rz * rz, 0.0))
    vy = -(vx * rx + vz * rz) / y
    s = np.zeros((10,) + rx.shape)
    s[ZP], s[ZPD] = sigma * zp, sigma * zpd
    s[X] = foot[0] + rx
    s[Y] = y
    s[Z] = foot[1] + s[ZP] + sigma * rz
    s[VX], s[VY] = vx, vy
    s[VZ] = s[ZPD] + sigma * vz
    return s


def mirrored(s, foot, sigma, moving_deck: bool) -> np.ndarray:
    """Mirrored coordinates ``[r_x, r_z, v_x, v_z(, zp, zpd)]`` of stance state ``s``."""
    rx = s[X] - foot[0]
    rz = sigma * (s[Z] - foot[1] - s[ZP])
    vz = sigma * (s[VZ] - s[ZPD])
    out = [rx, rz, s[VX], vz]
    if moving_deck:
        out += [sigma * s[ZP], sigma * s[ZPD]]
    return np.array(out, dtype=float)


def integrate_stance(s, foot, platform, duration, intervals=DESIGN_INTERVALS):
    """The design model's stance (the optimizer's equations, deck from ``platform``).

    ``s`` one state, or one state per column (``foot`` then per column too).
    """
    dt = duration / intervals
    if np.ndim(s) == 2:
        platform = np.asarray(platform, dtype=float)
        for _ in range(intervals):
            s = platform_step(s, foot, platform, dt)
        return s
    for _ in range(intervals):
        s = np.asarray(BIPED['rk4'](s, foot, platform, dt)).ravel()
    return s


_SAMPLES: dict[str, tuple[np.ndarray, np.ndarray]] = {}


def sampled_step(gait: NominalGait, samples: int = 600) -> tuple[np.ndarray, np.ndarray]:
    """The canonical step on a fine time grid: ``(t, states)``, states one column per time.

    Walkers that start part-way through a step start from this (interpolated),
    built once per gait with the design model.
    """
    return sampled_steps([gait], samples)[0]


def sampled_steps(gaits: list[NominalGait], samples: int = 600) -> list:
    """:func:`sampled_step` of several gaits, those not built yet integrated together.

    One column per gait: a host with twenty distinct gaits (its walkers'
    bodies) builds them in one pass rather than twenty.
    """
    todo = list({f'{g.name}:{samples}': g for g in gaits
                 if f'{g.name}:{samples}' not in _SAMPLES}.items())
    if todo:
        dt = np.array([g.step_time for _, g in todo]) / samples
        s = np.stack([np.concatenate([g.start, [0.0, 0.0]]) for _, g in todo], axis=1)
        platform = np.stack([np.asarray(g.platform, dtype=float) for _, g in todo], axis=1)
        foot = np.zeros((2, len(todo)))
        out = [s]
        for _ in range(samples):
            s = platform_step(s, foot, platform, dt)
            out.append(s)
        out = np.array(out)                         # (time, state, gait)
        for j, (key, g) in enumerate(todo):
            _SAMPLES[key] = (np.linspace(0.0, g.step_time, samples + 1), out[:, :, j].T.copy())
    return [_SAMPLES[f'{g.name}:{samples}'] for g in gaits]
