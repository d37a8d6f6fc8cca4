"""CasADi expressions translated to numpy code agree with CasADi, column by column."""

import casadi as ca
import numpy as np
import pytest

from pedestrian_node.gait.numpy_code import numpy_function


def test_every_supported_operation_agrees_with_casadi_on_every_column():
    x = ca.SX.sym('x', 3)
    a = ca.SX.sym('a')
    y = ca.vertcat(x[0] + x[1], x[1] - a, x[2] * a, x[0] / (1 + x[2] ** 2), ca.sqrt(x[2] ** 2 + 1),
                   -x[0], 2 * x[1], ca.fabs(x[2]), ca.sin(x[0]) * ca.cos(x[1]), ca.exp(-x[2] ** 2),
                   ca.log(1 + a ** 2), ca.fmin(x[0], x[1]), ca.fmax(x[0], a), x[1] ** 3,
                   1 / (2 + a))
    f = ca.Function('f', [x, a], [y, ca.dot(x, x), ca.DM.zeros(2, 1) + a * 0])
    g = numpy_function(f)
    rng = np.random.default_rng(0)
    cols = rng.normal(size=(3, 40))
    scal = rng.normal(size=40)
    rows, square, zeros = g(cols, scal)
    assert rows.shape == (15, 40) and square.shape == (40,) and zeros.shape == (2, 40)
    for j in range(40):
        expect = f(cols[:, j], scal[j])
        np.testing.assert_allclose(rows[:, j], np.asarray(expect[0]).ravel(), rtol=1e-14)
        np.testing.assert_allclose(square[j], float(expect[1]), rtol=1e-14)
    np.testing.assert_array_equal(zeros, 0.0)
    # a scalar argument may be one number for every column
    np.testing.assert_allclose(g(cols, 0.5)[0], g(cols, np.full(40, 0.5))[0])
    assert 'def f(a0, a1)' in g.source


def test_an_operation_without_translation_is_named():
    x = ca.SX.sym('x')
    with pytest.raises(NotImplementedError, match='ATAN2'):
        numpy_function(ca.Function('h', [x], [ca.atan2(x, 1 + x ** 2)]))


def test_only_sx_functions_translate():
    x = ca.MX.sym('x')
    with pytest.raises(TypeError, match='SX'):
        numpy_function(ca.Function('m', [x], [2 * x]))
