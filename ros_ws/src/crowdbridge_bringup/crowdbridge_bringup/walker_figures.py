"""Figures of the biped walkers: their robustness envelope and crowds on the real deck.

    crowdbridge figure envelope --out docs/figures   # planar gait on prescribed sways
    crowdbridge figure crowds --out docs/figures     # heterogeneous crowds, 1x damping

Both run the in-process reference loop (bit-identical to a ROS run, see
tests/test_biped_runs.py), on two processes.
"""

from __future__ import annotations

import numpy as np

from crowdbridge_protocol import topics

#: the sways the envelope is mapped over: frequency (Hz) and amplitude (m)
ENVELOPE_HZ = tuple(round(0.5 + 0.1 * i, 1) for i in range(11))
ENVELOPE_M = (0.01, 0.02, 0.035, 0.05, 0.07, 0.1, 0.14, 0.2, 0.28)
ENVELOPE_WALKERS = 10
ENVELOPE_STRIDES = 200
CROWD_SIZES = (100, 300, 1000, 2000)
COT = topics.STRIDE_FIELDS.index('cost_of_transport')


def _scenario(**walkers):
    from .cli import SCENARIOS
    from .scenario import load
    return load(SCENARIOS / 'biped.yaml'), walkers


def survives(hz: float, amplitude: float, walkers: int = ENVELOPE_WALKERS,
             strides: int = ENVELOPE_STRIDES, seed: int = 1) -> dict:
    """Planar walkers from random phases on ``amplitude sin(2 pi hz t)``: who is left."""
    from .reference import run
    base, _ = _scenario()
    s = base.with_overrides(
        pedestrians=walkers, seed=seed, duration=strides * 1.05,
        deck={'motion': 'sine', 'motion_amplitude': amplitude, 'motion_frequency': hz},
        walkers={'mass': 70.0, 'leg_length': 0.95, 'gait': 'planar', 'gait_mode': 'replay'})
    result = run(s)
    cot = [row[COT] for _, _, row in result.strides]
    return {'frequency_hz': hz, 'amplitude_m': amplitude, 'walkers': walkers,
            'fell': len(result.falls), 'survived': not result.falls,
            'cost_of_transport': float(np.mean(cot)) if cot else float('nan'),
            'reasons': ';'.join(sorted({why for _, _, why in result.falls}))}


def _envelope_column(hz):
    rows = []
    for a in ENVELOPE_M:
        rows.append(survives(hz, a))
        if not rows[-1]['survived']:
            break                      # larger sways are not tried once one fails
    return rows


def envelope(pool=None, progress=None) -> list[dict]:
    """For each frequency, amplitudes up to the first one that a walker does not survive."""
    mapper = pool.map if pool is not None else map
    rows = []
    for i, column in enumerate(mapper(_envelope_column, ENVELOPE_HZ)):
        rows += column
        if progress:
            progress(i + 1, len(ENVELOPE_HZ))
    return rows


def largest_survived(rows) -> dict[float, float]:
    """Frequency (Hz) -> the largest amplitude (m) every walker survived."""
    out = {}
    for r in rows:
        if r['survived']:
            out[r['frequency_hz']] = max(out.get(r['frequency_hz'], 0.0), r['amplitude_m'])
        else:
            out.setdefault(r['frequency_hz'], 0.0)
    return dict(sorted(out.items()))


def crowd_on_the_deck(n: int, duration: float = 300.0, damping: float = 1.0,
                      initial_displacement: float = 0.01, seed: int = 1,
                      balance: str = 'deck') -> dict:
    """A heterogeneous crowd replaying the planar optimum on the free deck."""
    from .reference import run
    base, _ = _scenario()
    s = base.with_overrides(pedestrians=n, per_process=1000, seed=seed, duration=duration,
                            deck={'damping_scale': damping,
                                  'initial_displacement': initial_displacement},
                            walkers={'balance': balance})
    result = run(s)
    t, y = result.deck[:, 0], result.deck[:, 1]
    steady = t >= 0.75 * duration
    cot = [row[COT] for tt, _, row in result.strides if tt >= 0.75 * duration]
    reasons = {}
    for _, _, why in result.falls:
        reasons[why] = reasons.get(why, 0) + 1
    return {'pedestrians': n, 'balance': balance, 'damping_scale': damping,
            'duration_s': duration,
            'initial_displacement_m': initial_displacement,
            'deck_amplitude_m': float(np.ptp(y[steady]) / 2),
            'deck_peak_m': float(np.abs(y).max()),
            'order_parameter': float(np.nanmean(result.order[steady])),
            'cost_of_transport': float(np.mean(cot)) if cot else float('nan'),
            'walkers_fallen': len(result.falls),
            'fall_reasons': ';'.join(f'{k}:{v}' for k, v in sorted(reasons.items())),
            'first_fall_s': min((tt for tt, _, _ in result.falls), default=float('nan'))}


