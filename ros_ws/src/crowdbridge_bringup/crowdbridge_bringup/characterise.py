"""The walker as engineers measure it: equivalent damping and added mass on a sine deck.

The experiment of Ingólfsson et al. (2011) on the computer: walkers on a
deck that moves as a prescribed sine ``y = A sin(2 pi f t)`` (the treadmill
motion of ``/bridge``), each walker's lateral force on the deck resolved,
over whole deck cycles after a transient, into an equivalent **damping**
``c`` (N s/m; negative feeds the sway) and **added mass** ``m`` (kg)::

    F = -c v - m a   (least squares over the window)

with ``v`` and ``a`` the deck's *mean* velocity and acceleration over each
coupling step, ``(y_{k+1} - y_k) / h`` and ``(v_{k+1} - v_k) / h``: the force
held over a step does the work ``F (y_{k+1} - y_k)``, as
:meth:`bridge_node.deck.DeckIntegrator.crowd_work` takes it (the velocity
at the step's start would bias ``c`` by ~3 N s/m at h = 10 ms).  Over whole
cycles ``v`` and ``a`` are orthogonal (to O(1/steps)), so the fit is the
projections ``c = -<F v>/<v^2>``, ``m = -<F a>/<a^2>``; the fit is exact for
a force that is linear in ``v`` and ``a`` whatever the window.

:func:`critical_crowd` predicts from such a characterisation the smallest
crowd whose damping cancels a deck's, on the deck loaded by the crowd's
added mass.  Pure: no ROS (the walkers are the nodes' own models).
"""

from __future__ import annotations

import math
import multiprocessing
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass

import numpy as np

from bridge_node.deck import DeckParameters
from bridge_node.master import SineMotion
from crowdbridge_protocol import topics
from crowdbridge_protocol.deck_motion import DeckSample
from pedestrian_node.crowd_host import CrowdHost

from . import analysis

#: deck frequencies a characterisation takes (Hz): (0, MAX_FREQUENCY]
MAX_FREQUENCY = 5.0
STRIDE_TIME = topics.STRIDE_FIELDS.index('stride_time')
STEP_WIDTH = topics.STRIDE_FIELDS.index('step_width')


@dataclass(frozen=True)
class Point:
    """The crowd's equivalent damping and added mass at one deck frequency and amplitude."""

    frequency_hz: float
    amplitude_m: float
    damping_ns_per_m: float          # mean over the walkers that did not fall
    damping_std_ns_per_m: float      # their spread (standard deviation)
    added_mass_kg: float
    added_mass_std_kg: float
    walkers: int
    fallen: int
    step_width_m: float              # mean of the walkers' strides (nan: no strides)
    stride_frequency_hz: float       # mean stride frequency (nan: no strides)
    phases: int = 1                  # starting phases each body walked from (averaged)

    def row(self) -> dict:
        return asdict(self)


def window(frequency: float, h: float, duration: float, transient: float) -> slice:
    """Steps ``[k0, k1)``: whole deck cycles between ``transient`` and ``duration`` (s)."""
    k0 = int(round(transient / h))
    cycles = math.floor((duration - transient) * frequency)
    if cycles < 1:
        raise ValueError(f'{duration - transient:g} s after the transient hold no whole cycle '
                         f'of a {frequency:g} Hz deck')
    return slice(k0, k0 + int(round(cycles / frequency / h)))


def resolve_forces(force: np.ndarray, y: np.ndarray, v: np.ndarray, h: float,
                   steps: slice) -> tuple[np.ndarray, np.ndarray]:
    """Each column of ``force`` (steps x walkers, N) as ``-c v - m a``: (c, m) per walker.

    ``y`` and ``v`` are the deck's displacement and velocity at every step
    boundary (one more than the steps); least squares over ``steps``.
    """
    v_mean = (np.diff(y) / h)[steps]
    a_mean = (np.diff(v) / h)[steps]
    basis = -np.column_stack([v_mean, a_mean])
    coef, *_ = np.linalg.lstsq(basis, force[steps], rcond=None)
    return coef[0], coef[1]


