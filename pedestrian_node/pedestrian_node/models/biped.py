"""Energy-optimal biped walkers (Joshi & Srinivasan's model), at the co-simulation's SI boundary.

Each walker replays a precomputed optimal gait (a library name or a gait
file) for its own body: the gaits are non-dimensional, so one gait serves
every mass and leg length, each walker in its own units (mass ``m``, leg
length ``l``, time ``sqrt(l/g)``).  This module only converts: the deck state
in (m, m/s, m/s^2 -> leg lengths and the walker's speed and g units), the
foot forces out (momentum in ``m sqrt(g l)`` per coupling step -> N).  The
physics is :mod:`pedestrian_node.walker`.

``gait_mode``:

- ``replay``: walk ``gait`` from the walker's own ``initial_phase`` (stride
  fraction, rad) with its ``first_side`` foot first; the feedback keeps it up;
- ``synchronised``: every walker starts at the start of the gait's stride,
  where the gait's own deck state is (``crowdbridge run`` starts the deck
  there: the paper's lumped crowd, walked by individual nodes);
- ``reoptimise``: start on ``gait`` (a fixed-ground gait like ``replay``; a
  bridge gait in step like ``synchronised``: the defectors of a crowd in
  step), then choose, from the deck motion it feels, its own optimum for it
  or that first gait (:mod:`..walker.reoptimise`, the gait ``atlas``).
"""

from __future__ import annotations

import math

import numpy as np

from crowdbridge_protocol.deck_motion import amplitude_and_phase
from crowdbridge_protocol.parameters import ParameterSpec

from ..gait import gaitfile, library
from ..gait.biped import ZP, ZPD, X, Y, Z
from ..gait.errors import GaitError, GaitFileError
from ..gait.optimize import Request, optimize
from ..gait.units import G
from ..walker import balance as balance_laws
from ..walker import cycle, design
from ..walker.crowd import Envelope, WalkerCrowd
from .base import CrowdModel, CrowdReply, DeckSample

MODES = ('replay', 'synchronised', 'reoptimise')
STEP_FREQUENCY_REFUSAL = ('step_frequency is for walkers that replay a gait or walk in step; '
                          're-optimising walkers choose their own step time')
BALANCE = tuple(balance_laws.LAWS)
#: how a walker chooses its push-off (walker parameter push_off)
PUSH_OFFS = ('feedback', 'planned')
SIDES = ('left', 'right')
_GAITS: dict[str, design.Controller] = {}


def gait_solution(gait: str):
    """The optimizer's solution of ``gait``: a library name or a gait file."""
    try:
        return library.load(gait) if gait in library.names() else gaitfile.load(gait)
    except GaitFileError as exc:
        raise GaitError(f'gait {gait!r} is neither a library gait ({", ".join(library.names())})'
                        f' nor a gait file: {exc}') from None


#: grid of the deck's sway frequency (non-dim) that fixed-ground gaits are designed for
SWAY_GRID = 0.02
#: grid of walking speeds (non-dim) a walker with a speed of its own walks the optimum of
SPEED_GRID = 0.002
#: grid of stride frequencies (non-dim) a walker with a step frequency of its own walks at
STRIDE_FREQUENCY_GRID = 0.001
_SOLUTIONS: dict[str, object] = {}


def walked_name(gait: str, speed: float | None = None,
                stride_frequency: float | None = None) -> str:
    """The name of ``gait`` walked at a speed and stride frequency of the walker's own."""
    return (gait + ('' if speed is None else f'@v{speed:.4f}')
            + ('' if stride_frequency is None else f'@f{stride_frequency:.4f}'))


def ground_optimum_at(gait: str, speed: float | None, stride_frequency: float | None = None):
    """The fixed-ground optimum at ``speed`` and/or ``stride_frequency`` (non-dim): built once.

    Warm-started from ``gait``.  A stride frequency without a speed keeps the
    gait's own speed: the walker steps faster or slower, not at another pace.
    """
    key = walked_name(gait, speed, stride_frequency)
    if key not in _SOLUTIONS:
        base = gait_solution(gait)
        if base.structure.kind != 'ground':
            raise GaitError(f'a walker with a speed or step frequency of its own walks a '
                            f'fixed-ground gait; {gait!r} is a {base.structure.kind} gait')
        if stride_frequency is not None and speed is None:
            speed = float(base.summary['speed'])
        sol = optimize(Request('ground', speed=speed, stride_frequency=stride_frequency),
                       guess=base.w)
        if not sol.success:
            raise GaitError(f'no optimal gait at {key.split("@", 1)[1]} (non-dim): '
                            f'{sol.status}')
        _SOLUTIONS[key] = sol
    return _SOLUTIONS[key]


