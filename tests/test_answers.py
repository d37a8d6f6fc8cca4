"""Trust on the wire: the bridge validates every answer; a bad or foreign one cannot break a run."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import crowdbridge_cmd, processes_in_domain, run_crowdbridge, write_scenario

from bridge_node import answers
from bridge_node.deck import DeckParameters
from bridge_node.master import DeckMaster, roster_from, rules_from
from crowdbridge_protocol import topics
from crowdbridge_protocol.codec import read_deck

WALKER = Path(__file__).parent / 'nodes' / 'foreign_walker.py'
H_NS = 10_000_000


def master(n=3, foreign=('ped_0002',), **params):
    names = [f'ped_{i:04d}' for i in range(n)]
    roster = roster_from(names, [0.0] * n, [-1.0] * n)
    rules = rules_from({'foreign_walkers': list(foreign), 'walker_masses': [70.0] * n,
                        **params}, roster, 0.01)
    return DeckMaster(DeckParameters(), H_NS, 1000, roster, rules=rules)


def step(m, host_forces, foreign=None, k=None):
    """One step: the hosts' batch for ped_0000.., then the foreign walker's answer."""
    m.begin_step()
    t = m.t_ns if k is None else k
    events = m.answer_batch(np.arange(len(host_forces)), t, host_forces,
                            np.zeros(len(host_forces)))
    if foreign is not None:
        events += m.answer_single('ped_0002', t, foreign, 0.0)
    complete = m.complete
    m.complete_step()
    return events, complete


@pytest.mark.parametrize('bad, reason', [(float('nan'), answers.NOT_FINITE),
                                         (float('inf'), answers.NOT_FINITE),
                                         (1e12, answers.MOMENTUM)])
def test_a_bad_answer_rejects_its_walker_and_the_run_goes_on_as_with_zero(bad, reason):
    a, b = master(), master()
    for k in range(60):
        fa = 5.0 if k < 20 else (bad if k == 20 else 123.0)     # then anything: not used
        ea, complete = step(a, [3.0, -2.0], fa)
        step(b, [3.0, -2.0], 5.0 if k < 20 else 0.0)
        assert complete
        if k == 20:
            assert [(e.who, e.kind, e.values['reason']) for e in ea] == \
                [('/crowd/ped_0002', topics.EVENT_REJECTED, reason)]
            assert ea[0].values['continuous_n'] == repr(bad)
        else:
            assert ea == []
    assert (a.y, a.v) == (b.y, b.v) and np.isfinite(a.y)
    assert a.summary()['walkers_rejected'] == ['ped_0002']


@pytest.mark.parametrize('late', [False, True])
def test_a_second_answer_rejects_the_walker_from_the_next_step_whenever_it_comes(late):
    """In the step it answered (before the hosts) or just after it: the same run."""
    a, b = master(), master()
    for k in range(30):
        step(b, [1.0, 1.0], 7.0 if k <= 10 else 0.0)
        a.begin_step()
        if late and k == 11:                   # the second answer for step 10, arriving now
            events = a.answer_single('ped_0002', 10 * H_NS, 8.0, 0.0)
            assert events[0].values['reason'] == answers.TWICE
        a.answer_single('ped_0002', a.t_ns, 7.0, 0.0)
        if not late and k == 10:
            events = a.answer_single('ped_0002', a.t_ns, 8.0, 0.0)
            assert events[0].values['reason'] == answers.TWICE
        assert a.answer_single('ped_0002', a.t_ns, 7.0, 0.0) == []      # a copy: ignored
        a.answer_batch(np.arange(2), a.t_ns, [1.0, 1.0], [0.0, 0.0])
        assert a.complete
        a.complete_step()
    assert (a.y, a.v) == (b.y, b.v)
    assert a.summary()['walkers_rejected'] == ['ped_0002']


def test_answers_for_another_step_or_on_the_wrong_channel_are_ignored_and_counted():
    a, b = master(), master()
    for k in range(20):
        a.begin_step()
        if k > 1:
            assert a.answer_single('ped_0002', a.t_ns - 2 * H_NS, 50.0, 0.0) == []   # stale
        first = a.answer_single('ped_0000', a.t_ns, 1000.0, 0.0)    # a host walker, alone
        assert [e.values['reason'] for e in first] == \
            ([answers.HOST_WALKER_ALONE] if k == 0 else [])         # evented once
        a.answer_batch(np.array([0, 1, 2]), a.t_ns, [1.0, 1.0, 900.0], [0.0] * 3)
        a.answer_single('ped_0002', a.t_ns, 2.0, 0.0)
        a.complete_step()
        step(b, [1.0, 1.0], 2.0)
    assert (a.y, a.v) == (b.y, b.v)
    assert a.ignored == {answers.STALE: 18, answers.HOST_WALKER_ALONE: 20,
                         answers.FOREIGN_IN_BATCH: 20}
    assert a.summary()['walkers_rejected'] == []


def test_the_momentum_bound_is_the_walkers_weight_over_the_step_and_a_speed_change():
    m = master()
    bound = 70.0 * (9.81 * 0.01 + 3.0)
    assert m.rules.bound[0] == pytest.approx(bound)
    assert m.rules.bound[2] == pytest.approx(150.0 * (9.81 * 0.01 + 3.0))    # foreign: 150 kg
    m.begin_step()
    ok = m.answer_batch(np.array([0, 1]), 0, [0.99 * bound / 0.01, 0.0], [0.0, 1.01 * bound /
                                                                          0.01])
    assert [e.who for e in ok] == ['/crowd/ped_0001']


def test_a_batch_is_taken_whole_only_when_no_answer_breaks_a_rule():
    """``admits_batch``, the critical path's one-pass check, against the rules answer by answer."""
    rng = np.random.default_rng(7)
    n = 12
    rules = answers.AnswerRules.of(np.full(n, 70.0), np.arange(n) == 5, 0.01, 3.0)
    unbounded = answers.AnswerRules.of(np.full(n, 70.0), np.zeros(n, dtype=bool), 0.01, 1e308)
    specials = [np.nan, np.inf, -np.inf, 1e12, 1e308, -1e308, 0.0]
    taken = 0
    for trial in range(400):
        slots = rng.choice([k for k in range(n) if k != 5], size=6, replace=False)
        if trial % 7 == 0:
            slots[rng.integers(6)] = rng.choice([-1, 5])   # unknown, or the foreign walker
        c, i = rng.normal(0, 300, 6), rng.normal(0, 300, 6)
        if trial % 3 == 0:
            (c if trial % 2 else i)[rng.integers(6)] = rng.choice(specials)
        for r in (rules, unbounded):
            whole = r.admits_batch(slots, c, i, 0.01)
            known = (slots >= 0).all() and not r.foreign[slots[slots >= 0]].any()
            clean = known and all(b is None for b in r.broken(slots, c, i, 0.01))
            if whole:
                assert clean
            elif known and np.isfinite(c + i).all():
                assert not clean                 # only an overflow may go the long way
            taken += whole
    assert taken > 300                           # the common batch goes the short way