def characterise_point(host: CrowdHost, motion: SineMotion, h_ns: int, duration: float,
                       transient: float, bodies: np.ndarray | None = None) -> Point:
    """Walk ``host``'s walkers on ``motion`` for ``duration`` s and resolve their forces.

    ``bodies``: each walker's body (an index), where one body walks from
    several starting phases; its damping and mass are averaged over them
    before the mean and spread over the bodies.  A walker whose stride
    frequency is the deck's keeps its phase to the deck through the window,
    and its damping depends on that phase (from about -1700 to +300 N s/m
    for the biped on `hof` at 1 Hz): only phases spread over the stride
    average it out.  None: every walker its own body.
    """
    h = h_ns * 1e-9
    steps = int(round(duration / h))
    n = len(host.names)
    force = np.zeros((steps, n))
    states = np.array([motion.state(k * h) for k in range(steps + 1)])
    fallen: set[str] = set()
    widths, stride_times = [], []
    index = {name: i for i, name in enumerate(host.names)}
    for k in range(steps):
        y, v, a = states[k]
        reply = host.step(DeckSample(k * h_ns, float(y), float(v), float(a)))
        if reply is None:
            continue
        cols = [index[name] for name in reply.names]
        force[k, cols] = reply.continuous + reply.impulsive
        fallen.update(name for name, _ in reply.falls)
        if k * h >= transient:
            for name, row in reply.strides:      # in each walker's units: leg, sqrt(l/g)
                i = index[name]
                stride_times.append(row[STRIDE_TIME] * host.model.time_unit[i])
                widths.append(row[STEP_WIDTH] * host.model.leg[i])
    win = window(motion.frequency, h, duration, transient)
    c, m = resolve_forces(force, states[:, 0], states[:, 1], h, win)
    up = np.array([name not in fallen for name in host.names])
    def over_the_standing(x, statistic):
        return float(statistic(x[up])) if up.any() else math.nan
    return Point(motion.frequency, motion.amplitude, over_the_standing(c, np.mean),
                 over_the_standing(c, np.std), over_the_standing(m, np.mean),
                 over_the_standing(m, np.std), n,
                 int((~up).sum()), float(np.mean(widths)) if widths else math.nan,
                 1.0 / float(np.mean(stride_times)) if stride_times else math.nan)


def characterise(make_host: Callable[[SineMotion], tuple[CrowdHost, np.ndarray | None]],
                 frequencies: Sequence[float], amplitudes: Sequence[float], h_ns: int,
                 duration: float, transient: float,
                 progress: Callable[[Point], None] | None = None, jobs: int = 1) -> list[Point]:
    """Every (frequency, amplitude) of the grid, each with fresh walkers from ``make_host``.

    ``make_host(motion)`` gives the host and each walker's body (or None).
    ``jobs`` > 1: the points shared among that many forked processes (each
    point's walkers are its own, so the points are the same; ``progress``
    hears of them as they end, the list is in grid order).
    """
    check_grid(frequencies, amplitudes)
    grid = [(f, a) for f in frequencies for a in amplitudes]
    task = (make_host, h_ns, duration, transient)
    if jobs <= 1 or len(grid) == 1:
        points = []
        for f, a in grid:
            points.append(_grid_point(task, f, a))
            if progress is not None:
                progress(points[-1])
        return points
    done = {}
    context = multiprocessing.get_context('fork')      # make_host is a closure: inherited
    with ProcessPoolExecutor(max_workers=jobs, mp_context=context, initializer=_worker,
                             initargs=task) as pool:
        futures = {pool.submit(_point_in_worker, f, a): (f, a) for f, a in grid}
        for future in as_completed(futures):
            done[futures[future]] = point = future.result()
            if progress is not None:
                progress(point)
    return [done[key] for key in grid]


def _grid_point(task, frequency: float, amplitude: float) -> Point:
    make_host, h_ns, duration, transient = task
    motion = SineMotion(amplitude, frequency)
    host, bodies = make_host(motion)
    try:
        return characterise_point(host, motion, h_ns, duration, transient, bodies)
    finally:
        host.model.close()


_TASK = None        # a worker's (make_host, h_ns, duration, transient), set as it starts


def _worker(*task) -> None:
    global _TASK
    _TASK = task


def _point_in_worker(frequency: float, amplitude: float) -> Point:
    return _grid_point(_TASK, frequency, amplitude)


def check_grid(frequencies: Sequence[float], amplitudes: Sequence[float]) -> None:
    """A ValueError naming the first deck frequency or amplitude a characterisation cannot take."""
    if not frequencies or not amplitudes:
        raise ValueError('a characterisation needs at least one frequency and one amplitude')
    for f in frequencies:
        if not (math.isfinite(f) and 0.0 < f <= MAX_FREQUENCY):
            raise ValueError(f'deck frequency {f!r} Hz is outside (0, {MAX_FREQUENCY:g}] Hz')
    for a in amplitudes:
        if not (math.isfinite(a) and a > 0.0):
            raise ValueError(f'deck amplitude {a!r} m must be > 0 m')


# -- from the walker to the deck ---------------------------------------------------
@dataclass(frozen=True)
class CriticalCrowd:
    """The predicted critical crowd of a deck, and the deck it is loaded to then."""

    walkers: int | None              # None: none up to the limit searched
    loaded_frequency_hz: float       # the deck's frequency under that crowd's added mass
    damping_per_walker_ns_per_m: float