#: the free gait of a walker: the fixed-ground optimum (at its own speed, for one that has one)
FREE_GAIT = 'planar'


def controller(gait: str, sway: float | None = None, speed: float | None = None,
               stride_frequency: float | None = None) -> design.Controller:
    """The nominal gait ``gait`` (library name or gait file) and its feedback, built once.

    ``sway``: for a fixed-ground gait, the deck's sway frequency (non-dim, on
    :data:`SWAY_GRID`) that the feedback carries a feed-forward for.  ``speed``
    and ``stride_frequency``: the walker's own (non-dim, on :data:`SPEED_GRID`
    and :data:`STRIDE_FREQUENCY_GRID`): the fixed-ground optimum at them
    instead of the gait's own.
    """
    walked = walked_name(gait, speed, stride_frequency)
    key = walked + ('' if sway is None else f'@{sway:.4f}')
    if key not in _GAITS:
        sol = (gait_solution(gait) if speed is None and stride_frequency is None
               else ground_optimum_at(gait, speed, stride_frequency))
        nominal = cycle.from_solution(sol, walked)
        if sway is not None and nominal.kind == 'ground':
            nominal = design.on_swaying_deck(nominal, sway)
        _GAITS[key] = design.design(nominal)
    return _GAITS[key]


def in_step(mode: str, gait: cycle.NominalGait) -> bool:
    """Whether a walker starts in step at its gait's phase (the in-step rule, its one place).

    Synchronised walkers do, and re-optimising ones that start on a gait of a
    moving deck (a bridge gait: the defectors of a crowd in step).
    """
    return mode == 'synchronised' or (mode == 'reoptimise' and gait.kind == 'bridge')


def first_side_sign(gait: cycle.NominalGait, side: str) -> float:
    """+1 if ``side`` is the stance foot of the gait's own first step, else -1.

    In the gait's first step the next foot lands at ``next_foot[1]`` (model z,
    + left): a next foot to the right means the stance foot is the left one.
    """
    own = 'left' if gait.next_foot[1] <= 0.0 else 'right'
    return 1.0 if side == own else -1.0


