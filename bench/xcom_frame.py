"""Science, a prototype: Hof's law with the centre of mass's velocity sensed in another frame.

Hof's law (``hof``, docs/model.md §12) places the new foot a margin beyond
the extrapolated centre of mass ``z + v / w0`` with ``z`` and ``v`` relative
to the deck: the frame in which the pendulum over the stance foot moves.
A person also sees the river banks, and vision gives the velocity in the
ground's frame.  This prototype counts a share of the deck's velocity in the
walker's ``v`` (0: ``hof``; 1: the velocity over the ground), with no other
constant: ``z_foot = z + (v_rel + share * v_deck) / w0 + side b``.  Not a law
shipped (findings §8.2 says what it found).

Writes docs/figures/xcom_frame.json and its section of bench/RESULTS.md.

    python bench/xcom_frame.py [--shares 0,0.5,1]
"""

import argparse
import datetime
import json
import platform
import types
from pathlib import Path

from one_fall import characterised, walkers
from results import write_section

from pedestrian_node.gait.biped import VZ, ZP, ZPD, Z
from pedestrian_node.walker.balance import extrapolated_com

WALKERS = 8
POINTS = ((0.0045, 0.7), (0.0045, 1.03), (0.0045, 1.5), (0.02, 0.8), (0.02, 0.9), (0.02, 1.03),
          (0.03, 0.8), (0.03, 0.9), (0.03, 1.03), (0.07, 1.0))
DOCS = Path(__file__).resolve().parent.parent / 'docs' / 'figures'


def sensing(share):
    """``WALKERS`` walkers on ``hof`` whose velocity counts ``share`` of the deck's."""
    model = walkers(WALKERS, 'hof')
    crowd = model.crowd

    def place(self, ev, se, zf):          # every walker here is on hof: the law's formula
        velocity = se[VZ] - (1.0 - share) * se[ZPD]
        zf[:] = extrapolated_com(se[Z] - se[ZP], velocity) + self._new_foot_side(ev) \
            * self.margin[ev]
    crowd._place_by_law = types.MethodType(place, crowd)
    return model


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--shares', default='0,0.5,1', help="the deck velocity's share, 0..1")
    args = ap.parse_args()
    rows = []
    for share in (float(x) for x in args.shares.split(',')):
        for amplitude, frequency in POINTS:
            rows.append(characterised(sensing(share), amplitude, frequency, share=share))
    DOCS.mkdir(parents=True, exist_ok=True)
    (DOCS / 'xcom_frame.json').write_text(json.dumps(rows, indent=1) + '\n')
    lines = [f'`bench/xcom_frame.py`, {datetime.date.today()}, {platform.node()}. A prototype, '
             f'not in the product: {WALKERS} walkers (70 kg, 0.95 m) on Hof\'s law whose '
             "extrapolated centre of mass counts that share of the deck's velocity (0: `hof`; "
             '1: the velocity over the ground); 40 s a point, c and m over the last 30 s. '
             'Falls out of 8, c (N s/m) and m (kg) of those standing.', '',
             '| share | ' + ' | '.join(f'{a * 1e3:g} mm {f:g} Hz' for a, f in POINTS) + ' |',
             '|---|' + '---|' * len(POINTS)]
    for share in sorted({r['share'] for r in rows}):
        cells = [f'{r["fallen"]}, {r["damping_ns_per_m"]:+.0f}, {r["added_mass_kg"]:+.0f}'
                 for r in rows if r['share'] == share]
        lines.append(f'| {share:g} | ' + ' | '.join(cells) + ' |')
    text = ("## Hof's law with the velocity in another frame, prototype "
            '(`bench/xcom_frame.py`)\n\n' + '\n'.join(lines))
    print(text)
    write_section('xcom_frame', text)


if __name__ == '__main__':
    main()
