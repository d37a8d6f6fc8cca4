"""CasADi expressions as compiled C functions over many columns, when a C compiler is here.

:func:`.numpy_code.numpy_function` runs the model's equations on numpy rows,
one numpy operation per instruction; on the few columns of a coupling step's
heel-strikes (a dozen walkers), numpy's cost per operation, not the
arithmetic, is the walker's cost.  :func:`compiled_function` turns the same
CasADi ``SX`` function into C with CasADi's code generator, wraps it in a
loop over the columns that reads and writes numpy's own strides, compiles it
once with the system's C compiler (``cc``; the shared object is kept in
``$XDG_CACHE_HOME/crowdbridge/kernels``, named by a hash of its source) and
calls it through :mod:`ctypes`.  The arrays go to C as they are and the C
reads their addresses and strides from numpy's array object (its ABI, which
numpy's own inline accessors read; checked once per kernel against what
numpy says, else numpy's translation runs): asking numpy for each address
from Python cost more than the arithmetic on a heel-strike's dozen columns.

**The same numbers.**  Only functions built from operations that IEEE 754
rounds exactly (``+ - * /``, ``sqrt``, ``fabs``, negation, ``fmin``,
``fmax``, constants) are compiled, and with ``-ffp-contract=off`` (no fused
multiply-adds) and no ``-ffast-math``: each instruction is the same
correctly rounded operation numpy does, in the same order, so a compiled
function returns numpy's translation to the last bit (``fmin``/``fmax`` as
numpy's ``minimum``/``maximum``, NaN in, NaN out).  ``tests/test_compiled_code.py``
checks this on every kernel the walkers use.  A function with any other
operation, no compiler, or ``CROWDBRIDGE_KERNELS=numpy`` in the environment:
:func:`column_function` gives numpy's translation instead, with the same
results, only slower.

The calling convention is :func:`.numpy_code.numpy_function`'s: an argument
of ``nnz`` entries as ``(nnz, n)`` rows (or ``(nnz,)``, the same for every
column), a scalar one as a number or ``(n,)``; outputs ``(numel, n)``, a
scalar one ``(n,)`` (``()`` from scalar arguments).
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np

from .numpy_code import numpy_function

#: compiler flags: no contraction into fused multiply-adds, no fast math (numpy's roundings)
FLAGS = ('-O2', '-fPIC', '-shared', '-ffp-contract=off', '-fno-fast-math')
#: the CasADi operations whose C and numpy results are the same correctly rounded number
EXACT = {'INPUT', 'OUTPUT', 'CONST', 'ADD', 'SUB', 'MUL', 'DIV', 'SQ', 'TWICE', 'NEG',
         'SQRT', 'FABS', 'INV', 'FMIN', 'FMAX', 'ASSIGN'}
#: the environment variable choosing the kernels, and what it may say (the first: unset)
KERNELS = 'CROWDBRIDGE_KERNELS'
KERNEL_CHOICES = ('compiled', 'numpy')

_OPS = {getattr(ca, name): name[3:] for name in dir(ca) if name.startswith('OP_')}
# CasADi's C99 fmin/fmax return the number when one argument is NaN; numpy's the NaN
_MINMAX = {'  return fmax(x, y);': '  return (x >= y || x != x) ? x : y;',
           '  return fmin(x, y);': '  return (x <= y || x != x) ? x : y;'}


def cache_dir() -> Path:
    base = os.environ.get('XDG_CACHE_HOME') or Path.home() / '.cache'
    return Path(base) / 'crowdbridge' / 'kernels'


def column_function(function: ca.Function):
    """``function`` over columns: compiled if it can be (:func:`compiled_function`), else numpy."""
    compiled = compiled_function(function)
    return compiled if compiled is not None else numpy_function(function)


def kernels_setting() -> str:
    """``CROWDBRIDGE_KERNELS``: ``compiled`` (also when unset) or ``numpy``; ValueError else.

    The entry scripts check it first and refuse a run on anything else; the
    kernels themselves never fail on it (anything but ``compiled``: numpy).
    """
    value = os.environ.get(KERNELS, KERNEL_CHOICES[0])
    if value not in KERNEL_CHOICES:
        raise ValueError(f'{KERNELS} must be {" or ".join(KERNEL_CHOICES)}, got {value!r}')
    return value


def is_compiled(f) -> bool:
    """Whether ``f`` is a compiled function (:func:`compiled_function`'s) rather than numpy's."""
    return isinstance(f, _Kernel)


def compiled_function(function: ca.Function):
    """A compiled C function computing ``function`` column by column, or None if it cannot be.

    None also when the environment says ``CROWDBRIDGE_KERNELS=numpy`` (or anything but
    ``compiled``: :func:`kernels_setting`).
    """
    if not function.is_a('SXFunction'):
        raise TypeError(f'{function.name()}: only SX functions compile here')
    if os.environ.get(KERNELS, KERNEL_CHOICES[0]) != 'compiled':
        return None
    inputs = function.sx_in()
    f = ca.Function(function.name(), inputs,
                    [ca.cse(ca.densify(e)) for e in function.call(inputs)])
    if any(_OPS[f.instruction_id(k)] not in EXACT for k in range(f.n_instructions())):
        return None
    source = _source(f)
    if source is None:
        return None
    library = _build(f.name(), source)
    if library is None:
        return None
    if not _reads_numpy(library):
        print(f'crowdbridge: {f.name()}: numpy arrays are not laid out as the kernels read '
              'them, numpy instead', file=sys.stderr)
        return None
    return _Kernel(f, getattr(library, f'{f.name()}_arrays'))


_DOUBLE = np.dtype(np.float64)


def _reads_numpy(library) -> bool:
    """Whether the library's ``numpy_layout`` reads a strided view as numpy describes it."""
    view = np.zeros((4, 6))[1::2, ::-3]
    out = np.zeros(6, dtype=np.int64)
    library.numpy_layout.argtypes = [ctypes.py_object, ctypes.c_void_p]
    library.numpy_layout(view, out.ctypes.data)
    return out.tolist() == [view.__array_interface__['data'][0], 2, *view.shape, *view.strides]


def _source(f: ca.Function) -> str | None:
    """C source of ``f`` and of ``NAME_columns``, its loop over strided columns."""
    generator = ca.CodeGenerator(f.name(), {'with_header': False, 'casadi_real': 'double',
                                            'casadi_int': 'long long int'})
    generator.add(f)
    code = generator.dump()
    for c99, numpy_rule in _MINMAX.items():
        code = code.replace(c99, numpy_rule)
    if 'fmax(x, y)' in code or 'fmin(x, y)' in code:
        return None                               # a CasADi whose min/max we do not know
    n_in, n_out = f.n_in(), f.n_out()
    nnz_in = [f.nnz_in(j) for j in range(n_in)]
    nnz_out = [f.nnz_out(j) for j in range(n_out)]
    off_in = np.concatenate([[0], np.cumsum(nnz_in)]).astype(int)
    off_out = np.concatenate([[0], np.cumsum(nnz_out)]).astype(int)
    # table row k = (address, row stride, column stride): the inputs', then the outputs'
    def element(k):
        return (f'((double*) (uintptr_t) t[{3 * k}])'
                f'[e * t[{3 * k + 1}] + j * t[{3 * k + 2}]]')
    setup = [f'  a[{i}] = x + {off_in[i]};' for i in range(n_in)]
    setup += [f'  r[{o}] = y + {off_out[o]};' for o in range(n_out)]
    gather = [f'    for (e = 0; e < {nnz_in[i]}; ++e) x[{off_in[i]} + e] = {element(i)};'
              for i in range(n_in)]
    scatter = [f'    for (e = 0; e < {nnz_out[o]}; ++e) {element(n_in + o)} = y[{off_out[o]} + e];'
               for o in range(n_out)]
    nnz = nnz_in + nnz_out
    arrays = ', '.join(f'const void* o{k}' for k in range(len(nnz)))
    rows = [f'  numpy_row(t + {3 * k}, o{k}, {nnz[k]});' for k in range(len(nnz))]
    newline = '\n'
    wrapper = _NUMPY_ROW + f'''

/* {f.name()} on n columns.  t: a row (address, rs, cs) per input, then per output;
   entry e of column j of that argument is at address[e * rs + j * cs] (in doubles). */
CASADI_SYMBOL_EXPORT int {f.name()}_columns(long long int n, const long long int* t) {{
  double x[{max(off_in[-1], 1)}], y[{max(off_out[-1], 1)}];
  const double* a[{max(f.sz_arg(), 1)}] = {{0}};
  double* r[{max(f.sz_res(), 1)}] = {{0}};
  long long int iw[{max(f.sz_iw(), 1)}];
  double w[{max(f.sz_w(), 1)}];
  long long int j, e;
{newline.join(setup)}
  for (j = 0; j < n; ++j) {{
{newline.join(gather)}
    if ({f.name()}(a, r, iw, w, 0)) return 1;
{newline.join(scatter)}
  }}
  return 0;
}}

/* {f.name()} on numpy arrays: the table of {f.name()}_columns from the arrays themselves. */
CASADI_SYMBOL_EXPORT int {f.name()}_arrays(long long int n, {arrays}) {{
  long long int t[{3 * (n_in + n_out)}];
{newline.join(rows)}
  return {f.name()}_columns(n, t);
}}
'''
    return code + wrapper


#: C: numpy's array object as its ABI lays it out (the start of ``PyArrayObject_fields``,
#: which numpy's own inline accessors read), and the table row of one argument from it
_NUMPY_ROW = '''
#include <stdint.h>

typedef struct {
  intptr_t refcount; void* type;                       /* PyObject_HEAD */
  char* data; int nd; intptr_t* dimensions; intptr_t* strides;
} numpy_array;

/* (address, row stride, column stride) of an argument of nnz rows, in doubles: (nnz, n)
   or (nnz,) for nnz > 1; (n,), a number or (1, n) for one row. */
static void numpy_row(long long int* t, const void* object, int nnz) {
  const numpy_array* a = (const numpy_array*) object;
  long long int size = 1;
  int d;
  for (d = 0; d < a->nd; ++d) size *= a->dimensions[d];
  t[0] = (long long int) (uintptr_t) a->data;
  t[1] = (a->nd == 2 || (a->nd == 1 && nnz > 1)) ? a->strides[0] / 8 : 0;
  t[2] = size == 1 ? 0 : a->nd == 2 ? a->strides[1] / 8 : (a->nd == 1 && nnz == 1) ?
         a->strides[0] / 8 : 0;
}

/* what numpy_row reads of an array, to check the layout once: data, nd, dims, strides */
CASADI_SYMBOL_EXPORT void numpy_layout(const void* object, long long int* out) {
  const numpy_array* a = (const numpy_array*) object;
  int d;
  out[0] = (long long int) (uintptr_t) a->data;
  out[1] = a->nd;
  for (d = 0; d < a->nd && d < 2; ++d) {
    out[2 + d] = a->dimensions[d];
    out[4 + d] = a->strides[d];
  }
}
'''


def _build(name: str, source: str):
    """The shared object of ``source``: from the cache, else compiled into it (None: cannot)."""
    compiler = shutil.which(os.environ.get('CC', 'cc'))
    if compiler is None:
        return None
    key = hashlib.sha256('\n'.join([source, *FLAGS]).encode()).hexdigest()[:16]
    directory = cache_dir()
    library = directory / f'{name}_{key}.so'
    try:
        if not library.exists():
            directory.mkdir(parents=True, exist_ok=True)
            with tempfile.TemporaryDirectory(dir=directory) as tmp:
                c_file, built = Path(tmp) / f'{name}.c', Path(tmp) / f'{name}.so'
                c_file.write_text(source)
                done = subprocess.run([compiler, *FLAGS, '-o', str(built), str(c_file), '-lm'],
                                      capture_output=True, text=True)
                if done.returncode != 0:
                    print(f'crowdbridge: {name}: the C compiler failed, numpy instead:\n'
                          f'{done.stderr[-500:]}', file=sys.stderr)
                    return None
                os.replace(built, library)       # atomic: processes building it at once
        return ctypes.CDLL(str(library))
    except OSError as exc:
        print(f'crowdbridge: {name}: no compiled kernel ({exc}), numpy instead', file=sys.stderr)
        return None


class _Kernel:
    """A compiled ``NAME_arrays`` called with numpy arrays (numpy_function's convention)."""

    def __init__(self, f: ca.Function, arrays):
        self.name = f.name()
        self.nnz_in = [f.nnz_in(j) for j in range(f.n_in())]
        self.numel_out = [f.numel_out(j) for j in range(f.n_out())]
        arrays.argtypes = [ctypes.c_longlong] + [ctypes.py_object] * (f.n_in() + f.n_out())
        arrays.restype = ctypes.c_int
        self.arrays = arrays
        self.__doc__ = f'compiled C translation of the CasADi function {self.name!r}'

    def __call__(self, *args):
        if len(args) != len(self.nnz_in):
            raise TypeError(f'{self.name} takes {len(self.nnz_in)} arguments, got {len(args)}')
        args = [a if type(a) is np.ndarray and a.dtype is _DOUBLE else
                np.asarray(a, dtype=float) for a in args]
        args = [np.ascontiguousarray(a) if any(s % 8 for s in a.strides) else a
                for a in args]                   # strides the kernel counts in doubles
        n = shape = None
        for a, nnz in zip(args, self.nnz_in, strict=True):
            if nnz > 1 and a.ndim == 2:
                n = a.shape[1]
                shape = (n,)
                break
        if shape is None:                  # scalar arguments: () or (n,), as numpy broadcasts
            shape = max((a.shape for a, nnz in zip(args, self.nnz_in, strict=True)
                         if nnz == 1), key=len)
            n = shape[0] if shape else 1
        for j, (a, nnz) in enumerate(zip(args, self.nnz_in, strict=True)):
            if not (a.shape in ((nnz, n), (nnz,)) if nnz > 1 else
                    (a.size == 1 or a.shape[-1:] == (n,)) and a.ndim <= 2):
                raise ValueError(f'{self.name}: argument {j} of shape {a.shape} does not fit '
                                 f'{nnz} rows over {n} columns')
        outputs = [np.empty((m, *shape)) if m > 1 else np.empty(shape) for m in self.numel_out]
        if self.arrays(n, *args, *outputs):
            raise RuntimeError(f'{self.name}: the compiled function failed')
        return outputs[0] if len(outputs) == 1 else tuple(outputs)
