"""The lockstep roster: who must answer, and a sum that ignores arrival order."""

import numpy as np
import pytest

from bridge_node.lockstep import Roster

NEVER = 2 ** 62


def roster():
    return Roster(['a', 'b', 'c', 'd'], [0, 0, 100, 0], [NEVER, NEVER, NEVER, 200])


def test_joins_and_leaves_follow_the_schedule():
    r = roster()
    out = r.begin_step(0, 0)
    assert sorted(out.joined) == ['a', 'b', 'd'] and r.pending == 3
    out = r.begin_step(1, 100)
    assert out.joined == ['c'] and r.pending == 4
    out = r.begin_step(2, 200)
    assert out.left == ['d'] and r.pending == 3


def test_a_step_completes_only_when_every_active_walker_answered():
    r = roster()
    r.begin_step(0, 0)
    assert r.answer(r.slots(['a', 'b']), 0, [1.0, 2.0], [0.0, 0.5]) == 2
    assert not r.complete and r.missing() == ['d']
    assert r.answer(r.slots(['a']), 0, [9.0], [0.0]) == 0      # a second answer is ignored
    assert r.answer(r.slots(['d']), 10, [1.0], [0.0]) == 0     # wrong step time
    assert r.answer(r.slots(['zz']), 0, [1.0], [0.0]) == 0     # not in the roster
    assert r.answer(r.slots(['c']), 0, [1.0], [0.0]) == 0      # not yet on the deck
    r.answer(r.slots(['d']), 0, [4.0], [0.0])
    assert r.complete
    assert r.forces() == (7.0, 7.5)


def test_lost_walkers_are_dropped_and_stay_lost():
    r = roster()
    r.begin_step(0, 0)
    r.answer(r.slots(['a', 'b']), 0, [1.0, 1.0], [0.0, 0.0])
    r.declare_lost(r.missing())
    assert r.complete and r.lost_names == ['d']
    r.begin_step(1, 100)
    assert 'd' not in r.missing() and r.pending == 3


def test_sum_does_not_depend_on_arrival_order_or_batching():
    rng = np.random.default_rng(3)
    names = [f'w{i}' for i in range(500)]
    forces = rng.normal(0, 30, 500) * 10.0 ** rng.integers(-8, 8, 500)
    totals = set()
    for trial in range(6):
        r = Roster(names, [0] * 500, [NEVER] * 500)
        r.begin_step(0, 0)
        order = rng.permutation(500)
        for chunk in np.array_split(order, trial + 1):
            r.answer(r.slots([names[i] for i in chunk]), 0, forces[chunk], np.zeros(chunk.size))
        assert r.complete
        totals.add(r.forces())
    assert len(totals) == 1


def test_duplicate_names_are_refused():
    with pytest.raises(ValueError):
        Roster(['a', 'a'], [0, 0], [1, 1])


def test_steps_between_schedule_changes_keep_the_crowd_and_its_zeros():
    """Between joins and leaves begin_step skips its update: the outcome must not show it."""
    r = Roster(['a', 'b', 'c'], [0, 0, 0], [NEVER, 250, NEVER])
    expected_pending = {0: 3, 1: 3, 2: 3, 3: 2, 4: 1, 5: 1}
    for k in range(6):
        out = r.begin_step(k, 100 * k)
        assert out.left == (['b'] if k == 3 else [])
        if k == 3:
            r.answer(r.slots(['a']), 300, [1.0], [0.0])
            r.declare_lost(['c'])                  # lost mid-step, then stable steps follow
            assert r.complete
            continue
        assert r.pending == expected_pending[k], k
        answering = [n for n in ('a', 'b', 'c') if n not in r.lost_names and
                     not (n == 'b' and k >= 3)]
        r.answer(r.slots(answering), 100 * k, [float(k + 1)] * len(answering),
                 [0.0] * len(answering))
        assert r.complete
        # the departed and the lost add nothing, even though their slots were not reset
        assert r.forces()[0] == pytest.approx((k + 1) * len(answering))
