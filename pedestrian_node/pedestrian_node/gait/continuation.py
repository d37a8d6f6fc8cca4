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


def _pass(requests, start_w):
    out, w = [], start_w
    for req in requests:
        sol = optimize(req, guess=w) if w is not None else optimize(req)
        if not sol.success and w is not None:       # lost the branch: reseed
            cold = optimize(req, max_seeds=3)
            if cold.success:
                sol = cold
        out.append(sol)
        if sol.success:
            w = sol.w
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
