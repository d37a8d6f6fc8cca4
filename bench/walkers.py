"""Benchmark: replaying biped walkers, in-process and over ROS 2.

Prints its figures and writes its section of bench/RESULTS.md.  Target on
2 cores: 1000 walkers at >= 5x real time in the co-simulation (5,000
walker-seconds per wall-second), cost per step linear in N.

In-process: the reference loop (one DeckMaster, the CrowdHosts wired
directly), walker physics and bookkeeping only.  Co-simulation:
``crowdbridge run`` over DDS, unrecorded and recorded; steps/s from the
bridge's own summary (discovery excluded).

    python bench/walkers.py [--sizes 1,100,1000,3000] [--seconds 20]
        [--balance LAW] [--push-off feedback] [--treadmill A_M,F_HZ] [--repeat K]

``--repeat K`` runs each size K times, in-process and co-simulated in turn,
and reports the median and the best: this machine's speed drifts by up to
2x within an hour (a shared virtual machine), so one run says little.

Report the falls with the speed: a fallen walker costs nothing, so a crowd
that sways its free deck and falls runs fast (1000 walkers on ``hof`` do).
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
import time
from pathlib import Path

from results import write_section

from crowdbridge_bringup import reference, scenario
from crowdbridge_bringup.scenario import SCENARIOS
from pedestrian_node.walker import stance

BIN = Path(sys.executable).parent


BALANCE = 'deck'      # the balance law of every walker (--balance)
PUSH_OFF = 'planned'   # their push-off (--push-off; the walkers' default)
TREADMILL = None       # (amplitude m, frequency Hz) of a prescribed deck, or None: the free deck


def crowd(n, seconds):
    return scenario.load(SCENARIOS / 'biped.yaml').with_overrides(
        pedestrians=n, duration=seconds, per_process=1000,
        walkers={'balance': BALANCE, 'push_off': PUSH_OFF}, deck=prescribed())


def prescribed():
    if TREADMILL is None:
        return {}
    return {'motion': 'sine', 'motion_amplitude': TREADMILL[0], 'motion_frequency': TREADMILL[1]}


def in_process(n, seconds):
    s = crowd(n, seconds)
    reference.run(crowd(n, 0.05))             # gaits and controllers built once, outside
    t0 = time.perf_counter()
    run = reference.run(s)
    wall = time.perf_counter() - t0
    return {'wall_s': wall, 'steps_per_s': seconds / 0.01 / wall, 'fallen': len(run.falls)}


def over_ros(n, seconds, domain):
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [str(BIN / 'crowdbridge'), 'run', '--model', 'biped', '--pedestrians', str(n),
               '--duration', str(seconds), '--no-progress', '--scene-rate', '0',
               '--balance', BALANCE, '--push-off', PUSH_OFF,
               *(['--treadmill', f'{TREADMILL[0]},{TREADMILL[1]}'] if TREADMILL else []),
               '--record', str(Path(tmp) / 'rec')]
        t0 = time.perf_counter()
        r = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=1800)
        total = time.perf_counter() - t0
        summary = json.loads((Path(tmp) / 'rec' / 'run_summary.json').read_text()) \
            if (Path(tmp) / 'rec' / 'run_summary.json').exists() else {}
    if r.returncode != 0:
        raise RuntimeError(f'N = {n}: crowdbridge run exited {r.returncode}: {r.stderr[-500:]}')
    return {'steps_per_s': summary['steps_per_second'], 'rtf': summary['real_time_factor'],
            'discovery_s': summary['discovery_seconds'], 'total_s': total,
            'fallen': summary['walkers_fallen']}


def treadmill(text):
    """``A_M,F_HZ`` -> (amplitude m >= 0, frequency Hz > 0)."""
    try:
        a, f = (float(x) for x in text.split(','))
    except ValueError:
        raise argparse.ArgumentTypeError(f'expected A_M,F_HZ, got {text!r}') from None
    if not (a >= 0 and f > 0):
        raise argparse.ArgumentTypeError(f'amplitude must be >= 0 m and frequency > 0 Hz, '
                                         f'got {text!r}')
    return a, f


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--sizes', default='1,100,1000,3000')
    ap.add_argument('--seconds', type=float, default=20.0, help='simulated seconds per run')
    ap.add_argument('--balance', default='deck', help='the balance law of every walker')
    ap.add_argument('--push-off', default='planned', choices=('feedback', 'planned'),
                    help="their push-off: planned one step ahead (the default) or the gait's "
                         "feedback's (changes nothing for deck and body)")
    ap.add_argument('--treadmill', metavar='A_M,F_HZ', type=treadmill,
                    help='a prescribed sine deck (0,1 holds it still); default the free deck')
    ap.add_argument('--repeat', type=int, default=1, metavar='K',
                    help='runs per size (median and best reported)')
    args = ap.parse_args()
    if args.repeat < 1:
        ap.error(f'--repeat must be at least 1, got {args.repeat}')
    global BALANCE, PUSH_OFF, TREADMILL
    BALANCE, PUSH_OFF = args.balance, args.push_off
    TREADMILL = args.treadmill
    sizes = [int(x) for x in args.sizes.split(',')]
    rows = []
    for i, n in enumerate(sizes):
        procs, roses = [], []
        for k in range(args.repeat):
            procs.append(in_process(n, args.seconds))
            roses.append(over_ros(n, args.seconds, 60 + i))
            if args.repeat > 1:
                print(f'N = {n:5d}, run {k + 1}/{args.repeat}: in-process '
                      f"{procs[-1]['steps_per_s']:7.0f} steps/s, co-simulation "
                      f"{roses[-1]['steps_per_s']:6.0f} steps/s", flush=True)
        proc_steps = [p['steps_per_s'] for p in procs]
        ros_steps = [r['steps_per_s'] for r in roses]
        in_steps = statistics.median(proc_steps)
        co_steps = statistics.median(ros_steps)
        row = {'n': n, 'in_steps': in_steps, 'in_best': max(proc_steps),
               'in_rtf': in_steps / 100, 'us_per_walker': 1e6 / in_steps / n,
               'ros_steps': co_steps, 'ros_best': max(ros_steps), 'ros_rtf': co_steps / 100,
               'walker_s': co_steps / 100 * n,
               'discovery': statistics.median(r['discovery_s'] for r in roses),
               'fallen': f"{procs[-1]['fallen']} / {roses[-1]['fallen']}"}
        rows.append(row)
        print(f"N = {n:5d}: in-process {row['in_steps']:7.0f} steps/s ({row['in_rtf']:5.1f}x, "
              f"{row['us_per_walker']:6.2f} us per walker per step); recorded co-simulation "
              f"{row['ros_steps']:6.0f} steps/s ({row['ros_rtf']:5.1f}x real time, "
              f"{row['walker_s']:8.0f} walker-s per wall-s), discovery {row['discovery']:.1f} s, "
              f"fallen (in-process / co-simulation) {row['fallen']}"
              + (f"; best of {args.repeat}: {row['in_best']:.0f} / {row['ros_best']:.0f} "
                 'steps/s' if args.repeat > 1 else ''),
              flush=True)
    big = [r for r in rows if r['n'] >= 100]
    slope = ''
    if len(big) >= 2:
        a, b = big[0], big[-1]
        per = (1e6 / b['in_steps'] - 1e6 / a['in_steps']) / (b['n'] - a['n'])
        slope = f'In-process cost per step grows by {per:.2f} us per walker from N = {a["n"]} ' \
                f'to N = {b["n"]}.'
    title = '' if BALANCE == 'deck' else f', balance {BALANCE}'
    flag = f'--balance {BALANCE}'
    if PUSH_OFF != 'planned':
        title, flag = f'{title}, push-off {PUSH_OFF}', f'{flag} --push-off {PUSH_OFF}'
    deck = 'the free deck of `scenarios/biped.yaml`'
    if TREADMILL:
        title, flag = f'{title}, treadmill', f'{flag} --treadmill {TREADMILL[0]:g},{TREADMILL[1]:g}'
        deck = (f'a prescribed sine deck of {TREADMILL[0] * 1e3:g} mm at {TREADMILL[1]:g} Hz'
                if TREADMILL[0] else 'a deck held still')
    lines = [
        f'## Biped walkers{title} (`bench/walkers.py {flag}`)', '',
        f'`bench/walkers.py`, {datetime.date.today()}, {platform.node()}, {os.cpu_count()} '
        f'cores, Python {platform.python_version()}. Heterogeneous walkers '
        '(`scenarios/biped.yaml`: mass N(75, 10) kg, leg length N(0.95, 0.07) m, random phases) '
        f'replaying the planar optimum, balance law {BALANCE}, push-off {PUSH_OFF}, '
        f'on {deck}, {args.seconds:g} simulated s, '
        f'h = 10 ms, one host process per 1000 walkers, stance kernels {stance.kernels()}, '
        f'{"one run" if args.repeat == 1 else f"median of {args.repeat} runs (best in brackets)"}'
        '. In-process: the reference loop (walker physics and '
        'bookkeeping). Co-simulation: `crowdbridge run`, recorded, steps/s from the bridge '
        '(discovery excluded). Target: 1000 walkers at >= 5x real time (5,000 walker-s per '
        'wall-s; Belykh et al. 2021\'s walker-level code does 320-460 here).', '',
        '| N | in-process steps/s | in-process real-time factor | us per walker per step '
        '| co-simulation steps/s | real-time factor | walker-s per wall-s | discovery s '
        '| fallen (in-process / co-simulation) |',
        '|---|---|---|---|---|---|---|---|---|']
    for r in rows:
        in_best, ros_best = ((f" ({r['in_best']:.0f})", f" ({r['ros_best']:.0f})")
                             if args.repeat > 1 else ('', ''))
        lines.append(f"| {r['n']} | {r['in_steps']:.0f}{in_best} | {r['in_rtf']:.1f} | "
                     f"{r['us_per_walker']:.2f} | {r['ros_steps']:.0f}{ros_best} | "
                     f"{r['ros_rtf']:.1f} | {r['walker_s']:.0f} | {r['discovery']:.1f} | "
                     f"{r['fallen']} |")
    lines += ['', slope]
    name = 'walkers' if BALANCE == 'deck' else f'walkers_{BALANCE}'
    name += '' if PUSH_OFF == 'planned' else f'_{PUSH_OFF}'
    name += '_treadmill' if TREADMILL else ''
    path = write_section(name, '\n'.join(lines) + '\n')
    print(f'written: {path}')


if __name__ == '__main__':
    main()
