"""CasADi expressions as numpy functions over many columns (one column per walker).

The model's equations are written once, in :mod:`.biped`; the optimizer uses
them as CasADi expressions.  A co-simulation host advances a thousand walkers
at every coupling step and needs the same equations on numpy arrays, one
column per walker, as fast as numpy can go.  Instead of writing them out a
second time, :func:`numpy_function` translates a CasADi ``SX`` function into
straight-line numpy code: CasADi's own expression graph (after common
subexpressions are merged) is walked instruction by instruction and every
instruction becomes one numpy operation on whole rows.  The generated source
is kept on the function (``.source``) for reading.

Argument ``k`` of the CasADi function (a column of ``nnz`` entries) is given
as an array of ``nnz`` rows (the walkers along the last axis) or, for a scalar
argument, as a number or a 1-D array over the walkers.  Every output comes
back as ``(numel, n)``; a scalar output as ``(n,)`` (``()`` from scalar arguments).
"""

from __future__ import annotations

import contextlib

import casadi as ca
import numpy as np

_OPS = {getattr(ca, name): name[3:] for name in dir(ca) if name.startswith('OP_')}
_BINARY = {'ADD': '{} + {}', 'SUB': '{} - {}', 'MUL': '{} * {}', 'DIV': '{} / {}',
           'POW': '{} ** {}', 'CONSTPOW': '{} ** {}',
           'FMIN': 'np.minimum({}, {})', 'FMAX': 'np.maximum({}, {})'}
_UNARY = {'SQ': '{0} * {0}', 'TWICE': '2.0 * {}', 'NEG': '-{}', 'SQRT': 'np.sqrt({})',
          'FABS': 'np.abs({})', 'SIN': 'np.sin({})', 'COS': 'np.cos({})', 'EXP': 'np.exp({})',
          'LOG': 'np.log({})', 'INV': '1.0 / {}'}


@contextlib.contextmanager
def as_written():
    """CasADi builds expressions exactly as written inside this block: no simplification.

    On the fly CasADi simplifies what it builds, ``(a / y) * y`` to ``a`` and
    ``(a + b) - a`` to ``b``: right in exact arithmetic, a rounding away from
    what numpy computes.  A function composed of others (their instructions
    already simplified as each was built) keeps their instructions, in order,
    where it is built and translated in here: numpy's numbers when those
    functions ran one after the other, to the last bit.
    """
    before = ca.GlobalOptions.getSimplificationOnTheFly()
    ca.GlobalOptions.setSimplificationOnTheFly(False)
    try:
        yield
    finally:
        ca.GlobalOptions.setSimplificationOnTheFly(before)


def numpy_function(function: ca.Function):
    """A numpy function computing ``function`` (an ``SX`` function) column by column."""
    if not function.is_a('SXFunction'):
        raise TypeError(f'{function.name()}: only SX functions translate to numpy')
    inputs = function.sx_in()
    outputs = [ca.cse(ca.densify(e)) for e in function.call(inputs)]
    f = ca.Function(function.name(), inputs, outputs)
    lines = []
    for j in range(f.n_out()):
        rows = f.numel_out(j)
        lines.append(f'o{j} = np.empty({"n" if rows == 1 else f"({rows}, *n)"})')
    for k in range(f.n_instructions()):
        op = _OPS[f.instruction_id(k)]
        args, (out, *rest) = f.instruction_input(k), f.instruction_output(k)
        if op == 'INPUT':
            arg, entry = args
            lines.append(f'w{out} = a{arg}' + ('' if f.nnz_in(arg) == 1 else f'[{entry}]'))
        elif op == 'OUTPUT':
            target = f'o{out}' + ('[...]' if f.numel_out(out) == 1 else f'[{rest[0]}]')
            lines.append(f'{target} = w{args[0]}')
        elif op == 'CONST':
            lines.append(f'w{out} = {float(f.instruction_constant(k))!r}')
        elif op in _BINARY:
            lines.append(f'w{out} = ' + _BINARY[op].format(f'w{args[0]}', f'w{args[1]}'))
        elif op in _UNARY:
            lines.append(f'w{out} = ' + _UNARY[op].format(f'w{args[0]}'))
        else:
            raise NotImplementedError(f'{function.name()}: CasADi operation {op} has no '
                                      'numpy translation here')
    names = [f'a{j}' for j in range(f.n_in())]
    columns = [a for j, a in enumerate(names) if f.nnz_in(j) > 1]
    # the walkers' axis: a many-row argument's last one, or the scalars' common shape
    width = (f'{columns[0]}.shape[-1:]' if columns else
             'np.broadcast_shapes({})'.format(', '.join(f'np.shape({a})' for a in names)))
    returned = ', '.join(f'o{j}' for j in range(f.n_out()))
    source = '\n    '.join([
        f'def {f.name()}({", ".join(names)}):',
        f'n = {width}',
        *lines,
        f'return {returned}',
    ]) + '\n'
    namespace = {'np': np}
    exec(compile(source, f'<numpy_function {f.name()}>', 'exec'), namespace)  # noqa: S102
    translated = namespace[f.name()]
    translated.source = source
    translated.__doc__ = f'numpy translation of the CasADi function {f.name()!r}'
    return translated
