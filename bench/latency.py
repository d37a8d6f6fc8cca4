"""Benchmark: the lockstep's real-time factor against network latency between two machines.

Prints its figures and writes its section of bench/RESULTS.md.

Two "machines" are two Linux network namespaces this script creates (and
deletes), joined not by a veth pair but by a user-space delay relay: the
relay process opens two TUN devices, moves one into each namespace
(addresses 10.214.x.1 and .2, assigned here, nowhere else) and copies every
IP packet from one to the other after a fixed one-way delay.  (``tc netem``
is not in these kernels.)  Machine A runs ``crowdbridge run --remote-hosts 1
--discovery-range subnet`` (bridge, recorder, one host), machine B the
remote host it prints; DDS over UDP only (both namespaces share /dev/shm).

Every coupling step the bridge waits for both hosts, so the step takes at
least one round trip: the bound is ``RTF <= h / (t0 + 2 d)`` for a one-way
delay ``d``, coupling step ``h`` and ``t0`` the step's wall time without
delay.  Needs root, ``ip`` and ``/dev/net/tun``.

    python bench/latency.py [--delays 0,1,2,5,10] [--seconds 20]
"""

import argparse
import datetime
import fcntl
import heapq
import json
import os
import platform
import select
import signal
import struct
import subprocess
import sys
import tempfile
import time
import uuid
from pathlib import Path

from results import write_section

BIN = Path(sys.executable).parent
TUNSETIFF, IFF_TUN, IFF_NO_PI = 0x400454CA, 0x0001, 0x1000
READY = 'relay ready'


def relay(name_a: str, name_b: str, delay_s: float) -> None:
    """Copy IP packets between TUN devices ``name_a`` and ``name_b``, each after ``delay_s``."""
    fds = []
    for name in (name_a, name_b):
        fd = os.open('/dev/net/tun', os.O_RDWR | os.O_NONBLOCK)
        fcntl.ioctl(fd, TUNSETIFF, struct.pack('16sH', name.encode(), IFF_TUN | IFF_NO_PI))
        fds.append(fd)
    other = {fds[0]: fds[1], fds[1]: fds[0]}
    print(READY, flush=True)
    due, order = [], 0            # (time, order, fd to write, packet)
    while True:
        timeout = max(0.0, due[0][0] - time.monotonic()) if due else 1.0
        readable, _, _ = select.select(fds, [], [], timeout)
        now = time.monotonic()
        for fd in readable:
            while True:
                try:
                    packet = os.read(fd, 65536)
                except BlockingIOError:
                    break
                except OSError:       # the device went away with its namespace
                    return
                order += 1
                heapq.heappush(due, (now + delay_s, order, other[fd], packet))
        while due and due[0][0] <= time.monotonic():
            _, _, fd, packet = heapq.heappop(due)
            try:
                os.write(fd, packet)
            except OSError:
                pass              # a device not up yet, or gone: the packet is lost


def _ip(*args, check=True):
    return subprocess.run(['ip', *args], capture_output=True, text=True, check=check)


class Machines:
    """Namespaces A and B joined by the delay relay; ``exec_a``/``exec_b`` prefix commands."""

    def __init__(self, delay_s: float):
        tag = uuid.uuid4().hex[:6]
        self.a, self.b = f'cb{tag}a', f'cb{tag}b'
        net = 10 + int(tag[:2], 16) % 200
        self.made = []
        for ns in (self.a, self.b):
            _ip('netns', 'add', ns)
            self.made.append(ns)
        tun_a, tun_b = f't{tag}a', f't{tag}b'
        self.relay = subprocess.Popen([sys.executable, __file__, '--relay', tun_a, tun_b,
                                       str(delay_s)], stdout=subprocess.PIPE, text=True)
        if self.relay.stdout.readline().strip() != READY:
            raise RuntimeError('the delay relay did not start')
        for ns, dev, host in ((self.a, tun_a, 1), (self.b, tun_b, 2)):
            _ip('link', 'set', dev, 'netns', ns)
            _ip('-n', ns, 'addr', 'add', f'10.214.{net}.{host}/24', 'dev', dev)
            _ip('-n', ns, 'link', 'set', dev, 'up', 'multicast', 'on')
            _ip('-n', ns, 'link', 'set', 'lo', 'up')
            _ip('-n', ns, 'route', 'add', '224.0.0.0/4', 'dev', dev)   # DDS discovery
        self.exec_a = ['ip', 'netns', 'exec', self.a]
        self.exec_b = ['ip', 'netns', 'exec', self.b]

    def close(self):
        for ns in self.made:
            for pid in _ip('netns', 'pids', ns, check=False).stdout.split():
                try:
                    os.kill(int(pid), signal.SIGKILL)
                except (ProcessLookupError, ValueError):
                    pass
            _ip('netns', 'del', ns, check=False)
        self.relay.kill()
        self.relay.wait()


ECHO = """
import socket, sys
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
s.bind(('0.0.0.0', 7411))
print('up', flush=True)
for _ in range(int(sys.argv[1])):
    data, peer = s.recvfrom(64)
    s.sendto(data, peer)
"""
PROBE = """
import socket, statistics, sys, time
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
s.settimeout(2.0)
rtt = []
for k in range(int(sys.argv[2])):
    t = time.perf_counter()
    s.sendto(b'%d' % k, (sys.argv[1], 7411))
    s.recvfrom(64)
    rtt.append(time.perf_counter() - t)
    time.sleep(0.05)
print(1000 * statistics.median(rtt))
"""


