"""The start of a run again at a finer step: the initial transient's peaks, resolved.

A closed loop as stiff as the thesis's (G_D = I on joint inertias near 1.5e-5 kg m²) has torque
peaks within the first millisecond: e3's |τ3| peaks at 0.43 ms and |τ4| at 27 µs, between the
samples of a 1 ms step. :func:`refine_start` reruns the first ``window`` seconds of a
simulation at a step ``dt``; :func:`~flapwing_pin.sim.metrics.compute_metrics` takes that run's
peaks for those seconds and the full run's for the rest.
"""

from __future__ import annotations

import dataclasses

from ..errors import FlapwingValueError
from .result import SimulationResult
from .simulator import Simulation

START_WINDOW_S = 0.05  # [s] covers e1-e4's fast transient (over within ~1 ms) many times over
START_DT_S = 1e-5  # [s] e3's peaks within 0.4 % of a 1 µs RK4 run (tests/test_transient.py)


def refine_start(sim: Simulation, window: float = START_WINDOW_S,
                 dt: float = START_DT_S) -> SimulationResult:
    """The first ``window`` seconds of ``sim`` at the step ``dt`` (logged every step).

    The same plant, controller, reference and initial state with the same integrator; only the
    step, the logging period and the duration change.

    Raises
    ------
    FlapwingValueError
        A step not finer than the run's, or a run with measurement noise (its noise is drawn
        once per step of the run, so a finer run would see other noise).
    """
    s = sim.settings
    if not 0 < dt < s.dt:
        raise FlapwingValueError(f"a refined start needs a step below the run's dt = {s.dt} s, "
                                 f"got {dt!r}")
    if sim.noise is not None:
        raise FlapwingValueError("the start of a run with measurement noise cannot be refined: "
                                 "its noise is drawn once per step")
    settings = dataclasses.replace(s, duration=min(window, s.duration), dt=dt, log_dt=dt)
    fine = Simulation(sim.plant, sim.controller, sim.trajectory, settings, q0=sim.q0, v0=sim.v0,
                      omega0=sim.omega0, omega_true=sim.omega_true, experiment=sim.experiment)
    return fine.run()
