"""Scenarios: a ROS 2 parameter YAML describing the deck, the crowd and the run.

A scenario file has up to three sections, each ``ros__parameters``::

    /**:              # the run
      ros__parameters: {duration: 600.0, seed: 1, coupling_step: 0.01}
    /bridge:          # the deck (SI), as the /bridge node's parameters
      ros__parameters: {mass: 1.13e5, damping: 1.1e4, stiffness: 4.73e6, ...}
    /crowd:           # the crowd
      ros__parameters:
        model: oscillator
        pedestrians: 200
        per_process: 1000
        arrival: {initial: 200, batch: 0, interval: 0.0}
        walkers:      # per-walker parameters: a number, or a distribution
          lateral_frequency: {distribution: normal, mean: deck, std: 0.63}
          initial_phase: {distribution: uniform, low: 0.0, high: 6.283185307179586}

Each walker's values are drawn from its own random stream, seeded by
``(seed, walker index)``: the crowd does not depend on how it is spread over
processes.  :func:`resolve` turns a scenario into the parameter file every
node of the run reads (``--params-file``), written into the run directory as
``scenario.yaml``.  That *resolved* file is a scenario too: :func:`load`
recognises it (it has a section per node), checks every node's section
against the node's parameter table, and a run of it starts exactly those
nodes with exactly those values, so it repeats the recorded run.

Values are checked against the nodes' own parameter tables
(:mod:`bridge_node.parameters`, :mod:`pedestrian_node.parameters`, each
model's walker table): one rule per parameter, here and in the node.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import yaml

from bridge_node.deck import DeckParameters
from bridge_node.master import motion_from
from bridge_node.parameters import BRIDGE_PARAMETERS, MIN_COUPLING_STEP
from crowdbridge_protocol import topics
from crowdbridge_protocol.parameters import ParameterError, check_all, few
from crowdbridge_protocol.span import Mode, ModeShape, Span, SpanError
from pedestrian_node.models import model_class
from pedestrian_node.parameters import HOST_PARAMETERS, REOPTIMISE_PARAMETERS

from . import traffic as traffic_mod

TWO_PI = 2.0 * math.pi


#: the scenarios shipped with crowdbridge
SCENARIOS = Path(__file__).parent / 'scenarios'

#: the largest crowd (walker names ped_0000 ... ped_99999)
MAX_PEDESTRIANS = 99_999


class ScenarioError(ParameterError):
    """A scenario is malformed or out of range; the message says where."""


#: /bridge keys a scenario sets (the rest of the bridge's table is written by ``run``)
BRIDGE_KEYS = {k: spec.kind for k, spec in BRIDGE_PARAMETERS.items() if spec.scenario}
RUN_KEYS = {'duration': float, 'seed': int, 'coupling_step': float, 'record_every': int,
            'record_take_interval': float, 'max_bag_size': int, 'max_bag_duration': float}
CROWD_KEYS = {'model', 'pedestrians', 'per_process', 'arrival', 'walkers', 'foreign_walkers',
              'reoptimise', 'traffic'}
#: keys of one entry of /bridge ``modes``
MODE_KEYS = {'mass', 'frequency', 'damping_ratio', 'shape', 'normalisation'}
NORMALISATIONS = ('max', 'mass')
ARRIVAL_KEYS = {'initial', 'batch', 'interval'}

# Strogatz et al. (2005): Omega_i ~ N(Omega_0, sigma), sigma = 0.63 rad/s.
DEFAULT_WALKERS = {
    'lateral_frequency': {'distribution': 'normal', 'mean': 'deck', 'std': 0.63},
    'initial_phase': {'distribution': 'uniform', 'low': 0.0, 'high': TWO_PI},
}


@dataclass(frozen=True)
class Arrival:
    """``initial`` walkers at t = 0, then ``batch`` more every ``interval`` s."""

    initial: int | None = None   # None: everyone at t = 0
    batch: int = 0
    interval: float = 0.0

    def join_time(self, index: int) -> float:
        if self.initial is None or index < self.initial:
            return 0.0
        return self.interval * (1 + (index - self.initial) // self.batch)


@dataclass(frozen=True)
class Scenario:
    """A validated scenario."""

    deck: dict = field(default_factory=dict)        # /bridge parameters (SI)
    duration: float = 60.0                           # s
    seed: int = 0
    coupling_step: float = 0.01                      # s
    record_every: int = 1      # foot-force batches of every k-th step recorded (decimation)
    record_compression: str = 'zstd'   # chunk compression of the recording: zstd or none
    # wall s between the recorder's bursts of taking what queued (0: at every message)
    record_take_interval: float = topics.RECORDER_TAKE_INTERVAL
    max_bag_size: int = 0          # bytes: a recording's files split at this size (0: never)
    max_bag_duration: float = 0.0  # simulated s: ... or at this duration (0: never)
    model: str = 'oscillator'
    pedestrians: int = 100
    per_process: int = 1000
    arrival: Arrival = Arrival()
    walkers: dict = field(default_factory=dict)      # per-walker parameter specs
    foreign_walkers: tuple = ()     # walkers answered by nodes of their own, not by hosts
    #: the re-optimisers' settings of every host (host parameters reoptimise_<key>)
    reoptimise: dict = field(default_factory=dict)
    #: the deck's modes on a span (/bridge ``modes``); None: the point deck of ``deck``
    span: Span | None = None
    #: how walkers use the span (/crowd ``traffic``); None: no geometry
    traffic: traffic_mod.Traffic | None = None
    #: run a crowd denser than people can walk in (``--allow-density``)
    allow_density: bool = False
    #: what the modes' check noticed: runs, but may not be what is meant
    span_warnings: tuple = ()
    source: str = '<defaults>'
    resolved: dict | None = None    # a resolved parameter file, run as it is

    def deck_parameters(self) -> DeckParameters:
        """The point deck, or the first mode of a span's."""
        return DeckParameters.from_parameters(self.deck)

    @property
    def has_geometry(self) -> bool:
        """The deck has a length and a width: walkers have places on it."""
        return float(self.deck.get('length', 0.0)) > 0.0

    @property
    def expected_density(self) -> float:
        """People per m^2 the traffic is expected to put on the deck (0: no geometry)."""
        if not self.has_geometry:
            return 0.0
        traffic = self.traffic or traffic_mod.Traffic()
        speed = None
        if traffic.kind != 'steady' and self.pedestrians:   # walkers that cross: how fast
            speeds = model_class(self.model).crossing_speeds(_bodies(self))
            # the mean crossing time is the length over the speeds' harmonic mean
            speed = float(len(speeds) / np.sum(1.0 / np.asarray(speeds))) if speeds else None
        return traffic_mod.expected_density(traffic, self.pedestrians, self.deck['length'],
                                            self.deck['width'], self.duration, speed)

    @property
    def hosts(self) -> int:
        return math.ceil(self.pedestrians / self.per_process) if self.pedestrians else 0

    def warnings(self) -> list[str]:
        """What the walkers' model says of this scenario: runs, but may not do what is meant."""
        if self.resolved is not None:
            return []
        return model_class(self.model).warnings(self.walkers) + list(self.span_warnings)

    def with_overrides(self, deck=None, walkers=None, **kw) -> Scenario:
        """The scenario with command-line values in place (None: keep).

        ``deck`` and ``walkers`` update /bridge parameters and walker specs.
        """
        kw = {k: v for k, v in kw.items() if v is not None}
        if deck:
            kw['deck'] = {**self.deck, **deck}
        if walkers:
            kw['walkers'] = {**self.walkers, **walkers}
        if self.resolved is not None and kw:
            options = ', '.join('--' + k.replace('_', '-') for k in kw)
            raise ScenarioError(f'{self.source} is the resolved parameter file of a run: it runs '
                                f'as it is, without {options} (change the scenario it came '
                                'from instead)')
        return validate(replace(self, **kw))


