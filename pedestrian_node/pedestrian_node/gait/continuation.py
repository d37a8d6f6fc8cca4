"""Continuation sweeps: follow an optimum along a parameter, forward and backward.

The paper's procedure for two local minima: along a sweep, warm-start each
point from its neighbour, sweep forward and backward, keep the lower cost.
The two passes run in parallel processes (both cores).
"""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor

import numpy as np

from .ip_problem import Solution
from .optimize import Request, optimize


def _pass(requests, start):
    """Follow ``requests`` in order from ``start`` (a Solution or a decision vector).

    Each point starts from its neighbour's decision vector (primal only), then
    from fresh seeds if that fails.  IPOPT's full warm start (multipliers too,
    small initial barrier) was tried here and loses the oscillating bridge
    branch across steps in N; it is kept for re-solves at fixed parameters.
    """
    out, prev = [], start.w if isinstance(start, Solution) else start
    for req in requests:
        sol = optimize(req, guess=prev) if prev is not None else optimize(req)
        if not sol.success and prev is not None:       # lost the branch: reseed
            cold = optimize(req, max_seeds=3)
            if cold.success:
                sol = cold
        out.append(sol)
        if sol.success:
            prev = sol.w
    return out


def sweep(requests: list[Request], forward_start: np.ndarray | None = None,
          backward_start: np.ndarray | None = None, parallel: bool = True):
    """Optimal gaits along ``requests``: (best, forward, backward) lists of Solutions."""
    jobs = [(requests, forward_start), (requests[::-1], backward_start)]
    if parallel:
        with ProcessPoolExecutor(max_workers=2) as pool:
            fwd, bwd = pool.map(_pass, *zip(*jobs, strict=True))
    else:
        fwd, bwd = (_pass(*j) for j in jobs)
    bwd = bwd[::-1]
    best = [pick(a, b) for a, b in zip(fwd, bwd, strict=True)]
    return best, fwd, bwd


def pick(a: Solution, b: Solution) -> Solution:
    """The lower-cost converged solution of two."""
    if a.success != b.success:
        return a if a.success else b
    return a if a.summary['cost_of_transport'] <= b.summary['cost_of_transport'] else b
