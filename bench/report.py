"""Benchmark: `crowdbridge report` on a long recording (600 s, 200 biped walkers, scene on).

Prints its figures and writes its section of bench/RESULTS.md.  Target: under 10 s.

    python bench/report.py [--walkers 200] [--seconds 600]
"""

import argparse
import datetime
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from results import write_section

BIN = Path(sys.executable).parent


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--walkers', type=int, default=200)
    ap.add_argument('--seconds', type=float, default=600.0)
    args = ap.parse_args()
    env = dict(os.environ, ROS_DOMAIN_ID='73', ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / 'long'
        subprocess.run([str(BIN / 'crowdbridge'), 'run', '--model', 'biped', '--pedestrians',
                        str(args.walkers), '--duration', str(args.seconds), '--no-progress',
                        '--record', str(out)], env=env, check=True, capture_output=True,
                       timeout=3600)
        size = sum(f.stat().st_size for f in out.glob('*.mcap')) / 2 ** 20
        times = []
        for _ in range(3):
            t0 = time.perf_counter()
            subprocess.run([str(BIN / 'crowdbridge'), 'report', str(out), '--json'],
                           check=True, capture_output=True, timeout=600)
            times.append(time.perf_counter() - t0)
    best = min(times)
    print(f'report of {args.seconds:g} s, {args.walkers} walkers ({size:.0f} MiB recorded, scene '
          f'at 20 Hz): best of 3 {best:.1f} s (all: {", ".join(f"{x:.1f}" for x in times)})')
    lines = ['## Report of a long recording (`bench/report.py`)', '',
             f'`bench/report.py`, {datetime.date.today()}, {platform.node()}, {os.cpu_count()} '
             f'cores, Python {platform.python_version()}. `crowdbridge report` (summary, plot, '
             f'walkers.csv) of a {args.seconds:g} s recording of {args.walkers} biped walkers '
             f'with the 3D scene at 20 Hz ({size:.0f} MiB). Target: under 10 s. It reads the deck, '
             'foot forces, strides and events only, the two per-step topics through the '
             "codec's CDR readers (rosbags' deserialisation of every message took 20.5 s).", '',
             '| walkers | simulated s | recording MiB | report s (best of 3) |',
             '|---|---|---|---|',
             f'| {args.walkers} | {args.seconds:g} | {size:.0f} | {best:.1f} |']
    print(f'written: {write_section("report", chr(10).join(lines) + chr(10))}')


if __name__ == '__main__':
    main()
