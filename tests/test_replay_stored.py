"""A replay draws with the plant's model and aerodynamics rebuilt from the stored result.

The replay must not rebuild the experiment (a flight experiment's trim analysis takes seconds)
nor import the composition root: it reads the prototype, link parameters, section frames,
areas, air density, wind and basis from ``result.config``. These tests compare what it draws
with what the simulation's own aerodynamic model gives.
"""

import ast
import copy
import json
import logging
from pathlib import Path

import numpy as np
import pytest

from flapwing_pin.aero.wind import DrydenTurbulence, SineGust, wind_from_description
from flapwing_pin.errors import FlapwingValueError
from flapwing_pin.experiment import build_simulation, load_experiment
from flapwing_pin.sim.result import SimulationResult
from flapwing_pin.urdfgen import dh_frame_name
from flapwing_pin.viewer import ResultReplay, replay
from flapwing_pin.viewer.replay import section_vectors

DURATION = 0.05  # [s] simulated: a few dozen logged samples
TIMES = np.linspace(-0.5, 12.0, 20001)  # [s] where winds are compared (before, in, after)
DRYDEN = 'aero.wind={kind="dryden", sigma=[0.5, 0.5, 0.5], seed=1}'
CASES = {
    "steady": [],
    "sine": ['aero.wind={kind="sine", amplitude=1.5, frequency=4.0, '
             'direction=[0.3, 0.1, 1.0], phase=0.7}'],
    "dryden": [DRYDEN],
    "dryden_altitude": ['aero.wind={kind="dryden", sigma=[0.5, 0.3, 0.4], seed=4, '
                        'altitude=20.0}'],
    "thesis_literal": ['aero.section_frames="thesis_literal"'],
    "uncertainty": ["uncertainty={mass=0.2, length=0.2, com=0.1, inertia=0.1, seed=3}"],
}


def _run(name, overrides=(), duration=DURATION):
    sim = build_simulation(load_experiment(name, [f"simulation.duration={duration}",
                                                  *overrides]))
    return sim, sim.run()


def _saved(result, folder) -> SimulationResult:
    """The result as a replay of a folder sees it (its configuration through JSON)."""
    return SimulationResult.load(result.save(folder))


def _winds_at(wind, times) -> np.ndarray:
    return np.array([wind.at(float(t), np.zeros((1, 3)))[0] for t in times])


def _assert_draws_as_the_simulation(sim, result):
    """Section frames as stored, and positions, lift and drag as the plant's aero model's."""
    shown = ResultReplay(result)
    aero, rebuilt = sim.plant.aero, shown.aero
    assert rebuilt is not None
    assert shown.model.nq == sim.model.nq and shown.model.floating == sim.model.floating
    stored = result.config["plant"]["aero"]
    assert [s.name for s in rebuilt.sections] == stored["sections"]
    np.testing.assert_array_equal(rebuilt.areas, stored["areas"])
    assert rebuilt.rho == stored["rho"]
    expected_wind = dict(stored["wind"])
    if expected_wind["kind"] == "dryden":  # rebuilt from the lengths the altitude gave
        expected_wind["altitude"] = None
    assert rebuilt.wind.describe() == expected_wind
    np.testing.assert_allclose(rebuilt.basis.nodes, aero.basis.nodes, rtol=0, atol=1e-15)
    # The section frames the rebuilt model computes are the stored ones: B = DH frame · R, AC at
    # the stored offset in the DH frame (v_link = R v_B, SectionSpec's convention).
    q = shown.configurations(result.t[[0, -1]])
    for k, row in enumerate((0, -1)):
        state = rebuilt.kinematics(q[k], result["v"][row], float(result.t[row]))
        placements = shown.model.placements(q[k])
        for i, frame in enumerate(stored["section_frames"]):
            dh = placements[dh_frame_name(frame["link"])]
            np.testing.assert_allclose(state.rot_world_b[i],
                                       dh[:3, :3] @ np.array(frame["rotation"]), atol=1e-14)
            np.testing.assert_allclose(state.positions[i],
                                       dh[:3, :3] @ np.array(frame["ac"]) + dh[:3, 3],
                                       atol=1e-14)
    np.testing.assert_array_equal(_winds_at(rebuilt.wind, TIMES), _winds_at(aero.wind, TIMES))
    # What is drawn, from the stored data, against the simulation's own aerodynamic model.
    drawn = np.array([[s.name for s in aero.sections].index(n) for n in shown.sections])
    assert drawn.size and np.all(aero.areas[drawn] > 0)
    sampled = shown.sample(result.t)
    for k in range(result.t.size):
        positions, lift, drag = section_vectors(aero, drawn, sampled.q[k], result["v"][k],
                                                float(result.t[k]), result["lift"][k],
                                                result["drag"][k])
        np.testing.assert_allclose(sampled.ac_positions[k], positions, rtol=0, atol=1e-12)
        np.testing.assert_allclose(sampled.lift[k], lift, rtol=0, atol=1e-12)
        np.testing.assert_allclose(sampled.drag[k], drag, rtol=0, atol=1e-12)
    assert np.abs(sampled.lift).max() > 0 and np.abs(sampled.drag).max() > 0
    return shown


@pytest.mark.parametrize("case", sorted(CASES))
def test_replay_draws_what_the_simulation_computed(case, tmp_path, caplog):
    sim, result = _run("e3", CASES[case])
    with caplog.at_level(logging.WARNING, logger="flapwing_pin.viewer.replay"):
        _assert_draws_as_the_simulation(sim, _saved(result, tmp_path / case))
    assert not caplog.records, [r.getMessage() for r in caplog.records]


