"""The gait optimizer against the paper and against physics."""

import json
import math

import numpy as np
import pytest

from pedestrian_node.gait import gaitfile, library
from pedestrian_node.gait.biped import F as BIPED
from pedestrian_node.gait.errors import GaitError
from pedestrian_node.gait.ip_problem import trajectory, unpack
from pedestrian_node.gait.optimize import Request, optimize, problem
from pedestrian_node.gait.units import Platform

PLANAR_COT = 0.3643


@pytest.fixture(scope='module')
def planar():
    return optimize(Request('ground'))


@pytest.fixture(scope='module')
def treadmill():
    return optimize(Request('treadmill', speed=0.4, stride_frequency=0.4, amplitude=0.03))


@pytest.fixture(scope='module')
def shaky_bridge():
    """An oscillating optimum at N = 1000, 0.4x damping: the shipped gait, solved again.

    The library's gait was continued from the undamped deck (``figures.oscillating_seed``);
    that it is an optimum of this optimizer is its own test below.  Solving it again
    here (a few iterations) gives the fixture this optimizer's multipliers and summary.
    """
    sol = optimize(Request('bridge', pedestrians=1000, damping_scale=0.4),
                   guess=library.load('bridge_n1000_d0.4'))
    assert sol.success and sol.summary['platform_amplitude'] > 0.1
    return sol


@pytest.mark.slow
def test_planar_optimum_matches_the_paper(planar):
    sm = planar.summary
    assert planar.success
    # model.md / paper: cost of transport about 0.36, stride frequency ~0.30, speed ~0.31
    assert sm['cost_of_transport'] == pytest.approx(0.36, abs=0.01)
    assert sm['stride_frequency'] == pytest.approx(0.30, abs=0.01)
    assert sm['speed'] == pytest.approx(0.31, abs=0.01)
    assert sum(sm['cost_terms'].values()) == pytest.approx(sm['cost_of_transport'], rel=1e-12)
    assert sm['step_width'] < 1e-6
    # IP walking: push-off and heel-strike works cancel on fixed ground, up to the
    # energy error of RK4 over a stride at 30 intervals per step (~4e-8)
    assert sm['push_off_work'] == pytest.approx(-sm['heel_strike_work'], rel=1e-5)


@pytest.mark.slow
@pytest.mark.parametrize('lateral', [0.001, 0.01, 0.03])
def test_planar_walking_is_optimal_from_3d_seeds(lateral):
    from pedestrian_node.gait.ip_problem import planar_guess
    req = Request('ground')
    prob = problem(req.structure)
    p = prob.parameter_vector(req.platform)
    sol = prob.solve(p, planar_guess(speed=0.35, lateral=lateral))
    assert sol.success
    assert sol.summary['step_width'] < 1e-6
    assert sol.summary['cost_of_transport'] == pytest.approx(PLANAR_COT, abs=1e-4)


def stride_residual(sol):
    """Re-simulate the stride; return |state after it - start shifted by D| per component."""
    traj = trajectory(sol)
    steps, xf2, zf2, stride = unpack(sol.w)
    p = sol.parameters
    plat = np.array([p['k'], p['b'], p['mu']])
    s_end = traj['steps'][1]['state'][-1]
    s_po, _ = BIPED['impulse'](s_end, np.array([xf2, zf2]), plat, steps[1]['I'])
    foot = np.array([stride, 0.0])
    i_hs = BIPED['heel_strike'](s_po, foot, plat)
    s_hs = np.asarray(BIPED['impulse'](s_po, foot, plat, i_hs)[0]).ravel()
    start = np.asarray(steps[0]['s0'])
    return np.abs(s_hs[:8] - np.concatenate([[start[0] + stride], start[1:8]]))


@pytest.mark.slow
def test_periodicity_residual(treadmill, shaky_bridge):
    # treadmill: the body's state closes; the platform's motion is prescribed (its
    # RK4 discretisation error, ~1e-7, is not a periodicity residual of the gait)
    assert stride_residual(treadmill)[:6].max() <= 1e-8
    # bridge: body and deck state are both periodic by constraint
    assert stride_residual(shaky_bridge).max() <= 1e-8


