"""The metabolic cost of one stride (``docs/model.md`` section 7), non-dimensional.

Cost of transport = (resting + stance work + stance force + swing) / stride
length, per unit ``m g`` per unit distance.
"""

from __future__ import annotations

RESTING_RATE = 0.04675        # 1.4 W/kg in units of m g sqrt(g l)
POSITIVE_EFFICIENCY = 0.25
NEGATIVE_EFFICIENCY = 1.2
FORCE_COEFFICIENT = 0.026     # per unit of integral F dt
FOOT_MASS = 0.05              # fraction of body mass


def resting(stride_time):
    return RESTING_RATE * stride_time


def stance_work(positive_work, negative_work):
    """``W_pos / 0.25 + |W_neg| / 1.2`` (``negative_work`` <= 0)."""
    return positive_work / POSITIVE_EFFICIENCY - negative_work / NEGATIVE_EFFICIENCY


def stance_force(force_integral):
    return FORCE_COEFFICIENT * force_integral


def swing(stride_length, step_time):
    """One step's swing: accelerate the foot over one stride length in one step, and stop it.

    **[choice]** ``(1/2) m_foot v^2 (1/0.25 + 1/1.2)`` with ``v`` = stride length /
    step time (docs/model.md section 7 explains why this reading).
    """
    v = stride_length / step_time
    return 0.5 * FOOT_MASS * v ** 2 * (1 / POSITIVE_EFFICIENCY + 1 / NEGATIVE_EFFICIENCY)
