"""The ``crowdbridge`` command: run, sweep and report co-simulations.

    crowdbridge run    [--scenario FILE] [--pedestrians N] [--per-process K] ...
    crowdbridge report DIR [--out DIR] [--json]
    crowdbridge sweep  --pedestrians 50,100,... [--out DIR] ...
    crowdbridge optimize planar|treadmill|bridge [--speed V] ... [--save FILE] [--json]
    crowdbridge figure 2a|3ab|3cd|s4|s6 [--out DIR]
    crowdbridge characterise --frequencies F1,... --amplitudes A1,... [--balance LAW] [--json]

Exit codes: 0 success, 1 the optimizer found no optimal gait (or a bug: an
unexpected exception, shown with its traceback), 2 bad input (one message),
3 a node failed, 4 walkers were lost (the run finished without them),
130 interrupted (the recording is valid).
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import sys
from pathlib import Path

from crowdbridge_protocol import topics
from crowdbridge_protocol.parameters import ParameterError
from pedestrian_node.gait.compiled_code import kernels_setting
from pedestrian_node.gait.errors import GaitError, GaitFileError

from . import characterise_cli, optimize_cli
from . import scenario as scenario_mod
from .launcher import EXIT_BAD_INPUT, EXIT_OK, Run
from .report import ReportError

#: what a user's input can get wrong: one message and exit 2.  Anything else is
#: a bug and keeps its traceback.
BAD_INPUT = (ParameterError, ReportError, GaitError, GaitFileError)

SCENARIOS = scenario_mod.SCENARIOS


def _whole_number(text):
    """An integer argument; its range is the scenario's to check (one message, exit 2)."""
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'not a whole number: {text!r}') from None


def _float(text):
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'not a number: {text!r}') from None


def _treadmill(text):
    try:
        amplitude, frequency = (float(x) for x in text.split(','))
    except ValueError:
        raise argparse.ArgumentTypeError(f'takes AMPLITUDE_M,FREQUENCY_HZ, got {text!r}') \
            from None
    return amplitude, frequency


def _port(text):
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'not a port number: {text!r}') from None
    if not 1 <= value <= 65535:
        raise argparse.ArgumentTypeError(f'a port is 1..65535, got {value}')
    return value


def _names(text):
    names = [n.strip() for n in text.split(',') if n.strip()]
    if not names:
        raise argparse.ArgumentTypeError('give walker names, e.g. ped_0000,ped_0001')
    return tuple(names)


