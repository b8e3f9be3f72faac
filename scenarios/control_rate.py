"""The control rate apart from the engine step: the controller runs every N engine steps and its
torque is held over them, so the engine step can change without changing the controller's sampling."""

from __future__ import annotations

TOLERANCE = 1e-6  # relative: 1/3 ms written as 0.000333333 divides 1 ms only up to its rounding


def substeps(rate: float, dt: float) -> int:
    """Engine steps per control tick: period / dt for a control period 1 / rate that dt divides,
    1 for a dt longer than the period (the controller then runs at the engine step's rate)."""
    period = 1.0 / rate
    if dt >= period * (1.0 - TOLERANCE):
        return 1
    n = round(period / dt)
    if abs(n * dt - period) > TOLERANCE * period:
        raise ValueError(
            f"dt = {dt:g} s does not divide the control period 1 / controller.rate = {period:g} s "
            f"({period / dt:.4g} steps); use dt = {period:g} / N s, e.g. {period / n:g} s, or another controller.rate"
        )
    return n


def at_step_rate(rate: float, dt: float) -> bool:
    """The engine step is longer than the control period: the controller runs once a step, slower than `rate`."""
    return dt > (1.0 + TOLERANCE) / rate


__all__ = ["TOLERANCE", "at_step_rate", "substeps"]
