"""Plots of the paper's figures from the optimizer's sweeps, with the paper's statements."""

from __future__ import annotations

import math

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402

from pedestrian_node.gait import figures  # noqa: E402
from pedestrian_node.gait.units import Units  # noqa: E402

PAPER_CRITICAL = {(1.0, 1.0): 750, (0.4, 1.0): 250, (0.0, 1.0): 1}


def _statement_box(ax, name, left=False, bottom=False):
    ax.text(0.01 if left else 0.99, 0.04 if bottom else 0.98,
            'paper: ' + '\n'.join(figures.PAPER[name]), transform=ax.transAxes,
            ha='left' if left else 'right', va='bottom' if bottom else 'top', fontsize=7,
            bbox={'fc': 'w', 'ec': '0.7', 'alpha': 0.85})


def plot(name, rows, path):
    if name == '2a':
        return _plot_2a(rows, path)
    if name in ('s1', 's7'):
        return _plot_force(name, rows, path)
    return _plot_bridge(name, rows, path)


def _plot_force(name, rows, path):
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for step in (1, 2):
        rs = [r for r in rows if r['step'] == step]
        t = [r['t'] for r in rs]
        axes[0].plot(t, [r['leg_force'] for r in rs], color=f'C{step - 1}', label=f'step {step}')
        axes[1].plot(t, [r['leg_length'] for r in rs], color=f'C{step - 1}')
        axes[2].plot(t, [r['leg_power'] for r in rs], color=f'C{step - 1}')
    axes[0].set_ylabel('leg force [m g]')
    axes[0].legend(fontsize=8)
    axes[1].set_ylabel('leg length [l_max]')
    axes[1].set_ylim(min(0.95, min(r['leg_length'] for r in rows) - 0.005), 1.002)
    axes[2].set_ylabel('leg power')
    axes[2].set_xlabel('time in the stride (non-dim)')
    g = {k[5:]: v for k, v in rows[0].items() if k.startswith('gait_')}
    fig.suptitle(f"Fig. {name.upper()}: force-parameterised optimum, cost of transport "
                 f"{g['cost_of_transport']:.4f} (IP gait {g['ip_cost_of_transport']:.4f})")
    for ax in axes:
        ax.grid(alpha=0.3)
    _statement_box(axes[1], name, left=True, bottom=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    notes = {'findings': [
        f"{name}: {g['status']}; cost of transport {g['cost_of_transport']:.4f} "
        f"(IP {g['ip_cost_of_transport']:.4f}); leg within 1 % of full length for "
        f"{g['fraction_near_full_length']:.0%} of stance (shortest {g['min_leg_length']:.4f}); "
        f"peak force {g['max_leg_force']:.2f}"], 'gait': g}
    return path, notes


def _plot_2a(rows, path):
    fig, ax = plt.subplots(figsize=(7, 4.5))
    notes = {'findings': []}
    for a in sorted({r['amplitude'] for r in rows}):
        rs = [r for r in rows if r['amplitude'] == a and r['success']]
        ax.plot([r['stride_frequency_set'] for r in rs], [r['cost_of_transport'] for r in rs],
                'o-', ms=3, label=f'amplitude {a:g}')
        notes['findings'].append(f'A = {a:g}: cost ' + ', '.join(
            f"{r['stride_frequency_set']:.2f}: {r['cost_of_transport']:.4f}" for r in rs))
    ax.set_xlabel('stride frequency (non-dim)')
    ax.set_ylabel('cost of transport (non-dim)')
    ax.set_title('Fig. 2a: shaken treadmill, speed 0.4')
    ax.legend(loc='lower right', fontsize=8)
    ax.grid(alpha=0.3)
    _statement_box(ax, '2a', left=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path, notes


def _plot_bridge(name, rows, path):
    figures.planar_floor(rows)
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.5))
    curves = sorted({(r['damping_scale'], r['stiffness_scale']) for r in rows})
    notes = {'findings': [], 'critical_crowd_size': {}}
    leg = Units().leg_length
    for d, s in curves:
        rs = sorted((r for r in rows if (r['damping_scale'], r['stiffness_scale']) == (d, s)),
                    key=lambda r: r['pedestrians'])
        nc = figures.critical_crowd_size(rows, d, s)
        label = f'{d:g}x damping, {s:g}x stiffness'
        notes['critical_crowd_size'][label] = nc
        paper = PAPER_CRITICAL.get((d, s)) if name in ('3ab', 's4') else None
        lost = figures.branch_lost_above(rows, d, s)
        notes['findings'].append(f'{label}: critical crowd size {nc:.0f}'
                                 + (f' (paper ~{paper})' if paper else '')
                                 + (f'; oscillating branch not found at N = {lost}' if lost
                                    else ''))
        n = [r['pedestrians'] for r in rs]
        line, = ax1.plot(n, [r['cost_of_transport'] for r in rs], 'o-', ms=3, label=label)
        ax2.plot(n, [r['platform_amplitude'] * leg * 100 for r in rs], 'o-', ms=3,
                 color=line.get_color())
        if paper and math.isfinite(paper):
            ax2.axvline(paper, color=line.get_color(), ls=':', lw=1)
    for ax in (ax1, ax2):
        ax.set_xscale('log')
        ax.set_xlabel('crowd size N (lumped, in step)')
        ax.grid(alpha=0.3)
    ax1.set_ylabel('cost of transport (non-dim)')
    ax2.set_ylabel('deck amplitude, half peak-to-peak [cm]')
    ax1.legend(fontsize=7, loc='lower left')
    ax2.set_title('dotted: paper\'s critical crowd size', fontsize=8)
    fig.suptitle(f'Fig. {name}: shaky bridge (Millennium Bridge modal values)')
    _statement_box(ax2, name, left=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path, notes