class BipedCrowd(CrowdModel):
    """Inverted-pendulum bipeds replaying optimal gaits with step-to-step feedback."""

    name = 'biped'
    parameters = (
        ParameterSpec('leg_length', 'm', 0.95, 0.0, False, 'leg length l (hip to foot)'),
        ParameterSpec('speed', 'm/s', 0.0, 0.0, True,
                      "walking speed (0: the gait's own, the free optimum for the planar "
                      "gait); a fixed-ground gait is then re-optimised at this speed for "
                      "the walker's body"),
        ParameterSpec('step_frequency', 'Hz', 0.0, 0.0, True,
                      "pacing frequency, steps per second (0: the gait's own); a "
                      'fixed-ground gait is then re-optimised at this step frequency (and '
                      "the walker's speed, or the gait's) for the walker's body"),
        ParameterSpec('initial_phase', 'rad', 0.0, 0.0, True,
                      'where in its stride the walker starts (replay mode), 0 .. 2 pi',
                      maximum=2 * math.pi),
        ParameterSpec('first_side', '', 'left', kind=str,
                      description='stance foot of the first step: left or right'),
        ParameterSpec('gait', '', 'planar', kind=str,
                      description='library gait name or gait file (JSON) to replay'),
        ParameterSpec('balance', '', 'deck', kind=str,
                      description='balance law (walker.balance): deck (the gait\'s feedback '
                                  'with a feed-forward on the deck\'s sway), body (its own '
                                  'state only), hof (Hof\'s constant margin beyond the '
                                  'extrapolated centre of mass), hof_timing (hof with the '
                                  'step time adapted) or hof_stepping (hof with an early step '
                                  'where the centre of mass would leave the stepping range)'),
        ParameterSpec('push_off', '', 'planned', kind=str,
                      description="planned (chosen one step ahead so that the next step ends "
                                  "nearest to the periodic gait the balance law walks; for "
                                  "hof's laws on fixed-ground gaits, walker/push_off.py; "
                                  "other walkers keep the gait's) or feedback (the gait's "
                                  'LQR: on hof\'s laws they fall near 1 Hz from 20 mm)'),
        ParameterSpec('gait_mode', '', 'replay', kind=str,
                      description='replay (own phase), synchronised (the gait\'s phase) or '
                                  'reoptimise (its own optimum for the deck motion it feels)'),
        ParameterSpec('atlas', '', '', kind=str,
                      description='gait atlas file of re-optimising walkers (empty: the '
                                  'shipped one)'),
        ParameterSpec('resolve_budget', 's/s', 0.0, 0.0, True,
                      're-optimising walkers: seconds of exact IPOPT re-solves per simulated '
                      'second their host may spend beside the lockstep (0: atlas only; the '
                      'same for every walker of a host)'),
        ParameterSpec('margin', 'm', 0.0157, 0.0, True,
                      "balance hof: the margin b of the new foot beyond the extrapolated "
                      "centre of mass (Hof et al. 2007's b_min, as Macdonald 2009 takes it)"),
        ParameterSpec('stepping_range', 'm', 0.20, 0.0, False,
                      'balance hof_stepping: how far sideways of the stance foot the '
                      'extrapolated centre of mass may get before the walker steps at once '
                      "(the stepping strategy's range, Hof et al. 2010)"),
        ParameterSpec('stepping_latency', 's', 0.30, 0.0, True,
                      'balance hof_stepping: the earliest after heel-strike such an early '
                      "step comes (the stepping strategy's 300 ms, Hof et al. 2010)"),
        ParameterSpec('step_time_bound', '1', 0.08, 0.0, True,
                      "balance hof_timing: the law changes the step time by at most this "
                      "share of the gait's (the phase capture's default bound)", maximum=0.5),
        ParameterSpec('foot_correction', 'l', 0.4, 0.0, False,
                      "balances deck and body: the feedback moves the new foot sideways by at "
                      "most this from the gait's (leg lengths)"),
        ParameterSpec('fall_height', 'l', 0.7, 0.0, False,
                      'a walker whose centre of mass gets lower than this (leg lengths) has '
                      'fallen', maximum=1.0),
        ParameterSpec('fall_lean', 'l', 0.7, 0.0, False,
                      'a walker whose centre of mass gets further than this sideways of its '
                      'stance foot (leg lengths) has fallen', maximum=1.0),
    )

    #: word parameters a scenario may give as shares of the crowd
    SHARED = ('gait_mode', 'balance', 'push_off')

    @classmethod
    def check_walkers(cls, walkers, prescribed_motion):
        """The gait, mode and balance law exist and fit the deck (read, not designed, here)."""
        words = {'gait_mode': MODES, 'balance': BALANCE, 'push_off': PUSH_OFFS}
        for name, known in words.items():
            spec = walkers.get(name, cls.all_parameters()[name].default)
            for word in (spec['values'] if isinstance(spec, dict) else [spec]):
                if word not in known:
                    raise ValueError(f'unknown {name} {word!r}; known: {", ".join(known)}')
        for name in ('first_side', 'gait', 'atlas'):
            if isinstance(walkers.get(name), dict):
                raise ValueError(f'walkers.{name} takes one word; shares of the crowd are for '
                                 f'{" and ".join(cls.SHARED)}')
        mode = walkers.get('gait_mode', 'replay')
        if 'reoptimise' in (mode['values'] if isinstance(mode, dict) else [mode]) and \
                walkers.get('step_frequency', 0.0) != 0.0:
            raise ValueError(STEP_FREQUENCY_REFUSAL)
        side = walkers.get('first_side', 'left')
        if side not in SIDES:
            raise ValueError(f'first_side must be left or right, got {side!r}')
        if walkers.get('atlas'):
            from ..gait.atlas import Atlas  # lazy: only re-optimising crowds read an atlas
            Atlas.load(walkers['atlas'])        # a GaitFileError (a ValueError) names the file
        name = walkers.get('gait', 'planar')
        sol = gait_solution(name)
        if prescribed_motion and sol.structure.kind == 'bridge':
            raise ValueError(f'gait {name!r} is a bridge gait (it moves the deck it walks on); '
                             'a treadmill deck (motion: sine) takes ground or treadmill gaits')
        own = [p for p in ('speed', 'step_frequency') if walkers.get(p, 0.0) != 0.0]
        if own and sol.structure.kind != 'ground':
            raise ValueError(f'walkers with a {" and ".join(own)} of their own walk a '
                             f'fixed-ground gait re-solved for it; {name!r} is a '
                             f'{sol.structure.kind} gait')

    @classmethod
    def span_refusal(cls, walkers):
        """Walkers replaying a fixed-ground gait walk on a span; the rest need the point deck.

        A deck-locked gait (a bridge or treadmill optimum), walkers in step with
        one deck phase, and re-optimisers (one deck estimate per host) are made
        for the one motion of a point deck, not for the motion under each walker.
        """
        def words(name, default):
            spec = walkers.get(name, default)
            if isinstance(spec, dict):
                return list(spec['values'])
            return [str(x) for x in spec] if isinstance(spec, (list, tuple, np.ndarray)) \
                else [str(spec)]
        modes = sorted(set(words('gait_mode', 'replay')) - {'replay'})
        if modes:
            return (f'biped walkers on a span replay their own gait (gait_mode replay); '
                    f'{", ".join(modes)} is for the point deck (one deck motion for all)')
        for gait in sorted(set(words('gait', 'planar'))):
            if gait_solution(gait).structure.kind != 'ground':
                return (f'gait {gait!r} is locked to one deck motion; biped walkers on a span '
                        'replay a fixed-ground gait (planar, or a gait file of one)')
        return None

    @classmethod
    def crossing_speeds(cls, walkers):
        """Each walker's own speed: its ``speed``, or its gait's for its leg length (m/s)."""
        return [float(w['speed']) if w.get('speed', 0.0) > 0 else
                float(gait_solution(w['gait']).summary['speed']) * math.sqrt(G * w['leg_length'])
                for w in walkers]

    @classmethod
    def starting_deck(cls, walkers, prescribed_motion):
        """A crowd all in step starts the deck where its gait has it at the start of a stride.

        The lumped crowd's deck state in the first walker's leg lengths, or, on
        a treadmill deck, the sine started at the gait's phase.
        """
        gaits = {w['gait'] for w in walkers}
        nominal = {g: cycle.from_solution(gait_solution(g), g) for g in gaits}
        if not all(in_step(w['gait_mode'], nominal[w['gait']]) for w in walkers):
            return {}
        gait = nominal[walkers[0]['gait']]
        zp, zpd = float(gait.start[ZP]), float(gait.start[ZPD])
        if prescribed_motion:
            return {'motion_phase': math.atan2(math.sqrt(float(gait.platform[0])) * zp, zpd)
                    if gait.platform[0] > 0 else 0.0}
        leg = walkers[0]['leg_length']
        return {'initial_displacement': zp * leg, 'initial_velocity': zpd * math.sqrt(G * leg)}

    @classmethod
    def warnings(cls, walkers):
        mode = walkers.get('gait_mode', 'replay')
        modes = mode['values'] if isinstance(mode, dict) else [mode]
        differ = [name for name in ('mass', 'leg_length') if isinstance(walkers.get(name), dict)]
        if 'synchronised' in modes and differ:
            return [f'gait_mode synchronised on a crowd whose bodies differ ({", ".join(differ)}'
                    ' drawn from a distribution): walkers of other leg lengths step at other '
                    'frequencies and drift out of step, and the lumped optimum is for '
                    'identical bodies (scenarios/lumped.yaml has them)']
        return []

    def __init__(self, walkers, deck_natural_frequency, deck_sway_frequency=None, host=None):
        super().__init__(walkers, deck_natural_frequency, deck_sway_frequency, host)
        n = self.count
        sway_si = self.deck_sway_frequency     # rad/s
        modes = [str(m) for m in walkers['gait_mode']]
        for m in set(modes) - set(MODES):
            raise GaitError(f'unknown gait_mode {m!r}; known: {", ".join(MODES)}')
        sides = [str(x) for x in walkers['first_side']]
        for x in set(sides) - set(SIDES):
            raise GaitError(f'first_side must be left or right, got {x!r}')
        self.mass = np.asarray(walkers['mass'], dtype=float)
        self.leg = np.asarray(walkers['leg_length'], dtype=float)
        self.time_unit = np.sqrt(self.leg / G)
        self.speed_unit = np.sqrt(G * self.leg)
        # each walker's feedback: its gait's, with a feed-forward for the deck's sway at
        # the walker's own non-dimensional sway frequency (fixed-ground gaits)
        try:
            laws = [balance_laws.law(str(b)) for b in walkers.get('balance', ['deck'] * n)]
        except ValueError as exc:
            raise GaitError(str(exc)) from None
        default = self.all_parameters()['margin'].default
        margin = np.asarray(walkers.get('margin', np.full(n, default)), dtype=float) / self.leg
        scale = {'length': self.leg, 'time': self.time_unit, 'ratio': 1.0}

        def per_walker(name, dimension='ratio'):       # a table row, in walker units
            value = walkers.get(name, np.full(n, self.all_parameters()[name].default))
            return np.asarray(value, dtype=float) / scale[dimension]

        constants = {name: per_walker(name, dimension)    # the laws' other constants
                     for rule in balance_laws.LAWS.values()
                     for name, dimension in rule.constants}
        envelope = Envelope(min_height=per_walker('fall_height'),
                            max_lean=per_walker('fall_lean'),
                            foot_correction=per_walker('foot_correction'))
        sway = np.round(sway_si * self.time_unit / SWAY_GRID) * SWAY_GRID
        sway = np.where([b.designs_for_sway for b in laws], sway, 0.0)
        speed = np.asarray(walkers.get('speed', np.zeros(n)), dtype=float) / self.speed_unit
        speed = np.where(speed > 0, np.round(speed / SPEED_GRID) * SPEED_GRID, 0.0)
        stride = (np.asarray(walkers.get('step_frequency', np.zeros(n)), dtype=float) / 2
                  * self.time_unit)
        stride = np.where(stride > 0, np.round(stride / STRIDE_FREQUENCY_GRID)
                          * STRIDE_FREQUENCY_GRID, 0.0)
        if any(f > 0 and m == 'reoptimise' for f, m in zip(stride, modes, strict=True)):
            raise GaitError(STEP_FREQUENCY_REFUSAL)
        keys = [(str(g), float(w), float(v), float(f))
                for g, w, v, f in zip(walkers['gait'], sway, speed, stride, strict=True)]
        known = sorted(set(keys))
        controllers = [controller(g, w or None, v or None, f or None) for g, w, v, f in known]
        index = np.array([known.index(k) for k in keys], dtype=int)
        sync = np.array([in_step(m, controllers[index[i]].gait) for i, m in enumerate(modes)])
        phase = np.where(sync, 0.0, np.asarray(walkers['initial_phase'], dtype=float))
        side = np.array([1.0 if sync[i] else first_side_sign(controllers[index[i]].gait,
                                                               sides[i]) for i in range(n)])
        self.reoptimiser = None
        reopt = np.flatnonzero(np.array([m == 'reoptimise' for m in modes], dtype=bool))
        if reopt.size:
            self.reoptimiser = self._reoptimiser(reopt, walkers, [known[index[i]] for i in reopt])
        default = self.all_parameters()['push_off'].default
        planned = np.array([str(p) == 'planned' for p in walkers.get('push_off', [default] * n)],
                           dtype=bool)
        self.crowd = WalkerCrowd(controllers, index, side, phase, laws, margin,
                                 policy=self.reoptimiser, constants=constants,
                                 envelope=envelope, planned=planned)
        self.last = None

    def _reoptimiser(self, idx, walkers, keys):
        """The re-optimiser of walkers ``idx``: their atlas, free gaits, exact re-solves."""
        # lazy: only re-optimising crowds load the atlas (scipy.interpolate, ~0.3 s a host)
        from ..gait.atlas import SPEEDS_PATH, Atlas
        from ..walker.reoptimise import Reoptimiser, ReoptimiserSettings  # lazy: as above
        from ..walker.resolver import Resolver  # lazy: as above
        atlases = {str(walkers['atlas'][i]) if 'atlas' in walkers else '' for i in idx}
        if len(atlases) > 1:
            raise GaitError(f'the re-optimising walkers of one host share one atlas; got '
                            f'{sorted(atlases)}')
        path = atlases.pop()
        atlas = Atlas.load(path) if path else Atlas.load()
        budgets = {float(walkers['resolve_budget'][i]) if 'resolve_budget' in walkers else 0.0
                   for i in idx}
        if len(budgets) > 1:
            raise GaitError(f'the re-optimising walkers of one host share one resolve_budget; '
                            f'got {sorted(budgets)}')
        budget = budgets.pop()
        resolver = None
        if budget > 0:
            resolver = Resolver(budget, path)
        speed = np.zeros(self.count)
        speed[idx] = [v for _, _, v, _ in keys]
        speeds_atlas = None
        if (speed > 0).any():
            speeds_atlas = Atlas.load(SPEEDS_PATH)
        # what a re-optimiser returns to where no deck gait is cheaper: its free gait, the
        # fixed-ground optimum for its body; for one that started in step with a crowd, not
        # the crowd's gait (its deck motion is gone once the walkers choose for themselves)
        free = []
        for g, w, v, _ in keys:
            first = controller(g, w or None, v or None)
            free.append(controller(FREE_GAIT, w or None, v or None)
                        if first.gait.kind == 'bridge' else first)
        return Reoptimiser(self.count, idx, self.leg, atlas, free, resolver, speed=speed,
                           speeds_atlas=speeds_atlas,
                           settings=ReoptimiserSettings.from_parameters(self.host))

    def step(self, deck: DeckSample, h: float, active: np.ndarray) -> CrowdReply:
        # the deck's phase for the stride statistics: one on the point deck, one per walker
        # (the motion under its feet) on a span
        _, psi = amplitude_and_phase(deck.position, deck.velocity, self.deck_natural_frequency)
        acceleration = deck.acceleration / G                 # a number, or one per walker
        result = self.crowd.advance(np.asarray(active, dtype=bool), h / self.time_unit,
                                    deck.position / self.leg, deck.velocity / self.speed_unit,
                                    np.full(self.count, acceleration) if np.ndim(acceleration)
                                    == 0 else np.array(acceleration, dtype=float),
                                    psi if np.ndim(psi) else float(psi))
        to_newton = self.mass * self.speed_unit / h       # momentum per walker unit -> N
        self.last = result
        switches, resolves = [], []
        if self.reoptimiser is not None:
            switches = self.reoptimiser.step(self.crowd, deck.t_ns * 1e-9, deck.position, h)
            resolves = self.resolve_events()
        return CrowdReply(phase=result.phase, continuous=result.lateral_momentum * to_newton,
                          impulsive=result.impulse * to_newton,
                          strides=(result.strides.walkers, result.strides.values),
                          falls=list(zip(result.fell.tolist(), result.fall_reasons,
                                         strict=True)),
                          switches=switches, resolves=resolves)

    def scene(self) -> dict:
        """Every walker's body and stance foot (SI, from its start), gait phase and state."""
        c, leg = self.crowd, self.leg
        phase = self.last.phase if self.last is not None else np.zeros(self.count)
        return {'body_x': c.s[X] * leg, 'body_lateral': c.s[Z] * leg,
                'body_height': c.s[Y] * leg, 'foot_x': c.foot[0] * leg,
                'foot_lateral': (c.foot[1] + c.s[ZP]) * leg, 'phase': phase,
                'fallen': c.fallen.copy(), 'started': c.started.copy()}

    def resolve_events(self):
        """Exact re-solves since the last call: (key, status, seconds, detail)."""
        r = self.reoptimiser.resolver if self.reoptimiser is not None else None
        return r.take_events() if r is not None else []

    def close(self) -> None:
        r = self.reoptimiser.resolver if self.reoptimiser is not None else None
        if r is not None:
            r.close()
