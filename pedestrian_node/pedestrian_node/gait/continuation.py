"""Continuation sweeps: follow an optimum along a parameter, forward and backward.

The paper's procedure for two local minima: along a sweep, warm-start each
point from its neighbour, sweep forward and backward, keep the lower cost.
The two passes run in parallel processes (both cores).
"""

from __future__ import annotations

import math
from concurrent.futures import ProcessPoolExecutor
from dataclasses import fields, replace

import numpy as np

from .ip_problem import Solution
from .optimize import Request, optimize, problem, solve_from


def follow_sweep(requests, start, splits: int = 2):
    """Follow ``requests`` in order from ``start`` (a Solution or a decision vector).

    Each point starts from its neighbour's decision vector (primal only); a
    step that does not converge quickly is split in two (:func:`_follow`),
    and a point that still fails is tried from fresh seeds.  IPOPT's full
    warm start (multipliers too, small initial barrier) was tried here and
    loses the oscillating bridge branch across steps in N; it is kept for
    re-solves at fixed parameters.
    """
    out, prev = [], start.w if isinstance(start, Solution) else start
    prev_req = None
    if isinstance(start, Solution) and start.success and solves(start, requests[0]):
        out, prev_req = [start], requests[0]      # already there: no re-solve
        requests = requests[1:]
    for req in requests:
        sol = _follow(prev_req, req, prev, splits) if prev is not None else optimize(req)
        if not sol.success and prev is not None:       # lost the branch: reseed
            cold = optimize(req, max_seeds=3)
            if cold.success:
                sol = cold
        out.append(sol)
        if sol.success:
            prev, prev_req = sol.w, req
    return out


def _follow(last: Request | None, req: Request, guess, splits: int = 2) -> Solution:
    """One continuation step from the optimum of ``last`` (decision vector ``guess``).

    A step that converges near its start (within ``ip_problem.NEAR_ITERATIONS``) is kept.
    Otherwise it is halved, up to ``splits`` times, through the midpoint
    request; a step that cannot be split further is solved by
    :func:`optimize` (near start, then IPOPT's default start).
    """
    mid = midpoint(last, req) if last is not None and splits > 0 else None
    if mid is None:
        return optimize(req, guess=guess)
    sol = solve_from(req, guess, near=True)
    if sol.success:
        return sol
    half = _follow(last, mid, guess, splits - 1)
    if not half.success:                  # the near start from guess already failed
        return optimize(req, guess=guess, near=False)
    return _follow(mid, req, half.w, splits - 1)


def solves(sol: Solution, req: Request) -> bool:
    """Whether ``sol`` is an optimum of ``req`` itself (same structure and parameters)."""
    if sol.structure != req.structure:
        return False
    p = req.parameters_for(problem(req.structure))
    return bool(np.array_equal(np.array(list(sol.parameters.values())), p))


def midpoint(a: Request, b: Request) -> Request | None:
    """The request halfway between ``a`` and ``b`` (crowd size geometrically), or None.

    Only numeric fields set in both may differ; anything else (problem kind,
    which quantities are fixed) makes the two not a continuation pair.
    """
    changes = {}
    for f in fields(Request):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if x == y:
            continue
        if not all(isinstance(v, float | int) and not isinstance(v, bool) for v in (x, y)):
            return None
        if f.name == 'intervals':
            return None
        changes[f.name] = math.sqrt(x * y) if f.name == 'pedestrians' else (x + y) / 2
    return replace(b, **changes) if changes else None


def sweep(requests: list[Request], forward_start: np.ndarray | None = None,
          backward_start: np.ndarray | None = None, parallel: bool = True):
    """Optimal gaits along ``requests``: (best, forward, backward) lists of Solutions."""
    jobs = [(requests, forward_start), (requests[::-1], backward_start)]
    if parallel:
        with ProcessPoolExecutor(max_workers=2) as pool:
            fwd, bwd = pool.map(follow_sweep, *zip(*jobs, strict=True))
    else:
        fwd, bwd = (follow_sweep(*j) for j in jobs)
    bwd = bwd[::-1]
    best = [pick(a, b) for a, b in zip(fwd, bwd, strict=True)]
    return best, fwd, bwd


def pick(a: Solution, b: Solution) -> Solution:
    """The lower-cost converged solution of two."""
    if a.success != b.success:
        return a if a.success else b
    return a if a.summary['cost_of_transport'] <= b.summary['cost_of_transport'] else b
