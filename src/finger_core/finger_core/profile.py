"""The minimum-jerk (quintic) time profile of the Section 4.2 point-to-point motion.

One implementation, used by the impedance controller's desired trajectory
(``impedance_controller.trajectory``) and by the simulator's default surface placement
(``hand_sim_node.sim_config.tip_on_min_jerk``).
"""
from __future__ import annotations


def min_jerk(tau: float) -> tuple[float, float, float]:
    """Normalized quintic s(τ) = 10τ³ - 15τ⁴ + 6τ⁵ on τ ∈ [0, 1] (clamped outside), with
    zero velocity and acceleration at both ends: ``(s, ds/dτ, d²s/dτ²)``, dimensionless
    plain floats (divide by the duration T once / twice for 1/s, 1/s²)."""
    if tau <= 0.0:
        return 0.0, 0.0, 0.0
    if tau >= 1.0:
        return 1.0, 0.0, 0.0
    t2 = tau * tau
    s = t2 * tau * (10.0 - 15.0 * tau + 6.0 * t2)
    ds = 30.0 * t2 * (1.0 - tau) ** 2
    dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau)
    return s, ds, dds


def min_jerk_fraction(t: float, duration: float) -> float:
    """s(t / duration) of :func:`min_jerk`: the fraction in [0, 1] of the motion done at time
    ``t`` s of a motion lasting ``duration`` s > 0."""
    return min_jerk(t / duration)[0]
