"""Benchmark and science: every balance law characterised as engineers measure a walker.

For each balance law (Hof's laws with their default push-off, planned one
step ahead, and with the gait's feedback's, ``LAW:feedback``): 10 bodies of
the biped crowd over the full grid of deck frequencies (0.3-1.8 Hz) and
amplitudes (4.5-50 mm), 60 s a point (the first 10 s not counted); the
damping and added mass, the falls; the critical crowd each law predicts for
the Millennium point deck.  Also the linear pendulum of Macdonald (2009),
numerically and in closed form.  Target: one law's grid in <= 5 minutes on 2 cores.

Writes docs/figures/characterisation.{json,png} and its section of
bench/RESULTS.md.

    python bench/characterise.py [--laws deck,body,hof,hof:feedback,...] [--duration 60]
    python bench/characterise.py --replot     # the figure and section again, from the JSON
"""

import argparse
import datetime
import json
import math
import platform
import time
from pathlib import Path

import numpy as np
from results import write_section

from bridge_node.master import SineMotion
from crowdbridge_bringup import characterise as ch
from crowdbridge_bringup import characterise_cli, scenario
from crowdbridge_bringup.walker_figures import balance_spec, law_label
from crowdbridge_protocol import topics
from pedestrian_node.crowd_host import CrowdHost
from pedestrian_node.models.pendulum import PendulumCrowd, hof_response
from pedestrian_node.walker import stance

FREQUENCIES = (0.3, 0.45, 0.6, 0.75, 0.9, 1.03, 1.2, 1.4, 1.6, 1.8)
AMPLITUDES = (0.0045, 0.01, 0.02, 0.03, 0.05)
DOCS = Path(__file__).resolve().parent.parent / 'docs' / 'figures'


def biped_law(law, walkers, duration, frequencies=FREQUENCIES, amplitudes=AMPLITUDES,
              jobs=2, **overrides):
    """``walkers`` bodies of the biped crowd on ``law`` (and walker ``overrides``), 4 phases
    each, over the grid in ``jobs`` processes: (points, wall seconds, the deck's parameters)."""
    base = scenario.load(scenario.SCENARIOS / 'biped.yaml')
    s = base.with_overrides(pedestrians=walkers, per_process=walkers,
                            walkers={'balance': law, **overrides})
    make, h_ns = characterise_cli.host_for(s, phases=4)
    t0 = time.perf_counter()
    points = ch.characterise(make, frequencies, amplitudes, h_ns, duration, 10.0,
                             progress=lambda p: print(f'  {law} {overrides or ""} '
                                                      f'{p.frequency_hz:g} Hz '
                                                      f'{p.amplitude_m * 1e3:g} mm: c '
                                                      f'{p.damping_ns_per_m:+.0f} m '
                                                      f'{p.added_mass_kg:+.0f} fell {p.fallen}',
                                                      flush=True), jobs=jobs)
    seconds = time.perf_counter() - t0
    return points, seconds, s.deck_parameters()


def pendulum(duration):
    """Macdonald's walker (76.9 kg, 1.17 m, 0.9 Hz strides), 8 phases, h = 1 ms."""
    rows = []
    for f in FREQUENCIES:
        n = 8
        w = {'mass': np.full(n, 76.9), 'leg_length': np.full(n, 1.17),
             'stride_frequency': np.full(n, 0.9),
             'initial_phase': 0.1 + 2 * math.pi * np.arange(n) / n, 'margin': np.full(n, 0.0157)}
        host = CrowdHost([topics.walker_name(i) for i in range(n)], PendulumCrowd(w, 6.47),
                         np.zeros(n), np.full(n, np.inf), 1_000_000)
        p = ch.characterise_point(host, SineMotion(0.01, f), 1_000_000, duration, 10.0)
        c, m = hof_response(76.9, 1.17, 0.9, f)
        rows.append({'frequency_hz': f, 'damping_ns_per_m': p.damping_ns_per_m,
                     'added_mass_kg': p.added_mass_kg, 'closed_form_damping_ns_per_m': c,
                     'closed_form_added_mass_kg': m})
    return rows