@pytest.mark.slow
def test_results_converge_with_the_mesh():
    coarse = optimize(Request('treadmill', speed=0.4, stride_frequency=0.5, amplitude=0.03,
                              intervals=20))
    fine = optimize(Request('treadmill', speed=0.4, stride_frequency=0.5, amplitude=0.03,
                            intervals=40), guess=coarse.w)
    change = abs(fine.summary['cost_of_transport'] - coarse.summary['cost_of_transport'])
    assert coarse.success and fine.success
    assert change < 1e-5, change


@pytest.mark.slow
def test_treadmill_oscillation_lowers_the_cost(treadmill):
    still = optimize(Request('treadmill', speed=0.4, stride_frequency=0.4, amplitude=0.0))
    assert treadmill.success and still.success
    assert treadmill.summary['cost_of_transport'] < still.summary['cost_of_transport'] - 1e-3
    assert treadmill.summary['platform_envelope'] == pytest.approx(0.03, rel=1e-8)
    assert treadmill.summary['platform_amplitude'] == pytest.approx(0.03, rel=1e-4)
    assert treadmill.summary['step_width'] > 0.1           # paper: step width is large


@pytest.mark.slow
def test_treadmill_leg_work_balances_the_platform_work(treadmill):
    """Over a stride the body's energy returns: legs' net work = - platform's work on it.

    Paper fig. S13 reports equal positive and negative leg work on the
    shaken treadmill; that holds exactly only if the platform does no net
    work on the body.  Here both sides are measured.
    """
    traj = trajectory(treadmill, samples_per_interval=8)
    platform_work = 0.0
    for st in traj['steps']:
        s, f, t = st['state'], st['force'], st['t']
        r_z = s[:, 2] - st['foot'][1] - s[:, 6]
        power = f * r_z * s[:, 7]          # leg force on the body, times the foot's velocity
        platform_work += np.trapezoid(power, t)
    for i, st in enumerate(traj['steps']):   # impulses: I e_z zpd at the transition
        s = st['state'][-1]
        for foot, mag in ((st['foot'], st['push_off']),
                          (traj['steps'][(i + 1) % 2]['foot'] + [traj['stride_length'] * i, 0],
                           st['heel_strike'])):
            r = np.array([s[0] - foot[0], s[1], s[2] - foot[1] - s[6]])
            platform_work += mag * r[2] / np.linalg.norm(r) * s[7]
    net_leg = treadmill.summary['net_leg_work']
    assert net_leg + platform_work == pytest.approx(0.0, abs=2e-5)
    # the walker's work on the platform, as every solution reports it: the same balance
    assert treadmill.summary['deck_work_per_stride'] == pytest.approx(net_leg, abs=2e-5)


@pytest.mark.slow
def test_free_speed_treadmill_optimum_is_no_dearer_than_any_fixed_speed(planar):
    free = optimize(Request('treadmill', stride_frequency=0.3, amplitude=0.07))
    assert free.success and free.structure.fixed_speed is False
    v = free.summary['speed']
    for speed in (v - 0.03, v + 0.03):
        # the optimum at a speed either side, continued from the free one
        fixed = optimize(Request('treadmill', speed=speed, stride_frequency=0.3, amplitude=0.07),
                         guess=free.w)
        assert fixed.success and fixed.summary['speed'] == pytest.approx(speed)
        assert free.summary['cost_of_transport'] < fixed.summary['cost_of_transport']
    # a still treadmill at the planar optimum's stride frequency is the planar optimum
    still = optimize(Request('treadmill', stride_frequency=planar.summary['stride_frequency'],
                             amplitude=0.0))
    assert still.summary['cost_of_transport'] == pytest.approx(
        planar.summary['cost_of_transport'], rel=1e-5)
    assert still.summary['deck_work_per_stride'] == 0.0


