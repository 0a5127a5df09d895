"""Running extrema of the applied torque over every integration step.

A log at 1 ms misses the peaks of a transient that lasts a fraction of a millisecond (e3's
|τ3| peaks at 0.43 ms). The loop therefore keeps, per joint, the largest |τ| of every step
since the previous logged row, and its time, and writes them into that row's ``tau_peak`` and
``tau_peak_t`` series; the NumPy path and the compiled kernel keep the same.

Only each step's first stage counts: it is evaluated at the accepted state ``x(t_k)``. The
later stages of a Rosenbrock W-method are evaluated at internal states that are not
approximations of the solution on a stiff loop: on e3 at 1 ms their |τ3| reaches 4.47 N m where
a 1 µs RK4 run peaks at 1.513 N m. A peak is resolved by a smaller step, not by those stages
(:func:`flapwing_pin.sim.transient.refine_start`).
"""

from __future__ import annotations

import numpy as np

EMPTY = -1.0  # below any |τ|: the first step of an interval always replaces it


class StepPeaks:
    """Largest ``|τ_j|`` and its time since the last :meth:`flush`, per joint."""

    def __init__(self, n: int):
        self.value = np.full(n, EMPTY)
        self.time = np.full(n, np.nan)

    def update(self, t: float, tau: np.ndarray) -> None:
        """Take one step's applied torque at time ``t`` [s]."""
        magnitude = np.abs(tau)
        larger = magnitude > self.value
        self.value[larger] = magnitude[larger]
        self.time[larger] = t

    def flush(self) -> tuple[np.ndarray, np.ndarray]:
        """``(|τ| maxima [N m], their times [s])`` of the interval; starts the next one."""
        out = self.value.copy(), self.time.copy()
        self.value[:] = EMPTY
        self.time[:] = np.nan
        return out