def _add_run_options(p, sweep=False):
    p.add_argument('--scenario', type=Path, help='ROS 2 parameter YAML (see scenarios/)')
    if not sweep:
        p.add_argument('--pedestrians', type=_whole_number, help='crowd size N (walker nodes)')
    p.add_argument('--per-process', type=_whole_number,
                   help='walker nodes per host process K (default from the scenario: 1000)')
    p.add_argument('--duration', type=_float, help='simulated seconds')
    p.add_argument('--seed', type=_whole_number, help='random seed of the crowd')
    p.add_argument('--model', help='walker model: oscillator (Strogatz), pendulum '
                                   "(Macdonald's balancing walker) or biped (energy-optimal "
                                   'inverted-pendulum walkers)')
    p.add_argument('--allow-density', action='store_true',
                   help='run a crowd denser than people can walk in (over 1.5 people per '
                        'm^2 on a deck with a length and width)')
    p.add_argument('--gait', help='biped: the gait to walk (a library name, e.g. planar, '
                                  'bridge_n1000_d0.4, or a gait file)')
    p.add_argument('--gait-mode', choices=['replay', 'synchronised', 'reoptimise'],
                   help='biped: replay from each walker\'s own phase, all in step at '
                        'the gait\'s phase with the deck in the gait\'s state, or '
                        're-optimise: each walker its own optimum for the deck motion it '
                        'feels (the gait atlas)')
    p.add_argument('--balance', help='biped: the balance law of every walker: deck (the '
                                     "gait's feedback with a feed-forward on the sway), body "
                                     "or hof (Hof's constant margin)")
    p.add_argument('--push-off', choices=['feedback', 'planned'],
                   help="biped walkers on hof's laws: the push-off planned one step ahead "
                        "(the default) or the gait's feedback's")
    p.add_argument('--damping-scale', type=_float, help='multiplies the deck\'s damping')
    p.add_argument('--stiffness-scale', type=_float, help='multiplies the deck\'s stiffness')
    if not sweep:
        p.add_argument('--remote-hosts', type=_whole_number, default=0, metavar='K',
                       help='run the last K host processes on other machines: crowdbridge '
                            'prints the command for each and waits for them (needs '
                            '--discovery-range subnet)')
        p.add_argument('--live', type=_port, nargs='?', const=8765, metavar='PORT',
                       help='serve the run to the Foxglove app while it runs (WebSocket on '
                            'localhost, default port 8765)')
    p.add_argument('--record-every', type=_whole_number, metavar='K',
                   help='record the foot-force batches of every K-th step only (long runs; '
                        'the deck, strides and events stay complete)')
    p.add_argument('--compression', choices=['zstd', 'none'],
                   help='chunk compression of the recording (default zstd)')
    p.add_argument('--max-bag-size', type=_whole_number, metavar='BYTES',
                   help='split the recording into files of this size (<dir>_0.mcap, '
                        '<dir>_1.mcap, ...; as ros2 bag record)')
    p.add_argument('--max-bag-duration', type=_float, metavar='S',
                   help='split the recording into files of this many simulated seconds')
    p.add_argument('--scene-rate', type=_float, metavar='HZ',
                   help='simulated rate of the 3D scene on /crowd/scene (default 20; 0: off, '
                        'as for benchmarks)')
    p.add_argument('--treadmill', type=_treadmill, metavar='A_M,F_HZ',
                   help='the deck follows A sin(2 pi F t) exactly (amplitude m, frequency '
                        'Hz), a shaking treadmill; 0,1 holds it still')
    p.add_argument('--domain-id', type=_whole_number,
                   help='ROS_DOMAIN_ID of the run (default: the environment\'s, else 0)')
    p.add_argument('--discovery-range', choices=['localhost', 'subnet'], default=None,
                   help='DDS discovery: localhost (default) or the subnet, for walkers on '
                        'other machines')
    p.add_argument('--discovery', choices=['simple', 'server'], default='simple',
                   help='DDS discovery protocol: simple (every process finds every other, '
                        'the default) or server (a Fast DDS discovery server, '
                        'fast-discovery-server, started and stopped with the run)')
    if not sweep:
        p.add_argument('--secure', type=Path, metavar='DIR',
                       help='every process over TCP with TLS only, verified against the run\'s '
                            'own authority (a keystore made by crowdbridge keystore DIR): '
                            'strangers on the network neither read nor answer')
        p.add_argument('--secure-address', default='127.0.0.1', metavar='ADDR',
                       help='--secure: the address the run\'s processes listen on (default '
                            '127.0.0.1)')
        p.add_argument('--foreign-walkers', type=_names, metavar='NAME[,NAME...]',
                       help='walkers of the crowd answered by nodes of your own on '
                            '/crowd/foot_force (msgs_doc/), not by a host; the bridge waits '
                            'for them')
    p.add_argument('--no-progress', action='store_true', help='no progress bar')


