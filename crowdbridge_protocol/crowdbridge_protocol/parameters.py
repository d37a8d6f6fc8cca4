"""Parameter tables: one :class:`ParameterSpec` per parameter of a node.

Each node (the bridge, a pedestrian host, a walker of each model) has one
table.  The same table drives

- the scenario check (``crowdbridge run`` refuses a value before any process starts),
- the node's own declaration and check of its parameters (:mod:`.node_parameters`), and
- the parameter tables in ``docs/parameters.md`` (:func:`markdown_table`; a test
  checks the page is current).

Pure Python: no ROS.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

KINDS = (float, int, bool, str, 'strings', 'floats')


class ParameterError(ValueError):
    """A parameter value is missing or out of range; the message names it."""


@dataclass(frozen=True)
class ParameterSpec:
    """A parameter: name, unit, default and the values allowed.

    ``default`` None means the parameter must be given.  ``kind`` is the
    value's type: ``float``, ``int``, ``bool``, ``str``, or ``'strings'`` /
    ``'floats'`` for arrays.  ``scenario`` says whether a user sets it in a
    scenario file (else ``crowdbridge run`` writes it into the resolved file).
    """

    name: str
    unit: str
    default: object
    minimum: float = -math.inf
    minimum_inclusive: bool = True
    description: str = ''
    kind: object = float
    scenario: bool = True
    maximum: float = math.inf

    def __post_init__(self):
        if self.kind not in KINDS:
            raise TypeError(f'{self.name}: unknown parameter kind {self.kind!r}')

    @property
    def numeric(self) -> bool:
        return self.kind in (float, int)

    def range_text(self) -> str:
        """The allowed values in words: ``> 0``, ``>= 0``, ``0 .. 101``, ``any``."""
        if not self.numeric:
            return 'any'
        lo = '' if math.isinf(self.minimum) else \
            f'{">=" if self.minimum_inclusive else ">"} {self.minimum:g}'
        if math.isinf(self.maximum):
            return lo or 'any'
        if not lo:
            return f'<= {self.maximum:g}'
        return f'{lo}, <= {self.maximum:g}'

    def check(self, value, where: str = ''):
        """``value`` as this parameter's kind, or :class:`ParameterError`.

        ``where`` prefixes the message: ``'deck '`` gives "deck mass must be > 0 kg".
        """
        label = f'{where}{self.name}'
        if value is None:
            raise ParameterError(f'{label} ({self.unit}) is not set')
        if not self.numeric:
            return value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParameterError(f'{label} must be a number, got {value!r}')
        if self.kind is int:
            if float(value) != int(value):
                raise ParameterError(f'{label} must be a whole number, got {value!r}')
            value = int(value)
        else:
            value = float(value)
        if not math.isfinite(value):
            raise ParameterError(f'{label} must be finite, got {value!r}')
        low = value < self.minimum if self.minimum_inclusive else value <= self.minimum
        if low or value > self.maximum:
            unit = '' if self.unit in ('', '1') else f' {self.unit}'
            raise ParameterError(f'{label} must be {self.range_text()}{unit}, got {value!r}')
        return value


def table(*specs: ParameterSpec) -> dict[str, ParameterSpec]:
    """A node's parameter table, by name (names must be unique)."""
    out = {}
    for spec in specs:
        if spec.name in out:
            raise ValueError(f'parameter {spec.name} listed twice')
        out[spec.name] = spec
    return out


def check_all(specs: dict[str, ParameterSpec], values: dict, where: str = '') -> dict:
    """Every value of ``values`` checked against ``specs`` (unknown names refused)."""
    unknown = sorted(set(values) - set(specs))
    if unknown:
        raise ParameterError(f'{where}unknown parameter(s) {few(unknown)}; known: '
                             f'{few(sorted(specs), 30)}')
    return {k: specs[k].check(v, where) for k, v in values.items()}


def few(names, at_most: int = 5) -> str:
    """A list of names for a message, cut after ``at_most`` with a count of the rest."""
    names = list(names)
    shown = ', '.join(repr(n) for n in names[:at_most])
    more = len(names) - at_most
    return f'[{shown}{f", ... ({more} more)" if more > 0 else ""}]'


def markdown_table(specs: dict[str, ParameterSpec]) -> str:
    """The table as Markdown: name, unit, allowed values, default, meaning."""
    rows = ['| parameter | unit | allowed | default | set in | meaning |',
            '|---|---|---|---|---|---|']
    for s in specs.values():
        default = 'required' if s.default is None else (
            'inf (stays)' if s.default == math.inf else f'`{s.default!r}`')
        rows.append(f'| `{s.name}` | {s.unit or "-"} | {s.range_text()} | {default} | '
                    f'{"scenario" if s.scenario else "resolved file"} | {s.description} |')
    return '\n'.join(rows) + '\n'
