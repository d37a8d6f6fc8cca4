"""Benchmark: the gait optimizer's build, cold and warm solve times, and figure sweeps.

Prints its figures and writes its section of bench/RESULTS.md.  Targets on
2 cores: warm bridge solve <= 50 ms median, cold <= 0.5 s, fig 3a/b sweep
<= 2 min.

    python bench/optimizer.py [--figures 2a,3ab,3cd]
"""

import argparse
import datetime
import os
import platform
import statistics
import time
from concurrent.futures import ProcessPoolExecutor

from results import write_section

from pedestrian_node.gait import figures
from pedestrian_node.gait.ip_problem import IPGaitProblem, planar_guess
from pedestrian_node.gait.optimize import Request, optimize

CASES = {
    'planar (ground, free speed)': Request('ground'),
    'treadmill A=0.03 f=0.4 v=0.4': Request('treadmill', speed=0.4, stride_frequency=0.4,
                                            amplitude=0.03),
    'bridge 1x, N=100 (planar optimum)': Request('bridge', pedestrians=100),
    'bridge 0.4x, N=1000 (oscillating)': Request('bridge', pedestrians=1000, damping_scale=0.4),
}


def perturbed(req):
    """The same request with its main parameter moved by ~1 %: a warm-start step."""
    if req.kind == 'bridge':
        return Request('bridge', pedestrians=req.pedestrians * 1.01,
                       damping_scale=req.damping_scale)
    if req.kind == 'treadmill':
        return Request('treadmill', speed=req.speed, stride_frequency=req.stride_frequency,
                       amplitude=req.amplitude * 1.01)
    return Request('ground', speed=0.31)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--figures', default='2a,3ab,3cd',
                    help='comma-separated figure sweeps to time ("" for none)')
    args = ap.parse_args()
    rows = []
    for name, req in CASES.items():
        t0 = time.perf_counter()
        prob = IPGaitProblem(req.structure)
        build = time.perf_counter() - t0
        p = req.parameters_for(prob)
        cold = prob.solve(p, planar_guess(speed=max(req.speed or 0.35, 0.35), lateral=0.03))
        best = optimize(req)
        if req.kind == 'bridge' and req.damping_scale < 1:   # follow the oscillating branch
            best = figures.oscillating_seed(req.pedestrians, req.damping_scale, 1.0)
        warm_req = perturbed(req)
        pw = warm_req.parameters_for(prob)
        warm = [prob.solve(pw, best.w, best.lam_x, best.lam_g) for _ in range(15)]
        rows.append({
            'case': name, 'build_s': build, 'cold_s': cold.solve_seconds,
            'cold_iter': cold.iterations, 'cold_status': cold.status,
            'warm_median_ms': 1e3 * statistics.median(s.solve_seconds for s in warm),
            'warm_iter': warm[0].iterations, 'warm_status': warm[0].status,
            'cost': best.summary['cost_of_transport']})
        print(rows[-1], flush=True)
    sweeps = []
    for fig in [f for f in args.figures.split(',') if f]:
        if True:
            t0 = time.perf_counter()
            with ProcessPoolExecutor(max_workers=2) as pool:
                out = figures.FIGURES[fig](pool=pool)
            sweeps.append((fig, time.perf_counter() - t0, len(out),
                           sum(r['success'] for r in out)))
            print(sweeps[-1], flush=True)
    lines = [
        '## Gait optimizer (`bench/optimizer.py`)', '',
        f'{datetime.date.today().isoformat()}, {platform.node()}, {os.cpu_count()} cores, '
        f'Python {platform.python_version()}; IP gait, 30 RK4 intervals per step, IPOPT '
        'tol 1e-10. Cold: one solve from a perturbed planar seed. Warm: re-solve after a 1 % '
        'parameter step from the neighbouring optimum (median of 15).', '',
        '| problem | NLP build s | cold s | cold iter | warm median ms | warm iter | CoT |',
        '|---|---|---|---|---|---|---|']
    for r in rows:
        lines.append(f"| {r['case']} | {r['build_s']:.2f} | {r['cold_s']:.3f} "
                     f"({r['cold_status']}) | {r['cold_iter']} | {r['warm_median_ms']:.1f} | "
                     f"{r['warm_iter']} | {r['cost']:.5f} |")
    if sweeps:
        lines += ['', '| figure sweep (2 processes) | seconds | points | converged |',
                  '|---|---|---|---|']
        lines += [f'| {f} | {s:.1f} | {n} | {ok} |' for f, s, n, ok in sweeps]
    text = '\n'.join(lines)
    print(text)
    write_section('optimizer', text)


if __name__ == '__main__':
    main()