def build_parser():
    parser = argparse.ArgumentParser(
        prog='crowdbridge', description='Co-simulate a swaying footbridge and its walkers.')
    sub = parser.add_subparsers(dest='command', required=True)

    run = sub.add_parser('run', help='one co-simulation run, recorded to MCAP')
    _add_run_options(run)
    run.add_argument('--record', type=Path,
                     help='recording directory (default runs/run_<date>_<time>)')
    run.add_argument('--bridge-only', action='store_true',
                     help='no walkers: the deck alone (free decay from initial_displacement)')

    rep = sub.add_parser('report', help='summarise and plot a recording')
    rep.add_argument('directory', type=Path)
    rep.add_argument('--scene', type=_float, metavar='T',
                     help='also draw the recorded 3D scene at simulated time T s '
                          '(scene_T.png)')
    rep.add_argument('--out', type=Path, help='where to write report.png and summary.json '
                                              '(default: the recording directory)')
    rep.add_argument('--json', action='store_true', help='print the summary as one JSON object')

    sw = sub.add_parser('sweep', help='one run per crowd size; amplitude vs N')
    sw.add_argument('--pedestrians', required=True,
                    help='comma-separated crowd sizes, e.g. 50,100,150,200')
    _add_run_options(sw, sweep=True)
    sw.add_argument('--out', type=Path, help='sweep directory (default runs/sweep_<date>_<time>)')

    ks = sub.add_parser('keystore', help="a run's certificate authority and one certificate "
                        'per process, for run --secure')
    ks.add_argument('directory', type=Path, help='where the keystore goes (a new directory)')
    ks.add_argument('--hosts', type=_whole_number, default=8,
                    help='certificates for host_000 ... (default 8)')
    ks.add_argument('--foreign-walkers', type=_names, metavar='NAME[,NAME...]', default=[],
                    help='a certificate for each walker of your own')
    ks.add_argument('--days', type=_float, default=1.0,
                    help='validity of every certificate (default 1 day)')
    chk = sub.add_parser('check', help="a footbridge against crowd-induced lateral sway, as "
                         "the design guides ask (HiVoSS traffic and comfort classes)")
    chk.add_argument('bridge', type=Path, help='a scenario with /bridge length, width and modes')
    chk.add_argument('--classes', help='traffic classes to run, comma-separated (default: '
                                       "the guide's five, TC1-TC5)")
    chk.add_argument('--seeds', type=_whole_number, default=3,
                     help='crowds drawn per class (seeds 1..K, default 3)')
    chk.add_argument('--duration', type=_float, default=120.0,
                     help='simulated seconds of each crowd (default 120)')
    chk.add_argument('--out', type=Path, help='directory for check.json, check.csv and a '
                                              'plot per mode (default check_<bridge>)')
    chk.add_argument('--json', action='store_true', help='print the report as one JSON object')
    optimize_cli.add_parsers(sub, _float)
    characterise_cli.add_parser(sub, _whole_number, _float)
    return parser


def _stamp():
    return datetime.datetime.now().strftime('%Y%m%d_%H%M%S')


def load_scenario(args, pedestrians=None):
    # without a scenario: the model's own (scenarios/<model>.yaml), else the oscillators'
    own = SCENARIOS / f'{args.model}.yaml' if args.model else None
    default = own if own is not None and own.exists() else SCENARIOS / 'default.yaml'
    base = scenario_mod.load(args.scenario or default)
    deck = {k: v for k, v in (('damping_scale', args.damping_scale),
                              ('stiffness_scale', args.stiffness_scale)) if v is not None}
    if getattr(args, 'scene_rate', None) is not None:
        deck['scene_rate'] = args.scene_rate
    if args.treadmill is not None:
        deck.update(motion='sine', motion_amplitude=args.treadmill[0],
                    motion_frequency=args.treadmill[1])
    walkers = {k: v for k, v in (('gait', args.gait), ('gait_mode', args.gait_mode),
                                 ('balance', getattr(args, 'balance', None)),
                                 ('push_off', getattr(args, 'push_off', None)))
               if v is not None}
    return base.with_overrides(
        record_every=getattr(args, 'record_every', None),
        record_compression=getattr(args, 'compression', None),
        max_bag_size=getattr(args, 'max_bag_size', None),
        max_bag_duration=getattr(args, 'max_bag_duration', None),
        pedestrians=pedestrians, per_process=args.per_process, duration=args.duration,
        seed=args.seed, model=args.model, deck=deck, walkers=walkers,
        foreign_walkers=getattr(args, 'foreign_walkers', None),
        allow_density=True if getattr(args, 'allow_density', False) else None)


def _domain_id(args):
    if args.domain_id is not None:
        if not 0 <= args.domain_id <= 101:
            raise scenario_mod.ScenarioError(f'--domain-id must be 0..101, got {args.domain_id}')
        return args.domain_id
    return int(os.environ.get('ROS_DOMAIN_ID', '0') or 0)