#: crowd size, damping scale, balance: the crowds of ``crowdbridge figure crowds``
CROWD_CASES = tuple((n, 1.0, 'deck') for n in CROWD_SIZES) + \
    tuple((n, d, 'body') for n in (100, 1000) for d in (1.0, 0.4)) + ((1000, 0.4, 'deck'),)


def _crowd_case(case):
    n, damping, balance = case
    return crowd_on_the_deck(n, damping=damping, balance=balance)


def crowds(pool=None, progress=None, cases=CROWD_CASES) -> list[dict]:
    """Heterogeneous planar crowds on the free deck: sizes, damping, what balance knows."""
    mapper = pool.map if pool is not None else map
    rows = []
    for i, row in enumerate(mapper(_crowd_case, cases)):
        rows.append(row)
        if progress:
            progress(i + 1, len(cases))
    return rows


FIGURES = {'envelope': envelope, 'crowds': crowds}


def plot(name: str, rows: list[dict], path):
    """The PNG of a walker figure and its findings (dict)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 4.2))
    if name == 'envelope':
        best = largest_survived(rows)
        for r in rows:
            ax.plot(r['frequency_hz'], r['amplitude_m'] * 1e3, 'o' if r['survived'] else 'x',
                    color='C2' if r['survived'] else 'C3', ms=5)
        ax.plot(list(best), [a * 1e3 for a in best.values()], '-', color='C2',
                label=f'largest sway all {rows[0]["walkers"]} walkers survived '
                      f'{ENVELOPE_STRIDES} strides')
        ax.add_patch(plt.Rectangle((0.8, 0), 0.4, 70, color='C0', alpha=0.15,
                                   label='Millennium Bridge, observed: 70 mm at 0.8-1.2 Hz'))
        ax.set_xlabel('deck sway frequency [Hz]')
        ax.set_ylabel('deck sway amplitude [mm]')
        ax.set_title('Planar optimum replayed from random phases on a prescribed sway')
        ax.set_ylim(0, 1.45 * max(r['amplitude_m'] for r in rows) * 1e3)
        findings = [f'{hz:.1f} Hz: survived up to {a * 1e3:.0f} mm' for hz, a in best.items()]
        notes = {'largest_survived_m': best, 'findings': findings}
    else:
        for (balance, damping), style in (((('deck', 1.0)), 'o-'), (('body', 1.0), 's--'),
                                          (('body', 0.4), '^:'), (('deck', 0.4), 'v-')):
            rs = [r for r in rows if r['balance'] == balance and r['damping_scale'] == damping]
            if rs:
                ax.plot([r['pedestrians'] for r in rs],
                        [max(r['deck_peak_m'], 1e-6) * 1e3 for r in rs], style,
                        label=f'balance on {balance}, {damping:g}x damping')
        ax.set_xscale('log')
        ax.set_yscale('log')
        ax.axhline(10, color='0.5', lw=0.8, ls=':')
        ax.set_xlabel('crowd size N (walker nodes)')
        ax.set_ylabel('deck peak over 300 s [mm] (start: 10 mm)')
        ax.set_title('Heterogeneous walkers on the planar optimum, Millennium deck')
        findings = [f'N = {r["pedestrians"]}, {r["damping_scale"]:g}x damping, balance on '
                    f'{r["balance"]}: steady amplitude {r["deck_amplitude_m"] * 1e3:.3g} mm, '
                    f'peak {r["deck_peak_m"] * 1e3:.3g} mm, R {r["order_parameter"]:.2f}, '
                    f'cost {r["cost_of_transport"]:.4f}, {r["walkers_fallen"]} fell'
                    + (f' ({r["fall_reasons"]}, first at {r["first_fall_s"]:.0f} s)'
                       if r['walkers_fallen'] else '') for r in rows]
        notes = {'findings': findings}
    ax.grid(alpha=0.3)
    ax.legend(loc='upper left', fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path, notes

