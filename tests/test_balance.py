"""Balance laws and the walker as engineers measure it (damping and added mass on a sine deck).

In-process: BipedCrowds and CrowdHosts driven on a prescribed deck, and
``crowdbridge characterise`` as a user runs it.
"""

import json
import math

import numpy as np
import pytest
from conftest import run_crowdbridge, write_scenario

from bridge_node.deck import DeckParameters
from bridge_node.master import SineMotion
from crowdbridge_bringup import characterise as ch
from crowdbridge_protocol import topics
from pedestrian_node.crowd_host import CrowdHost
from pedestrian_node.gait.biped import VZ, ZP, ZPD, Z
from pedestrian_node.gait.errors import GaitError
from pedestrian_node.models import BipedCrowd, CrowdModel, CrowdReply, DeckSample
from pedestrian_node.models.biped import controller
from pedestrian_node.models.pendulum import PendulumCrowd, hof_response
from pedestrian_node.walker import balance, push_off

H_NS = 10_000_000
WIDTH = topics.STRIDE_FIELDS.index('step_width')


def bipeds(n, law, leg=0.95, sway=None, margin=0.0157, step_frequency=0.0, **table):
    """``n`` walkers of 70 kg on the planar gait; ``table``: other rows of the biped's table."""
    rng = np.random.default_rng(5)
    w = {'mass': np.full(n, 70.0), 'speed': np.zeros(n), 'leg_length': np.full(n, leg),
         'step_frequency': np.full(n, step_frequency),
         'initial_phase': rng.uniform(0, 2 * math.pi, n), 'first_side': ['left'] * n,
         'gait': ['planar'] * n, 'gait_mode': ['replay'] * n, 'balance': [law] * n,
         'margin': np.full(n, margin), 'join_time': np.zeros(n),
         'leave_time': np.full(n, np.inf), 'seed': np.zeros(n), **table}
    return BipedCrowd(w, 6.47, sway)


def forces_on(model, motion, steps=2000):
    """Each coupling step's forces of ``model``'s walkers on a prescribed deck (N)."""
    h, out = H_NS * 1e-9, []
    for k in range(steps):
        y, v, a = motion.state(k * h)
        reply = model.step(DeckSample(k * H_NS, y, v, a), h, np.ones(model.count, dtype=bool))
        out.append(reply.continuous + reply.impulsive)
    return np.array(out)


def host(model):
    n = model.count
    return CrowdHost([topics.walker_name(i) for i in range(n)], model, np.zeros(n),
                     np.full(n, np.inf), H_NS)


# -- the laws ----------------------------------------------------------------------
def test_hof_places_the_foot_a_margin_beyond_the_extrapolated_centre_of_mass():
    # by hand: z + v / w0 (relative to the deck), then +- b
    z, v = np.array([0.08, -0.06]), np.array([0.2, -0.2])
    xcom = np.array([0.08 + 0.2 / 2.9, -0.06 - 0.2 / 2.9])
    assert balance.extrapolated_com(z, v, 2.9) == pytest.approx(xcom, abs=1e-15)
    placed = balance.law('hof').foot_placement(z, v, np.array([1.0, -1.0]), np.full(2, 0.0157),
                                               2.9)
    assert placed == pytest.approx(xcom + [0.0157, -0.0157], abs=1e-15)


def test_hof_keeps_the_gaits_sagittal_push_off_feedback_and_nothing_lateral():
    gains = controller('planar', 0.4).gains              # a design with deck gains too
    kept = balance.law('hof').feedback_gains(gains)
    assert kept[0, list(balance.SAGITTAL)] == pytest.approx(gains[0, list(balance.SAGITTAL)])
    lateral = [j for j in range(gains.shape[1]) if j not in balance.SAGITTAL]
    assert np.abs(gains[0, lateral]).max() > 0 or np.abs(gains[1]).max() > 0
    assert not kept[0, lateral].any() and not kept[1].any()
    for name in ('deck', 'body'):
        assert balance.law(name).feedback_gains(gains) is gains
        with pytest.raises(NotImplementedError):
            balance.law(name).foot_placement(np.zeros(1), np.zeros(1), np.ones(1), np.zeros(1))
    with pytest.raises(ValueError, match="unknown balance law 'lqr'; known: deck, body, hof, "
                                         'hof_timing, hof_stepping'):
        balance.law('lqr')


