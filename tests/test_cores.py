"""The coupling step's two cores without ROS: DeckMaster (bridge) and CrowdHost (a host)."""

import math

import numpy as np
import pytest

from bridge_node.deck import DeckIntegrator, DeckParameters
from bridge_node.master import DeckMaster, roster_from
from crowdbridge_protocol import topics
from crowdbridge_protocol.deck_motion import DeckSample
from pedestrian_node.crowd_host import CrowdHost
from pedestrian_node.models import OscillatorCrowd

H_NS = 10_000_000


def master(names=('a', 'b', 'c'), joins=None, leaves=None, steps=100, y0=0.01):
    joins = joins or [0.0] * len(names)
    leaves = leaves or [topics.STAYS] * len(names)
    return DeckMaster(DeckParameters(), H_NS, steps, roster_from(names, joins, leaves), y0)


def test_the_deck_is_advanced_exactly_under_the_summed_force_whatever_the_reply_order():
    forces = {'a': (3.0, 1.0), 'b': (-7.5, 0.25), 'c': (100.0, -2.0)}
    finals = []
    for order in (('a', 'b', 'c'), ('c', 'a', 'b'), ('b', 'c', 'a')):
        m = master()
        for _ in range(50):
            deck, _ = m.begin_step()
            for n in order:
                cont, imp = forces[n]
                done = m.answer(m.roster.slots([n]), deck.t_ns, [cont], [imp])
            assert done
            m.complete_step()
        finals.append((m.y, m.v, m.a))
    assert finals[0] == finals[1] == finals[2]
    # the same as the integrator alone under the constant total force
    integ = DeckIntegrator(DeckParameters(), H_NS * 1e-9)
    y, v = 0.01, 0.0
    cont = sum(f[0] for f in forces.values())
    total = sum(f[0] + f[1] for f in forces.values())
    for _ in range(50):
        y, v = integ.advance(y, v, total)
    assert (y, v) == pytest.approx(finals[0][:2], rel=1e-14)
    assert finals[0][2] == pytest.approx(integ.acceleration(y, v, cont), rel=1e-12)


def test_a_step_completes_only_when_every_active_walker_answered_once():
    m = master()
    deck, events = m.begin_step()
    assert [e.kind for e in events] == ['joined'] * 3
    assert not m.answer(m.roster.slots(['a']), deck.t_ns, [1.0], [0.0])
    assert not m.answer(m.roster.slots(['a']), deck.t_ns, [1.0], [0.0])   # twice: ignored
    assert not m.answer(m.roster.slots(['b']), deck.t_ns + H_NS, [1.0], [0.0])  # other step
    assert not m.answer(m.roster.slots(['zz', 'b']), deck.t_ns, [9.0, 1.0], [0.0, 0.0])
    lost = m.declare_lost(3.0)
    assert [(e.who, e.kind, e.values['timeout_s']) for e in lost] == [('/crowd/c', 'lost', '3.0')]
    assert m.complete and m.roster.lost_names == ['c']


def test_joins_leaves_and_the_end_of_the_run():
    m = master(joins=[0.0, 0.02, 0.0], leaves=[topics.STAYS, topics.STAYS, 0.03], steps=5)
    kinds = []
    while not m.done:
        deck, events = m.begin_step()
        kinds.append(sorted((e.who, e.kind) for e in events))
        active = [n for n in 'abc' if m.roster.active[m.roster.index[n]]]
        m.answer(m.roster.slots(active), deck.t_ns, [0.0] * len(active), [0.0] * len(active))
        m.complete_step()
    assert kinds == [[('/crowd/a', 'joined'), ('/crowd/c', 'joined')], [],
                     [('/crowd/b', 'joined')], [('/crowd/c', 'left')], []]
    assert m.step == 5 and m.summary()['stopped_early'] is False


def oscillators(n, initial_phase=0.0):
    values = {'mass': np.full(n, 70.0), 'lateral_frequency': np.full(n, 6.0),
              'initial_phase': np.full(n, initial_phase), 'force_amplitude': np.full(n, 30.0),
              'coupling': np.full(n, 16.0), 'phase_lag': np.full(n, math.pi / 2)}
    return OscillatorCrowd(values, 6.47)


def test_the_crowd_host_answers_for_the_walkers_on_the_deck_and_keeps_its_name_list():
    host = CrowdHost(['p0', 'p1', 'p2'], oscillators(3), [0.0, 0.0, 0.02],
                     [math.inf, 0.04, math.inf], H_NS)
    replies = [host.step(DeckSample(k * H_NS, 0.01, 0.0, 0.0)) for k in range(6)]
    assert [r.names for r in replies] == [['p0', 'p1']] * 2 + [['p0', 'p1', 'p2']] * 2 \
        + [['p0', 'p2']] * 2
    assert [r.names_changed for r in replies] == [True, False, True, False, True, False]
    assert replies[1].names is replies[0].names
    assert all(r.continuous.shape == r.impulsive.shape == r.phase.shape == (len(r.names),)
               for r in replies)
    assert host.step(DeckSample(5 * H_NS, 0.01, 0.0, 0.0)) is None      # already answered
    assert host.step(DeckSample(7 * H_NS, 0.01, 0.0, 0.0)) is not None  # a step skipped
    assert host.irregular_steps == 1


def test_a_host_with_nobody_on_the_deck_sends_nothing():
    host = CrowdHost(['p0'], oscillators(1), [1.0], [math.inf], H_NS)
    assert host.step(DeckSample(0, 0.0, 0.0, 0.0)) is None
    assert host.step(DeckSample(100 * H_NS, 0.0, 0.0, 0.0)).names == ['p0']
