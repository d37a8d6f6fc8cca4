"""Compiled kernels return numpy's translation to the last bit, or are not used."""

import os
import subprocess
import sys

import casadi as ca
import numpy as np
import pytest

from pedestrian_node.gait import compiled_code
from pedestrian_node.gait.compiled_code import compiled_function
from pedestrian_node.gait.numpy_code import numpy_function

needs_cc = pytest.mark.skipif(compiled_code.shutil.which('cc') is None, reason='no C compiler')


@pytest.fixture(autouse=True)
def _own_cache(tmp_path, monkeypatch):
    monkeypatch.setenv('XDG_CACHE_HOME', str(tmp_path))
    monkeypatch.delenv(compiled_code.KERNELS, raising=False)


def _walkers(n, seed):
    from pedestrian_node.gait import biped
    rng = np.random.default_rng(seed)
    s = rng.normal(0.0, 0.3, (biped.NX, n))
    s[biped.Y] = 0.95 + 0.03 * rng.standard_normal(n)
    return s, rng.normal(0.0, 0.2, (2, n)), rng


@needs_cc
def test_every_exact_operation_compiles_to_numpys_numbers_nan_included():
    x = ca.SX.sym('x', 3)
    a = ca.SX.sym('a')
    y = ca.vertcat(x[0] + x[1], x[1] - a, x[2] * a, x[0] / (1 + x[2] ** 2),
                   ca.sqrt(x[2] ** 2 + 1), -x[0], 2 * x[1], ca.fabs(x[2]), ca.fmin(x[0], x[1]),
                   ca.fmax(x[0], a), x[1] ** 3, 1 / (2 + a), ca.sqrt(x[0]))
    f = ca.Function('exact', [x, a], [y, ca.dot(x, x)])
    compiled, translated = compiled_function(f), numpy_function(f)
    assert compiled is not None
    cols = np.random.default_rng(0).normal(size=(3, 40))
    cols[0, :5] = np.nan                       # numpy's maximum and minimum keep a NaN
    cols[1, 5:8] = [0.0, -0.0, np.inf]
    scal = np.random.default_rng(1).normal(size=40)
    scal[8] = np.nan
    with np.errstate(invalid='ignore'):
        for mine, theirs in zip(compiled(cols, scal), translated(cols, scal), strict=True):
            np.testing.assert_array_equal(mine, theirs)
            assert mine.shape == theirs.shape
        # a scalar argument as one number, a view with strides, a single column
        np.testing.assert_array_equal(compiled(cols, 0.5)[0], translated(cols, 0.5)[0])
        view = cols[:, ::3]
        np.testing.assert_array_equal(compiled(view, scal[::3])[0], translated(view, scal[::3])[0])
        np.testing.assert_array_equal(compiled(cols[:, :1], scal[:1])[1],
                                      translated(cols[:, :1], scal[:1])[1])
        # reversed, and a float64 field of a packed record array (strides not of doubles)
        np.testing.assert_array_equal(compiled(cols[:, ::-1], scal[::-1])[0],
                                      translated(cols[:, ::-1], scal[::-1])[0])
        packed = np.zeros(40, dtype=[('flag', 'u1'), ('a', '<f8')])
        packed['a'] = scal
        np.testing.assert_array_equal(compiled(cols, packed['a'])[0], translated(cols, scal)[0])


@needs_cc
def test_the_walkers_kernels_are_compiled_and_their_numbers_are_numpys():
    from pedestrian_node.gait import biped
    from pedestrian_node.walker import stance
    s, foot, rng = _walkers(60, 3)
    acc, dt, push = rng.normal(0, 0.5, 60), rng.uniform(0, 0.05, 60), rng.uniform(0, 0.3, 60)
    foot_, acc_, push_, dt_ = (ca.SX.sym('foot', 2), ca.SX.sym('zpdd'), ca.SX.sym('push'),
                               ca.SX.sym('dt'))
    s_ = ca.SX.sym('s', biped.NX)
    rhs = numpy_function(ca.Function('rhs', [s_, foot_, acc_],
                                     [biped.prescribed_stance_rhs(s_, foot_, acc_)]))
    assert compiled_code.is_compiled(stance.step)
    numpy_step = biped.rk4(lambda tau, x: rhs(x, foot, acc), s, dt)
    np.testing.assert_array_equal(stance.step(s, foot, acc, dt), numpy_step)
    plan = stance.still_deck_steps(3)(s, foot, 0.2)
    x = s
    for _ in range(3):
        x = biped.rk4(lambda tau, y: rhs(y, foot, np.zeros(60)), x, 0.2)
    np.testing.assert_array_equal(plan, x)
    pushed, work = biped.impulse(s_, foot_, (0.0, 0.0, 0.0), push_)
    impulse = numpy_function(ca.Function('p', [s_, foot_, push_], [pushed, work]))
    for mine, theirs in zip(stance.push_off(s, foot, push)[:2], impulse(s, foot, push),
                            strict=True):
        np.testing.assert_array_equal(mine, theirs)
    assert dt_ is not None


