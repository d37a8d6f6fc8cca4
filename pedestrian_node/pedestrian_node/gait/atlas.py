"""The gait atlas: free-speed treadmill optima over a grid of deck amplitude and frequency.

A walker that re-optimises as it walks needs the energy-optimal gait for the
deck motion it feels, many times a second across a crowd: far more than
IPOPT can give.  The atlas holds the optimum of the shaken-treadmill problem
(``docs/model.md`` §8; speed and timing relative to the deck free, the stride
locked to the deck's period) at every point of a grid of amplitude (leg
lengths) and stride frequency (non-dimensional), with its feedback
(:mod:`..walker.design`).  Between the grid points the optimum is
interpolated (cubic in each axis, on the decision vector and on every number
of its summary); :func:`refine` turns an interpolated gait into the exact
optimum with one warm-started IPOPT solve.

Amplitude 0 is fixed ground at that stride frequency.  Everything is
non-dimensional (mass m, length l, time sqrt(l/g)): one atlas serves every body.

Rebuilt by ``crowdbridge optimize atlas`` (~3 min on 2 cores); shipped as
``gaits/atlas_treadmill.json``.
"""

from __future__ import annotations

import json
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.interpolate import RegularGridInterpolator

from .errors import GaitError, GaitFileError
from .ip_problem import Solution
from .optimize import Request, optimize

FORMAT = 'crowdbridge-gait-atlas/1'
PATH = Path(__file__).parent / 'gaits' / 'atlas_treadmill.json'
AMPLITUDES = (0.0, 0.005, 0.01, 0.015, 0.02, 0.03, 0.04, 0.05, 0.06, 0.07, 0.085, 0.1, 0.125,
              0.15, 0.2, 0.25, 0.3, 0.35)
STRIDE_FREQUENCIES = tuple(round(0.22 + 0.02 * i, 2) for i in range(13))   # 0.22 .. 0.46
#: summary numbers kept per point (and interpolated)
NUMBERS = ('cost_of_transport', 'speed', 'stride_length', 'step_width', 'platform_amplitude',
           'deck_work_per_stride', 'push_off_work', 'heel_strike_work')


def _request(amplitude: float, stride_frequency: float) -> Request:
    return Request('treadmill', stride_frequency=stride_frequency, amplitude=amplitude)


def _row(stride_frequency: float, amplitudes=AMPLITUDES) -> list[dict]:
    """The optima along amplitude at one stride frequency, by continuation from fixed ground."""
    from .continuation import follow_sweep
    requests = [_request(a, stride_frequency) for a in amplitudes]
    start = optimize(requests[0])
    points = []
    for a, sol in zip(amplitudes, follow_sweep(requests, start), strict=True):
        if not sol.success:
            raise GaitError(f'atlas: no optimum at amplitude {a}, stride frequency '
                            f'{stride_frequency}: {sol.status}')
        points.append(_point(a, stride_frequency, sol))
    return points


def mirrored(w: np.ndarray) -> np.ndarray:
    """The same gait reflected in the walking direction (lateral quantities negated).

    On the shaken treadmill (and on fixed ground) a gait and its mirror image,
    the stride started on the other foot half a deck period later, are both
    optima of the same problem.
    """
    from .biped import VZ, ZP, ZPD, Z
    from .ip_problem import W
    w = np.array(w, dtype=float)
    for i in range(2):
        start = W['start', i].start
        for k in (Z, VZ, ZP, ZPD):
            w[start + k] = -w[start + k]
    w[W['foot_z']] = -w[W['foot_z']]
    return w


def canonical(w: np.ndarray) -> np.ndarray:
    """Of a gait and its mirror image, the one whose second foot lands to the right (z < 0).

    Every atlas point is stored this way, so that neighbours are the same
    branch and interpolating between them means something.
    """
    from .ip_problem import W
    return mirrored(w) if float(np.asarray(w)[W['foot_z']].ravel()[0]) > 0 else np.asarray(w)


