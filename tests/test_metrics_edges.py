"""Metrics at their edges: a ratio whose divisor is zero is null, and says why."""

import numpy as np
import pytest

from flapwing_pin.experiment import build_simulation, load_experiment
from flapwing_pin.sim.metrics import compute_metrics


@pytest.fixture(scope="module")
def result():
    return build_simulation(load_experiment("e3", ["simulation.duration=0.05"])).run()


def test_a_lyapunov_function_starting_at_zero_has_no_relative_increase(result):
    result.series["lyapunov"] = np.linspace(0.0, 2.0, result.t.size)
    metrics = compute_metrics(result)
    assert metrics["lyapunov_max_increase"] == pytest.approx(2.0 / (result.t.size - 1))
    assert metrics["lyapunov_max_increase_relative"] is None
    assert "V(t0) = 0" in metrics["lyapunov_max_increase_relative_note"]


def test_a_lyapunov_function_starting_above_zero_has_its_ratio(result):
    result.series["lyapunov"] = np.linspace(4.0, 6.0, result.t.size)
    metrics = compute_metrics(result)
    step = 2.0 / (result.t.size - 1)
    assert metrics["lyapunov_max_increase_relative"] == pytest.approx(step / 4.0, rel=1e-12)
    assert "lyapunov_max_increase_relative_note" not in metrics