def cmd_run(args) -> int:
    if args.bridge_only:
        s = load_scenario(args, pedestrians=args.pedestrians or 1)
    else:
        s = load_scenario(args, pedestrians=args.pedestrians)
    record = args.record or Path('runs') / f'run_{_stamp()}'
    for line in s.warnings():
        print(f'crowdbridge run: warning: {line}', file=sys.stderr)
    if args.secure is not None and (args.discovery_range is not None
                                    or args.discovery != 'simple'):
        raise scenario_mod.ScenarioError(
            '--secure runs every process over TLS with discovery through the bridge: it takes '
            'no --discovery-range or --discovery server (they would route around it)')
    discovery_range = args.discovery_range or 'localhost'
    if args.remote_hosts:
        if args.remote_hosts < 0:
            raise scenario_mod.ScenarioError(f'--remote-hosts must be >= 0, got '
                                             f'{args.remote_hosts}')
        if discovery_range != 'subnet' and args.secure is None:
            raise scenario_mod.ScenarioError('--remote-hosts needs --discovery-range subnet '
                                             '(localhost discovery stays on this machine)')
        if args.remote_hosts > s.hosts:
            raise scenario_mod.ScenarioError(
                f'--remote-hosts {args.remote_hosts}, but the run has {s.hosts} host '
                f'process(es) ({s.pedestrians} walkers, {s.per_process} per process)')
    result = Run(s, record, domain_id=_domain_id(args), discovery_range=discovery_range,
                 discovery=args.discovery,
                 bridge_only=args.bridge_only, progress=not args.no_progress,
                 live_port=args.live, remote_hosts=args.remote_hosts, secure=args.secure,
                 secure_address=args.secure_address).execute()
    for m in result.messages:
        print(f'crowdbridge: {m}', file=sys.stderr)
    if result.exit_code == EXIT_BAD_INPUT:
        return result.exit_code
    sm = result.summary
    if sm:
        lost = sm.get('walkers_lost') or []
        print(f"run: {sm['steps']} steps, {sm['simulated_seconds']:.2f} sim s in "
              f"{sm['wall_seconds']:.2f} s ({sm.get('real_time_factor') or 0:.1f}x real time), "
              f"{sm['walkers']} walkers, {len(lost)} lost, "
              f"{len(sm.get('walkers_rejected') or [])} rejected, "
              f"{sm.get('walkers_fallen', 0)} fell, "
              f"deck peak {sm['deck_peak_m'] * 1e3:.2f} mm")
        if sm.get('deck_area_m2'):
            print(f"crowd: at most {sm['walkers_on_deck_peak']} on the deck at once, "
                  f"{sm['walkers_on_deck_peak'] / sm['deck_area_m2']:.2f} people per m^2 "
                  f"({sm['deck_area_m2']:g} m^2)")
        if sm.get('mode_peaks_m'):
            print('modes: ' + ', '.join(f'{f:.3f} Hz peak {p * 1e3:.2f} mm' for f, p in zip(
                sm['mode_frequencies_hz'], sm['mode_peaks_m'], strict=True)))
        if sm.get('startup_seconds') is not None:
            print(f"start-up: {sm['startup_seconds']:.1f} s to step 0 "
                  f"(discovery {sm.get('discovery_seconds', 0.0):.1f} s of it)")
        if lost:
            print(f"walkers lost: {', '.join(lost[:20])}{' ...' if len(lost) > 20 else ''}")
        rejected = sm.get('walkers_rejected') or []
        if rejected:
            print(f"walkers rejected (their answers broke a rule; 0 N from then on): "
                  f"{', '.join(rejected[:20])}{' ...' if len(rejected) > 20 else ''}")
        if sm.get('answers_ignored'):
            print('answers ignored: ' + ', '.join(f'{n} {why}' for why, n in
                                                  sm['answers_ignored'].items()))
    if result.record_dir is not None:
        print(f'recording: {result.record_dir}')
        print(f'           crowdbridge report {result.record_dir}')
    return result.exit_code