@pytest.mark.slow  # e9's build runs its trim analysis (seconds)
def test_flight_replay_with_altitude_turbulence_is_rebuilt_without_the_trim(tmp_path):
    # e9: Icarus with a tail in free flight, Dryden turbulence from the standard's lengths at
    # 10 m. Its build runs a trim analysis; the replay must not.
    sim, result = _run("e9", duration=0.02)
    saved = _saved(result, tmp_path / "e9")
    assert saved.config["plant"]["aero"]["wind"]["altitude"] is not None
    shown = _assert_draws_as_the_simulation(sim, saved)
    assert shown.model.floating and shown.model.name == "icarus_tail"


def test_a_scaled_plant_is_drawn_as_simulated_and_without_link_data_as_nominal(caplog):
    sim, result = _run("e3", CASES["uncertainty"])
    nominal = build_simulation(load_experiment("e3", [f"simulation.duration={DURATION}"]))
    q, v = result["q"][-1], result["v"][-1]
    scaled_positions = sim.plant.aero.kinematics(q, v).positions
    assert np.abs(scaled_positions - nominal.plant.aero.kinematics(q, v).positions).max() > 1e-3
    np.testing.assert_array_equal(ResultReplay(result).aero.kinematics(q, v).positions,
                                  scaled_positions)
    config = copy.deepcopy(result.config)
    del config["plant"]["model"]["links"]
    with caplog.at_level(logging.WARNING, logger="flapwing_pin.viewer.replay"):
        shown = ResultReplay(SimulationResult(series=result.series, config=config))
    (record,) = caplog.records
    assert "uncertainty" in record.getMessage() and "no link parameters" in record.getMessage()
    np.testing.assert_array_equal(shown.aero.kinematics(q, v).positions,
                                  nominal.plant.aero.kinematics(q, v).positions)


def test_a_wind_that_is_a_bare_function_draws_no_arrows(caplog):
    _, result = _run("e3")
    config = copy.deepcopy(result.config)
    config["plant"]["aero"]["wind"] = {"kind": "function", "function": "<function gust>"}
    with caplog.at_level(logging.WARNING, logger="flapwing_pin.viewer.replay"):
        shown = ResultReplay(SimulationResult(series=result.series, config=config))
    assert shown.aero is None and shown.sections == ()
    assert "lift and drag arrows are not drawn" in caplog.text
    assert shown.sample(result.t[:3]).lift.shape == (3, 0, 3)


# -- wind_from_description -------------------------------------------------------------------

def _through_json(description):
    return json.loads(json.dumps(description))


@pytest.mark.parametrize("wind", [
    DrydenTurbulence(mean=(-11.0, 0.0, 0.0), sigma=(0.5, 0.5, 0.5), seed=9, altitude=10.0,
                     duration=3.0),
    DrydenTurbulence(mean=(1.0, -4.0, 0.5), sigma=(0.2, 0.0, 0.7), length=(3.0, 1.5, 0.7),
                     duration=2.0, dt=2e-3, seed=5),
    DrydenTurbulence(mean=(0.0, -5.0, 0.0), duration=1.0),
    SineGust(mean=(0.5, -5.0, 0.2), amplitude=2.0, frequency=3.3, direction=(1.0, 2.0, -0.5),
             phase=0.4),
])
def test_a_described_wind_is_rebuilt_to_the_same_series(wind):
    rebuilt = wind_from_description(_through_json(wind.describe()))
    assert type(rebuilt) is type(wind)
    assert rebuilt.describe()["kind"] == wind.describe()["kind"]
    values = np.array([wind(float(t)) for t in TIMES])
    np.testing.assert_array_equal(np.array([rebuilt(float(t)) for t in TIMES]), values)
    if isinstance(wind, DrydenTurbulence):
        np.testing.assert_array_equal(rebuilt.scale_lengths, wind.scale_lengths)
        assert rebuilt.altitude is None


def test_steady_and_function_winds_and_bad_descriptions():
    assert wind_from_description({"kind": "steady", "mean": [0.0, -5.0, 1.5]}) == [0.0, -5.0,
                                                                                  1.5]
    assert wind_from_description({"kind": "function", "function": "<lambda>"}) is None
    for bad in ({"kind": "vortex"}, {"kind": "sine", "mean": [0, 0, 0]}, None,
                {"kind": "dryden", "mean": [0.0, -5.0, 0.0], "sigma": "x"}):
        with pytest.raises(FlapwingValueError):
            wind_from_description(bad)


# -- layering --------------------------------------------------------------------------------

def test_the_replay_does_not_import_the_composition_root():
    source = Path(replay.__file__).read_text(encoding="utf-8")
    imported = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            imported |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = "flapwing_pin.viewer".split(".")[: 3 - node.level] if node.level else []
            stem = ".".join(base + ([node.module] if node.module else []))
            imported |= {stem} | {f"{stem}.{alias.name}" for alias in node.names}
    assert imported, "no imports parsed"
    assert "flapwing_pin.aero.wind" in imported  # relative imports are resolved
    bad = sorted(n for n in imported if n == "flapwing_pin.experiment"
                 or n.startswith("flapwing_pin.experiment.")
                 or n.endswith(".build_simulation"))
    assert not bad, bad