def test_hof_on_still_ground_walks_a_periodic_gait_with_a_step_width_like_peoples():
    """One walker, still ground: the steps settle to one width, 11.2 cm for l = 0.95 m."""
    model = bipeds(1, 'hof')
    widths, h = [], H_NS * 1e-9
    for k in range(4000):
        reply = model.step(DeckSample(k * H_NS, 0.0, 0.0, 0.0), h, np.ones(1, dtype=bool))
        assert not reply.falls
        widths += list(reply.strides[1][:, WIDTH] * 0.95)
    late = np.array(widths[-10:])
    assert np.ptp(late) < 1e-6                                   # periodic
    b = 0.0157
    step_time = controller('planar').gait.step_time               # in units of sqrt(l/g)
    # the linear pendulum with Hof's law steps b (1 + e^{w0 T}) wide (9.9 cm here); the
    # rigid leg's push-off and heel-strike widen it a little; people: ~0.1 m
    assert late.mean() == pytest.approx(b * (1 + math.exp(step_time)), rel=0.2)
    assert late.mean() == pytest.approx(0.112, abs=0.002)


@pytest.mark.slow
def test_hof_walkers_feed_a_swaying_deck_where_the_gaits_own_feedback_damps_it():
    """10 walkers on a 6 mm, 1.03 Hz deck: hof as a negative damper, deck as a positive one."""
    motion = SineMotion(0.006, 1.03)
    c = {}
    for law in ('deck', 'hof'):
        point = ch.characterise_point(host(bipeds(10, law, sway=2 * math.pi * 1.03)), motion,
                                      H_NS, 40.0, 10.0)
        assert point.fallen == 0
        c[law] = point.damping_ns_per_m
    assert c['deck'] > 0.0
    assert c['hof'] < -100.0                      # of the order of Arup's -300 N s/m


# -- the characterisation ----------------------------------------------------------
class LinearDouble(CrowdModel):
    """A test double: each walker's force is ``-c v - m a`` of the deck's mean motion."""

    name = 'linear_double'
    parameters = ()

    def __init__(self, c, m, motion):
        super().__init__({'mass': np.ones(len(c))}, 6.47)
        self.c, self.m, self.motion = np.asarray(c), np.asarray(m), motion

    def step(self, deck, h, active):
        y0, v0, _ = self.motion.state(deck.time)
        y1, v1, _ = self.motion.state(deck.time + h)
        force = -self.c * (y1 - y0) / h - self.m * (v1 - v0) / h
        return CrowdReply(phase=np.zeros(self.count), continuous=0.3 * force,
                          impulsive=0.7 * force)


@pytest.mark.parametrize('frequency', [0.37, 1.03, 1.6])
def test_characterise_recovers_a_linear_walkers_damping_and_mass(frequency):
    motion = SineMotion(0.01, frequency)
    c, m = np.array([-250.0, 40.0, 0.0]), np.array([12.0, -30.0, 75.0])
    point = ch.characterise_point(host(LinearDouble(c, m, motion)), motion, H_NS, 17.3, 2.1)
    assert point.damping_ns_per_m == pytest.approx(c.mean(), rel=1e-6)
    assert point.damping_std_ns_per_m == pytest.approx(c.std(), rel=1e-6)
    assert point.added_mass_kg == pytest.approx(m.mean(), rel=1e-6)
    assert point.added_mass_std_kg == pytest.approx(m.std(), rel=1e-6)


def test_a_grid_shared_among_processes_gives_the_same_points_in_grid_order():
    from crowdbridge_bringup import characterise_cli, scenario
    s = scenario.load(scenario.SCENARIOS / 'biped.yaml').with_overrides(
        pedestrians=2, per_process=2, walkers={'balance': 'hof'})
    make, h_ns = characterise_cli.host_for(s, phases=2)
    heard = []
    grid = ((0.6, 1.03, 1.4), (0.01,))
    alone = ch.characterise(make, *grid, h_ns, 12.0, 2.0)
    shared = ch.characterise(make, *grid, h_ns, 12.0, 2.0, progress=heard.append, jobs=2)
    assert [p.row() for p in shared] == [p.row() for p in alone]
    assert [p.frequency_hz for p in shared] == [0.6, 1.03, 1.4]
    assert sorted(p.frequency_hz for p in heard) == [0.6, 1.03, 1.4]


