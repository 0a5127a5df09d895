"""Torque peaks: the running maxima of every step, and the refined start against a 1 µs run.

The reference is RK4 at 1 µs over e3's first 20 ms, logged every 10 µs (the issue's set-up);
its peaks are read from its log, not from the maxima under test. Tolerance: 2 % on each peak
(the issue's), 10 µs on each peak's time (one logged sample of the reference).
"""

import numpy as np
import pytest

from flapwing_pin.errors import FlapwingValueError
from flapwing_pin.experiment.build import build_simulation, load_experiment
from flapwing_pin.sim.metrics import compute_metrics
from flapwing_pin.sim.peaks import StepPeaks
from flapwing_pin.sim.transient import refine_start

WINDOW = 0.02  # [s]


@pytest.fixture(scope="module")
def reference():
    cfg = load_experiment("e3", [f"simulation.duration={WINDOW}", "simulation.dt=1e-6",
                                 'simulation.integrator="rk4"', "simulation.log_dt=1e-5"])
    result = build_simulation(cfg).run()
    assert result.status == "ok"
    tau = np.abs(result["tau"])
    return tau.max(axis=0), result.t[np.argmax(tau, axis=0)]


def test_step_peaks_keep_the_largest_magnitude_and_its_time():
    peaks = StepPeaks(2)
    for t, tau in ((0.0, [1.0, -2.0]), (0.1, [-3.0, 1.0]), (0.2, [2.0, 0.5])):
        peaks.update(t, np.array(tau))
    value, when = peaks.flush()
    np.testing.assert_array_equal(value, [3.0, 2.0])
    np.testing.assert_array_equal(when, [0.1, 0.0])
    peaks.update(0.3, np.array([0.0, 0.0]))
    np.testing.assert_array_equal(peaks.flush()[0], [0.0, 0.0])


def test_e3_refined_peaks_match_a_1us_rk4_run(reference):
    ref_peak, ref_time = reference
    # τ2, τ3 and τ4 peak within the first millisecond; τ1's maximum is later, outside it.
    joints = [1, 2, 3]
    assert np.all(ref_time[joints] < 1e-3)
    sim = build_simulation(load_experiment("e3", ["simulation.duration=0.2"]))
    coarse = sim.run()
    resolved = compute_metrics(coarse, start=refine_start(sim, window=WINDOW))["peak_torque_Nm"]
    np.testing.assert_allclose(np.array(resolved["all"])[joints], ref_peak[joints], rtol=0.02)
    np.testing.assert_allclose(np.array(resolved["time_s"])[joints], ref_time[joints],
                               atol=1e-5)
    assert "the first 0.02 s at dt = 1e-05 s" in resolved["sampled"]
    # Without the refinement the 1 ms run misses |τ3| and |τ4| by more than the tolerance:
    # the comparison above can fail.
    plain = np.array(compute_metrics(coarse)["peak_torque_Nm"]["all"])
    assert np.all(np.abs(plain[[2, 3]] / ref_peak[[2, 3]] - 1) > 0.05)


def test_refine_start_refuses_a_coarser_step_and_noise():
    sim = build_simulation(load_experiment("e3", ["simulation.duration=0.01"]))
    with pytest.raises(FlapwingValueError, match="step below the run's dt"):
        refine_start(sim, dt=1e-3)
    noisy = build_simulation(load_experiment("e3", ["simulation.duration=0.01",
                                                    "noise={q_std=1e-4, v_std=1e-3, seed=3}"]))
    with pytest.raises(FlapwingValueError, match="measurement noise"):
        refine_start(noisy)