def table_row(law, seconds, critical, points):
    """The RESULTS row of one law: wall s, critical crowd, c and m at 1.03 Hz, 4.5 mm, falls."""
    at = {p.frequency_hz: p for p in points if p.amplitude_m == AMPLITUDES[0]}
    return (law, seconds, critical, at[1.03].damping_ns_per_m, at[1.03].added_mass_kg,
            sum(p.fallen > 0 for p in points))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--laws', default='deck,body,hof,hof_timing,hof_stepping,hof:feedback,'
                                      'hof_timing:feedback,hof_stepping:feedback',
                    help="balance laws; LAW:feedback: with the gait's feedback's push-off "
                         '(push_off; the default is planned)')
    ap.add_argument('--walkers', type=int, default=10)
    ap.add_argument('--duration', type=float, default=60.0)
    ap.add_argument('--jobs', type=int, default=2,
                    help='grid points at once (default 2: the target is on 2 cores)')
    ap.add_argument('--replot', action='store_true',
                    help='the figure and the section again from the shipped JSON, not running')
    args = ap.parse_args()
    if args.jobs < 1:
        ap.error(f'--jobs must be at least 1, got {args.jobs}')
    path = DOCS / 'characterisation.json'
    if args.replot:
        out = json.loads(path.read_text())
        args.walkers, args.duration = out['walkers'], out['duration_s']
        curves = {law: [ch.Point(**row) for row in entry['rows']]
                  for law, entry in out.items() if isinstance(entry, dict) and 'rows' in entry}
        table = [table_row(law, out[law]['seconds'], out[law]['critical_walkers_predicted'],
                           points) for law, points in curves.items()]
    else:
        curves, table, out = {}, [], {'grid': {'frequencies_hz': FREQUENCIES,
                                                'amplitudes_m': AMPLITUDES},
                                       'walkers': args.walkers, 'duration_s': args.duration}
        for spec in args.laws.split(','):
            law, push = balance_spec(spec)
            points, seconds, deck = biped_law(law, args.walkers, args.duration,
                                              jobs=args.jobs, **push)
            law = law_label(spec)
            curves[law] = points
            crit = ch.critical_crowd(points, deck)
            out[law] = {'seconds': seconds, 'critical_walkers_predicted': crit.walkers,
                        'loaded_frequency_hz': crit.loaded_frequency_hz,
                        'rows': [p.row() for p in points]}
            table.append(table_row(law, seconds, crit.walkers, points))
            print(f'{law}: {seconds:.0f} s, predicted critical crowd {crit.walkers}', flush=True)
        out['pendulum'] = pendulum(70.0)
        DOCS.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(out, indent=1) + '\n')
    smallest = {law: [p for p in pts if p.amplitude_m == AMPLITUDES[0]]
                for law, pts in curves.items()}
    characterise_cli.plot(smallest, DOCS / 'characterisation.png')
    lines = [f'`bench/characterise.py`, {datetime.date.today()}, {platform.node()}, 2 cores. '
             f'{args.walkers} bodies of the biped crowd (mass N(75, 10) kg, leg N(0.95, 0.07) '
             f'm), the planar gait, on a sine deck: {len(FREQUENCIES)} frequencies '
             f'{FREQUENCIES[0]}-{FREQUENCIES[-1]} Hz x {len(AMPLITUDES)} amplitudes '
             f'{AMPLITUDES[0] * 1e3:g}-{AMPLITUDES[-1] * 1e3:g} mm, {args.duration:g} s a point '
             f'(10 s transient), h = 10 ms, {args.jobs} grid points at once, stance kernels '
             f'{stance.kernels()}. Target: one law\'s grid <= 5 min.', '',
             '| balance | grid wall s | c at 1.03 Hz, 4.5 mm (N s/m) | m (kg) | points with '
             'falls | predicted critical crowd, Millennium point deck |',
             '|---|---|---|---|---|---|']
    grid = len(FREQUENCIES) * len(AMPLITUDES)
    lines += [f'| {law} | {s:.0f} | {c:+.0f} | {m:+.0f} | {nf} of {grid}'
              f' | {n if n is not None else "none"} |' for law, s, n, c, m, nf in table]
    lines += ['', 'Macdonald\'s lateral pendulum (76.9 kg, 1.17 m, 0.9 Hz strides, Hof b = '
              '15.7 mm), 10 mm, h = 1 ms, against its closed form (docs/model.md §12):', '',
              '| Hz | c simulated | c closed form | m simulated | m closed form |',
              '|---|---|---|---|---|']
    lines += [f'| {r["frequency_hz"]:g} | {r["damping_ns_per_m"]:+.1f} | '
              f'{r["closed_form_damping_ns_per_m"]:+.1f} | {r["added_mass_kg"]:+.1f} | '
              f'{r["closed_form_added_mass_kg"]:+.1f} |' for r in out['pendulum']]
    text = '## Characterisation of the balance laws (`bench/characterise.py`)\n\n' + \
        '\n'.join(lines)
    print(text)
    write_section('characterise', text)


if __name__ == '__main__':
    main()