def points(c_of_f, m_of_f, frequencies=(0.5, 0.75, 1.0, 1.25, 1.5), amplitude=0.005):
    return [ch.Point(f, amplitude, c_of_f(f), 0.0, m_of_f(f), 0.0, 10, 0, math.nan, math.nan)
            for f in frequencies]


def test_the_critical_crowd_cancels_the_decks_damping_on_the_loaded_deck():
    deck = DeckParameters()                                 # the Millennium deck, 1.03 Hz
    flat = ch.critical_crowd(points(lambda f: -200.0, lambda f: 0.0), deck)
    assert flat.walkers == math.ceil(deck.damping / 200.0)   # 55: every walker at the antinode
    assert flat.loaded_frequency_hz == pytest.approx(deck.natural_frequency / (2 * math.pi))
    # damping that depends on frequency, added mass that loads the deck: against a scan
    c_of_f, m_of_f = (lambda f: -400.0 * (f - 0.6)), (lambda f: 60.0)
    found = ch.critical_crowd(points(c_of_f, m_of_f), deck)
    for n in range(1, 2000):
        f = math.sqrt(deck.stiffness / (deck.mass + n * 60.0)) / (2 * math.pi)
        if deck.damping + n * c_of_f(f) <= 0.0:
            break
    assert found.walkers == n
    assert found.loaded_frequency_hz == pytest.approx(f, rel=1e-6)
    none = ch.critical_crowd(points(lambda f: 50.0, lambda f: 0.0), deck)
    assert none.walkers is None


@pytest.mark.slow
def test_characterise_json_has_a_row_per_point_and_the_predicted_crowd(tmp_path):
    out = tmp_path / 'c'
    r = run_crowdbridge('characterise', '--balance', 'hof', '--frequencies', '1.03',
                        '--amplitudes', '0.006,0.01', '--walkers', '2', '--duration', '25',
                        '--out', out, '--json', timeout=300)
    assert r.returncode == 0, r.stderr
    result = json.loads(r.stdout)
    assert result['balance'] == 'hof' and len(result['rows']) == 2
    for row in result['rows']:
        assert {'frequency_hz', 'amplitude_m', 'damping_ns_per_m', 'damping_std_ns_per_m',
                'added_mass_kg', 'added_mass_std_kg', 'fallen'} <= set(row)
        assert row['damping_ns_per_m'] < 0.0
    assert result['critical_walkers_predicted'] > 0
    assert json.loads((out / 'characterisation.json').read_text()) == result
    assert (out / 'characterisation.csv').read_text().count('\n') == 3
    assert (out / 'characterisation.png').stat().st_size > 20_000


@pytest.mark.parametrize('args, message', [
    (['--balance', 'lqr'], "unknown balance 'lqr'; known: deck, body, hof, hof_timing"),
    (['--frequencies', '0,1'], 'deck frequency 0.0 Hz is outside (0, 5] Hz'),
    (['--frequencies', '5.5'], 'deck frequency 5.5 Hz is outside (0, 5] Hz'),
    (['--amplitudes', '0.01,0'], 'deck amplitude 0.0 m must be > 0 m'),
    (['--amplitudes', 'x'], 'takes comma-separated numbers'),
    (['--phases', '0'], '--phases must be >= 1'),
    (['--jobs', '0'], '--jobs must be >= 1'),
])
def test_bad_characterisations(tmp_path, args, message):
    out = tmp_path / 'c'
    given = dict(zip(args[::2], args[1::2], strict=True))
    grid = {'--frequencies': '1.0', '--amplitudes': '0.01', **given}
    r = run_crowdbridge('characterise', *[x for kv in grid.items() for x in kv], '--out', out,
                        timeout=60)
    assert r.returncode == 2, r.stderr
    assert message in r.stderr, r.stderr
    assert not out.exists()


@pytest.mark.parametrize('args, message', [
    (['--model', 'biped', '--balance', 'lqr'], "unknown balance 'lqr'; known: deck, body, hof"),
    (['--model', 'pendulum', '--balance', 'deck'], "the pendulum walker balances by hof; "
                                                   "got 'deck'"),
])
def test_a_run_with_an_unknown_balance_law_is_refused(tmp_path, args, message):
    out = tmp_path / 'run'
    r = run_crowdbridge('run', *args, '--pedestrians', '2', '--record', out, '--no-progress',
                        timeout=60)
    assert r.returncode == 2 and message in r.stderr, r.stderr
    assert r.stderr.count('\n') == 1
    assert not out.exists()


