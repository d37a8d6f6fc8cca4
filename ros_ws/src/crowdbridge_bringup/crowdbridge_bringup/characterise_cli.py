"""``crowdbridge characterise``: a crowd's walkers on a sine deck, as damping and added mass.

    crowdbridge characterise --balance hof --frequencies 0.5,0.8,1.03 --amplitudes 0.006,0.02
        [--scenario FILE] [--walkers N] [--duration S] [--json] [--out DIR]

The walkers' bodies come from the scenario (default: the biped crowd); the
deck is the scenario's deck moving as each prescribed sine in turn (the
physics is :mod:`.characterise`).  Writes ``characterisation.json`` (the
rows and the predicted critical crowd of the scenario's deck),
``characterisation.csv`` and ``characterisation.png`` into ``--out``.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from crowdbridge_protocol import topics
from crowdbridge_protocol.parameters import ParameterError
from pedestrian_node.models.biped import BipedCrowd

from . import scenario as scenario_mod

#: Arup's per-person lateral force coefficient, F = k v (Dallard et al. 2001), N s/m
ARUP_K = 300.0
#: the deck frequencies (Hz) and amplitudes (m) of Ingólfsson et al. (2011)'s treadmill tests
INGOLFSSON_FREQUENCIES = (0.33, 1.07)
INGOLFSSON_AMPLITUDES = (0.0045, 0.048)


def _floats(text):
    try:
        values = [float(x) for x in text.split(',') if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f'takes comma-separated numbers, got {text!r}') \
            from None
    if not values:
        raise argparse.ArgumentTypeError('give at least one number')
    return values


def add_parser(sub, whole_number, number) -> None:
    p = sub.add_parser('characterise',
                       help="walkers on a sine deck: each walker's equivalent damping and "
                            'added mass (N s/m, kg), and the critical crowd they predict')
    p.add_argument('--balance', help='balance law of every walker (deck, body, hof; default: '
                                     "the scenario's)")
    p.add_argument('--push-off', choices=['feedback', 'planned'],
                   help="biped walkers on hof's laws: the push-off planned one step ahead or the "
                        "gait's feedback's (default: the scenario's, planned if it says none)")
    p.add_argument('--frequencies', type=_floats, required=True, metavar='F1,F2,...',
                   help='deck frequencies, Hz (0 < f <= 5)')
    p.add_argument('--amplitudes', type=_floats, required=True, metavar='A1,A2,...',
                   help='deck amplitudes, m, > 0')
    p.add_argument('--scenario', type=Path,
                   help='the bodies and deck (default: the biped crowd on the Millennium deck)')
    p.add_argument('--walkers', type=whole_number, default=10,
                   help='how many of the scenario\'s walkers (bodies) to characterise '
                        '(default 10)')
    p.add_argument('--phases', type=whole_number, default=4,
                   help='starting phases each body walks from, averaged (default 4): a walker '
                        'whose stride is at the deck frequency keeps its phase to the deck')
    p.add_argument('--duration', type=number, default=60.0,
                   help='simulated seconds per point (default 60; the first --transient '
                        'are not counted)')
    p.add_argument('--transient', type=number, default=10.0, help='seconds (default 10)')
    p.add_argument('--coupling-step', type=number, metavar='S',
                   help="the coupling step h, s (default: the scenario's)")
    p.add_argument('--onset', action='store_true',
                   help='also co-simulate the onset on the scenario\'s deck: the smallest crowd '
                        'whose 10 mm push grows over the first minute, by bisection (5 %%)')
    p.add_argument('--jobs', type=whole_number, default=1, metavar='J',
                   help='grid points walked at once, in J processes (default 1; the same '
                        'numbers whatever J)')
    p.add_argument('--out', type=Path, help='output directory (default runs/characterise)')
    p.add_argument('--json', action='store_true', help='print one JSON object')


def _scenario(args):
    base = scenario_mod.load(args.scenario or scenario_mod.SCENARIOS / 'biped.yaml')
    if args.walkers < 1:
        raise ParameterError(f'--walkers must be >= 1, got {args.walkers}')
    if not (math.isfinite(args.transient) and args.transient >= 0.0):
        raise ParameterError(f'--transient must be >= 0 s, got {args.transient}')
    if not (math.isfinite(args.duration) and args.duration > args.transient):
        raise ParameterError(f'--duration must be longer than --transient, got '
                             f'{args.duration} s')
    walkers = {k: v for k, v in (('balance', args.balance), ('push_off', args.push_off))
               if v is not None}
    s = base.with_overrides(pedestrians=args.walkers, per_process=args.walkers,
                            walkers=walkers, coupling_step=args.coupling_step)
    for flag, key in (('--balance', 'balance'), ('--push-off', 'push_off')):
        if s.model != 'biped' and key in walkers:
            raise ParameterError(f'{flag} is for biped walkers; the scenario\'s are {s.model}')
    return s


def _lazy():
    """The characterisation and the reference loop (lazy: every command builds this parser)."""
    from . import characterise, reference  # lazy: per command (the models, scipy)
    return characterise, reference


def host_for(s, phases: int = 1):
    """``make(motion)``: a host of the scenario's bodies, each from ``phases`` starting phases.

    Body ``b`` walks from its own phase plus ``2 pi k / phases`` (``k < phases``).
    """
    h_ns = topics.to_ns(s.coupling_step)

    def make(motion):
        moving = s.with_overrides(deck={'motion': 'sine', 'motion_amplitude': motion.amplitude,
                                        'motion_frequency': motion.frequency})
        bodies = scenario_mod.sample_crowd(moving)
        walkers = [{**w, 'name': topics.walker_name(k * len(bodies) + b),
                    'initial_phase': (w['initial_phase'] + 2 * math.pi * k / phases)
                    % (2 * math.pi)} for k in range(phases) for b, w in enumerate(bodies)]
        grouped = replace(moving, per_process=len(walkers))
        return (_lazy()[1].crowd_hosts(grouped, walkers, h_ns)[0],
                np.tile(np.arange(len(bodies)), phases))
    return make, h_ns


def cmd_characterise(args) -> int:
    ch = _lazy()[0]
    try:
        ch.check_grid(args.frequencies, args.amplitudes)
    except ValueError as exc:
        raise ParameterError(str(exc)) from None
    s = _scenario(args)
    for f in args.frequencies:                   # every grid point is a valid treadmill
        s.with_overrides(deck={'motion': 'sine', 'motion_amplitude': args.amplitudes[0],
                               'motion_frequency': f})
    if args.phases < 1:
        raise ParameterError(f'--phases must be >= 1, got {args.phases}')
    if args.jobs < 1:
        raise ParameterError(f'--jobs must be >= 1, got {args.jobs}')
    make, h_ns = host_for(s, args.phases)
    total = len(args.frequencies) * len(args.amplitudes)
    done = []

    def progress(point):
        done.append(point)
        if not args.json:
            print(f'[{len(done)}/{total}] {point.frequency_hz:g} Hz, '
                  f'{point.amplitude_m * 1e3:g} mm: c = {point.damping_ns_per_m:+.1f} N s/m, '
                  f'm = {point.added_mass_kg:+.1f} kg, {point.fallen} of {point.walkers} fell',
                  file=sys.stderr, flush=True)

    points = ch.characterise(make, args.frequencies, args.amplitudes, h_ns, args.duration,
                             args.transient, progress, jobs=args.jobs)
    deck = s.deck_parameters()
    try:
        critical = ch.critical_crowd(points, deck)
        prediction = {'critical_walkers_predicted': critical.walkers,
                      'loaded_frequency_hz': critical.loaded_frequency_hz,
                      'damping_per_walker_ns_per_m': critical.damping_per_walker_ns_per_m}
    except ValueError as exc:
        prediction = {'critical_walkers_predicted': None, 'why': str(exc)}
    if args.onset:
        found = cosimulated_onset(s, prediction.get('critical_walkers_predicted') or 10,
                                  progress=not args.json)
        prediction.update(critical_walkers_cosimulated=found.unstable,
                          largest_stable_walkers=found.stable,
                          onset_runs=[{'walkers': n, 'growth_rate_per_s': r}
                                      for n, r in found.runs])
    balance = args.balance or str(s.walkers.get('balance', 'deck'))
    result = {'balance': balance,
              'push_off': args.push_off or str(s.walkers.get(
                  'push_off', BipedCrowd.all_parameters()['push_off'].default)),
              'walkers': args.walkers, 'phases': args.phases,
              'coupling_step_s': s.coupling_step,
              'duration_s': args.duration, 'transient_s': args.transient,
              'deck': {'mass_kg': deck.mass, 'damping_ns_per_m': deck.damping,
                       'stiffness_n_per_m': deck.stiffness,
                       'frequency_hz': deck.natural_frequency / (2 * math.pi)},
              **prediction, 'rows': [p.row() for p in points]}
    out = args.out or Path('runs') / 'characterise'
    out.mkdir(parents=True, exist_ok=True)
    (out / 'characterisation.json').write_text(json.dumps(result, indent=2) + '\n')
    with open(out / 'characterisation.csv', 'w', newline='') as f:
        w = csv.DictWriter(f, fieldnames=list(result['rows'][0]))
        w.writeheader()
        w.writerows(result['rows'])
    png = plot({balance: points}, out / 'characterisation.png')
    if args.json:
        print(json.dumps(result))
    else:
        n = result['critical_walkers_predicted']
        print(f'predicted critical crowd of the deck: {n if n is not None else "none"}'
              f' (walkers at the antinode)')
        print(f'characterisation: {out / "characterisation.json"}, {png}')
    return 0


#: the push and the time over which the onset's co-simulations measure growth
PUSH_M, GROWTH_WINDOW_S = 0.01, 60.0


def cosimulated_onset(s, start: int, progress: bool = True):
    """The smallest crowd of ``s``'s walkers whose deck, pushed 10 mm, grows over a minute.

    Returns a :class:`.characterise.Onset`.
    """
    ch, reference = _lazy()
    w0 = s.deck_parameters().natural_frequency

    def growth(n):
        run = s.with_overrides(pedestrians=n, per_process=n, duration=GROWTH_WINDOW_S)
        result = reference.run(run, initial_displacement=PUSH_M)
        # up to the first fall: from then on fewer walkers push (at least 5 s of it)
        window = min([GROWTH_WINDOW_S] + [max(t, 5.0) for t, _, _ in result.falls])
        rate = ch.growth_rate(result.deck, w0, window)
        if progress:
            fell = f', {len(result.falls)} fell (from {window:.1f} s)' if result.falls else ''
            print(f'onset: {n} walkers, growth rate {rate:+.4f} /s{fell}', file=sys.stderr,
                  flush=True)
        return rate
    return ch.onset(growth, start)


def plot(curves: dict, path: Path) -> Path:
    """Damping and added mass against deck frequency, one curve per law and amplitude."""
    import matplotlib  # lazy: the command's other work needs no matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt  # lazy: plots only
    fig, (ax_c, ax_m) = plt.subplots(2, 1, figsize=(7, 7), sharex=True)
    for law, points in curves.items():
        for a in sorted({p.amplitude_m for p in points}):
            pts = sorted((p for p in points if p.amplitude_m == a), key=lambda p: p.frequency_hz)
            f = [p.frequency_hz for p in pts]
            label = f'{law}, {a * 1e3:g} mm'
            ax_c.errorbar(f, [p.damping_ns_per_m for p in pts],
                          yerr=[p.damping_std_ns_per_m for p in pts], marker='o', capsize=3,
                          label=label)
            ax_m.errorbar(f, [p.added_mass_kg for p in pts],
                          yerr=[p.added_mass_std_kg for p in pts], marker='o', capsize=3,
                          label=label)
    ax_c.axhline(-ARUP_K, color='k', ls='--', lw=1,
                 label=f'Arup: F = k v, k = {ARUP_K:g} N s/m (Dallard et al. 2001)')
    ax_c.axvspan(*INGOLFSSON_FREQUENCIES, color='0.9', zorder=0,
                 label="Ingólfsson et al. 2011's test frequencies")
    ax_c.axhline(0.0, color='0.5', lw=0.8)
    ax_m.axhline(0.0, color='0.5', lw=0.8)
    ax_c.set_ylabel('equivalent damping c (N s/m)\nnegative feeds the sway')
    ax_m.set_ylabel('added mass m (kg)\nnegative raises the deck frequency')
    ax_m.set_xlabel('deck frequency (Hz)')
    ax_c.legend(fontsize=7)
    ax_c.set_title('walkers on a sine deck: mean and spread over the bodies')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
