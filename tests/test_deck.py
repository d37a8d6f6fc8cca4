"""The deck's exact discretisation against closed-form solutions."""

import math

import numpy as np
import pytest

from bridge_node.deck import DeckIntegrator, DeckParameters, free_decay
from crowdbridge_protocol.deck_motion import amplitude_and_phase


def step_through(integ, y, v, n, force=0.0):
    ys = np.empty(n + 1)
    ys[0] = y
    for k in range(n):
        y, v = integ.advance(y, v, force)
        ys[k + 1] = y
    return ys, v


@pytest.mark.parametrize('damping_scale', [1.0, 0.0, 400.0])  # under-, un- and over-damped
def test_free_decay_matches_the_closed_form(damping_scale):
    deck = DeckParameters.scaled(1.13e5, 1.1e4, 4.73e6, damping_scale=damping_scale)
    h, n = 0.01, 6000
    integ = DeckIntegrator(deck, h)
    ys, _ = step_through(integ, 0.05, 0.01, n)
    exact = free_decay(deck, 0.05, 0.01, h * np.arange(n + 1))
    scale = np.max(np.abs(exact))
    assert np.max(np.abs(ys - exact)) / scale < 1e-9


def test_constant_force_settles_at_the_static_deflection():
    deck = DeckParameters(1.13e5, 1.1e4 * 20, 4.73e6)
    ys, v = step_through(DeckIntegrator(deck, 0.01), 0.0, 0.0, 20000, force=1000.0)
    assert ys[-1] == pytest.approx(1000.0 / 4.73e6, rel=1e-9)
    assert abs(v) < 1e-12


def test_free_mass_receives_exactly_the_impulse():
    deck = DeckParameters(2.0, 0.0, 0.0)
    integ = DeckIntegrator(deck, 0.1)
    y, v = integ.advance(0.0, 0.0, 3.0)
    assert v == pytest.approx(3.0 * 0.1 / 2.0, rel=1e-14)
    assert y == pytest.approx(0.5 * 1.5 * 0.1 ** 2, rel=1e-12)


def test_undamped_deck_conserves_energy_over_many_periods():
    deck = DeckParameters(1.13e5, 0.0, 4.73e6)
    integ = DeckIntegrator(deck, 0.01)
    y, v = 0.02, 0.0
    for _ in range(100_000):
        y, v = integ.advance(y, v, 0.0)
    energy = 0.5 * deck.mass * v * v + 0.5 * deck.stiffness * y * y
    assert energy == pytest.approx(0.5 * deck.stiffness * 0.02 ** 2, rel=1e-9)


def test_millennium_bridge_numbers():
    deck = DeckParameters()
    assert deck.natural_frequency / (2 * math.pi) == pytest.approx(1.03, abs=0.005)
    assert deck.damping_ratio == pytest.approx(0.0075, abs=0.0002)


@pytest.mark.parametrize('kw', [dict(mass=0.0), dict(mass=-1.0), dict(damping=-1.0),
                                dict(stiffness=-5.0), dict(mass=math.nan)])
def test_bad_deck_parameters_are_refused(kw):
    with pytest.raises(ValueError):
        DeckParameters(**kw)
    with pytest.raises(ValueError):
        DeckIntegrator(DeckParameters(), 0.0)


def test_amplitude_and_phase_invert_a_harmonic_motion():
    w, a, psi = 6.47, 0.03, 1.2
    amp, ph = amplitude_and_phase(a * math.sin(psi), a * w * math.cos(psi), w)
    assert amp == pytest.approx(a, rel=1e-12)
    assert ph == pytest.approx(psi, rel=1e-12)


def test_the_crowds_forces_and_work_are_recovered_from_the_deck_states():
    """Forces inverted from consecutive states; their work is the deck's energy balance."""
    rng = np.random.default_rng(5)
    n, h = 4000, 0.01
    forces = 2000.0 * np.sin(2 * math.pi * 1.0 * h * np.arange(n)) + rng.normal(0, 500.0, n)
    for deck in (DeckParameters(1.13e5, 0.0, 4.73e6), DeckParameters(1.13e5, 1.1e4, 4.73e6)):
        integ = DeckIntegrator(deck, h)
        y, v = np.zeros(n + 1), np.zeros(n + 1)
        y[0] = 0.01
        for k in range(n):
            y[k + 1], v[k + 1] = integ.advance(y[k], v[k], forces[k])
        np.testing.assert_allclose(integ.forces(y, v), forces, rtol=0, atol=1e-6)
        work = integ.crowd_work(y, v)
        energy = 0.5 * deck.mass * v ** 2 + 0.5 * deck.stiffness * y ** 2
        dissipated = deck.damping * np.sum((v[:-1] ** 2 + v[1:] ** 2) / 2) * h   # trapezoid
        balance = energy[-1] - energy[0] + dissipated
        assert work.sum() == pytest.approx(balance, rel=1e-9 if deck.damping == 0 else 1e-3)
        assert abs(balance) > 100.0                          # J: a balance worth checking