def test_macdonalds_walkers_run_from_their_own_default_scenario(domain, tmp_path):
    """``--model pendulum`` alone: Belykh et al.'s bodies on the Millennium deck."""
    out = tmp_path / 'macdonald'
    r = run_crowdbridge('run', '--model', 'pendulum', '--pedestrians', 5, '--duration', 3,
                        '--record', out, '--no-progress', timeout=300)
    assert r.returncode == 0, r.stderr
    summary = json.loads(run_crowdbridge('report', out, '--json').stdout)
    assert summary['pedestrians'] == 5 and summary['deck_peak_m'] > 0.0


def test_a_negative_margin_or_an_unknown_law_in_a_scenario_is_refused(tmp_path):
    for walkers, message in (('{margin: -0.01}', 'margin must be >= 0 m'),
                             ('{balance: hof_stepping, stepping_range: 0.0}',
                              'stepping_range must be > 0 m'),
                             ('{balance: hof_stepping, stepping_latency: -0.1}',
                              'stepping_latency must be >= 0 s'),
                             ('{step_frequency: -2.0}', 'step_frequency must be >= 0 Hz'),
                             ('{fall_height: 1.5}', 'fall_height must be > 0, <= 1 l'),
                             ('{gait_mode: reoptimise, step_frequency: 2.1}',
                              're-optimising walkers choose their own step time'),
                             ('{gait: bridge_n100_d1.0, step_frequency: 2.1}',
                              "'bridge_n100_d1.0' is a bridge gait"),
                             ('{balance: {distribution: shares, values: {hof: 0.5, x: 0.5}}}',
                              "unknown balance 'x'"),
                             ('{balance: hof, push_off: maybe}', "unknown push_off 'maybe'")):
        path = write_scenario(tmp_path / 'bad.yaml',
                              f'/crowd: {{ros__parameters: {{model: biped, walkers: {walkers}}}}}')
        out = tmp_path / 'run'
        r = run_crowdbridge('run', '--scenario', path, '--pedestrians', '2', '--record', out,
                            '--no-progress', timeout=60)
        assert r.returncode == 2 and message in r.stderr, r.stderr
        assert not out.exists()


def test_the_push_off_flag_of_characterise_brings_back_the_feedbacks_falls(tmp_path):
    """README: walkers on Hof's law plan their push-off by default and walk on at 20 mm near
    1 Hz; ``--push-off feedback`` gives the gait's own, on which they fall there."""
    fallen = {}
    for push in ('planned', 'feedback'):
        flags = ['--push-off', push] if push == 'feedback' else []
        r = run_crowdbridge('characterise', '--balance', 'hof', *flags, '--frequencies', '1.03',
                            '--amplitudes', '0.02', '--walkers', '4', '--phases', '1',
                            '--duration', '25', '--out', tmp_path / push, '--json')
        assert r.returncode == 0, r.stderr
        result = json.loads(r.stdout)
        assert result['push_off'] == push
        fallen[push] = result['rows'][0]['fallen']
    assert fallen['planned'] == 0 and fallen['feedback'] >= 3


def test_a_crowd_can_mix_balance_laws_in_shares(tmp_path):
    from crowdbridge_bringup import scenario
    path = write_scenario(tmp_path / 'mixed.yaml', '/crowd: {ros__parameters: {model: biped, '
                          'pedestrians: 10, walkers: {balance: {distribution: shares, '
                          'values: {hof: 0.3, deck: 0.7}}}}}')
    walkers = scenario.sample_crowd(scenario.load(path))
    assert sorted(w['balance'] for w in walkers) == ['deck'] * 7 + ['hof'] * 3


def test_hof_timing_brings_a_wide_step_forward_to_keep_the_legs_reach():
    law = balance.law('hof_timing')
    nominal, length, b = np.full(3, 1.6), np.full(3, 0.6), np.full(3, 0.016)
    w = 0.016 * (1 + math.exp(1.6)) / 2               # still ground: half the step width
    offset = np.array([w, w + 0.1, w - 0.02])
    # by hand: T (1 + (w^2 - d^2) / (2 l^2)), within 8 % of T
    expected = 1.6 * (1 + np.clip((w ** 2 - offset ** 2) / (2 * 0.6 ** 2), -0.08, 0.08))
    assert law.step_time(nominal, length, offset, b, 0.08) == pytest.approx(expected, abs=1e-15)
    assert expected[0] == 1.6 and expected[1] < 1.6 < expected[2]
    assert balance.law('hof').owns_step_time is False and law.owns_step_time