def test_an_inexact_operation_or_the_environment_keeps_numpys_translation(monkeypatch):
    x = ca.SX.sym('x')
    assert compiled_function(ca.Function('s', [x], [ca.sin(x)])) is None
    monkeypatch.setenv(compiled_code.KERNELS, 'numpy')
    assert compiled_function(ca.Function('t', [x], [2 * x])) is None
    monkeypatch.delenv(compiled_code.KERNELS)
    monkeypatch.setenv('CC', '/nonexistent/cc')
    assert compiled_function(ca.Function('u', [x], [3 * x])) is None
    g = compiled_code.column_function(ca.Function('v', [x], [4 * x]))
    np.testing.assert_array_equal(g(np.arange(3.0)), 4 * np.arange(3.0))


def test_nonsense_in_the_kernels_variable_is_refused_by_the_entry_scripts(domain, tmp_path,
                                                                        monkeypatch):
    from conftest import run_crowdbridge
    monkeypatch.setenv(compiled_code.KERNELS, 'fast')
    with pytest.raises(ValueError, match="must be compiled or numpy, got 'fast'"):
        compiled_code.kernels_setting()
    out = tmp_path / 'run'
    r = run_crowdbridge('run', '--pedestrians', '2', '--duration', '1', '--record', out,
                        '--no-progress', timeout=120)
    assert r.returncode == 2, r.stderr
    assert r.stderr.strip() == ("crowdbridge run: error: CROWDBRIDGE_KERNELS must be compiled "
                                "or numpy, got 'fast'")
    assert not out.exists()
    host = subprocess.run([os.path.join(os.path.dirname(sys.executable), 'pedestrian_node')],
                          capture_output=True, text=True, timeout=120)
    assert host.returncode != 0
    assert "pedestrian_node: error: CROWDBRIDGE_KERNELS must be compiled or numpy" in host.stderr


@needs_cc
def test_a_broken_compiler_says_so_and_numpy_takes_over(tmp_path, monkeypatch, capsys):
    broken = tmp_path / 'cc'
    broken.write_text('#!/bin/sh\necho "cc: out of luck" >&2\nexit 1\n')
    broken.chmod(0o755)
    monkeypatch.setenv('CC', str(broken))
    x = ca.SX.sym('x')
    assert compiled_function(ca.Function('w', [x], [5 * x])) is None
    assert 'out of luck' in capsys.readouterr().err


@needs_cc
def test_kernels_that_would_misread_numpys_arrays_are_not_used(monkeypatch, capsys):
    x = ca.SX.sym('x')
    f = ca.Function('layout', [x], [3 * x])
    assert compiled_code.is_compiled(compiled_function(f))       # numpy's layout, as read
    monkeypatch.setattr(compiled_code, '_reads_numpy', lambda library: False)
    assert compiled_function(f) is None
    assert 'not laid out as the kernels read them' in capsys.readouterr().err


@needs_cc
def test_arguments_of_the_wrong_shape_are_refused_not_read_past_their_end():
    x = ca.SX.sym('x', 3)
    a = ca.SX.sym('a')
    f = compiled_function(ca.Function('shape', [x, a], [x * a]))
    with pytest.raises(ValueError, match='argument 0'):
        f(np.zeros((2, 5)), np.zeros(5))
    with pytest.raises(ValueError, match='argument 1'):
        f(np.zeros((3, 5)), np.zeros(4))
    assert f(np.zeros((3, 0)), np.zeros(0)).shape == (3, 0)