@pytest.mark.slow
def test_bridge_net_leg_work_equals_damper_dissipation(shaky_bridge):
    """Over a periodic stride the legs replace exactly what the deck's damper dissipates.

    The deck stores far more energy than it loses per stride, so RK4's energy
    error shows at 30 intervals per step (1.6e-4 relative); at 120 it is gone.
    """
    req = Request('bridge', pedestrians=1000, damping_scale=0.4, intervals=120)
    fine = optimize(req, guess=shaky_bridge.w)
    sm = fine.summary
    assert fine.success and sm['platform_amplitude'] > 0.05
    assert sm['net_leg_work'] > 0
    assert sm['net_leg_work'] == pytest.approx(sm['damper_dissipation'], rel=1e-5)
    # what the walker does to the deck, from its foot forces and impulses: the same energy
    assert sm['deck_work_per_stride'] == pytest.approx(sm['damper_dissipation'], rel=1e-3)
    coarse = shaky_bridge.summary
    assert coarse['net_leg_work'] == pytest.approx(coarse['damper_dissipation'], rel=1e-3)


@pytest.mark.slow
def test_bridge_oscillation_beats_planar_where_the_paper_says(shaky_bridge, planar):
    assert shaky_bridge.summary['cost_of_transport'] < planar.summary['cost_of_transport']
    one = optimize(Request('bridge', pedestrians=1, damping_scale=0.0))    # 0x: even one
    assert one.summary['platform_amplitude'] > 0.01
    assert one.summary['cost_of_transport'] < PLANAR_COT - 1e-3
    few = optimize(Request('bridge', pedestrians=50))                      # 1x, small crowd
    assert few.summary['platform_amplitude'] < 1e-6
    assert few.summary['cost_of_transport'] == pytest.approx(PLANAR_COT, abs=1e-4)


@pytest.mark.slow
def test_gait_file_round_trip(treadmill, tmp_path):
    path = gaitfile.save(treadmill, tmp_path / 'g.json',
                         Request('treadmill', speed=0.4, stride_frequency=0.4, amplitude=0.03))
    back = gaitfile.load(path)
    assert np.array_equal(back.w, treadmill.w)
    assert back.summary == json.loads(json.dumps(treadmill.summary))
    doc = json.loads(path.read_text())
    assert doc['version'] == gaitfile.VERSION and len(doc['steps']) == 2
    assert doc['steps'][0]['heel_strike'] > 0
    doc['version'] = 99
    (tmp_path / 'v99.json').write_text(json.dumps(doc))
    with pytest.raises(gaitfile.GaitFileError, match='version 99'):
        gaitfile.load(tmp_path / 'v99.json')
    (tmp_path / 'junk.json').write_text('{"format": "other"}')
    with pytest.raises(gaitfile.GaitFileError, match='not a crowdbridge-gait'):
        gaitfile.load(tmp_path / 'junk.json')


@pytest.mark.parametrize('kw', [dict(speed=-0.4), dict(stride_frequency=0.0),
                                dict(amplitude=-0.1), dict(pedestrians=-5),
                                dict(damping_scale=-1)])
def test_bad_requests(kw):
    with pytest.raises(GaitError):
        Request('bridge', **kw)


def test_platform_constants():
    assert Platform.treadmill(2 * math.pi * 0.4).k == pytest.approx((2 * math.pi * 0.4) ** 2)