def test_hof_stepping_steps_where_the_extrapolated_com_leaves_the_stepping_range():
    law = balance.law('hof_stepping')
    offset = np.array([0.25, -0.25, 0.15, 0.25])        # sideways of the stance foot
    since = np.array([0.4, 0.4, 0.4, 0.2])              # since heel-strike
    early = law.early_step(offset, since, np.full(4, 0.2), np.full(4, 0.3))
    assert early.tolist() == [True, True, False, False]  # beyond the range, after the latency
    assert law.steps_early and not balance.law('hof').steps_early
    z, v, side, b = np.array([0.05]), np.array([0.1]), np.array([1.0]), np.array([0.0157])
    assert law.foot_placement(z, v, side, b) == balance.law('hof').foot_placement(z, v, side, b)


def test_a_walker_pushed_beyond_its_stepping_range_steps_at_once_and_then_on_its_gaits_time():
    model = bipeds(1, 'hof_stepping')
    crowd, h = model.crowd, H_NS * 1e-9
    nominal = crowd.step_time[0]
    heel_strikes, kicked = [], None
    for k in range(300):
        if kicked is None and k * h > 1.0 and crowd.tau[0] * math.sqrt(0.95 / 9.81) > 0.35:
            s = crowd.s[:, 0]                             # past the latency: a shove outwards
            offset = s[Z] - s[ZP] + s[VZ] - s[ZPD] - crowd.foot[1, 0]
            s[VZ] += 0.1 * np.sign(offset)
            kicked = k
        tau = crowd.tau[0]
        reply = model.step(DeckSample(k * H_NS, 0.0, 0.0, 0.0), h, np.ones(1, dtype=bool))
        assert not reply.falls
        if crowd.tau[0] < tau:
            heel_strikes.append((k, tau))
    after = [k for k, _ in heel_strikes if k >= kicked]
    cut = dict(heel_strikes)[after[0]]
    assert cut < nominal - 0.1                            # that step was cut short
    assert crowd.step_time[0] == nominal                  # and the next is the gait's again
    hof = bipeds(1, 'hof')                                # where hof waits for the gait's time
    assert hof.crowd.step_time[0] == nominal


def test_hof_stepping_is_hof_while_the_centre_of_mass_stays_within_its_range():
    """On a 4.5 mm deck the extrapolated centre of mass stays within 20 cm: forces as hof's."""
    motion, forces = SineMotion(0.0045, 1.03), {}
    for law in ('hof', 'hof_stepping'):
        model = bipeds(6, law)
        forces[law] = forces_on(model, motion)
        assert not model.crowd.stepped_early.any()
    assert np.array_equal(forces['hof'], forces['hof_stepping'])


def test_hof_timing_with_no_room_for_its_step_time_is_hof():
    """``step_time_bound`` 0 leaves hof_timing the gait's step time: hof's forces exactly,
    on a deck where the law with its own bound walks otherwise."""
    motion = SineMotion(0.01, 0.9)
    hof = forces_on(bipeds(4, 'hof'), motion)
    bound = np.array([0.0, 0.0, 0.08, 0.08])
    timing = forces_on(bipeds(4, 'hof_timing', step_time_bound=bound), motion)
    assert np.array_equal(hof[:, :2], timing[:, :2])
    assert np.abs(hof[:, 2:] - timing[:, 2:]).max() > 1.0


def test_the_envelope_of_walking_and_the_feedbacks_reach_are_each_walkers_own():
    """``fall_height``, ``fall_lean`` (leg lengths) say where a walker has fallen;
    ``foot_correction`` how far the gait's feedback moves its foot sideways."""
    # on still ground the planar gait's body is 0.968 leg lengths high at heel-strike and
    # a hof walker's 0.06 sideways of its stance foot
    model = bipeds(3, 'hof', fall_height=np.array([0.99, 0.7, 0.7]),
                   fall_lean=np.array([0.7, 0.03, 0.7]))
    forces_on(model, SineMotion(0.0, 1.0), steps=500)
    assert model.crowd.fallen.tolist() == [True, True, False]
    assert model.crowd.fall_reason[:2] == ['envelope', 'envelope']
    # a body-feedback walker with no reach keeps the gait's own (planar) foot: no step width
    model = bipeds(2, 'body', foot_correction=np.array([0.0, 0.4]))
    widths = [[], []]
    for k in range(1000):
        y, v, a = SineMotion(0.01, 1.03).state(k * 0.01)
        reply = model.step(DeckSample(k * H_NS, y, v, a), 0.01, np.ones(2, dtype=bool))
        for i, row in zip(*reply.strides, strict=True):
            widths[i].append(abs(row[WIDTH]))
    assert max(widths[0]) < 1e-9 < max(widths[1])