def _point(amplitude, stride_frequency, sol: Solution) -> dict:
    from ..walker import cycle, design
    if amplitude > 0:
        sol = _with_w(sol, canonical(sol.w))
    summary = dict(sol.summary, platform_amplitude=amplitude)
    nominal = cycle.from_solution(sol, f'atlas a={amplitude} f={stride_frequency}')
    if amplitude == 0:     # fixed ground: the feedback still knows the deck's sway
        nominal = design.on_swaying_deck(nominal, 2 * np.pi * stride_frequency)
    ctl = design.design(nominal)
    return {'amplitude': amplitude, 'stride_frequency': stride_frequency,
            **{k: float(summary[k]) for k in NUMBERS},
            'phase': float(summary['phase']) if amplitude > 0 else None,
            'iterations': sol.iterations, 'w': sol.w.tolist(),
            'gains': ctl.gains.tolist(), 'fixed_point': ctl.fixed_point.tolist()}


def _with_w(sol: Solution, w: np.ndarray) -> Solution:
    from dataclasses import replace
    if np.array_equal(w, sol.w):
        return sol
    from .biped import ZP
    from .ip_problem import W
    first = W['start', 0].start
    summary = dict(sol.summary)
    if summary.get('phase') is not None and abs(sol.w[first + ZP]) > 0:
        summary['phase'] = float(np.angle(-np.exp(1j * summary['phase'])))   # half a period on
    return replace(sol, w=w, summary=summary, lam_x=None, lam_g=None)


def build(path: Path = PATH, amplitudes=AMPLITUDES, frequencies=STRIDE_FREQUENCIES,
          processes: int = 2, progress=None) -> Path:
    """Solve every grid point (one continuation per stride frequency) and write the atlas."""
    t0 = time.perf_counter()
    rows = []
    with ProcessPoolExecutor(max_workers=processes) as pool:
        for k, row in enumerate(pool.map(_row, frequencies, [amplitudes] * len(frequencies))):
            rows.append(row)
            if progress:
                progress(f'atlas: stride frequency {frequencies[k]:.2f} done '
                         f'({k + 1}/{len(frequencies)}, {time.perf_counter() - t0:.0f} s)')
    doc = {'format': FORMAT, 'problem': 'treadmill, free speed, stride = deck period',
           'units': 'non-dimensional: mass m, length l, time sqrt(l/g)',
           'amplitudes': list(amplitudes), 'stride_frequencies': list(frequencies),
           'command': 'crowdbridge optimize atlas',
           'points': [p for row in rows for p in row]}
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(doc, separators=(',', ':')) + '\n')
    return path


@dataclass
class AtlasGait:
    """The atlas's optimum at one (amplitude, stride frequency): interpolated or exact."""

    amplitude: float
    stride_frequency: float
    numbers: dict
    solution: Solution
    exact: bool