def _number(value, where, kind=float):
    if isinstance(value, str):
        # ROS's parameter parser reads 1.13e5 as a double; YAML 1.1 (PyYAML) as a string.
        try:
            value = float(value)
        except ValueError:
            raise ScenarioError(f'{where} must be a number, got {value!r}') from None
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(f'{where} must be a number, got {value!r}')
    if kind is int:
        if float(value) != int(value):
            raise ScenarioError(f'{where} must be a whole number, got {value!r}')
        return int(value)
    value = float(value)
    if math.isnan(value):
        raise ScenarioError(f'{where} must be a number, got {value!r}')
    return value


def _section(doc, key, source):
    if key not in doc:
        return {}
    body = doc[key]
    if not isinstance(body, dict) or set(body) != {'ros__parameters'}:
        raise ScenarioError(f'{source}: section {key!r} must hold exactly one key, ros__parameters')
    params = body['ros__parameters'] or {}
    if not isinstance(params, dict):
        raise ScenarioError(f'{source}: {key}.ros__parameters must be a mapping')
    return params


def load(path: str | Path) -> Scenario:
    """Read and validate a scenario file."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ScenarioError(f'cannot read scenario {path}: {exc.strerror}') from None
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        where = f' (line {mark.line + 1}, column {mark.column + 1})' if mark else ''
        problem = getattr(exc, 'problem', None) or str(exc).splitlines()[0]
        raise ScenarioError(f'{path} is not valid YAML{where}: {problem}') from None
    return parse(doc, str(path))


def parse(doc, source='<scenario>') -> Scenario:
    """Validate a scenario given as the parsed YAML document."""
    if doc is None:
        doc = {}
    if not isinstance(doc, dict):
        raise ScenarioError(f'{source}: a scenario is a mapping of /**, /bridge and /crowd')
    if any(_is_node_section(k) for k in doc):
        return parse_resolved(doc, source)
    unknown = set(doc) - {'/**', '/bridge', '/crowd'}
    if unknown:
        raise ScenarioError(f'{source}: unknown section(s) {few(sorted(map(str, unknown)))}; '
                            'expected /**, /bridge, /crowd')
    run = _section(doc, '/**', source)
    bridge = dict(_section(doc, '/bridge', source))
    crowd = _section(doc, '/crowd', source)
    modes = bridge.pop('modes', None)
    for params, keys, name in ((run, RUN_KEYS, '/**'), (bridge, BRIDGE_KEYS, '/bridge'),
                               (crowd, CROWD_KEYS, '/crowd')):
        bad = set(params) - set(keys)
        if bad:
            raise ScenarioError(f'{source}: unknown parameter(s) in {name}: {few(sorted(bad))}; '
                                f'known: {sorted(keys)}')
    deck = {k: _value(BRIDGE_PARAMETERS[k], v, f'{source}: /bridge {k}')
            for k, v in bridge.items()}
    kw = {k: _number(v, f'{source}: /** {k}', RUN_KEYS[k]) for k, v in run.items()}
    if 'model' in crowd:
        if not isinstance(crowd['model'], str):
            raise ScenarioError(f'{source}: /crowd model must be a name')
        kw['model'] = crowd['model']
    for k in ('pedestrians', 'per_process'):
        if k in crowd:
            kw[k] = _number(crowd[k], f'{source}: /crowd {k}', int)
    arrival = crowd.get('arrival') or {}
    if not isinstance(arrival, dict) or set(arrival) - ARRIVAL_KEYS:
        raise ScenarioError(f'{source}: /crowd arrival takes {sorted(ARRIVAL_KEYS)}')
    if arrival:
        kw['arrival'] = Arrival(
            initial=_number(arrival.get('initial', 0), f'{source}: arrival.initial', int),
            batch=_number(arrival.get('batch', 1), f'{source}: arrival.batch', int),
            interval=_number(arrival.get('interval', 0.0), f'{source}: arrival.interval'))
    walkers = crowd.get('walkers') or {}
    if not isinstance(walkers, dict):
        raise ScenarioError(f'{source}: /crowd walkers must map parameter names to values')
    kw['walkers'] = walkers
    foreign = crowd.get('foreign_walkers') or []
    if not (isinstance(foreign, list) and all(isinstance(n, str) for n in foreign)):
        raise ScenarioError(f'{source}: /crowd foreign_walkers must be a list of walker names')
    kw['foreign_walkers'] = tuple(foreign)
    kw['reoptimise'] = _checked_reoptimise(crowd.get('reoptimise') or {}, source)
    if 'traffic' in crowd:
        try:
            kw['traffic'] = traffic_mod.checked(crowd['traffic'] or {}, f'{source}: /crowd')
        except ParameterError as exc:
            raise ScenarioError(str(exc)) from None
    if modes is not None:
        kw['span'], kw['span_warnings'] = _checked_modes(modes, deck, source)
        deck.update(_first_mode(kw['span']))
    return validate(Scenario(deck=deck, source=source, **kw))


def _checked_modes(modes, deck: dict, source: str) -> tuple[Span, tuple]:
    """/bridge ``modes``: a list of {mass, frequency, damping_ratio, shape}, as a Span.

    With it, a warning for each mode whose mass and shape cannot both be
    right: a table far from a maximum of 1 (a mass-normalised export?) given
    with a mass of its own.
    """
    where = f'{source}: /bridge modes'
    if not (isinstance(modes, list) and modes):
        raise ScenarioError(f'{where} must be a list of {{mass, frequency, damping_ratio, '
                            'shape}}, one per lateral mode')
    given = sorted(set(deck) & {'mass', 'damping', 'stiffness'})
    if given:
        raise ScenarioError(f'{where}: give the modes or the one-mode shorthand '
                            f'{", ".join(given)}, not both')
    length, width = deck.get('length', 0.0), deck.get('width', 0.0)
    if not (length > 0 and width > 0):
        raise ScenarioError(f'{where}: the span\'s length and width must be > 0 m, got length '
                            f'{length!r}, width {width!r}')
    out, warnings = [], []
    for i, entry in enumerate(modes, 1):
        at = f'{where}[{i}]'
        if not isinstance(entry, dict) or set(entry) - MODE_KEYS:
            raise ScenarioError(f'{at} takes {sorted(MODE_KEYS)}, got {entry!r}')
        norm = entry.get('normalisation', 'max')
        if norm not in NORMALISATIONS:
            raise ScenarioError(f'{at}: normalisation must be max (mass for the shape scaled to '
                                f'1) or mass (a mass-normalised export), got {norm!r}')
        missing = sorted({'frequency', 'damping_ratio', 'shape'} - set(entry)
                         | ({'mass'} - set(entry) if norm == 'max' else set()))
        if missing:
            raise ScenarioError(f'{at}: missing {", ".join(missing)}')
        shape = _checked_shape(entry['shape'], length, source, at)
        if norm == 'mass':         # phi of modal mass 1 kg: scaled to 1, the mass is 1/peak^2
            mass = 1.0 / shape.peak ** 2
        else:
            mass = _number(entry['mass'], f'{at}.mass')
            if not 0.5 <= shape.peak <= 2.0:
                warnings.append(
                    f'mode {i}: its shape table peaks at {shape.peak:.3g}, not ~1: a '
                    'mass-normalised finite-element export? crowdbridge scales the shape to a '
                    f'maximum of 1 and takes the mass {mass:.4g} kg as that shape\'s (say '
                    'normalisation: mass for an export of modal mass 1 kg)')
        try:
            out.append(Mode(mass, _number(entry['frequency'], f'{at}.frequency'),
                            _number(entry['damping_ratio'], f'{at}.damping_ratio'), shape))
        except SpanError as exc:
            raise ScenarioError(f'{at}: {exc}') from None
    try:
        return Span(length, width, tuple(out)), tuple(warnings)
    except SpanError as exc:
        raise ScenarioError(f'{where}: {exc}') from None


def _checked_shape(shape, length: float, source: str, at: str) -> ModeShape:
    """A mode's shape: a word, or a CSV file of (x m, shape) rows (relative to the scenario)."""
    if not isinstance(shape, str):
        raise ScenarioError(f'{at}.shape must be uniform, half_sine, full_sine or a .csv file, '
                            f'got {shape!r}')
    try:
        if not shape.endswith('.csv'):
            return ModeShape(shape, length)
        path = Path(shape)
        if not path.is_absolute() and source not in ('<scenario>', '<defaults>'):
            path = Path(source).parent / path
        x, values = read_shape_csv(path)
        return ModeShape('table', length, tuple(x), tuple(values))
    except SpanError as exc:
        raise ScenarioError(f'{at}: {exc}') from None