def test_hof_stepping_keeps_walking_at_20_mm_and_1_hz_where_hof_on_its_feedback_falls():
    """People walked on at 20-30 mm; on the gait's feedback push-off hof's walkers all fall
    there, the stepping strategy's mostly walk on (docs/findings.md §8.2)."""
    motion, fallen = SineMotion(0.02, 1.03), {}
    for law in ('hof', 'hof_stepping'):
        point = ch.characterise_point(host(bipeds(8, law, push_off=['feedback'] * 8)), motion,
                                      H_NS, 20.0, 10.0)
        fallen[law] = point.fallen
    assert fallen['hof'] == 8 and fallen['hof_stepping'] <= 2


@pytest.mark.slow
@pytest.mark.parametrize('law', ['hof', 'hof_timing'])
def test_walkers_on_hofs_laws_walk_on_at_20_30_mm_near_1_hz_with_the_planned_push_off(law):
    """People walked on at 20-30 mm at 0.8-1.0 Hz and fed the sway (findings §8.2): with
    the push-off planned one step ahead (the default) none of 8 walkers falls at 20 mm and
    1.03 Hz (where all 8 on the gait's feedback do) or at 30 mm and 0.9-1.03 Hz, and at
    1.03 Hz they are negative dampers of Arup's order."""
    fallen = {}
    for amplitude, frequency in ((0.02, 1.03), (0.03, 0.9), (0.03, 1.03)):
        point = ch.characterise_point(host(bipeds(8, law)), SineMotion(amplitude, frequency),
                                      H_NS, 25.0, 10.0)
        fallen[amplitude, frequency] = point.fallen
        if (amplitude, frequency) == (0.02, 1.03):
            assert point.damping_ns_per_m < -100.0
    assert fallen == dict.fromkeys(fallen, 0)
    feedback = ch.characterise_point(host(bipeds(8, law, push_off=['feedback'] * 8)),
                                     SineMotion(0.02, 1.03), H_NS, 25.0, 10.0)
    assert feedback.fallen >= 6


def test_a_planned_push_off_on_the_laws_own_periodic_gait_is_the_gaits_push_off():
    """At the fixed point of the step map with Hof's foot in it, the plan is the gait's
    push-off, and that periodic gait steps sideways (Hof's step width) where the gait's
    own does not."""
    gait = controller('planar').gait
    law, margin = balance.law('hof'), np.array([0.0157 / 0.95, 0.03])
    star = push_off.law_fixed_point(gait, law, margin)
    again = push_off.law_step_map(gait, law, star, np.full(2, gait.push_off), margin)
    assert np.abs(again - star).max() < 1e-10
    nominal = np.full(2, gait.push_off)
    assert push_off.planned_push(gait, law, star, margin, star, nominal) == \
        pytest.approx(nominal, abs=1e-9)
    # from 0.03 off, one Gauss-Newton step comes 30 times closer
    plan = push_off.planned_push(gait, law, star, margin, star, nominal + 0.03)
    assert np.abs(plan - nominal).max() < 1e-3
    assert 0.04 < star[1, 0] < star[1, 1]          # wider with the wider margin
    with pytest.raises(GaitError, match='fixed-ground'):
        push_off.law_fixed_point(controller('bridge_n1000_d0.4').gait, law, margin)


def test_a_planned_push_off_is_only_for_the_laws_that_place_the_foot():
    """``push_off: planned`` on a ``deck`` walker changes nothing: its LQR places the foot."""
    motion = SineMotion(0.006, 1.03)
    planned = forces_on(bipeds(3, 'deck', push_off=['planned'] * 3), motion, steps=600)
    assert np.array_equal(planned, forces_on(bipeds(3, 'deck'), motion, steps=600))