def cmd_report(args) -> int:
    from .report import load_run, plot, summarize, walker_table, write_csv  # lazy: per command
    run = load_run(args.directory)
    summary = summarize(run)
    out = args.out or args.directory
    out.mkdir(parents=True, exist_ok=True)
    (out / 'summary.json').write_text(json.dumps(summary, indent=2) + '\n')
    if run.strides or run.falls:
        write_csv(walker_table(run), out / 'walkers.csv')
    png = plot(run, out / 'report.png', title=f'{args.directory.name}: {run.walkers} walkers')
    if args.scene is not None:
        from .scene_view import render  # lazy: per command
        scene_png = render(args.directory, args.scene, out / f'scene_{args.scene:g}.png')
        print(f'{"scene":>30}: {scene_png}')
    if args.json:
        print(json.dumps(summary))
    else:
        for k, v in summary.items():
            if k not in ('lost', 'fall_reasons', 'rejected'):
                print(f'{k:>30}: {v:.6g}' if isinstance(v, float) else f'{k:>30}: {v}')
        print(f'{"plot":>30}: {png}')
    return EXIT_OK


def cmd_keystore(args) -> int:

    from . import secure  # lazy: per command
    if args.hosts < 0:
        raise ParameterError(f'--hosts must be >= 0, got {args.hosts}')
    names = list(secure.PROCESSES) + [topics.host_name(i) for i in range(args.hosts)] \
        + list(args.foreign_walkers)
    files = secure.make_keystore(args.directory, names, args.days)
    print(f'keystore: {args.directory}: the run\'s authority ca.pem and certificates for '
          f'{", ".join(names)} ({len(files)} files, valid {args.days:g} day(s)); keep ca.key '
          'away from the machines of the run')
    return EXIT_OK


def cmd_check(args) -> int:
    from . import check  # lazy: per command
    kw = {} if args.classes is None else {'classes': tuple(
        c.strip() for c in args.classes.split(',') if c.strip())}
    st = check.setup(args.bridge, seeds=tuple(range(1, args.seeds + 1)),
                     duration=args.duration, **kw)
    for line in st.base.warnings():
        print(f'crowdbridge check: warning: {line}', file=sys.stderr)
    result = check.run_check(st, progress=check.main_progress)
    out = args.out or Path(f'check_{args.bridge.stem}')
    out.mkdir(parents=True, exist_ok=True)
    (out / 'check.json').write_text(json.dumps(result, indent=2) + '\n')
    from .report import write_csv  # lazy: per command
    write_csv([{k: v for k, v in r.items() if k != 'critical_walkers_range'}
               for r in result['rows']], out / 'check.csv')
    plots = [check.plot(result, m, out / f'mode_{m}.png')
             for m in sorted({r['mode'] for r in result['rows']})]
    if args.json:
        print(json.dumps(result))
    else:
        print(check.table(result))
        print(f'report: {out / "check.json"}, {out / "check.csv"}; plots: '
              + ', '.join(str(p) for p in plots))
    return EXIT_OK


def cmd_sweep(args) -> int:
    from .sweep import parse_sizes, sweep  # lazy: per command
    sizes = parse_sizes(args.pedestrians)
    scenarios = [load_scenario(args, pedestrians=n) for n in sizes]
    out = args.out or Path('runs') / f'sweep_{_stamp()}'
    return sweep(scenarios, out, domain_id=_domain_id(args),
                 discovery_range=args.discovery_range or 'localhost', discovery=args.discovery,
                 progress=not args.no_progress)


def _check_environment() -> None:
    """The environment a run reads: nonsense in it is bad input like a bad flag."""
    try:
        kernels_setting()
    except ValueError as exc:
        raise ParameterError(str(exc)) from None


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    commands = {'run': cmd_run, 'report': cmd_report, 'sweep': cmd_sweep,
                'optimize': optimize_cli.cmd_optimize, 'figure': optimize_cli.cmd_figure,
                'characterise': characterise_cli.cmd_characterise, 'check': cmd_check,
                'keystore': cmd_keystore}
    try:
        _check_environment()
        return commands[args.command](args)
    except BAD_INPUT as exc:
        print(f'crowdbridge {args.command}: error: {exc}', file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        return 130


if __name__ == '__main__':
    sys.exit(main())

