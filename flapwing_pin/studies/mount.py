"""Icarus on its wind-tunnel mount: stroke-mean loads over a grid, and a force-balance trim.

Studies of the mounted bird (``scripts/icarus_study.py`` draws them, docs/icarus.md reports
them), kept apart from the library: they compose :func:`~flapwing_pin.flight.loads.prescribed_loads`
and are not used by any simulation. The level-flight trim the flight controller uses is
:func:`flapwing_pin.flight.trim.analyse`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from ..flight.loads import StrokeLoads, body_pose, prescribed_loads


def sweep(free, aero, coefficients, amplitudes, frequencies, pitch=0.0, twist=0.0,
          samples=120) -> dict:
    """Stroke-mean lift, thrust and moments over a grid of amplitudes [rad] × frequencies [Hz]."""
    shape = (len(amplitudes), len(frequencies))
    out = {k: np.zeros(shape) for k in ("lift", "thrust", "pitching", "rolling", "yawing")}
    for i, amp in enumerate(amplitudes):
        for j, freq in enumerate(frequencies):
            loads = prescribed_loads(free, aero, coefficients, amp, freq, pitch, twist, samples)
            out["lift"][i, j] = loads.lift
            out["thrust"][i, j] = loads.thrust
            out["pitching"][i, j] = loads.pitching_moment
            out["rolling"][i, j] = loads.rolling_moment
            out["yawing"][i, j] = loads.yawing_moment
    out["amplitudes"] = np.asarray(amplitudes)
    out["frequencies"] = np.asarray(frequencies)
    return out


@dataclass(frozen=True)
class TrimResult:
    """Outcome of :func:`trim_search`."""

    found: bool
    amplitude: float  # [rad]
    frequency: float  # [Hz]
    pitch: float  # [rad]
    twist: float  # [rad]
    residual: np.ndarray  # world (x, z) force imbalance over weight
    loads: StrokeLoads
    message: str


def trim_search(free, aero, coefficients, bounds=None, tolerance=0.02, samples=60,
                starts=((0.5, 3.8, 0.1, 0.1), (0.3, 5.0, 0.0, 0.2), (0.8, 3.0, 0.2, -0.1)),
                ) -> TrimResult:
    """Flapping amplitude, frequency, wing twist and body pitch balancing weight and drag.

    Solves ``mean F_x = 0`` and ``mean F_z = W`` (world axes, body at rest in the tunnel wind)
    by bounded least squares from a few starts. The moment balance is reported, not imposed.
    ``found`` is True when both residuals are within ``tolerance`` of the weight.
    """
    weight = free.spec.mass * -free.spec.gravity[2]
    lower, upper = bounds or ((math.radians(5), 1.0, math.radians(-30), math.radians(-30)),
                              (math.radians(60), 8.0, math.radians(30), math.radians(30)))

    def residual(x):
        amp, freq, pitch, twist = x
        loads = prescribed_loads(free, aero, coefficients, amp, freq, pitch, twist, samples)
        rot = free.frame_placement(np.concatenate([body_pose(pitch), free.home()[7:]]),
                                   free.spec.root_link)[:3, :3]
        world = rot @ loads.aero_force
        return np.array([world[0], world[2] - weight]) / weight

    best = None
    for start in starts:
        sol = least_squares(residual, np.clip(start, lower, upper), bounds=(lower, upper),
                            xtol=1e-6, ftol=1e-8, max_nfev=60)
        if best is None or sol.cost < best.cost:
            best = sol
    amp, freq, pitch, twist = best.x
    loads = prescribed_loads(free, aero, coefficients, amp, freq, pitch, twist, samples)
    found = bool(np.all(np.abs(best.fun) <= tolerance))
    msg = ("trim found" if found else
           f"no trim within the bounds: best force imbalance {np.abs(best.fun).max():.3g} W")
    return TrimResult(found, float(amp), float(freq), float(pitch), float(twist),
                      best.fun.copy(), loads, msg)
