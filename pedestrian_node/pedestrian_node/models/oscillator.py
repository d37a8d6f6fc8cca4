"""Phase-oscillator pedestrians of Strogatz et al., Nature 438, 43 (2005).

The baseline walker model: its critical crowd size is known analytically,
so the co-simulation can be proven right before the energy-optimal walkers
arrive.  Each walker ``i`` has a gait phase ``theta_i`` and pushes the deck
sideways with ``G sin(theta_i)``; it drifts at its own frequency
``Omega_i`` and is pulled toward the deck's phase ``Psi``:

    theta_i' = Omega_i + C A sin(Psi - theta_i + alpha)

with ``A``, ``Psi`` the deck's amplitude and phase defined by
``y = A sin Psi``, ``y' = A Omega_0 cos Psi`` (``Omega_0`` the deck's natural
angular frequency).

**[choice]** Within a coupling step ``[t_k, t_k + h)`` the deck is taken to
move as a free harmonic oscillation from the state it publishes at ``t_k``:
``A`` fixed, ``Psi = Psi_k + Omega_0 (t - t_k)``.  The phases are advanced by
one classical Runge-Kutta step, and the mean force over the step is
Simpson's rule on ``G sin theta`` at start, RK midpoint and end.
"""

from __future__ import annotations

import math

import numpy as np

from .base import CrowdModel, CrowdReply, DeckSample, WalkerParameter

TWO_PI = 2.0 * math.pi


class OscillatorCrowd(CrowdModel):
    """Strogatz phase oscillators, one array slot per walker."""

    name = 'oscillator'
    parameters = (
        WalkerParameter('lateral_frequency', 'rad/s', None, 0.0, False,
                        'Omega_i, natural frequency of the lateral gait cycle'),
        WalkerParameter('initial_phase', 'rad', None, description='theta_i at joining'),
        WalkerParameter('force_amplitude', 'N', 30.0, 0.0, True,
                        'G, amplitude of the lateral foot force'),
        WalkerParameter('coupling', '1/(m s)', 16.0, 0.0, True,
                        'C, sensitivity of the gait phase to deck motion'),
        WalkerParameter('phase_lag', 'rad', math.pi / 2, description='alpha'),
    )

    def __init__(self, walkers, deck_natural_frequency):
        super().__init__(walkers, deck_natural_frequency)
        self.theta = np.array(walkers['initial_phase'], dtype=float)
        self.omega = np.asarray(walkers['lateral_frequency'], dtype=float)
        self.G = np.asarray(walkers['force_amplitude'], dtype=float)
        self.CA_scale = np.asarray(walkers['coupling'], dtype=float)
        self.alpha = np.asarray(walkers['phase_lag'], dtype=float)

    def step(self, deck: DeckSample, h: float, active: np.ndarray) -> CrowdReply:
        w0 = self.deck_natural_frequency
        amplitude = math.hypot(deck.position, deck.velocity / w0)
        psi = math.atan2(w0 * deck.position, deck.velocity)
        ca = self.CA_scale * amplitude
        omega, alpha, th = self.omega, self.alpha, self.theta

        def rate(dt, theta):
            return omega + ca * np.sin(psi + w0 * dt - theta + alpha)

        k1 = rate(0.0, th)
        k2 = rate(0.5 * h, th + 0.5 * h * k1)
        k3 = rate(0.5 * h, th + 0.5 * h * k2)
        k4 = rate(h, th + h * k3)
        th_mid = th + 0.5 * h * k2
        th_end = th + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        force = self.G * (np.sin(th) + 4.0 * np.sin(th_mid) + np.sin(th_end)) / 6.0

        self.theta = np.where(active, np.mod(th_end, TWO_PI), th)
        continuous = np.where(active, force, 0.0)
        return CrowdReply(phase=self.theta.copy(), continuous=continuous,
                          impulsive=np.zeros_like(continuous))
