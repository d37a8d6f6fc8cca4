"""The Strogatz onset measured on the co-simulation, against the analytic N_c.

The sweep runs on the in-process reference loop, which test_ros_integration
proves bit-identical to a run over DDS.
"""

import math
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest

from crowdbridge_bringup import analysis, reference, scenario
from crowdbridge_bringup.cli import SCENARIOS
from crowdbridge_bringup.sweep import analytic_critical_size

SIZES = [100, 130, 150, 160, 170, 180, 200, 240]


def steady(n):
    s = scenario.load(SCENARIOS / 'onset.yaml').with_overrides(pedestrians=n)
    states, order = reference.simulate(s)
    window = analysis.steady_window(states[:, 0])
    amp = analysis.envelope(states[:, 1], states[:, 2], s.deck_parameters().natural_frequency)
    return float(np.mean(amp[window])), float(np.mean(order[window]))


@pytest.mark.slow
def test_onset_is_within_ten_percent_of_the_analytic_critical_crowd_size():
    s = scenario.load(SCENARIOS / 'onset.yaml')
    nc = analytic_critical_size(s)
    assert math.isclose(nc, 149.06, abs_tol=0.05)
    with ProcessPoolExecutor(max_workers=2) as pool:
        results = list(pool.map(steady, SIZES))
    amp = np.array([r[0] for r in results])
    order = np.array([r[1] for r in results])
    onset = analysis.onset_crowd_size(SIZES, amp, order)
    assert abs(onset - nc) / nc < 0.10, (onset, nc, amp, order)
    below = np.array(SIZES) < 0.9 * nc
    above = np.array(SIZES) > 1.15 * nc
    assert np.all(amp[below] < 0.005) and np.all(order[below] < 0.2)
    assert np.all(amp[above] > 0.02) and np.all(order[above] > 0.4)
    # above onset, amplitude and order rise together with the crowd ...
    assert np.all(np.diff(amp[above]) > 0) and np.all(np.diff(order[above]) > 0)
    # ... along the square-root law of the locking balance
    law = analysis.synchronised_amplitude(np.array(SIZES)[above], nc, 16.0, 0.63)
    assert np.allclose(amp[above], law, rtol=0.10), (amp[above], law)