@pytest.mark.slow
@pytest.mark.parametrize('kind', ['treadmill', 'bridge'])
def test_force_parameterised_gait_rediscovers_inverted_pendulum_walking(kind, shaky_bridge):
    from pedestrian_node.gait.optimize import optimize_force_parameterised
    if kind == 'treadmill':
        req = Request('treadmill', speed=0.4, stride_frequency=0.3, amplitude=0.03)
        sol = optimize_force_parameterised(req)
    else:
        req = Request('bridge', pedestrians=1000, damping_scale=0.4)
        sol = optimize_force_parameterised(req, shaky_bridge)
    sm = sol.summary
    assert sol.success, sol.status
    assert sol.problem.structure.segments >= 14
    # the leg stays within 1 % of full length for most of stance (paper figs S1, S7) ...
    assert sm['fraction_near_full_length'] > 0.9 and sm['min_leg_length'] <= 1.0
    # ... and the force never leaves its bounds
    assert 0.0 <= sm['max_leg_force'] <= 4.0 + 1e-9
    p = sol.problem.parameter_vector(req.platform, req.amplitude, req.speed or 0.0,
                                     req.stride_frequency or 0.0)
    for step in sol.problem.profile(sol.w, p):
        f, n = step['force'], len(step['force'])
        ends = np.concatenate([f[: n // 14], f[-(n // 14):]])
        # the force peaks at the step-to-step transitions ...
        assert ends.max() > f[n // 4: 3 * n // 4].max()
        # ... and the leg works only there: mid-stance power is a small fraction of the peak
        power = np.abs(step['power'])
        assert power[n // 4: 3 * n // 4].max() < 0.2 * power.max()


@pytest.mark.slow
def test_shipped_gait_library_holds_optima_of_this_optimizer():
    assert set(library.names()) == set(library.ENTRIES)
    for name, (req, _) in library.ENTRIES.items():
        gait = library.load(name)
        assert gait.success, name
        again = optimize(req, guess=gait)
        assert again.success and again.iterations <= 10, (name, again.iterations)
        assert again.summary['cost_of_transport'] == pytest.approx(
            gait.summary['cost_of_transport'], abs=1e-9), name
    with pytest.raises(gaitfile.GaitFileError, match='no gait'):
        library.load('moonwalk')


def test_a_scenarios_deck_reaches_the_bridge_problem_as_the_papers_scaling_says():
    """The lumped problem sees the deck only per crowd mass: (2M, 2B, 2K) with 2N is (M, B, K)."""
    from crowdbridge_protocol.deck_motion import (
        MILLENNIUM_MODAL_DAMPING as B,
    )
    from crowdbridge_protocol.deck_motion import (
        MILLENNIUM_MODAL_MASS as M,
    )
    from crowdbridge_protocol.deck_motion import (
        MILLENNIUM_MODAL_STIFFNESS as K,
    )
    default = Request('bridge', pedestrians=1000, damping_scale=0.4).platform
    doubled = Request('bridge', pedestrians=2000, damping_scale=0.4,
                      deck=(2 * M, 2 * B, 2 * K)).platform
    assert doubled.k == pytest.approx(default.k, rel=1e-15)
    assert doubled.b == pytest.approx(default.b, rel=1e-15)
    assert doubled.mu == pytest.approx(default.mu, rel=1e-15)
    stiffer = Request('bridge', pedestrians=1000, deck=(M, B, 2 * K)).platform
    assert stiffer.natural_frequency == pytest.approx(math.sqrt(2) * default.natural_frequency)


@pytest.mark.slow
def test_optimize_bridge_on_a_scenarios_deck(tmp_path):
    """A deck twice the Millennium's under 2000 walkers: the shipped N = 1000, 0.4x optimum."""
    from conftest import run_crowdbridge, write_scenario

    deck = write_scenario(tmp_path / 'double.yaml', '/bridge: {ros__parameters: {mass: 2.26e5, '
                          'damping: 2.2e4, stiffness: 9.46e6, damping_scale: 0.4}}')
    r = run_crowdbridge('optimize', 'bridge', '--scenario', deck, '--pedestrians', 2000,
                        '--from', library.path('bridge_n1000_d0.4'), '--json', timeout=300)
    assert r.returncode == 0, r.stderr
    shipped = library.load('bridge_n1000_d0.4').summary
    out = json.loads(r.stdout)
    assert out['cost_of_transport'] == pytest.approx(shipped['cost_of_transport'], rel=1e-6)
    assert out['platform_amplitude'] == pytest.approx(shipped['platform_amplitude'], rel=1e-5)
    r = run_crowdbridge('optimize', 'planar', '--scenario', deck)
    assert r.returncode == 2 and '--scenario gives the bridge problem its deck' in r.stderr
