"""Benchmark: 1000 recorded walkers against a fixed reference code, on the same machine.

This machine's speed drifts by up to 2x within minutes, and by as much
between sessions, so a real-time factor alone says as much about the day as
about the code.  The target (1000 walkers at >= 5x real time, recorded) was
first met by the walkers of commit 699112b (session 6: 6.6x, bench/RESULTS.md
"Biped walkers").  This bench runs that commit (a git worktree of this
repository, its packages first on PYTHONPATH, the same virtual environment)
and today's code in turn, the order rotated from round to round, and reports
the medians and, per law, the median over the rounds of today's factor over
the reference's in the same round: times 6.6, the factor today's code would
have on the machine where the reference ran at 6.6x.

    python bench/against_reference.py [--rounds 5] [--seconds 20] [--laws hof,deck]

Today's walkers walk on a still deck (``--treadmill 0,1``: none falls, a
fallen walker costs nothing); the reference's on its free deck, which its
walkers do not move.  Prints its figures and writes its section of
bench/RESULTS.md.
"""

import argparse
import datetime
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import rounds
from results import write_section

from pedestrian_node.walker.balance import LAWS

ROOT = Path(__file__).resolve().parent.parent
BIN = Path(sys.executable).parent
REFERENCE = '699112b'          # session 6: 1000 walkers at 6.6x real time, recorded
REFERENCE_FACTOR = 6.6
PACKAGES = ('pedestrian_node', 'bridge_node', 'crowdbridge_protocol',
            'ros_ws/src/crowdbridge_bringup')
DOMAIN = 71


def run(tree: Path, flags: list[str], seconds: float, pythonpath: str | None) -> float:
    """One recorded ``crowdbridge run`` of 1000 walkers from ``tree``: its real-time factor."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    if pythonpath is not None:
        env['PYTHONPATH'] = pythonpath
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [str(BIN / 'crowdbridge'), 'run', '--model', 'biped', '--pedestrians', '1000',
               '--duration', str(seconds), '--no-progress', *flags,
               '--record', str(Path(tmp) / 'rec')]
        r = subprocess.run(cmd, cwd=tree, env=env, capture_output=True, text=True, timeout=1800)
        summary = Path(tmp) / 'rec' / 'run_summary.json'
        if r.returncode != 0 or not summary.exists():
            raise RuntimeError(f'{" ".join(cmd[1:])} exited {r.returncode}: {r.stderr[-500:]}')
        return json.loads(summary.read_text())['real_time_factor']


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    rounds.add_arguments(ap)
    ap.add_argument('--laws', default='hof,deck', help="today's balance laws to run")
    args = ap.parse_args()
    rounds.check_arguments(ap, args)
    laws = args.laws.split(',')
    unknown = [law for law in laws if law not in LAWS]
    if unknown:
        ap.error(f'unknown balance law(s) {", ".join(unknown)}; known: {", ".join(LAWS)}')
    with tempfile.TemporaryDirectory() as tmp:
        tree = Path(tmp) / 'reference'
        made = subprocess.run(['git', '-C', str(ROOT), 'worktree', 'add', '--detach', str(tree),
                               REFERENCE], capture_output=True, text=True)
        if made.returncode != 0:
            print(f'against_reference: error: no worktree of {REFERENCE} (a shallow clone?): '
                  f'{made.stderr.strip()}', file=sys.stderr)
            return 2
        try:
            factors = measure(tree, laws, args.rounds, args.seconds)
        finally:
            subprocess.run(['git', '-C', str(ROOT), 'worktree', 'remove', '--force', str(tree)],
                           capture_output=True)
    report(factors, laws, args.rounds, args.seconds)
    return 0


def measure(tree: Path, laws: list[str], count: int, seconds: float) -> dict:
    reference_path = os.pathsep.join(str(tree / p) for p in PACKAGES)
    runs = [('reference', lambda: run(tree, [], seconds, reference_path))]
    runs += [(law, lambda law=law: run(ROOT, ['--balance', law, '--treadmill', '0,1'],
                                       seconds, None)) for law in laws]
    return rounds.run_rounds(runs, count)


def report(factors: dict, laws: list[str], rounds: int, seconds: float) -> None:
    ref = factors['reference']
    lines = [f'`bench/against_reference.py`, {datetime.date.today()}, {platform.node()}, '
             f'{os.cpu_count()} cores, Python {platform.python_version()}. 1000 walkers of '
             '`scenarios/biped.yaml`, `crowdbridge run` recorded, '
             f'{seconds:g} simulated s a run, {rounds} rounds, the order rotated each round. '
             f'Reference: commit {REFERENCE} (session 6, {REFERENCE_FACTOR}x on its day), its '
             "walkers on its free deck; today's on a still deck (`--treadmill 0,1`), push-off "
             'planned. "on the reference\'s machine": the median over the rounds of today\'s '
             f'factor over the reference\'s in the same round, times {REFERENCE_FACTOR}. '
             'Target: 1000 walkers at >= 5x real time recorded.', '',
             '| walkers | median real-time factor | range | median ratio to the reference | '
             "on the reference's machine |",
             '|---|---|---|---|---|',
             f'| reference ({REFERENCE}) | {statistics.median(ref):.2f} | '
             f'{min(ref):.2f}-{max(ref):.2f} | 1 | {REFERENCE_FACTOR} |']
    for law in laws:
        f = factors[law]
        ratio = statistics.median(a / b for a, b in zip(f, ref, strict=True))
        lines.append(f'| today, `{law}` | {statistics.median(f):.2f} | {min(f):.2f}-{max(f):.2f}'
                     f' | {ratio:.2f} | {ratio * REFERENCE_FACTOR:.1f} |')
        print(f'{law}: median {statistics.median(f):.2f}x today, {ratio:.2f} of the reference '
              f"in the same rounds: {ratio * REFERENCE_FACTOR:.1f}x on the reference's machine")
    print(f'reference: median {statistics.median(ref):.2f}x today ({REFERENCE_FACTOR}x on its day)')
    write_section('against_reference', '## 1000 walkers against the reference code '
                  '(`bench/against_reference.py`)\n\n' + '\n'.join(lines) + '\n')
    print('written: ' + str(ROOT / 'bench' / 'RESULTS.md'))


if __name__ == '__main__':
    sys.exit(main())