def test_the_deck_never_becomes_non_finite():
    m = master(max_lateral_speed_change=1e308)      # the bound switched off
    for _ in range(3):
        step(m, [1e308, 1e308], 1e308)
        if m.done:
            break
    assert m.done and m.failure and 'non-finite' in m.failure
    assert np.isfinite([m.y, m.v, m.a]).all()
    assert m.summary()['failure'] == m.failure


# -- over DDS ---------------------------------------------------------------------------
def foreign_run(tmp_path, name, *walker_args, foreign='ped_0002', pedestrians=3):
    """A run of ``pedestrians`` walkers, ``foreign`` answered by tests/nodes/foreign_walker.py."""
    out = tmp_path / name
    walker = subprocess.Popen([sys.executable, str(WALKER), foreign, *map(str, walker_args)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        r = run_crowdbridge('run', '--pedestrians', pedestrians, '--foreign-walkers', foreign,
                            '--duration', 2, '--seed', 4, '--record', out, '--no-progress')
        walker.wait(timeout=60)
    finally:
        walker.kill()
    return r, out


def deck(out):
    from test_ros_integration import deck_payloads
    return [read_deck(p) for p in deck_payloads(out)]


def events(out, kind):
    from rosbags.highlevel import AnyReader
    found = []
    with AnyReader([out]) as reader:
        conns = [c for c in reader.connections if c.topic == '/crowd/events']
        for conn, _, raw in reader.messages(connections=conns):
            for s in reader.deserialize(raw, conn.msgtype).status:
                if s.message == kind:
                    found.append((s.name, {kv.key: kv.value for kv in s.values}))
    return found


def test_bad_foreign_walkers_are_rejected_over_dds(domain, tmp_path):
    references = {}
    for k in (30, 31):        # a bad answer at step 30: 0 N from 30; a second one: from 31
        base, base_out = foreign_run(tmp_path, f'zero{k}', 5.0, '--zero-from', k)
        assert base.returncode == 0, base.stderr
        references[k] = deck(base_out)
        assert len(references[k]) == 200
    assert references[30] != references[31]
    for name, args, reason, k in (
            ('nan', ('--bad', 'nan', '--at', 30), answers.NOT_FINITE, 30),
            ('inf', ('--bad', 'inf', '--at', 30), answers.NOT_FINITE, 30),
            ('huge', ('--bad', '1e12', '--at', 30), answers.MOMENTUM, 30),
            ('twice', ('--twice-at', 30), answers.TWICE, 31)):
        r, out = foreign_run(tmp_path, name, 5.0, *args)
        assert r.returncode == 5, (name, r.stderr)
        assert 'walkers rejected (their answers broke a rule; 0 N from then on): ped_0002' \
            in r.stdout
        assert deck(out) == references[k], name
        rejected = events(out, 'rejected')
        assert [(who, v['reason']) for who, v in rejected] == \
            [('/crowd/ped_0002', reason)], name
        summary = json.loads((out / 'run_summary.json').read_text())
        assert summary['walkers_rejected'] == ['ped_0002']
        reported = json.loads(run_crowdbridge('report', out, '--json').stdout)
        assert reported['walkers_rejected'] == 1 and reported['rejected'] == {'ped_0002': reason}
    assert processes_in_domain(domain) == []


def test_stale_answers_are_ignored_and_counted_not_held_against_the_walker(domain, tmp_path):
    clean, clean_out = foreign_run(tmp_path, 'clean', 5.0)
    stale, stale_out = foreign_run(tmp_path, 'stale', 5.0, '--stale')
    assert clean.returncode == 0 and stale.returncode == 0, stale.stderr
    assert deck(stale_out) == deck(clean_out)
    summary = json.loads((stale_out / 'run_summary.json').read_text())
    assert summary['answers_ignored'] == {answers.REPEAT: 199}
    assert summary['walkers_rejected'] == []


def test_an_answer_under_a_host_walkers_name_is_ignored_and_evented(domain, tmp_path):
    """1000 N under ped_0001 (a host's walker), from a publisher that is not its host."""
    clean, clean_out = foreign_run(tmp_path, 'clean', 0.0)
    forged, forged_out = foreign_run(tmp_path, 'forged', 0.0, '--as', 'ped_0001:1000')
    assert clean.returncode == 0 and forged.returncode == 0, forged.stderr
    assert deck(forged_out) == deck(clean_out)
    assert [(who, v['reason']) for who, v in events(forged_out, 'ignored')] == \
        [('/crowd/ped_0001', answers.HOST_WALKER_ALONE)]
    summary = json.loads((forged_out / 'run_summary.json').read_text())
    assert summary['answers_ignored'] == {answers.HOST_WALKER_ALONE: 200}


def test_a_foreign_walker_with_the_old_volatile_qos_is_told_at_once(domain, tmp_path):
    sc = write_scenario(tmp_path / 's.yaml',
                        '/bridge: {ros__parameters: {discovery_timeout: 8.0}}\n')
    walker = subprocess.Popen([sys.executable, str(WALKER), 'ped_0000', '1', '--volatile'],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        r = subprocess.run(crowdbridge_cmd('run', '--scenario', sc, '--pedestrians', 2,
                                           '--foreign-walkers', 'ped_0000', '--duration', 1,
                                           '--record', tmp_path / 'r', '--no-progress'),
                           capture_output=True, text=True, timeout=120)
    finally:
        walker.kill()
        walker.wait()
    assert r.returncode == 3
    line = next(ln for ln in r.stderr.splitlines() if 'incompatible QoS' in ln)
    assert '/crowd/foot_force' in line and 'DURABILITY' in line
    assert 'msgs_doc requires reliable, keep_last, depth 5000, transient_local' in line
    assert 'foreign walkers 0 of 1 (ped_0000) on /crowd/foot_force' in r.stderr
    assert processes_in_domain(domain) == []


def test_a_deck_that_would_become_non_finite_stops_the_run_with_its_recording(domain, tmp_path):
    """Bound off, a deck of 1 g: 1e308 N overflows it; exit 3, recorded up to there."""
    sc = write_scenario(tmp_path / 's.yaml',
                        '/bridge: {ros__parameters: {max_lateral_speed_change: 1.0e308, '
                        'mass: 1.0e-3, damping: 0.0, stiffness: 1.0}}\n')   # a feather
    out = tmp_path / 'r'
    walker = subprocess.Popen([sys.executable, str(WALKER), 'ped_0002', '5', '--bad', '1e308',
                               '--at', '40'], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        r = run_crowdbridge('run', '--scenario', sc, '--pedestrians', 3, '--foreign-walkers',
                            'ped_0002', '--duration', 2, '--record', out, '--no-progress')
    finally:
        walker.kill()
        walker.wait()
    assert r.returncode == 3, r.stderr
    assert 'the deck would become non-finite in step 40' in r.stderr
    states = deck(out)
    assert len(states) == 41 and all(np.isfinite(s[1:]).all() for s in states)
    assert [v['message'][:40] for _, v in events(out, 'deck_failed')] == \
        ['the deck would become non-finite in step']
