"""Benchmark: start-up at scale, from `crowdbridge run` to the bridge's step 0.

Prints its figures and writes its section of bench/RESULTS.md.  Targets on
2 cores: 1000 walker nodes under 5 s, 10000 under 30 s, one node per walker.

For each crowd size N, walkers per host process K and DDS discovery (simple,
or the run's own Fast DDS discovery server): the launch-to-step-0 time (the
launcher's ``startup_seconds``: parameter files, process starts, walker
nodes, gaits and feedback, discovery), the part of it the bridge spent
waiting for discovery, and the real-time factor of the few seconds of
stepping that follow (fewer walkers per host start faster but step on more
messages per step).  Heterogeneous biped walkers (``scenarios/biped.yaml``),
recorded, no 3D scene.

    python bench/startup.py [--sizes 1000,3000,10000] [--per-process 250,1000,2500]
                            [--discovery simple,server] [--seconds 2]
"""

import argparse
import datetime
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from results import write_section

BIN = Path(sys.executable).parent


def start(n, per_process, discovery, seconds, domain):
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    with tempfile.TemporaryDirectory() as tmp:
        rec = Path(tmp) / 'rec'
        cmd = [str(BIN / 'crowdbridge'), 'run', '--model', 'biped', '--pedestrians', str(n),
               '--per-process', str(per_process), '--discovery', discovery,
               '--duration', str(seconds), '--no-progress', '--scene-rate', '0',
               '--record', str(rec)]
        t0 = time.perf_counter()
        r = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=900)
        total = time.perf_counter() - t0
        summary_file = rec / 'run_summary.json'
        summary = json.loads(summary_file.read_text()) if summary_file.exists() else {}
    if r.returncode != 0 or 'startup_seconds' not in summary:
        print(f'N = {n}, K = {per_process}, {discovery}: crowdbridge run exited '
              f'{r.returncode}: {r.stderr[-800:]}', file=sys.stderr)
        return None
    return {'n': n, 'per_process': per_process, 'hosts': -(-n // per_process),
            'discovery': discovery, 'startup_s': summary['startup_seconds'],
            'discovery_s': summary['discovery_seconds'], 'rtf': summary['real_time_factor'],
            'lost': len(summary.get('walkers_lost') or []), 'total_s': total}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--sizes', default='1000,3000,10000')
    ap.add_argument('--per-process', default='250,1000,2500',
                    help='walkers per host process (values above N are skipped)')
    ap.add_argument('--discovery', default='simple,server')
    ap.add_argument('--seconds', type=float, default=2.0, help='simulated seconds per run')
    ap.add_argument('--max-hosts', type=int, default=20,
                    help='skip crowds of more host processes (40 hosts of 250 walkers did not '
                         'finish discovery within the 120 s timeout here)')
    args = ap.parse_args()
    sizes = [int(x) for x in args.sizes.split(',')]
    per = [int(x) for x in args.per_process.split(',')]
    rows, domain = [], 70
    for n in sizes:
        ks = sorted({min(k, n) for k in per if -(-n // min(k, n)) <= args.max_hosts})
        for k in ks:
            for discovery in args.discovery.split(','):
                domain += 1
                row = start(n, k, discovery, args.seconds, domain)
                if row is None:
                    rows.append({'n': n, 'per_process': k, 'hosts': -(-n // k),
                                 'discovery': discovery, 'failed': True})
                    continue
                rows.append(row)
                print(f"N = {n:5d}, {k:4d} per host ({row['hosts']:2d} hosts), {discovery:6s}: "
                      f"start-up {row['startup_s']:5.1f} s (discovery wait "
                      f"{row['discovery_s']:4.1f} s), then {row['rtf']:4.2f}x real time, "
                      f"{row['lost']} lost", flush=True)
    lines = [
        '## Start-up at scale (`bench/startup.py`)', '',
        f'`bench/startup.py`, {datetime.date.today()}, {platform.node()}, {os.cpu_count()} '
        f'cores, Python {platform.python_version()}. `crowdbridge run` of heterogeneous biped '
        f'walkers (`scenarios/biped.yaml`), one node per walker, recorded, no 3D scene, '
        f'{args.seconds:g} simulated s. Start-up: launch to the bridge\'s step 0 '
        '(`startup_seconds` of the run summary); discovery wait: the part of it the bridge '
        'spent waiting for every host and the recorder (it starts last, in parallel with the '
        'hosts\' own start). Real-time factor: the stepping that follows. Targets: 1000 '
        'walkers < 5 s, 10000 < 30 s. Crowds of more than '
        f'{args.max_hosts} hosts are left out: 40 hosts of 250 walkers (N = 10000) did not '
        'finish discovery within the bridge\'s 120 s timeout.', '',
        '| N | walkers per host | hosts | discovery | start-up s | discovery wait s '
        '| real-time factor | lost |',
        '|---|---|---|---|---|---|---|---|']
    for r in rows:
        if r.get('failed'):
            lines.append(f"| {r['n']} | {r['per_process']} | {r['hosts']} | {r['discovery']} "
                         '| did not start | | | |')
            continue
        lines.append(f"| {r['n']} | {r['per_process']} | {r['hosts']} | {r['discovery']} | "
                     f"{r['startup_s']:.1f} | {r['discovery_s']:.1f} | {r['rtf']:.2f} | "
                     f"{r['lost']} |")
    path = write_section('startup', '\n'.join(lines) + '\n')
    print(f'written: {path}')


if __name__ == '__main__':
    main()
