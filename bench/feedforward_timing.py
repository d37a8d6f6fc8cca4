"""Science, a prototype: the ``deck`` law's feed-forward, acting on the deck early or late.

The ``deck`` law's feedback (docs/model.md §10) is an LQR designed on the
gait with the deck's sway as two more states: at each push-off it acts on
the deck's displacement and velocity as they are, a walker that knows the
deck's sway exactly.  Its walkers walk on to 100 mm and are inert (+7 N s/m,
findings §8.2).  This prototype asks what the *timing* of that knowledge does:
the feed-forward acting on the deck's state ``anticipation`` seconds later
than now (> 0: a walker that anticipates a periodic sway; < 0: one that acts
on what it sensed that long ago, a sensorimotor latency).  On a sine deck of
angular frequency ``w`` that state is the present one rotated by ``w
anticipation``, so the prototype rotates the walkers' deck gains once; nothing
of the product changes.  Not a law shipped: ``anticipation`` is a free
constant, and a constant chosen to give Arup's k would be tuned (findings §8.2
says what it found).

Writes docs/figures/feedforward_timing.json and its section of bench/RESULTS.md.

    python bench/feedforward_timing.py [--anticipations -0.2,-0.1,0,0.05,0.1,0.2]
"""

import argparse
import datetime
import json
import math
import platform
from pathlib import Path

import numpy as np
from one_fall import H, characterised, walkers
from results import write_section

from bridge_node.master import SineMotion
from crowdbridge_protocol import topics
from pedestrian_node.models import DeckSample

WALKERS = 8
COT = topics.STRIDE_FIELDS.index('cost_of_transport')
DAMPING_AT = (0.5, 0.7, 0.9, 1.03, 1.2, 1.5)          # Hz, at 4.5 mm
FALLS_AT = ((0.02, 0.8), (0.02, 0.9), (0.02, 1.03), (0.03, 0.8), (0.03, 0.9), (0.03, 1.03),
            (0.05, 0.9), (0.07, 1.0))
DOCS = Path(__file__).resolve().parent.parent / 'docs' / 'figures'


def anticipating(model, frequency, anticipation):
    """``model``'s deck gains acting on the sine deck's state ``anticipation`` s ahead."""
    c = model.crowd
    w = 2 * math.pi * frequency * model.time_unit          # non-dimensional, per walker
    for i in range(c.n):
        phi = w[i] * anticipation / model.time_unit[i]
        ahead = np.array([[math.cos(phi), math.sin(phi) / w[i]],
                          [-w[i] * math.sin(phi), math.cos(phi)]])
        c.gains[i, :, 4:6] = c.gains[i, :, 4:6] @ ahead
    return model


def cost_of_transport(anticipation, amplitude=0.02, frequency=1.03, seconds=40.0):
    """The walkers' realised cost of transport (their strides after 10 s, of those standing)."""
    model = anticipating(walkers(WALKERS, 'deck', 2 * math.pi * frequency), frequency,
                         anticipation)
    motion, cots = SineMotion(amplitude, frequency), []
    for k in range(int(seconds / H)):
        y, v, a = motion.state(k * H)
        reply = model.step(DeckSample(int(k * H * 1e9), y, v, a), H, np.ones(WALKERS, bool))
        if k * H > 10.0:
            cots += [row[COT] for i, row in zip(*reply.strides, strict=True)
                     if not model.crowd.fallen[i]]
    return float(np.mean(cots)) if cots else math.nan


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--anticipations', default='-0.2,-0.1,0,0.05,0.1,0.2',
                    help='s, comma-separated (> 0 early, < 0 late)')
    args = ap.parse_args()
    rows, costs = [], {}
    for anticipation in (float(x) for x in args.anticipations.split(',')):
        for amplitude, frequency in [(0.0045, f) for f in DAMPING_AT] + list(FALLS_AT):
            model = anticipating(walkers(WALKERS, 'deck', 2 * math.pi * frequency), frequency,
                                 anticipation)
            rows.append(characterised(model, amplitude, frequency, anticipation_s=anticipation))
        costs[anticipation] = cost_of_transport(anticipation)
        print(f'{anticipation:+g} s: cost of transport at 20 mm, 1.03 Hz: '
              f'{costs[anticipation]:.4f}', flush=True)
    DOCS.mkdir(parents=True, exist_ok=True)
    costs_20mm = [{'anticipation_s': a, 'amplitude_m': 0.02, 'frequency_hz': 1.03,
                   'cost_of_transport': c} for a, c in costs.items()]
    (DOCS / 'feedforward_timing.json').write_text(
        json.dumps({'points': rows, 'costs': costs_20mm}, indent=1) + '\n')
    lines = [f'`bench/feedforward_timing.py`, {datetime.date.today()}, {platform.node()}. A '
             f'prototype, not in the product: {WALKERS} walkers (70 kg, 0.95 m, `deck`) whose '
             "feed-forward acts on the deck's state that many seconds ahead (> 0) or behind "
             '(< 0); 40 s a point, c and m over the last 30 s (of those standing). c (N s/m) '
             'at 4.5 mm; then falls out of 8 where people walked on, and at 50 and 70 mm; the '
             "walkers' realised cost of transport at 20 mm, 1.03 Hz (strides after 10 s).", '',
             '| anticipation s | ' + ' | '.join(f'c at {f:g} Hz' for f in DAMPING_AT)
             + ' | m at 1.03 Hz (kg) | ' + ' | '.join(f'falls {a * 1e3:g} mm {f:g} Hz'
                                                  for a, f in FALLS_AT)
             + ' | cost of transport, 20 mm 1.03 Hz |',
             '|---|' + '---|' * (len(DAMPING_AT) + 2 + len(FALLS_AT))]
    for anticipation in sorted({r['anticipation_s'] for r in rows}):
        mine = [r for r in rows if r['anticipation_s'] == anticipation]
        damping = [r for r in mine if r['amplitude_m'] == 0.0045]
        mass = next(r['added_mass_kg'] for r in damping if r['frequency_hz'] == 1.03)
        falls = [r for r in mine if r['amplitude_m'] != 0.0045]
        lines.append(f'| {anticipation:+g} | ' + ' | '.join(f'{r["damping_ns_per_m"]:+.0f}'
                                                          for r in damping)
                     + f' | {mass:+.0f} | ' + ' | '.join(str(r['fallen']) for r in falls)
                     + f' | {costs[anticipation]:.4f} |')
    text = ("## The deck law's feed-forward, early or late, prototype "
            '(`bench/feedforward_timing.py`)\n\n' + '\n'.join(lines))
    print(text)
    write_section('feedforward_timing', text)


if __name__ == '__main__':
    main()