def test_a_planned_push_off_on_still_ground_walks_hofs_step_width():
    """On still ground both push-offs settle on the same periodic gait, Hof's."""
    widths = {}
    for push in ('feedback', 'planned'):
        model = bipeds(1, 'hof', push_off=[push])
        rows = []
        for k in range(1500):
            reply = model.step(DeckSample(k * H_NS, 0.0, 0.0, 0.0), 0.01, np.ones(1, bool))
            rows += [row[WIDTH] for row in reply.strides[1]]
        widths[push] = np.mean(rows[-4:]) * 0.95
    assert widths['planned'] == pytest.approx(widths['feedback'], abs=2e-3)
    assert 0.10 < widths['planned'] < 0.13


def still_ground_strides(model, seconds=20.0):
    """Each walker's step frequency (Hz) and speed (m/s) over its last strides, still deck."""
    stride_time = topics.STRIDE_FIELDS.index('stride_time')
    length = topics.STRIDE_FIELDS.index('stride_length')
    rows = [[] for _ in range(model.count)]
    for k in range(int(seconds / 0.01)):
        reply = model.step(DeckSample(k * H_NS, 0.0, 0.0, 0.0), 0.01,
                           np.ones(model.count, dtype=bool))
        for i, row in zip(*reply.strides, strict=True):
            rows[i].append((row[stride_time] * model.time_unit[i], row[length] * model.leg[i]))
    last = [np.array(r[-4:]) for r in rows]
    return (np.array([2.0 / r[:, 0].mean() for r in last]),
            np.array([(r[:, 1] / r[:, 0]).mean() for r in last]))


def test_a_walker_with_a_step_frequency_of_its_own_steps_at_it_at_its_gaits_speed():
    """``step_frequency`` re-solves the fixed-ground optimum at that cadence, same speed."""
    own_cadence, own_speed = still_ground_strides(bipeds(1, 'hof'))
    cadence, speed = still_ground_strides(bipeds(1, 'hof', step_frequency=2.1))
    assert 1.85 < own_cadence[0] < 2.0                         # the optimum's own
    assert cadence[0] == pytest.approx(2.1, rel=2e-3)          # the grid is 0.1 %
    assert speed[0] == pytest.approx(own_speed[0], rel=1e-2)   # hof's width: ~1 % slow


def test_hof_walkers_stepping_faster_keep_walking_at_20_mm_and_1_hz_and_still_feed_it():
    """Under Hof's law a step's lateral error grows as e^(w0 T): stepping ~10 % faster,
    the walkers that all fell at their own cadence walk on, and remain negative dampers
    (docs/findings.md §8.2, bench/cadence.py)."""
    motion = SineMotion(0.02, 1.03)
    point = ch.characterise_point(host(bipeds(8, 'hof', step_frequency=2.1)), motion, H_NS,
                                  30.0, 10.0)
    assert point.fallen == 0
    assert point.damping_ns_per_m < -50.0


# -- the linear pendulum: characterisation against its closed form --------------------
def pendulums(n, leg=1.17, stride=0.9):
    w = {'mass': np.full(n, 76.9), 'leg_length': np.full(n, leg),
         'stride_frequency': np.full(n, stride),
         'initial_phase': 0.1 + 2 * math.pi * np.arange(n) / n, 'balance': ['hof'] * n,
         'margin': np.full(n, 0.0157)}
    return PendulumCrowd(w, 6.47)


@pytest.mark.slow
@pytest.mark.parametrize('frequency', [0.5, 1.03, 1.6])
def test_the_pendulum_with_hof_has_the_damping_and_mass_of_its_closed_form(frequency):
    """Macdonald's walker on a sine deck: simulated against docs/model.md §12, within 2 %.

    Deck frequencies away from the walker's own stride (0.9 Hz) and step (1.8 Hz)
    frequencies; eight walkers spread over the stride average over the phases; a 1 ms
    coupling step (the deck acceleration held over a step lags by h/2: at 10 ms that
    moves c by ~m Omega^2 h / 2, up to 5 % here).
    """
    h_ns = 1_000_000
    motion = SineMotion(0.01, frequency)
    pend = pendulums(8)
    names = [topics.walker_name(i) for i in range(8)]
    point = ch.characterise_point(CrowdHost(names, pend, np.zeros(8), np.full(8, np.inf), h_ns),
                                  motion, h_ns, 70.0, 10.0)
    c, m = hof_response(76.9, 1.17, 0.9, frequency)
    assert point.damping_ns_per_m == pytest.approx(c, rel=0.02)
    assert point.added_mass_kg == pytest.approx(m, rel=0.02)