@needs_cc
def test_a_crowd_walks_the_same_to_the_last_bit_on_either_kernels(tmp_path):
    # the same scenario in two processes, one told to keep numpy's translation
    script = '''
import hashlib, numpy as np
from crowdbridge_bringup import reference, scenario
from crowdbridge_bringup.scenario import SCENARIOS
s = scenario.load(SCENARIOS / 'biped.yaml').with_overrides(
    pedestrians=12, duration=3.0,
    walkers={'balance': {'distribution': 'shares',
                         'values': {'hof': 0.25, 'hof_timing': 0.25, 'deck': 0.25, 'body': 0.25}}})
run = reference.run(s)
strides = np.array([[t, *v] for t, _, v in run.strides], dtype=float)
print(hashlib.sha256(run.deck.tobytes() + strides.tobytes()).hexdigest(), len(strides),
      len(run.falls))
'''
    digests = []
    for kernels in ('compiled', 'numpy'):
        env = dict(os.environ, XDG_CACHE_HOME=str(tmp_path), CROWDBRIDGE_KERNELS=kernels)
        done = subprocess.run([sys.executable, '-c', script], env=env, capture_output=True,
                              text=True, timeout=600)
        assert done.returncode == 0, done.stderr[-2000:]
        digests.append(done.stdout.split())
    assert digests[0] == digests[1]
    assert list((tmp_path / 'crowdbridge' / 'kernels').glob('stance_step_*.so'))


@pytest.mark.parametrize('kernels', ['compiled', 'numpy'])
def test_the_planned_step_map_in_one_call_is_its_steps_one_after_the_other(kernels, monkeypatch):
    """push_off.law_step_map, composed into one function, against its steps run one by one
    (push-off, Hof's foot, heel-strike, stance, as the walkers ran them before), bit for bit."""
    if kernels == 'compiled' and compiled_code.shutil.which('cc') is None:
        pytest.skip('no C compiler')
    from pedestrian_node.gait.biped import VZ, ZP, ZPD, X, Y, Z
    from pedestrian_node.models.biped import controller
    from pedestrian_node.walker import balance, push_off, stance
    from pedestrian_node.walker.cycle import full_state, mirrored
    monkeypatch.setenv(compiled_code.KERNELS, kernels)
    gait, law = controller('planar').gait, balance.law('hof')
    step_map = push_off._step_map.__wrapped__(law, push_off.PLAN_INTERVALS)
    assert compiled_code.is_compiled(step_map) == (kernels == 'compiled')
    rng = np.random.default_rng(5)
    k = 400
    margin = rng.uniform(0.005, 0.05, k)
    x = push_off.law_fixed_point(gait, law, margin) * (1 + rng.normal(0.0, 0.2, (4, k)))
    x[3, :20] += 2.0                                   # too fast sideways: no foot to place
    push, side, dt = rng.uniform(0.0, 0.3, k), -1.0, gait.step_time / push_off.PLAN_INTERVALS
    s, _, _ = stance.push_off(full_state(*x), np.zeros((2, k)), push)
    zf = law.foot_placement(s[Z] - s[ZP], s[VZ] - s[ZPD], np.full(k, side), margin)
    reach = 1.0 - s[Y] ** 2 - (s[Z] - zf - s[ZP]) ** 2
    ok = reach > 0.0
    foot = np.array([s[X] + np.sqrt(np.where(ok, reach, 0.0)), zf])
    s = np.array(stance.heel_strike(s, foot)[0])
    s[8:] = 0.0
    expected = mirrored(stance.still_deck_steps(push_off.PLAN_INTERVALS)(s, foot, dt), foot,
                        -1.0, False)
    got, got_reach = step_map(x, push, margin, side, dt)
    assert 0 < (~ok).sum() < k // 4
    assert got[:, ok].tobytes() == expected[:, ok].tobytes()
    assert got_reach.tobytes() == reach.tobytes()
    assert np.isnan(push_off.law_step_map(gait, law, x, push, margin)[:, ~ok]).all()


def test_as_written_builds_what_it_is_told_and_restores_casadis_simplification():
    from pedestrian_node.gait.numpy_code import as_written
    a, y = ca.SX.sym('a'), ca.SX.sym('y')
    assert str((a / y) * y) == 'a'                     # CasADi's own: a rounding lost
    with as_written():
        assert str((a / y) * y) == '((a/y)*y)'
    assert ca.GlobalOptions.getSimplificationOnTheFly()
