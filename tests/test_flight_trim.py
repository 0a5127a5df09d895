"""Icarus's trim orbit, its Floquet multipliers and the stroke-to-stroke controller.

The orbit is checked by integrating it (at the shooting's step and at half of it), the
monodromy matrix against finite differences of an independent integration (DOP853 of the same
equations), the neutral multipliers against the symmetries that force them, the controller by
its closed-loop multipliers and by flying: the full closed loop (adaptive inner loop, stroke
LQR) holds level flight from off the orbit, and the same run without the outer loop does not.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from flapwing_pin.aero.coefficients import stall_coefficients
from flapwing_pin.aero.quasi_steady import QuasiSteadyAero
from flapwing_pin.cli import main
from flapwing_pin.flight.control import (
    closed_loop_multipliers,
    controllability,
    linearise,
    lqr_gain,
)
from flapwing_pin.flight.loads import FLIGHT_GOALS
from flapwing_pin.flight.orbit import (
    CompiledBodyDynamics,
    local,
    monodromy,
    periodicity_defect,
    retract,
)
from flapwing_pin.flight.setup import trim_for
from flapwing_pin.flight.trim import neutral_subspace
from flapwing_pin.model import load_prototype
from flapwing_pin.runner import run_experiment

AIRSPEED = 11.0  # [m/s]
STEADY = 'aero.wind={kind="steady", mean=[-11.0, 0.0, 0.0]}'


@pytest.fixture(scope="module")
def trim():
    model = load_prototype("icarus", fixed_base=False)
    coefficients = stall_coefficients()
    aero = QuasiSteadyAero(model, wind=(-AIRSPEED, 0.0, 0.0))
    # The same cached analysis the flight experiments use (e9's weights are the defaults).
    from flapwing_pin.sim.config import FlightConfig

    flight = FlightConfig()
    analysis = trim_for(model, aero.sections, coefficients, AIRSPEED, flight.frequency_hz,
                        aero.rho, flight.state_weights, flight.input_weight,
                        flight.updates_per_stroke)
    return analysis, CompiledBodyDynamics(model, aero, coefficients)


def test_shooting_converges_from_the_averaged_trim(trim):
    analysis, _ = trim
    assert analysis.averaged["residual_mps2"] < 1e-9
    assert analysis.orbit.residual < 1e-10
    # The orbit is not the averaged trim: the body moves during the stroke.
    moved = [abs(analysis.orbit.parameters.as_degrees()[k] - analysis.averaged["parameters"][k])
             for k in ("amplitude_deg", "sweep_deg", "pronation_deg")]
    assert max(moved) > 0.1


def test_one_period_returns_to_the_start_at_two_step_sizes(trim):
    analysis, dyn = trim
    orbit = analysis.orbit
    assert periodicity_defect(dyn, orbit) < 1e-8
    assert periodicity_defect(dyn, orbit, 2 * orbit.steps_per_period) < 1e-8
    # Level flight: no net climb, drift or turn over the stroke (it returns to its start).
    law = dyn.law(orbit.frequency, orbit.parameters)
    end = dyn.flow(orbit.initial_state, 0.0, orbit.period, law, 2 * orbit.steps_per_period)
    np.testing.assert_allclose(end[:3], orbit.initial_state[:3], atol=1e-8)


def test_monodromy_matches_an_independent_integration(trim):
    analysis, dyn = trim
    orbit = analysis.orbit
    law = dyn.law(orbit.frequency, orbit.parameters)
    eps = 1e-5
    starts = np.concatenate([retract(orbit.initial_state, s * eps * np.eye(12)[j])
                             for j in range(12) for s in (1.0, -1.0)])

    def rate(t, xs):
        return np.concatenate([dyn.rate(t, x, law) for x in xs.reshape(-1, 13)])

    sol = solve_ivp(rate, (0.0, orbit.period), starts, method="DOP853", rtol=1e-11,
                    atol=1e-11)
    ends = sol.y[:, -1].reshape(12, 2, 13)
    independent = np.column_stack([
        (local(orbit.initial_state, ends[j, 0]) - local(orbit.initial_state, ends[j, 1]))
        / (2 * eps) for j in range(12)])
    scale = np.abs(independent).max()
    np.testing.assert_allclose(analysis.stroke_map.monodromy, independent, rtol=0,
                               atol=1e-5 * scale)


def test_symmetry_neutral_multipliers_are_one(trim):
    """Translations (x, y, z) and heading map to themselves: multipliers 1 to 1e-6.

    Heading is a symmetry of flight through uniform air; in the head wind it comes with the
    lateral drift ``U T`` per stroke per radian (a Jordan block), which is checked too.
    """
    analysis, _ = trim
    neutral = neutral_subspace(analysis.stroke_map.monodromy, analysis.orbit, AIRSPEED)
    assert neutral["fit_residual"] < 1e-6
    np.testing.assert_allclose(neutral["multipliers"], 1.0, atol=1e-6)
    assert neutral["heading_drift_m"] == pytest.approx(AIRSPEED * analysis.orbit.period,
                                                       rel=1e-6)
    # The other multipliers are away from 1: the orbit has an unstable mode.
    others = [abs(complex(*m["multiplier"])) for m in
              analysis.to_json()["modes"] if not m["kind"].startswith("neutral")]
    assert max(others) > 1.01


def test_stroke_map_is_controllable_and_the_lqr_stabilises_it(trim):
    analysis, _ = trim
    az, bz = analysis.stroke_map.augmented()
    report = controllability(az, bz)
    assert report["controllable"] and report["stabilisable"]
    assert np.abs(analysis.closed_loop).max() < 0.99
    # Without the lateral inputs (differential sweep, twist and pronation) the lateral modes
    # are lost.
    lateral_off = controllability(az, bz[..., [0, 1, 2, 3, 6]])
    assert not lateral_off["stabilisable"]


def test_updates_within_the_stroke_split_the_monodromy(trim):
    """With N updates per stroke, the phase transition matrices multiply to the monodromy."""
    analysis, dyn = trim
    split = linearise(dyn, analysis.orbit, updates=4)
    assert split.A.shape == (4, 12, 12)
    whole = monodromy(dyn, analysis.orbit)
    np.testing.assert_allclose(split.monodromy, whole, rtol=0,
                               atol=1e-6 * np.abs(whole).max())
    az, bz = split.augmented()
    gains = lqr_gain(az, bz)
    assert gains.shape == (4, 8, 22)
    assert np.abs(closed_loop_multipliers(az, bz, gains)).max() < 0.99
    assert controllability(az, bz)["stabilisable"]


def test_trim_command_writes_trim_json(tmp_path, capsys):
    assert main(["trim", "icarus", "--out", str(tmp_path / "t"), "--quiet"]) == 0
    data = json.loads((tmp_path / "t" / "trim.json").read_text())
    for key in ("period_s", "parameters", "initial_state", "orbit_residual",
                "floquet_open_loop", "floquet_closed_loop", "modes"):
        assert key in data
    assert data["period_s"] == pytest.approx(1 / 3.8)
    assert len(data["floquet_open_loop"]) == 12
    assert (tmp_path / "t" / "floquet_multipliers.png").stat().st_size > 10_000
    assert main(["trim", "daedalus", "--out", str(tmp_path / "d")]) == 2


def _fly(tmp_path, name, outer_loop, *settings, wind=STEADY, duration=6.0):
    run = run_experiment("e9", [wind, f"simulation.duration={duration}",
                                f'flight.outer_loop="{outer_loop}"', *settings],
                         out_dir=tmp_path / name, progress=False, figures=False)
    return run.metrics["flight"]


def test_outer_loop_holds_level_flight_and_without_it_the_bird_departs(tmp_path):
    """From 5° nose up and 0.5 m/s slow, steady head wind: the goals hold only with the LQR."""
    held = _fly(tmp_path, "on", "lqr")
    assert held["holds_goals"], held
    left = _fly(tmp_path, "off", "off")
    assert not left["holds_goals"]
    assert any(left[key] is None or left[key] > goal for key, goal in FLIGHT_GOALS.items())


def test_outer_loop_holds_the_goals_in_turbulence(tmp_path):
    """e9 in Dryden turbulence of σ = 0.25 m/s for 10 s: held with the periodic LQR, lost
    without the outer loop and lost with the once-per-stroke LQR (docs/icarus.md §9, §10)."""
    wind = "aero.wind.sigma=[0.25, 0.25, 0.25]"
    held = _fly(tmp_path, "on", "lqr", wind=wind, duration=10.0)
    assert held["holds_goals"], held
    # The airspeed error is the controller's share beyond the gusts': within 0.1 m/s of them.
    assert held["airspeed_error_max_mps"] <= held["airspeed_gust_max_mps"] + 0.1
    for name, setting in (("off", None), ("once", "flight.updates_per_stroke=1")):
        left = _fly(tmp_path, name, "off" if setting is None else "lqr",
                    *([setting] if setting else []), wind=wind, duration=10.0)
        assert not left["holds_goals"], (name, left)


@pytest.mark.parametrize("updates", [1, 4])
def test_flight_runs_agree_on_both_backends(tmp_path, updates):
    """The stroke law and the outer loop in the compiled kernel: the NumPy path's run."""
    runs = {}
    for backend in ("compiled", "numpy"):
        runs[backend] = run_experiment(
            "e9", [STEADY, "simulation.duration=0.6", f'simulation.backend="{backend}"',
                   f"flight.updates_per_stroke={updates}"],
            out_dir=tmp_path / backend, progress=False, figures=False).result
    a, b = runs["compiled"], runs["numpy"]
    assert a.info["backend"]["name"] == "compiled"
    np.testing.assert_allclose(a["q"], b["q"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(a["q_d"], b["q_d"], rtol=0, atol=1e-9)


def test_bad_flight_input_is_refused(tmp_path):
    assert main(["run", "e9", "--dry-run", "--set", "flight.frequency_hz=0.0"]) == 2
    assert main(["run", "e9", "--dry-run", "--set", "flight.outer_loop=\"pid\""]) == 2
    assert main(["run", "e9", "--dry-run", "--set",
                 'aero.wind={kind="steady", mean=[0.0, -8.0, 0.0]}']) == 2
    assert main(["run", "e3", "--dry-run", "--set", "flight.frequency_hz=3.0"]) == 2
    assert main(["run", "e9", "--dry-run", "--set", "flight.updates_per_stroke=0"]) == 2
    assert main(["run", "e9", "--dry-run", "--set", "flight.updates_per_stroke=7"]) == 2
    # 480 updates per stroke at 3.8 Hz: an interval of 0.55 ms, under two steps of 0.5 ms.
    assert main(["run", "e9", "--dry-run", "--set", "flight.updates_per_stroke=480"]) == 2
    assert main(["run", "e9", "--dry-run", "--set", "flight.updates_per_stroke=8"]) == 0
    with pytest.raises(SystemExit) as usage:
        main(["trim", "icarus", "--updates", "0"])
    assert usage.value.code == 2