def test_the_closed_form_feeds_the_sway_near_1_hz_and_damps_it_slowly():
    """Macdonald (2009): negative damping above about half the walking frequency."""
    c_slow, _ = hof_response(76.9, 1.17, 0.9, 0.4)
    c_fast, _ = hof_response(76.9, 1.17, 0.9, 1.03)
    assert c_slow > 0.0 > c_fast
    assert -300.0 < c_fast < -100.0


SMALL_DECK = """
/bridge: {ros__parameters: {mass: 22600.0, damping: 2200.0, stiffness: 946000.0}}
/crowd:
  ros__parameters:
    model: biped
    walkers:
      mass: {distribution: normal, mean: 75.0, std: 10.0}
      leg_length: {distribution: normal, mean: 0.95, std: 0.07}
      initial_phase: {distribution: uniform, low: 0.0, high: 6.283185307179586}
      balance: hof
"""


@pytest.mark.slow
def test_the_predicted_critical_crowd_is_the_cosimulated_onset_within_15_percent(tmp_path):
    """A fifth of the Millennium deck (same frequency and damping ratio): ~10 hof walkers."""
    from crowdbridge_bringup import characterise_cli, scenario
    s = scenario.load(write_scenario(tmp_path / 'small.yaml', SMALL_DECK))
    s = s.with_overrides(pedestrians=10, per_process=10)
    make, h_ns = characterise_cli.host_for(s, phases=4)
    points = ch.characterise(make, [0.9, 1.03, 1.15], [0.006], h_ns, 40.0, 10.0)
    predicted = ch.critical_crowd(points, s.deck_parameters()).walkers
    found = characterise_cli.cosimulated_onset(s, predicted, progress=False)
    assert found.unstable is not None and found.unstable - found.stable == 1
    assert predicted == pytest.approx(found.unstable, rel=0.15)
    assert 5 <= predicted <= 20


def test_onset_brackets_the_first_crowd_that_grows_by_bisection():
    calls = []

    def growth(n):
        calls.append(n)
        return n - 137.5                     # grows from 138 on
    found = ch.onset(growth, 10, rel_tol=0.0)
    assert (found.stable, found.unstable) == (137, 138)
    assert len(calls) < 16
    assert ch.onset(lambda n: 1.0, 40).unstable == 1
    assert ch.onset(lambda n: -1.0, 40, limit=500).unstable is None


def test_the_run_line_and_the_summary_count_the_walkers_that_fell(domain, tmp_path):
    """hof walkers on the opening day's sway (70 mm at 1 Hz) fall; the run says how many."""
    out = tmp_path / 'opening_day'
    r = run_crowdbridge('run', '--model', 'biped', '--balance', 'hof', '--pedestrians', 6,
                        '--duration', 8, '--treadmill', '0.07,1.0', '--record', out,
                        '--no-progress', timeout=300)
    assert r.returncode == 0, r.stderr
    summary = json.loads((out / 'run_summary.json').read_text())
    reported = json.loads(run_crowdbridge('report', out, '--json').stdout)
    assert summary['walkers_fallen'] == reported['walkers_fallen'] > 0
    assert sum(summary['fall_reasons'].values()) == summary['walkers_fallen']
    assert f"0 lost, 0 rejected, {summary['walkers_fallen']} fell" in r.stdout
    assert not (out / 'falls.json').exists()


def test_synchronised_walkers_whose_bodies_differ_get_one_warning(domain, tmp_path):
    out = tmp_path / 'sync'
    r = run_crowdbridge('run', '--model', 'biped', '--gait', 'bridge_n1000_d0.4',
                        '--gait-mode', 'synchronised', '--pedestrians', 2, '--duration', 1,
                        '--record', out, '--no-progress', timeout=300)
    assert r.returncode == 0, r.stderr
    warnings = [line for line in r.stderr.splitlines() if 'warning' in line]
    assert len(warnings) == 1 and 'bodies differ (mass, leg_length' in warnings[0]
    from crowdbridge_bringup import scenario
    assert scenario.load(scenario.SCENARIOS / 'lumped.yaml').warnings() == []
