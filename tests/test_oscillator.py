"""The Strogatz phase-oscillator walker against analytic results."""

import math

import numpy as np
import pytest

from crowdbridge_bringup.analysis import (
    critical_crowd_size,
    gaussian_density_at_mean,
    order_parameter,
)
from pedestrian_node.models import DeckSample, OscillatorCrowd, model_class


def crowd(omega, theta0, coupling=16.0, g=30.0):
    n = len(omega)
    return OscillatorCrowd({'lateral_frequency': np.asarray(omega, float),
                            'initial_phase': np.asarray(theta0, float),
                            'force_amplitude': np.full(n, g), 'coupling': np.full(n, coupling),
                            'phase_lag': np.full(n, math.pi / 2)}, 6.47)


def test_a_still_deck_leaves_each_walker_at_its_own_frequency():
    c = crowd([6.0, 7.0], [0.3, 1.0])
    h = 0.01
    still = DeckSample(0, 0.0, 0.0, 0.0)
    theta = np.array([0.3, 1.0])
    for _ in range(100):
        reply = c.step(still, h, np.array([True, True]))
        # mean of G sin(theta0 + Omega t) over the step, analytically
        exact = 30.0 * (np.cos(theta) - np.cos(theta + np.array([6.0, 7.0]) * h)) \
            / (np.array([6.0, 7.0]) * h)
        assert reply.continuous == pytest.approx(exact, rel=1e-7, abs=1e-9)
        theta = theta + np.array([6.0, 7.0]) * h
    assert reply.phase == pytest.approx(np.mod(theta, 2 * math.pi), abs=1e-9)


def test_inactive_walkers_neither_move_nor_push():
    c = crowd([6.0, 7.0], [0.3, 1.0])
    reply = c.step(DeckSample(0, 0.01, 0.0, 0), 0.01, np.array([True, False]))
    assert reply.continuous[1] == 0.0 and reply.phase[1] == 1.0
    assert reply.impulsive.tolist() == [0.0, 0.0]


def test_a_walker_locks_to_a_deck_swaying_within_its_locking_range():
    # |Omega - Omega_0| < C A: the phase difference to the deck settles.
    w0, amplitude = 6.47, 0.01
    for omega, locks in ((w0 + 0.9 * 16.0 * amplitude, True), (w0 + 1.5 * 16.0 * amplitude, False)):
        c = crowd([omega], [0.0])
        h, diffs = 0.01, []
        for k in range(20000):
            t = k * h
            deck = DeckSample(round(t * 1e9), amplitude * math.sin(w0 * t),
                              amplitude * w0 * math.cos(w0 * t), 0)
            reply = c.step(deck, h, np.array([True]))
            diffs.append(math.remainder(w0 * (t + h) - reply.phase[0], 2 * math.pi))
        drift = np.ptp(np.unwrap(diffs[-3000:]))
        assert (drift < 0.05) == locks, (omega, drift)


def test_critical_crowd_size_of_the_millennium_bridge():
    w0 = math.sqrt(4.73e6 / 1.13e5)
    nc = critical_crowd_size(1.1e4, w0, 30.0, 16.0, gaussian_density_at_mean(0.63))
    assert nc == pytest.approx(149.06, abs=0.05)
    # N_c scales with damping and inversely with G, C and the density
    assert critical_crowd_size(2.2e4, w0, 30.0, 16.0, gaussian_density_at_mean(0.63)) \
        == pytest.approx(2 * nc)


def test_order_parameter():
    assert order_parameter(np.zeros(10)) == pytest.approx(1.0)
    assert order_parameter(np.linspace(0, 2 * math.pi, 100, endpoint=False)) < 1e-12
    assert order_parameter([0.0, math.pi]) < 1e-15