def critical_crowd(points: Sequence[Point], deck: DeckParameters,
                   limit: int = 100_000) -> CriticalCrowd:
    """The smallest N whose damping ``N c(f_N)`` cancels the deck's damping.

    ``f_N`` is the deck's frequency loaded by the crowd's added mass,
    ``sqrt(K / (M + N m(f_N))) / 2 pi``, found by fixed-point iteration;
    ``c`` and ``m`` are interpolated linearly in frequency between the
    points (one amplitude: the smallest characterised, where the walker is
    closest to linear) and held constant beyond them.  Every walker is at
    the mode's antinode (the point deck).  Doubling N, then bisection: the
    first N found unstable, assuming stability is lost once as N grows.
    """
    a0 = min(p.amplitude_m for p in points)
    pts = sorted((p for p in points if p.amplitude_m == a0 and math.isfinite(p.damping_ns_per_m)),
                 key=lambda p: p.frequency_hz)
    if not pts:
        raise ValueError('no characterised point without falls to predict from')
    fs = np.array([p.frequency_hz for p in pts])
    cs = np.array([p.damping_ns_per_m for p in pts])
    ms = np.array([p.added_mass_kg for p in pts])

    def loaded(n: int) -> tuple[float, float]:
        f = deck.natural_frequency / (2 * math.pi)
        for _ in range(50):
            mass = deck.mass + n * float(np.interp(f, fs, ms))
            if mass <= 0.0:
                return math.nan, math.nan
            f_new = math.sqrt(deck.stiffness / mass) / (2 * math.pi)
            if abs(f_new - f) < 1e-9:
                break
            f = f_new
        return f, float(np.interp(f, fs, cs))

    def unstable(n: int) -> bool:
        f, c = loaded(n)
        return math.isfinite(c) and deck.damping + n * c <= 0.0

    hi = 1                        # doubling, then bisection: the first N that is unstable
    while not unstable(hi):
        f, c = loaded(hi)
        if hi >= limit or not math.isfinite(f):   # none, or the crowd outweighs the deck
            return CriticalCrowd(None, f, c)
        hi = min(2 * hi, limit)
    lo = hi // 2                  # stable (0: no crowd)
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (lo, mid) if unstable(mid) else (mid, hi)
    f, c = loaded(hi)
    return CriticalCrowd(hi, f, c)


# -- the onset, co-simulated ---------------------------------------------------------
def growth_rate(deck: np.ndarray, angular_frequency: float, window: float) -> float:
    """The deck envelope's exponential growth rate (1/s) over the first ``window`` s.

    ``deck``: rows ``(t, y, v, a)``; the envelope ``|(y, v / w)|`` with ``w``
    the deck's natural angular frequency, its logarithm fitted by a straight
    line (the ripple of a deck that the crowd has detuned averages out over
    many cycles).  A caller whose walkers fell passes the window up to the
    first fall: a walker that fell pushes no more.
    """
    t = deck[:, 0]
    keep = t <= t[0] + window
    envelope = analysis.envelope(deck[keep, 1], deck[keep, 2], angular_frequency)
    if (envelope <= 0.0).any():
        raise ValueError('the deck stood still: give it a push to measure a growth rate')
    slope, _ = np.polyfit(t[keep], np.log(envelope), 1)
    return float(slope)


@dataclass(frozen=True)
class Onset:
    """The co-simulated onset: the largest crowd found stable and the smallest unstable."""

    stable: int
    unstable: int | None            # None: none up to the limit
    runs: tuple                     # (N, growth rate 1/s) of every co-simulation, in order


def onset(growth: Callable[[int], float], start: int, rel_tol: float = 0.05,
          limit: int = 20_000) -> Onset:
    """The smallest N whose deck grows (``growth(N) > 0``), bracketed to ``rel_tol``.

    Doubling (or halving) from ``start`` for a bracket, then bisection until
    ``unstable - stable <= rel_tol * unstable`` (or they are neighbours).
    """
    runs = []

    def grows(n):
        rate = growth(n)
        runs.append((n, rate))
        return rate > 0.0

    n = max(1, int(start))
    if grows(n):
        hi, lo = n, 0
        while lo == 0 and hi > 1:
            if grows(hi // 2):
                hi //= 2
            else:
                lo = hi // 2
    else:
        lo, hi = n, None
        while hi is None:
            if lo >= limit:
                return Onset(lo, None, tuple(runs))
            candidate = min(2 * lo, limit)
            if grows(candidate):
                hi = candidate
            else:
                lo = candidate
    while hi - lo > max(1, rel_tol * hi):
        mid = (lo + hi) // 2
        if grows(mid):
            hi = mid
        else:
            lo = mid
    return Onset(lo, hi, tuple(runs))
