"""Benchmark: what the recorder costs the lockstep, waking per message or taking in bursts.

1000 walkers of ``scenarios/biped.yaml`` (``--balance``, default ``hof``,
on a still deck: ``--treadmill 0,1``) run by ``crowdbridge run`` three ways:
unrecorded; recorded with the recorder waking for every message
(``record_take_interval: 0``); recorded with the recorder taking what
queued in bursts (the default, ``record_take_interval`` 0.005 s).  The
order is rotated from round to round (this machine's speed drifts by up to
2x within minutes), and each recorded way is reported as the median over
the rounds of its factor over the unrecorded run's in the same round.

    python bench/recorder_bursts.py [--rounds 5] [--seconds 20] [--balance hof]

Prints its figures and writes its section of bench/RESULTS.md.
"""

import argparse
import datetime
import os
import platform
import statistics
import sys
import tempfile
from pathlib import Path

import rounds
from results import write_section

from crowdbridge_bringup import scenario
from crowdbridge_bringup.launcher import Run
from crowdbridge_bringup.scenario import SCENARIOS
from crowdbridge_protocol import topics
from pedestrian_node.walker.balance import LAWS

DOMAIN = 72
WAYS = (('unrecorded', None), ('recorded, a wake per message', 0.0),
        ('recorded, bursts (the default)', topics.RECORDER_TAKE_INTERVAL))


def run(take_interval: float | None, law: str, seconds: float) -> float:
    """One co-simulation of 1000 walkers: its real-time factor (the bridge's summary).

    ``take_interval``: the recorder's (None: unrecorded).
    """
    s = scenario.load(SCENARIOS / 'biped.yaml').with_overrides(
        pedestrians=1000, per_process=1000, duration=seconds, walkers={'balance': law},
        deck={'motion': 'sine', 'motion_amplitude': 0.0, 'motion_frequency': 1.0,
              'scene_rate': 0.0},
        record_take_interval=0.0 if take_interval is None else take_interval)
    with tempfile.TemporaryDirectory() as tmp:
        result = Run(s, None if take_interval is None else Path(tmp) / 'rec', domain_id=DOMAIN,
                     progress=False).execute()
    if result.exit_code != 0:
        raise RuntimeError(f'a run of 1000 {law} walkers failed: {result.messages}')
    return result.summary['real_time_factor']


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    rounds.add_arguments(ap)
    ap.add_argument('--balance', default='hof', help='the balance law of every walker')
    args = ap.parse_args()
    rounds.check_arguments(ap, args)
    if args.balance not in LAWS:
        ap.error(f'unknown balance law {args.balance!r}; known: {", ".join(LAWS)}')
    ways = [(name, lambda interval=interval: run(interval, args.balance, args.seconds))
            for name, interval in WAYS]
    report(rounds.run_rounds(ways, args.rounds), args)
    return 0


def report(factors: dict, args) -> None:
    bare = factors['unrecorded']
    lines = [f'`bench/recorder_bursts.py`, {datetime.date.today()}, {platform.node()}, '
             f'{os.cpu_count()} cores, Python {platform.python_version()}. 1000 walkers of '
             f'`scenarios/biped.yaml`, balance law {args.balance}, on a still deck '
             f'(`--treadmill 0,1`), {args.seconds:g} simulated s a run, {args.rounds} rounds, '
             'the order rotated each round; real-time factor from the bridge\'s summary '
             '(discovery excluded). "of unrecorded": the median over the rounds of the '
             'factor over the unrecorded run\'s in the same round.', '',
             '| run | median real-time factor | range | of unrecorded |', '|---|---|---|---|']
    for name, _ in WAYS:
        f = factors[name]
        share = statistics.median(a / b for a, b in zip(f, bare, strict=True))
        lines.append(f'| {name} | {statistics.median(f):.2f} | {min(f):.2f}-{max(f):.2f} | '
                     f'{share:.2f} |')
        print(f'{name}: median {statistics.median(f):.2f}x, {share:.2f} of unrecorded')
    write_section('recorder_bursts', '## What the recorder costs the lockstep '
                  '(`bench/recorder_bursts.py`)\n\n' + '\n'.join(lines) + '\n')
    print('written: ' + str(Path(__file__).resolve().parent / 'RESULTS.md'))


if __name__ == '__main__':
    sys.exit(main())