def test_the_phase_sum_is_the_same_however_the_batches_come_and_it_is_read():
    """Batch by batch, read between batches or only at the end: the sum of exp(i phase)."""
    from crowdbridge_protocol.order import PhaseSum
    rng = np.random.default_rng(3)
    batches = [rng.uniform(0, 2 * math.pi, k) for k in (5, 1, 12, 7)]
    at_end, read_between = PhaseSum(), PhaseSum()
    for k, b in enumerate(batches):
        at_end.add(b)
        read_between.add(b)
        assert read_between.order_parameter == pytest.approx(
            order_parameter(np.concatenate(batches[:k + 1])), abs=1e-14)
    assert at_end.count == read_between.count == 25
    assert at_end.total == read_between.total
    assert at_end.total == pytest.approx(np.exp(1j * np.concatenate(batches)).sum(), abs=1e-12)
    assert math.isnan(PhaseSum().order_parameter)


def test_unknown_model_is_refused_by_name():
    with pytest.raises(ValueError, match='known models: biped, oscillator'):
        model_class('energy_optimal_v0')


def textbook_step(theta, omega, ca, alpha, psi, w0, h, g):
    """Classical RK4 of theta' = Omega + C A sin(Psi + w0 t - theta + alpha), Simpson force."""
    def rate(dt, th):
        return omega + ca * np.sin(psi + w0 * dt - th + alpha)
    k1 = rate(0.0, theta)
    k2 = rate(h / 2, theta + h / 2 * k1)
    k3 = rate(h / 2, theta + h / 2 * k2)
    k4 = rate(h, theta + h * k3)
    end = theta + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    force = g * (np.sin(theta) + 4 * np.sin(theta + h / 2 * k2) + np.sin(end)) / 6
    return end, force


def test_the_in_place_step_is_classical_rk4_with_simpson_force():
    rng = np.random.default_rng(5)
    n, w0, h = 50, 6.47, 0.01
    omega = rng.normal(w0, 0.63, n)
    c = OscillatorCrowd({'lateral_frequency': omega, 'initial_phase': rng.uniform(0, 6, n),
                         'force_amplitude': rng.uniform(20, 40, n),
                         'coupling': rng.uniform(8, 24, n),
                         'phase_lag': rng.uniform(0, 3, n)}, w0)
    theta = c.theta.copy()
    for k in range(400):
        y, v = 0.05 * math.sin(0.9 * w0 * k * h), 0.05 * 0.9 * w0 * math.cos(0.9 * w0 * k * h)
        active = rng.uniform(size=n) < 0.8
        reply = c.step(DeckSample(round(k * h * 1e9), y, v, 0.0), h, active)
        end, force = textbook_step(theta, omega, c.CA_scale * math.hypot(y, v / w0), c.alpha,
                                   math.atan2(w0 * y, v), w0, h, c.G)
        theta = np.where(active, np.mod(end, 2 * math.pi), theta)
        assert reply.continuous == pytest.approx(np.where(active, force, 0.0), abs=1e-11)
        assert np.abs(np.angle(np.exp(1j * (reply.phase - theta)))).max() < 1e-11


def test_phases_stay_in_one_turn_whatever_they_start_at_or_whichever_way_they_run():
    # A deck held at y = 5 cm (Psi = pi/2) with this phase lag pulls every phase
    # to -0.28 rad: walker 0 runs backwards through 0, walkers 1-2 start outside [0, 2 pi).
    n = 3
    c = OscillatorCrowd({'lateral_frequency': np.array([0.5, 6.0, 6.0]),
                         'initial_phase': np.array([0.2, 20.0, -1.0]),
                         'force_amplitude': np.full(n, 30.0), 'coupling': np.full(n, 400.0),
                         'phase_lag': np.full(n, -math.pi / 2 - 0.3)}, 6.47)
    wrapped = False
    for k in range(200):
        reply = c.step(DeckSample(k * 10_000_000, 0.05, 0.0, 0.0), 0.01, np.ones(n, bool))
        assert np.all((reply.phase >= 0.0) & (reply.phase < 2 * math.pi)), reply.phase
        wrapped |= reply.phase[0] > math.pi
    assert wrapped