def echo_ms(m: Machines, count: int = 9) -> float:
    """Median UDP round trip A -> B -> A (ms), through the relay (no ping here)."""
    b_address = _ip('-n', m.b, '-4', '-o', 'addr', 'show').stdout.split('inet ')[-1].split('/')[0]
    echo = subprocess.Popen(m.exec_b + [sys.executable, '-c', ECHO, str(count)],
                            stdout=subprocess.PIPE, text=True)
    try:
        echo.stdout.readline()
        r = subprocess.run(m.exec_a + [sys.executable, '-c', PROBE, b_address, str(count)],
                           capture_output=True, text=True, timeout=60)
        return float(r.stdout.strip()) if r.returncode == 0 else float('nan')
    finally:
        echo.kill()
        echo.wait()


def run_over(m: Machines, seconds: float, domain: int) -> dict:
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), FASTDDS_BUILTIN_TRANSPORTS='UDPv4')
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / 'lat'
        run = subprocess.Popen(
            m.exec_a + [str(BIN / 'crowdbridge'), 'run', '--pedestrians', '20',
                        '--per-process', '10', '--duration', str(seconds), '--seed', '4',
                        '--scene-rate', '0', '--discovery-range', 'subnet',
                        '--remote-hosts', '1', '--record', str(out), '--no-progress'],
            env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
            text=True)
        remote = None
        try:
            deadline = time.monotonic() + 120
            while time.monotonic() < deadline:
                line = run.stderr.readline()
                if 'pedestrian_node --ros-args' in line:
                    words = line.split()
                    at = words.index('pedestrian_node')
                    cmd = ['env', *words[:at], str(BIN / 'pedestrian_node'), *words[at + 1:]]
                    break
            else:
                raise RuntimeError('no remote host command printed')
            remote = subprocess.Popen(m.exec_b + cmd, env=env, stdin=subprocess.DEVNULL,
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            _, err = run.communicate(timeout=1200)
            if run.returncode != 0:
                raise RuntimeError(f'crowdbridge run exited {run.returncode}: {err[-1500:]}')
            summary = json.loads((out / 'run_summary.json').read_text())
        finally:
            for p in (run, remote):
                if p is not None and p.poll() is None:
                    p.kill()
                    p.wait()
    return summary


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--delays', default='0,1,2,5,10', help='one-way delays, ms')
    ap.add_argument('--seconds', type=float, default=20.0, help='simulated seconds per run')
    ap.add_argument('--relay', nargs=3, metavar=('TUN_A', 'TUN_B', 'DELAY_S'),
                    help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.relay:
        relay(args.relay[0], args.relay[1], float(args.relay[2]))
        return
    if os.geteuid() != 0 or not Path('/dev/net/tun').exists():
        sys.exit('bench/latency.py needs root and /dev/net/tun (network namespaces, TUN)')
    rows = []
    for i, d in enumerate(float(x) for x in args.delays.split(',')):
        m = Machines(d / 1000)
        try:
            rtt = echo_ms(m)
            s = run_over(m, args.seconds, 80 + i)
        finally:
            m.close()
        step_ms = 1000 * s['wall_seconds'] / s['steps']
        rows.append({'delay': d, 'rtt': rtt, 'rtf': s['real_time_factor'], 'step_ms': step_ms,
                     'lost': len(s['walkers_lost'])})
        print(f"one-way delay {d:4.1f} ms (UDP echo {rtt:5.2f} ms): {s['real_time_factor']:5.2f}x "
              f"real time, {step_ms:5.2f} ms a 10 ms step, {rows[-1]['lost']} lost", flush=True)
    t0 = rows[0]['step_ms'] if rows and rows[0]['delay'] == 0 else None
    lines = [
        '## Latency between machines (`bench/latency.py`)', '',
        f'`bench/latency.py`, {datetime.date.today()}, {platform.node()}, {os.cpu_count()} '
        f'cores. Two network namespaces joined by a user-space relay that delays every IP '
        f'packet by a fixed one-way delay (TUN devices; `tc netem` is not in these kernels); '
        f'20 oscillator walkers, one host on each side, {args.seconds:g} simulated s, '
        'h = 10 ms, DDS over UDP. Each step waits for the remote host: the bound is '
        'RTF <= h / (t0 + 2 d), t0 the step without delay.', '',
        '| one-way delay ms | UDP round trip ms | real-time factor | wall ms per step '
        '| bound h / (t0 + 2d) | lost |',
        '|---|---|---|---|---|---|']
    for r in rows:
        bound = f"{10.0 / (t0 + 2 * r['delay']):.2f}" if t0 else ''
        lines.append(f"| {r['delay']:g} | {r['rtt']:.2f} | {r['rtf']:.2f} | "
                     f"{r['step_ms']:.2f} | {bound} | {r['lost']} |")
    path = write_section('latency', '\n'.join(lines) + '\n')
    print(f'written: {path}')


if __name__ == '__main__':
    main()