def read_shape_csv(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Rows ``x, shape`` (m, any scale) of a mode shape CSV.

    ``#`` lines are comments; one header line before the first row is allowed.
    """
    try:
        lines = path.read_text().splitlines()
    except OSError as exc:
        raise SpanError(f'cannot read mode shape {path}: {exc.strerror}') from None
    rows, header = [], False
    for n, line in enumerate(lines, 1):
        cells = [c.strip() for c in line.replace(';', ',').split(',')]
        if not line.strip() or line.lstrip().startswith('#'):
            continue
        try:
            if len(cells) != 2:
                raise ValueError
            rows.append((float(cells[0]), float(cells[1])))
        except ValueError:
            header, seen = True, header
            if rows or seen:
                raise SpanError(f'{path} line {n}: expected two numbers, x (m) and the shape, '
                                f'got {line.strip()!r}') from None
    if not rows:
        raise SpanError(f'{path}: no (x, shape) rows')
    table = np.array(rows)
    return table[:, 0], table[:, 1]


def _first_mode(span: Span) -> dict:
    """The /bridge shorthand of a span's first mode: what every point-deck rule reads."""
    m = span.modes[0]
    return {'mass': m.mass, 'damping': m.damping, 'stiffness': m.stiffness}




def _checked_reoptimise(block, source: str) -> dict:
    """A ``/crowd`` ``reoptimise`` block as host parameter values (``reoptimise_<key>``)."""
    if not isinstance(block, dict):
        raise ScenarioError(f'{source}: /crowd reoptimise maps settings to values')
    known = {spec.name.removeprefix('reoptimise_'): spec for spec in REOPTIMISE_PARAMETERS}
    bad = sorted(set(block) - set(known))
    if bad:
        raise ScenarioError(f'{source}: unknown /crowd reoptimise setting(s) {few(bad)}; '
                            f'known: {sorted(known)}')
    out = {}
    for key, value in block.items():
        spec = known[key]
        try:
            out[spec.name] = spec.check(_number(value, f'{source}: /crowd reoptimise {key}',
                                                spec.kind), f'{source}: /crowd reoptimise ')
        except ParameterError as exc:
            raise ScenarioError(str(exc)) from None
    return out


def reoptimise_settings(s: Scenario) -> dict:
    """Every re-optimiser setting of the scenario's hosts, defaults filled in."""
    return {spec.name: s.reoptimise.get(spec.name, spec.default)
            for spec in REOPTIMISE_PARAMETERS}


def validate(s: Scenario) -> Scenario:
    """Check ranges; raise ScenarioError with the first problem found.

    Returns the scenario with walker values normalised (numbers as floats);
    the scenario given is not changed.
    """
    try:
        modal = ('mass', 'damping', 'stiffness')         # checked as the deck's, below
        check_all({k: BRIDGE_PARAMETERS[k] for k in BRIDGE_KEYS if k not in modal},
                  {k: v for k, v in s.deck.items() if k not in modal}, '/bridge ')
        s.deck_parameters()
    except ValueError as exc:
        raise ScenarioError(f'{s.source}: {exc}') from None
    if not (math.isfinite(s.duration) and s.duration > 0):
        raise ScenarioError(f'duration must be > 0 s, got {s.duration!r}')
    if not (math.isfinite(s.coupling_step) and s.coupling_step >= MIN_COUPLING_STEP):
        raise ScenarioError(f'coupling_step must be >= {MIN_COUPLING_STEP:g} s, '
                            f'got {s.coupling_step!r}')
    if s.seed < 0:
        raise ScenarioError(f'seed must be >= 0, got {s.seed!r}')
    if s.record_compression not in ('zstd', 'none'):
        raise ScenarioError(f'record compression must be zstd or none, got '
                            f'{s.record_compression!r}')
    if s.max_bag_size < 0 or not (s.max_bag_duration >= 0 and math.isfinite(s.max_bag_duration)):
        raise ScenarioError(f'max_bag_size (bytes) and max_bag_duration (s) must be >= 0 (0: one '
                            f'file), got {s.max_bag_size!r} and {s.max_bag_duration!r}')
    if not 0.0 <= s.record_take_interval <= 1.0:
        raise ScenarioError(f'record_take_interval must be 0-1 s (wall clock), got '
                            f'{s.record_take_interval!r}')
    if s.record_every < 1:
        raise ScenarioError(f'record_every must be >= 1 (a step out of how many), got '
                            f'{s.record_every!r}')
    if s.pedestrians <= 0 and s.resolved is None:
        raise ScenarioError(f'the crowd needs at least one pedestrian, got {s.pedestrians!r} '
                            '(for a run without walkers use --bridge-only)')
    if s.pedestrians > MAX_PEDESTRIANS:
        raise ScenarioError(f'at most {MAX_PEDESTRIANS} pedestrians, got {s.pedestrians!r}')
    if s.per_process <= 0:
        raise ScenarioError(f'per_process must be >= 1 walker per host, got {s.per_process!r}')
    try:
        cls = model_class(s.model)
    except ValueError as exc:
        raise ScenarioError(str(exc)) from None
    a = s.arrival
    if a.initial is not None:
        if a.initial < 0 or a.batch < 1 or not (a.interval >= 0 and math.isfinite(a.interval)):
            raise ScenarioError('arrival needs initial >= 0, batch >= 1 and interval >= 0 s')
    try:
        motion = motion_from(s.deck)
    except ValueError as exc:
        raise ScenarioError(f'{s.source}: {exc}') from None
    if s.resolved is not None:
        return s
    table = cls.all_parameters()
    known = {name for name, spec in table.items() if spec.scenario}
    bad = set(s.walkers) - known
    if bad:
        raise ScenarioError(f'{s.source}: unknown walker parameter(s) {few(sorted(bad))} for '
                            f'model {s.model!r}; known: {sorted(known)}')
    walkers = {name: _checked_distribution(name, spec, s.source, table[name])
               for name, spec in s.walkers.items()}
    try:
        cls.check_walkers(walkers, prescribed_motion=motion is not None)
    except ValueError as exc:
        raise ScenarioError(f'{s.source}: {exc}') from None
    return _checked_geometry(replace(s, walkers=walkers), cls, motion is not None)


def _checked_geometry(s: Scenario, cls, prescribed_motion: bool) -> Scenario:
    """The span, its modes and its traffic agree with each other and with the crowd.

    A stream's walkers are its arrivals: ``pedestrians`` becomes their number.
    """
    where = f'{s.source}: /bridge'
    if s.span is not None:
        if s.deck.get('damping_scale', 1.0) != 1.0 or s.deck.get('stiffness_scale', 1.0) != 1.0:
            raise ScenarioError(f'{where}: damping_scale and stiffness_scale scale the one-mode '
                                'shorthand; with modes, change their damping ratios and '
                                'frequencies')
        first = _first_mode(s.span)
        if any(s.deck.get(k) != v for k, v in first.items()):
            raise ScenarioError(f'{where}: give the modes or the one-mode shorthand mass, '
                                'damping, stiffness, not both')
        refusal = cls.span_refusal({**DEFAULT_WALKERS, **s.walkers}) \
            if not s.span.is_point else None
        if refusal:
            raise ScenarioError(f'{s.source}: {refusal}')
        if not s.span.is_point and prescribed_motion:
            raise ScenarioError(f'{where}: a prescribed motion (a treadmill) has no span: leave '
                                'out modes or the motion')
    if not s.has_geometry:
        if s.traffic is not None:
            raise ScenarioError(f'{s.source}: /crowd traffic needs the deck\'s geometry, /bridge '
                                'length and width (m)')
        if s.deck.get('width', 0.0) > 0:
            raise ScenarioError(f'{where}: a width without a length; give both (m)')
        return s
    if not s.deck.get('width', 0.0) > 0:
        raise ScenarioError(f'{where}: a length of {s.deck["length"]:g} m needs the deck\'s usable '
                            'width (m, > 0) as well')
    t = s.traffic or traffic_mod.Traffic()
    if t.kind == 'stream':
        if s.arrival.initial is not None:
            raise ScenarioError(f'{s.source}: /crowd arrival is for a steady crowd; a stream\'s '
                                'walkers arrive at its flow')
        n = len(traffic_mod.stream_arrivals(t, s.duration, s.seed))
        if n == 0:
            raise ScenarioError(f'{s.source}: a flow of {t.flow:g} people/s brings nobody in '
                                f'{s.duration:g} s')
        if n > MAX_PEDESTRIANS:
            raise ScenarioError(f'{s.source}: the stream brings {n} walkers, at most '
                                f'{MAX_PEDESTRIANS}')
        s = replace(s, pedestrians=n)
    return s


def _value(spec, value, where):
    """A scenario value as its parameter's kind: a number, or a word."""
    if spec.numeric:
        return _number(value, where)
    if not isinstance(value, str):
        raise ScenarioError(f'{where} must be a word, got {value!r}')
    return value


def _checked_distribution(name, spec, source, parameter):
    """A walker parameter's value or distribution, checked; numbers as floats."""
    where = f'{source}: walkers.{name}'
    if not parameter.numeric:
        if isinstance(spec, dict):
            return _checked_shares(spec, where)
        return _value(parameter, spec, where)
    if spec == 'deck':
        return spec
    if not isinstance(spec, dict):
        return _number(spec, where)
    kind = spec.get('distribution')
    need = {'normal': {'mean', 'std'}, 'normal_quantiles': {'mean', 'std'},
            'uniform': {'low', 'high'}}.get(kind)
    if need is None:
        raise ScenarioError(f'{where}: distribution must be normal, normal_quantiles or '
                            f'uniform, got {kind!r}')
    if set(spec) != need | {'distribution'}:
        raise ScenarioError(f'{where}: a {kind} distribution takes {sorted(need)}')
    out = {'distribution': kind}
    for k in sorted(need):
        out[k] = spec[k] if (k == 'mean' and spec[k] == 'deck') else \
            _number(spec[k], f'{where}.{k}')
    if kind.startswith('normal') and out['std'] < 0:
        raise ScenarioError(f'{where}: std must be >= 0')
    if kind == 'uniform' and out['high'] < out['low']:
        raise ScenarioError(f'{where}: high must be >= low')
    return out


def _checked_shares(spec: dict, where: str) -> dict:
    """``{distribution: shares, values: {word: share, ...}}``: shares of the crowd, summing to 1."""
    if spec.get('distribution') != 'shares' or set(spec) != {'distribution', 'values'} \
            or not isinstance(spec['values'], dict) or not spec['values']:
        raise ScenarioError(f'{where}: a word or {{distribution: shares, values: {{word: share, '
                            f'...}}}}, got {spec!r}')
    shares = {str(k): _number(v, f'{where}.values.{k}') for k, v in spec['values'].items()}
    if any(v < 0 for v in shares.values()):
        raise ScenarioError(f'{where}: shares must be >= 0, got {shares}')
    total = sum(shares.values())
    if abs(total - 1.0) > 1e-9:
        raise ScenarioError(f'{where}: shares must sum to 1, got {total:g} ({shares})')
    return {'distribution': 'shares', 'values': shares}


def shared_words(spec: dict, n: int, seed: int, salt: int) -> list[str]:
    """Words for ``n`` walkers in the given shares: exact counts, a seeded order.

    Counts by largest remainder (``round(share N)`` that add up to ``N``); the
    walkers that get each word are a seeded permutation, so a share of 10 %
    of 1000 is exactly 100 walkers, the same ones for the same seed.
    """
    words = list(spec['values'])
    exact = np.array([spec['values'][w] * n for w in words])
    counts = np.floor(exact).astype(int)
    for k in np.argsort(-(exact - counts), kind='stable')[:n - counts.sum()]:
        counts[k] += 1
    labels = np.repeat(np.arange(len(words)), counts)
    order = np.random.default_rng([seed, n, salt]).permutation(n)
    return [words[labels[order[i]]] for i in range(n)]


# -- the crowd -------------------------------------------------------------
def sample_crowd(s: Scenario) -> list[dict]:
    """Every walker's parameter values, each drawn from its own seeded stream."""
    cls = model_class(s.model)
    w0 = s.deck_parameters().natural_frequency
    specs = {**DEFAULT_WALKERS, **s.walkers}
    stratified = _stratified(specs, s, w0)
    for k, (name, spec) in enumerate(sorted(specs.items())):
        if isinstance(spec, dict) and spec.get('distribution') == 'shares':
            stratified[name] = shared_words(spec, s.pedestrians, s.seed, 104729 + k)
    walkers = []
    for i in range(s.pedestrians):
        rng = np.random.default_rng([s.seed, i])
        values = {'seed': float(rng.integers(0, 2 ** 31))}
        name = topics.walker_name(i)
        for p in cls.all_parameters().values():
            if p.name == 'seed':
                continue
            spec = specs.get(p.name, p.default)
            if p.name == 'join_time' and p.name not in s.walkers:
                spec = s.arrival.join_time(i)
            value = stratified[p.name][i] if p.name in stratified else \
                spec if not p.numeric else _draw(spec, rng, w0)
            if value is None:
                raise ScenarioError(f'walker {name}: no value for {p.name} ({p.unit})')
            if p.name == 'leave_time' and math.isinf(value):
                values[p.name] = value
                continue
            try:
                values[p.name] = p.check(value, f'walker {name}: ')
            except ValueError as exc:
                raise ScenarioError(f'{exc} (drawn from walkers.{p.name} = {spec!r})') from None
        walkers.append({'name': name, **values})
    plan = crossing_plan(s, walkers)
    if plan is None:
        return walkers
    # on a span, the traffic says who is on it when: one roster entry per crossing
    return [{**walkers[b], 'name': topics.walker_name(k), 'join_time': float(join),
             'leave_time': float(leave)}
            for k, (b, join, leave) in enumerate(zip(plan.body, plan.join_time,
                                                      plan.leave_time, strict=True))]


def check_density(s: Scenario) -> None:
    """Refuse a crowd denser than people walk in, unless the scenario allows it."""
    density = s.expected_density
    limit = traffic_mod.WALKING_DENSITY_LIMIT
    if density > limit and not s.allow_density:
        raise ScenarioError(
            f'{s.source}: the crowd would be {density:.2f} people per m^2 on the '
            f'{s.deck["length"]:g} x {s.deck["width"]:g} m deck, denser than people walk '
            f'({limit:g} per m^2, HiVoSS\'s densest traffic class TC5); --allow-density runs '
            'it anyway')


def crossing_plan(s: Scenario, walkers: list[dict]) -> traffic_mod.Plan | None:
    """Where each walker of ``walkers`` enters, walks and leaves (None: no geometry).

    ``walkers`` as drawn, before the traffic (their own join and leave times
    are a steady crowd's): one per body.
    """
    if not s.has_geometry or not walkers:
        return None
    return traffic_mod.plan(s.traffic or traffic_mod.Traffic(), len(walkers),
                            [w['join_time'] for w in walkers],
                            [w['leave_time'] for w in walkers],
                            s.deck['length'], s.deck['width'], s.duration, s.seed,
                            model_class(s.model).crossing_speeds(walkers))


def _stratified(specs, s, w0):
    """Values of ``normal_quantiles`` parameters: the N quantiles, in seeded random order.

    Walker ``i`` gets ``mean + std * Phi^-1((j_i + 1/2) / N)`` with ``j`` a
    seeded permutation: the crowd samples the normal distribution evenly, so
    a finite crowd does not carry the sample-to-sample scatter of a random
    draw (its density near the mean scatters by ~15 % at N = 150).
    """
    from scipy.special import ndtri  # lazy: quantiles only
    out = {}
    for name, spec in specs.items():
        if isinstance(spec, dict) and spec.get('distribution') == 'normal_quantiles':
            n = s.pedestrians
            mean = w0 if spec['mean'] == 'deck' else spec['mean']
            order = np.random.default_rng([s.seed, n, 7919]).permutation(n)
            out[name] = mean + spec['std'] * ndtri((order + 0.5) / n)
    return out


def _draw(spec, rng, w0):
    if spec is None:
        return None
    if spec == 'deck':
        return w0
    if isinstance(spec, dict):
        mean = w0 if spec.get('mean') == 'deck' else spec.get('mean')
        if spec['distribution'] == 'normal':
            return float(mean + spec['std'] * rng.standard_normal())
        return float(rng.uniform(spec['low'], spec['high']))
    return spec if isinstance(spec, str) else float(spec)


def resolve(s: Scenario, record_dir: Path | None, bridge_only: bool = False) -> dict:
    """The parameter file of a run: one section per node, every value explicit.

    For a resolved file (``s.resolved``) that is the file itself, with only
    the recording's output directory (and who waits for the recorder) set
    for this run.
    """
    if s.resolved is not None:
        return _rerun(s, record_dir)
    check_density(s)
    deck = s.deck_parameters()
    walkers = [] if bridge_only else sample_crowd(s)
    names = [w['name'] for w in walkers]
    unknown = [n for n in s.foreign_walkers if n not in names]
    if unknown:
        raise ScenarioError(f'foreign walkers {few(unknown)} are not in the crowd '
                            f'({names[0]} ... {names[-1]})' if names else
                            f'foreign walkers {few(unknown)} but no crowd')
    carried = [w for w in walkers if w['name'] not in s.foreign_walkers]
    hosts = [] if bridge_only else [carried[i:i + s.per_process]
                                    for i in range(0, len(carried), s.per_process)]
    recording = record_dir is not None
    bridge = {k: v if isinstance(v, str) else float(v) for k, v in s.deck.items()}
    bridge.update(synchronised_deck(s, walkers))
    bridge.update({
        'coupling_step': s.coupling_step, 'duration': s.duration,
        'roster': [w['name'] for w in walkers],
        'join_times': [w['join_time'] for w in walkers],
        'leave_times': [topics.STAYS if math.isinf(w['leave_time']) else w['leave_time']
                        for w in walkers],
        'walker_masses': [float(w['mass']) for w in walkers],
        'expected_hosts': len(hosts), 'expect_recorder': recording,
    })
    if s.foreign_walkers and not bridge_only:
        bridge['foreign_walkers'] = list(s.foreign_walkers)
    if not walkers:  # ROS cannot type an empty list: leave the arrays out
        for k in ('roster', 'join_times', 'leave_times', 'walker_masses'):
            del bridge[k]
    crossing = {}
    if s.has_geometry and walkers:
        plan = crossing_plan(s, _bodies(s))
        crossing = {w['name']: row for w, row in zip(walkers, zip(
            plan.position, plan.direction, plan.speed, plan.lane, strict=True), strict=True)}
        bridge.update(_crossing_arrays(crossing, [w['name'] for w in walkers]))
    span = s.span.to_parameters() if s.span is not None and not s.span.is_point else {}
    bridge.update(span)
    params = {'/bridge': {'ros__parameters': bridge}}
    for h, group in enumerate(hosts):
        params[f'/crowd/{topics.host_name(h)}'] = {'ros__parameters': {
            **span, **(_crossing_arrays(crossing, [w['name'] for w in group]) if span else {}),
            'walkers': [w['name'] for w in group], 'model': s.model,
            'coupling_step': s.coupling_step,
            'deck_natural_frequency': deck.natural_frequency,
            'deck_sway_frequency': deck_sway_frequency(s),
            'expected_force_subscribers': 2 if recording else 1,
            'scene_rate': float(s.deck.get('scene_rate', 20.0)),
            **reoptimise_settings(s),
        }}
    for w in walkers:
        values = {k: v for k, v in w.items() if k != 'name'}
        if math.isinf(values['leave_time']):
            values['leave_time'] = topics.STAYS
        params[f'/crowd/{w["name"]}'] = {'ros__parameters': values}
    if recording:
        params[f'/{topics.RECORDER_NODE_NAME}'] = {'ros__parameters': {
            'output': str(record_dir), 'compression': s.record_compression,
            'record_every': s.record_every, 'coupling_step': s.coupling_step,
            'take_interval': float(s.record_take_interval),
            'max_bag_size': s.max_bag_size, 'max_bag_duration': float(s.max_bag_duration),
            'expected_hosts': sum(k.startswith('/crowd/host_') for k in params),
            'expected_foreign_walkers': len(
                params['/bridge']['ros__parameters'].get('foreign_walkers') or [])}}
    return params


def _bodies(s: Scenario) -> list[dict]:
    """The scenario's walkers as drawn, before the traffic (one per body)."""
    return sample_crowd(replace(s, deck={**s.deck, 'length': 0.0}))


def _crossing_arrays(crossing: dict, names: list[str]) -> dict:
    """The walker_* arrays of ``names`` (SI), as the bridge and hosts read them."""
    rows = [crossing[n] for n in names]
    return {key: [float(r[k]) for r in rows] for k, key in enumerate(
        ('walker_positions', 'walker_directions', 'walker_speeds', 'walker_lanes'))}


def deck_sway_frequency(s: Scenario) -> float:
    """The frequency (rad/s) a prescribed deck motion sways at; 0: the deck's natural one."""
    if s.deck.get('motion', 'free') == 'sine':
        return 2 * math.pi * float(s.deck.get('motion_frequency', 1.0))
    return 0.0


def synchronised_deck(s: Scenario, walkers: list[dict]) -> dict:
    """Where the deck starts for this crowd: what its model says (``CrowdModel.starting_deck``).

    For a crowd walking a gait in step, the gait's own deck state; empty for
    anything else.
    """
    if not walkers:
        return {}
    return model_class(s.model).starting_deck(walkers, prescribed_motion=s.deck.get(
        'motion', 'free') == 'sine')


def _is_node_section(key) -> bool:
    return isinstance(key, str) and (key.startswith('/crowd/')
                                     or key == f'/{topics.RECORDER_NODE_NAME}')


def parse_resolved(doc: dict, source: str) -> Scenario:
    """A resolved parameter file (``scenario.yaml`` of a run), checked node by node."""
    sections = {k: _section(doc, k, source) for k in doc}
    unknown = [k for k in sections if k != '/bridge' and not _is_node_section(k)]
    if unknown:
        raise ScenarioError(f'{source}: a resolved parameter file has /bridge and /crowd/... '
                            f'sections only, not {few(unknown)}')
    if '/bridge' not in sections:
        raise ScenarioError(f'{source}: no /bridge section')
    try:
        bridge = check_all(BRIDGE_PARAMETERS, sections['/bridge'], '/bridge ')
        hosts = {k: check_all(HOST_PARAMETERS, v, f'{k} ') for k, v in sections.items()
                 if k.startswith('/crowd/host_')}
        models = {h['model'] for h in hosts.values()}
        if len(models) > 1:
            raise ScenarioError(f'{source}: hosts of different models {sorted(models)}')
        model = models.pop() if models else 'oscillator'
        table = model_class(model).all_parameters()
        carried = [n for h in hosts.values() for n in h.get('walkers', [])]
        foreign = list(bridge.get('foreign_walkers') or [])
        roster = bridge.get('roster', [])
        if sorted(carried + foreign) != sorted(roster):
            unmatched = sorted(set(carried + foreign) ^ set(roster))
            raise ScenarioError(f'{source}: the hosts carry {len(carried)} walkers and '
                                f'{len(foreign)} are foreign, the roster has {len(roster)}; '
                                f'they must be the same walkers (differ: {few(unmatched)})')
        for name in carried:
            key = f'/crowd/{name}'
            if key not in sections:
                raise ScenarioError(f'{source}: walker {name} has no section {key}')
            values = dict(sections[key])
            if values.get('leave_time') == topics.STAYS:     # stays to the end
                del values['leave_time']
            check_all(table, values, f'walker {name}: ')
    except ValueError as exc:
        raise ScenarioError(f'{source}: {exc}' if source not in str(exc) else str(exc)) \
            from None
    deck = {k: v for k, v in bridge.items() if k in BRIDGE_KEYS}
    per_host = max((len(h.get('walkers', [])) for h in hosts.values()), default=1)
    return validate(Scenario(
        deck=deck, duration=bridge.get('duration', 10.0),
        coupling_step=bridge.get('coupling_step', 0.01), model=model,
        pedestrians=len(roster), per_process=per_host, source=source,
        resolved={k: v for k, v in doc.items() if k != f'/{topics.RECORDER_NODE_NAME}'}))


def _rerun(s: Scenario, record_dir: Path | None) -> dict:
    params = copy.deepcopy(s.resolved)
    recording = record_dir is not None
    params['/bridge']['ros__parameters']['expect_recorder'] = recording
    for key, section in params.items():
        if key.startswith('/crowd/host_'):
            section['ros__parameters']['expected_force_subscribers'] = 2 if recording else 1
    if recording:
        before = (s.resolved.get(f'/{topics.RECORDER_NODE_NAME}') or {}).get(
            'ros__parameters', {})
        params[f'/{topics.RECORDER_NODE_NAME}'] = {'ros__parameters': {
            'output': str(record_dir),
            'compression': str(before.get('compression', 'zstd')),
            'record_every': int(before.get('record_every', 1)),
            'coupling_step': float(params['/bridge']['ros__parameters']['coupling_step']),
            'take_interval': float(before.get('take_interval', topics.RECORDER_TAKE_INTERVAL)),
            'max_bag_size': int(before.get('max_bag_size', 0)),
            'max_bag_duration': float(before.get('max_bag_duration', 0.0)),
            'expected_hosts': sum(k.startswith('/crowd/host_') for k in params),
            'expected_foreign_walkers': len(
                params['/bridge']['ros__parameters'].get('foreign_walkers') or [])}}
    return params


def host_sections(params: dict, host_key: str) -> list[str]:
    """The sections of a run's parameter file that host ``host_key`` reads: its own, its walkers'.

    rcl copies every parameter file of a process for each node it creates;
    a host given only its own walkers' sections starts in time linear in
    its walkers, whatever the crowd (``docs/ros2_notes.md``).
    """
    walkers = params[host_key]['ros__parameters']['walkers']
    keys = ['/**', host_key] + [f'/{topics.CROWD_NAMESPACE}/{name}' for name in walkers]
    return [k for k in keys if k in params]


def params_text(params: dict) -> dict[str, str]:
    """Each node section of a parameter file as YAML; joined in order, the whole file.

    Floats round-trip exactly through repr.
    """
    dumper = getattr(yaml, 'CSafeDumper', yaml.SafeDumper)      # the same text, 3x faster
    return {k: yaml.dump({k: v}, Dumper=dumper, sort_keys=False, default_flow_style=None,
                         width=120) for k, v in params.items()}


def dump_params(params: dict, path: Path, keys: list[str] | None = None,
                text: dict[str, str] | None = None) -> None:
    """Write a ROS 2 parameter file of ``params`` (of its sections ``keys``, default all).

    ``text``: the sections already as YAML (:func:`params_text`), when one
    run writes several files from them.
    """
    text = text if text is not None else params_text(params)
    path.write_text(''.join(text[k] for k in (keys if keys is not None else params)))
