"""``crowdbridge report``: read a recording back, summarise it, plot it.

The recording is read with ``rosbags`` (an independent reader of rosbag2
MCAP), not with the code that wrote it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from crowdbridge_protocol import topics
from crowdbridge_protocol.codec import batch_from_message

from . import analysis


class ReportError(RuntimeError):
    """The directory is not a readable crowdbridge recording."""


@dataclass
class RunData:
    """The time series of one recorded run (SI)."""

    t: np.ndarray                 # s, deck samples
    position: np.ndarray          # m
    velocity: np.ndarray          # m/s
    acceleration: np.ndarray      # m/s^2
    crowd_t: np.ndarray           # s, one entry per step with walkers on the deck
    crowd_size: np.ndarray        # walkers answering
    order: np.ndarray             # order parameter R
    natural_frequency: float      # rad/s of the deck
    walkers: int                  # in the roster
    lost: list[str] = field(default_factory=list)
    coupling_step: float = float('nan')
    finished: bool = False


def load_run(directory: str | Path) -> RunData:
    """Deck, crowd and events of a recording made by ``crowdbridge run``."""
    from rosbags.highlevel import AnyReader
    directory = Path(directory)
    if not (directory / 'metadata.yaml').exists():
        raise ReportError(f'{directory} is not a recording (no metadata.yaml)')
    t, pos, vel, acc = [], [], [], []
    phases: dict[int, list[np.ndarray]] = {}
    lost: list[str] = []
    info = {}
    finished = False
    try:
        with AnyReader([directory]) as reader:
            for conn, _, raw in reader.messages():
                msg = reader.deserialize(raw, conn.msgtype)
                if conn.topic == topics.DECK.name:
                    p = msg.points[0]
                    t.append(msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec)
                    pos.append(p.positions[0])
                    vel.append(p.velocities[0])
                    acc.append(p.accelerations[0])
                elif conn.topic == topics.FOOT_FORCES.name:
                    batch = batch_from_message(msg)
                    phases.setdefault(batch.stamp_ns, []).append(batch.phase)
                elif conn.topic == topics.EVENTS.name:
                    for s in msg.status:
                        values = {kv.key: kv.value for kv in s.values}
                        if s.message == topics.EVENT_LOST:
                            lost.append(s.name.rsplit('/', 1)[-1])
                        elif s.message == topics.EVENT_STARTED:
                            info = values
                        elif s.message == topics.EVENT_FINISHED:
                            finished = True
    except ReportError:
        raise
    except Exception as exc:  # rosbags raises several types for a broken bag
        raise ReportError(f'cannot read the recording in {directory}: {exc}') from None
    if not t:
        raise ReportError(f'{directory} holds no /bridge/deck messages')
    order = np.argsort(t, kind='stable')
    stamps = sorted(phases)
    crowd = [np.concatenate(phases[s]) for s in stamps]
    return RunData(
        t=np.asarray(t, dtype=np.int64)[order] * 1e-9,
        position=np.asarray(pos)[order], velocity=np.asarray(vel)[order],
        acceleration=np.asarray(acc)[order],
        crowd_t=np.asarray(stamps, dtype=np.int64) * 1e-9,
        crowd_size=np.asarray([c.size for c in crowd], dtype=int),
        order=np.asarray([analysis.order_parameter(c) for c in crowd]),
        natural_frequency=float(info.get('deck_natural_frequency_rad_s', 'nan')),
        walkers=int(info.get('walkers', 0)),
        lost=lost, coupling_step=float(info.get('coupling_step_s', 'nan')),
        finished=finished)


def summarize(run: RunData, steady_fraction: float = 0.25) -> dict:
    """The numbers a user asks of a run first (SI units)."""
    w0 = run.natural_frequency
    if not math.isfinite(w0):
        w0 = 2 * math.pi * analysis.dominant_frequency(run.t, run.position)
    env = analysis.envelope(run.position, run.velocity, w0)
    steady = analysis.steady_window(run.t, steady_fraction)
    crowd_steady = analysis.steady_window(run.crowd_t, steady_fraction) if run.crowd_t.size \
        else np.zeros(0, dtype=bool)
    order = float(np.mean(run.order[crowd_steady])) if crowd_steady.any() else float('nan')
    duration = float(run.t[-1] - run.t[0] + (run.coupling_step if math.isfinite(
        run.coupling_step) else 0.0))
    return {
        'pedestrians': run.walkers,
        'duration_s': duration,
        'steps_recorded': int(run.t.size),
        'deck_amplitude_m': float(np.mean(env[steady])),
        'deck_peak_m': float(np.max(np.abs(run.position))),
        'dominant_frequency_hz': analysis.dominant_frequency(run.t[steady], run.position[steady]),
        'deck_natural_frequency_hz': w0 / (2 * math.pi),
        'order_parameter': order,
        'crowd_size_final': int(run.crowd_size[-1]) if run.crowd_size.size else 0,
        'walkers_lost': len(run.lost),
        'lost': run.lost,
        'finished': run.finished,
        'steady_state': f'last {steady_fraction:.0%} of the run',
    }


def plot(run: RunData, path: Path, title: str = '') -> Path:
    """Deck displacement and envelope, order parameter and crowd size vs time."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    w0 = run.natural_frequency if math.isfinite(run.natural_frequency) else 1.0
    env = analysis.envelope(run.position, run.velocity, w0)
    fig, axes = plt.subplots(3, 1, figsize=(9, 7.5), sharex=True,
                             gridspec_kw={'height_ratios': [2, 1, 1]})
    ax = axes[0]
    ax.plot(run.t, run.position * 1e3, lw=0.4, color='0.55', label='displacement y')
    ax.plot(run.t, env * 1e3, lw=1.3, color='C3', label='envelope A')
    ax.set_ylabel('deck lateral [mm]')
    ax.legend(loc='upper left', fontsize=8)
    ax.set_title(title or 'crowdbridge run')
    axes[1].plot(run.crowd_t, run.order, lw=0.8, color='C0')
    axes[1].set_ylabel('order parameter R')
    axes[1].set_ylim(0, 1)
    axes[2].step(run.crowd_t, run.crowd_size, where='post', color='C2')
    axes[2].set_ylabel('walkers on deck')
    axes[2].set_xlabel('simulation time [s]')
    for a in axes:
        a.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