class Atlas:
    """A loaded atlas, interpolated between its grid points."""

    def __init__(self, doc: dict, source: str = 'atlas'):
        try:
            if doc.get('format') != FORMAT:
                raise GaitFileError(f'{source}: not a gait atlas (format {doc.get("format")!r}, '
                                    f'expected {FORMAT!r})')
            self.amplitudes = np.array(doc['amplitudes'], dtype=float)
            self.frequencies = np.array(doc['stride_frequencies'], dtype=float)
            shape = (len(self.amplitudes), len(self.frequencies))
            grid = {}
            for p in doc['points']:
                i = int(np.flatnonzero(np.isclose(self.amplitudes, p['amplitude']))[0])
                j = int(np.flatnonzero(np.isclose(self.frequencies, p['stride_frequency']))[0])
                grid[i, j] = p
            if len(grid) != shape[0] * shape[1]:
                raise GaitFileError(f'{source}: {len(grid)} grid points, expected '
                                    f'{shape[0]} x {shape[1]}')
            order = [grid[i, j] for i in range(shape[0]) for j in range(shape[1])]
            w = np.array([p['w'] for p in order], dtype=float).reshape(*shape, -1)
            numbers = {k: np.array([p[k] for p in order], dtype=float).reshape(shape)
                       for k in NUMBERS}
            gains = np.array([p['gains'] for p in order], dtype=float).reshape(*shape, 2, 6)
            fixed = np.array([p['fixed_point'] for p in order], dtype=float).reshape(*shape, 6)
        except (KeyError, TypeError, ValueError, IndexError) as exc:
            if isinstance(exc, GaitFileError):
                raise
            raise GaitFileError(f'{source}: not a valid gait atlas ({type(exc).__name__}: '
                                f'{exc})') from None
        axes = (self.amplitudes, self.frequencies)
        self._w = RegularGridInterpolator(axes, w, method='cubic')
        self._numbers = {k: RegularGridInterpolator(axes, v, method='cubic')
                         for k, v in numbers.items()}
        self._gains = RegularGridInterpolator(axes, gains, method='cubic')
        self._fixed = RegularGridInterpolator(axes, fixed, method='cubic')
        self.grid = numbers
        self.grid_w = w

    @classmethod
    def load(cls, path: str | Path = PATH) -> Atlas:
        path = Path(path)
        try:
            doc = json.loads(path.read_text())
        except FileNotFoundError:
            raise GaitFileError(f'gait atlas {path} not found (build it: crowdbridge optimize '
                                'atlas)') from None
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise GaitFileError(f'gait atlas {path} is not JSON: {exc}') from None
        if not isinstance(doc, dict):
            raise GaitFileError(f'gait atlas {path}: not a JSON object')
        return cls(doc, str(path))

    def covers(self, amplitude: float, stride_frequency: float) -> bool:
        return (self.amplitudes[0] <= amplitude <= self.amplitudes[-1]
                and self.frequencies[0] <= stride_frequency <= self.frequencies[-1])

    def _check(self, amplitude, stride_frequency):
        if not self.covers(amplitude, stride_frequency):
            raise GaitError(f'amplitude {amplitude:.4g}, stride frequency '
                            f'{stride_frequency:.4g} outside the atlas '
                            f'({self.amplitudes[0]}-{self.amplitudes[-1]} leg lengths, '
                            f'{self.frequencies[0]}-{self.frequencies[-1]})')

    def number(self, name: str, amplitude, stride_frequency):
        """One summary number (e.g. ``cost_of_transport``) at the given points, interpolated."""
        a, f = np.broadcast_arrays(np.asarray(amplitude, float), np.asarray(stride_frequency,
                                                                               float))
        for ai, fi in zip(a.ravel(), f.ravel(), strict=True):
            self._check(ai, fi)
        values = self._numbers[name](np.stack([a.ravel(), f.ravel()], axis=-1))
        return float(values[0]) if a.ndim == 0 else values.reshape(a.shape)

    def gait(self, amplitude: float, stride_frequency: float) -> AtlasGait:
        """The interpolated optimum at one point (a Solution whose ``w`` is interpolated)."""
        self._check(amplitude, stride_frequency)
        at = np.array([[amplitude, stride_frequency]])
        numbers = {k: float(v(at)[0]) for k, v in self._numbers.items()}
        req = _request(amplitude, stride_frequency)
        from .optimize import problem
        prob = problem(req.structure)
        p = req.parameters_for(prob)
        w = self._w(at)[0]
        sol = Solution(req.structure, dict(zip(_parameter_names(), p.tolist(), strict=True)),
                       w, 'interpolated', True, 0, 0.0, dict(numbers))
        return AtlasGait(amplitude, stride_frequency, numbers, sol, exact=False)


    def controller(self, amplitude: float, stride_frequency: float, name: str = ''):
        """The interpolated gait with its interpolated feedback (a walker's Controller).

        No design runs here: a walker switching gaits in the lockstep must not
        wait for one (the gains and fixed points of the grid were designed when
        the atlas was built, :mod:`..walker.design`).
        """
        from ..walker import cycle, design
        g = self.gait(amplitude, stride_frequency)
        at = np.array([[amplitude, stride_frequency]])
        nominal = cycle.from_solution(g.solution, name or f'atlas a={amplitude:.4f} '
                                                         f'f={stride_frequency:.4f}')
        if amplitude == 0:
            nominal = design.on_swaying_deck(nominal, 2 * np.pi * stride_frequency)
        return design.Controller(nominal, self._fixed(at)[0], self._gains(at)[0],
                                 open_loop=np.array([]), closed_loop=np.array([]))


def _parameter_names():
    from .ip_problem import PARAMETERS
    return PARAMETERS


def refine(gait: AtlasGait) -> AtlasGait:
    """The exact optimum at ``gait``'s point, warm-started from the interpolated gait."""
    sol = optimize(_request(gait.amplitude, gait.stride_frequency), guess=gait.solution.w)
    if not sol.success:
        raise GaitError(f'no treadmill optimum at amplitude {gait.amplitude:.4g}, stride '
                        f'frequency {gait.stride_frequency:.4g}: {sol.status}')
    numbers = {k: float(sol.summary[k]) for k in NUMBERS if k != 'platform_amplitude'}
    numbers['platform_amplitude'] = gait.amplitude
    return AtlasGait(gait.amplitude, gait.stride_frequency, numbers, sol, exact=True)

