"""Benchmark: a soak run, one simulated hour of 1000 biped walkers, memory sampled.

Prints its figures and writes its section of bench/RESULTS.md.  Targets:
no process's resident memory grows by more than 5 % after the warm-up,
no walker lost, the recording complete (every deck state of the hour, read
back whole from its split files).

``crowdbridge run`` records the deck, strides and events completely and the
foot-force batches of every ``--record-every``-th step, in files of
``--max-bag-duration`` simulated seconds; every process of the run is
sampled (``VmRSS``) every ``--sample`` wall-clock seconds.  The warm-up is
the first 10 % of the run (gaits built, histories and caches filled).

    python bench/soak.py [--pedestrians 1000] [--seconds 3600] [--record-every 100]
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
NAMES = ('bridge_node', 'pedestrian_node', 'crowd_recorder')


def rss_by_process(root: int) -> dict[str, int]:
    """kB resident of every process of the run (by name; hosts by their node name)."""
    out = {}
    for entry in Path('/proc').iterdir():
        if not entry.name.isdigit():
            continue
        try:
            cmd = (entry / 'cmdline').read_bytes().split(b'\0')
            status = (entry / 'status').read_text()
            env = (entry / 'environ').read_bytes()
        except OSError:
            continue
        if f'CROWDBRIDGE_SOAK={root}'.encode() not in env:
            continue
        # an entry script runs as: python3 .../bin/<script> --ros-args ...
        scripts = [Path(arg.decode()).name for arg in cmd[:2]]
        exe = next((x for x in scripts if x in NAMES), None)
        if exe is None:
            continue
        name = exe
        for arg in cmd:
            if arg.startswith(b'host:__node:='):
                name = arg.decode().split('=', 1)[1]
        rss = [int(line.split()[1]) for line in status.splitlines() if line.startswith('VmRSS')]
        if rss:
            out[name] = rss[0]
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--pedestrians', type=int, default=1000)
    ap.add_argument('--seconds', type=float, default=3600.0, help='simulated seconds')
    ap.add_argument('--record-every', type=int, default=100)
    ap.add_argument('--max-bag-duration', type=float, default=600.0)
    ap.add_argument('--sample', type=float, default=10.0, help='wall-clock s between samples')
    args = ap.parse_args()
    tag = os.getpid()
    env = dict(os.environ, ROS_DOMAIN_ID='88', ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               CROWDBRIDGE_SOAK=str(tag))
    samples = []
    with tempfile.TemporaryDirectory() as tmp:
        rec = Path(tmp) / 'soak'
        cmd = [str(BIN / 'crowdbridge'), 'run', '--model', 'biped',
               '--pedestrians', str(args.pedestrians), '--duration', str(args.seconds),
               '--record-every', str(args.record_every), '--scene-rate', '0',
               '--max-bag-duration', str(args.max_bag_duration), '--no-progress',
               '--record', str(rec)]
        t0 = time.monotonic()
        log = open(Path(tmp) / 'run.log', 'w')
        p = subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT)
        while p.poll() is None:
            time.sleep(args.sample)
            rss = rss_by_process(tag)
            if rss:
                samples.append((time.monotonic() - t0, rss))
                print(f"{samples[-1][0]:7.0f} s: " + ', '.join(
                    f'{k} {v / 1024:.0f} MiB' for k, v in sorted(rss.items())), flush=True)
        wall = time.monotonic() - t0
        log.close()
        text = (Path(tmp) / 'run.log').read_text()
        if p.returncode != 0:
            raise RuntimeError(f'crowdbridge run exited {p.returncode}: {text[-1500:]}')
        summary = json.loads((rec / 'run_summary.json').read_text())
        from crowdbridge_bringup.recorder import bag_files
        from crowdbridge_bringup.report import load_run, summarize
        files = bag_files(rec)
        size = sum(f.stat().st_size for f in files)
        t_read = time.monotonic()
        run = load_run(rec)
        report = summarize(run)
        read_s = time.monotonic() - t_read
    steps = summary['steps']
    # memory after the warm-up (the first 10 % of the run) against the end
    stepping = [s for s in samples if s[0] > summary['startup_seconds']]
    warm = [s for s in stepping if s[0] >= stepping[0][0] + 0.1 * (stepping[-1][0]
                                                                  - stepping[0][0])]
    first = warm[0][1]
    # the last sample of the whole run (before any process began to leave)
    last = next(rss for _, rss in reversed(warm) if set(first) <= set(rss))
    growth = {k: (last[k] - first[k]) / first[k] for k in first if k in last}
    worst = max(growth, key=lambda k: growth[k])
    complete = len(run.t) == steps
    print(f"{steps} steps ({summary['simulated_seconds']:.0f} sim s) in {wall:.0f} s wall "
          f"({summary['real_time_factor']:.2f}x real time), {len(summary['walkers_lost'])} "
          f"walkers lost, {report.get('walkers_fallen', 0)} fallen; recording {len(files)} "
          f"files, {size / 1e6:.0f} MB, {len(run.t)} deck states "
          f"({'complete' if complete else 'INCOMPLETE'}), "
          f"read back in {read_s:.1f} s; RSS growth after warm-up: worst {worst} "
          f"{100 * growth[worst]:+.1f} %", flush=True)
    lines = [
        '## Soak (`bench/soak.py`)', '',
        f'`bench/soak.py`, {datetime.date.today()}, {platform.node()}, {os.cpu_count()} cores, '
        f'Python {platform.python_version()}. `crowdbridge run --model biped --pedestrians '
        f'{args.pedestrians} --duration {args.seconds:g} --record-every {args.record_every} '
        f'--max-bag-duration {args.max_bag_duration:g} --scene-rate 0`: one host process, '
        f'heterogeneous walkers replaying the planar optimum. Resident memory (`VmRSS`) of '
        f'every process sampled every {args.sample:g} s of wall time; growth from the end of '
        'the warm-up (first 10 % of the stepping) to the last sample. Target: <= 5 %.', '',
        f"- {steps} coupling steps ({summary['simulated_seconds']:.0f} simulated s) in "
        f"{wall:.0f} s wall ({summary['real_time_factor']:.2f}x real time), start-up "
        f"{summary['startup_seconds']:.1f} s; walkers lost: {len(summary['walkers_lost'])}; "
        f"fallen: {report.get('walkers_fallen', 0)}.",
        f"- Recording: {len(files)} files ({', '.join(f.name for f in files)}), "
        f"{size / 1e6:.0f} MB; {len(run.t)} deck states of {steps} steps "
        f"({'complete' if complete else 'incomplete'}), read back by `report` in "
        f"{read_s:.1f} s.", '',
        '| process | RSS after warm-up MiB | RSS at the end MiB | growth |',
        '|---|---|---|---|']
    for k in sorted(growth):
        lines.append(f'| {k} | {first[k] / 1024:.0f} | {last[k] / 1024:.0f} | '
                     f'{100 * growth[k]:+.1f} % |')
    path = write_section('soak', '\n'.join(lines) + '\n')
    print(f'written: {path}')


if __name__ == '__main__':
    main()
