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


def test_torques_orders_of_magnitude_beyond_the_effort_limits_are_flagged(tmp_path, capsys):
    from flapwing_pin.cli import main as cli_main

    assert cli_main(["run", "e3", "--duration", "0.2", "--set", "controller.GD=1e12",
                     "--out", str(tmp_path / "r"), "--quiet", "--no-figures"]) == 0
    out = capsys.readouterr().out
    assert "NOT A PHYSICAL RESULT" in out and "theta2" in out
    import json

    flagged = json.loads((tmp_path / "r" / "metrics.json").read_text())["effort_exceeded"]
    assert flagged["implausible"] and flagged["ratio_max"] > 1e6


def test_torques_within_the_effort_limits_are_not_flagged(result):
    metrics = compute_metrics(result)
    peaks = metrics["peak_torque_Nm"]["all"]
    limits = result.config["plant"]["model"]["effort_limits"]
    assert all(p <= e for p, e in zip(peaks, limits, strict=True))
    assert "effort_exceeded" not in metrics


def test_a_peak_beyond_one_limit_is_reported_by_its_ratio(result):
    limits = result.config["plant"]["model"]["effort_limits"]
    peaks = compute_metrics(result)["peak_torque_Nm"]["all"]
    result.config["plant"]["model"]["effort_limits"] = [peaks[0] / 2] + limits[1:]
    flagged = compute_metrics(result)["effort_exceeded"]
    name = result.config["joint_names"][0]
    assert flagged["joints"] == {name: pytest.approx(2.0)}
    assert not flagged["implausible"]
    result.config["plant"]["model"]["effort_limits"] = limits
