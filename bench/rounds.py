"""Rotated rounds: the same runs in turn, the order rotated, for a machine whose speed drifts.

This machine's speed drifts by up to 2x within minutes, so benches that
compare ways of running (``against_reference``, ``recorder_bursts``) run each
way once a round, rotate the order from round to round, and compare ways
within a round.
"""

import argparse


def add_arguments(ap: argparse.ArgumentParser) -> None:
    """``--rounds`` and ``--seconds`` (simulated seconds a run)."""
    ap.add_argument('--rounds', type=int, default=5)
    ap.add_argument('--seconds', type=float, default=20.0, help='simulated seconds per run')


def check_arguments(ap: argparse.ArgumentParser, args) -> None:
    """Exit 2 with one message for fewer than one round or a run of no time."""
    if args.rounds < 1:
        ap.error(f'--rounds must be at least 1, got {args.rounds}')
    if not args.seconds > 0:
        ap.error(f'--seconds must be > 0, got {args.seconds:g}')


def run_rounds(ways: list, rounds: int) -> dict:
    """``ways`` (name, run) in turn for ``rounds`` rounds: each name's results, round by round.

    Round k starts with way ``k mod len(ways)``; each round is printed as it ends.
    """
    results = {name: [] for name, _ in ways}
    for k in range(rounds):
        for name, go in ways[k % len(ways):] + ways[:k % len(ways)]:
            results[name].append(go())
        print(f'round {k + 1}/{rounds}: ' + ', '.join(
            f'{name} {results[name][-1]:.2f}x' for name, _ in ways), flush=True)
    return results
