"""Shared set-ups of the tests: built models and the flight analyses (seconds each).

The session fixtures are computed once per test process (once per pytest-xdist worker) and
shared read-only: a test that needs a stateful object built from them (a stroke law, an outer
loop, a simulation) builds its own.
"""

import functools
import json
import logging
import warnings

import numpy as np
import pytest

import flapwing_pin as fp
from flapwing_pin.cli import main as cli_main
from flapwing_pin.flight.defaults import STATE_WEIGHTS

PROTOTYPES = ("daedalus", "larus", "icarus")
#: Icarus's level-flight airspeed in the flight tests [m/s] (the flight defaults').
AIRSPEED = 11.0
#: e9 as it was before the tail (docs/icarus.md sections 9-11): the tailless Icarus holding
#: its ground track with the default weights. Its trim is the session's ``icarus_trim``.
TAILLESS = ['prototype="icarus"', 'flight.speed_reference="ground"',
            "flight.state_weights=" + json.dumps(list(STATE_WEIGHTS))]


@functools.cache
def prototype(name, fixed_base=None):
    """A built prototype shared by the session's tests; nothing may change it."""
    return fp.load_prototype(name, fixed_base=fixed_base)


@pytest.fixture(scope="session", params=PROTOTYPES)
def model(request):
    return prototype(request.param)


@pytest.fixture(scope="session")
def models():
    return {name: prototype(name) for name in PROTOTYPES}


@pytest.fixture
def rng():
    return np.random.default_rng(20261213)


def random_state(model, rng, speed=3.0):
    """A random configuration within the joint limits and a random velocity [rad/s, m/s]."""
    q = model.random_configuration(rng)
    v = rng.uniform(-speed, speed, model.nv)
    return q, v


@pytest.fixture(scope="session")
def icarus_trim():
    """``(analysis, dynamics)``: the tailless Icarus's trim at 11 m/s, default flight settings.

    The analysis (:func:`flapwing_pin.flight.trim.analyse` through the experiments' cache of
    trims, :func:`flapwing_pin.experiment.flight.trim_for`: several seconds unless the cache on
    disk holds it) is the one the flight experiments that fly the tailless bird with the
    default weights, updates and ground track (``TAILLESS``) use; the compiled body dynamics
    are those of its head wind. Both are shared: read only.
    """
    from flapwing_pin.aero.coefficients import stall_coefficients
    from flapwing_pin.aero.quasi_steady import QuasiSteadyAero
    from flapwing_pin.experiment.config import FlightConfig
    from flapwing_pin.experiment.flight import trim_for
    from flapwing_pin.flight.orbit import CompiledBodyDynamics

    # Built from its spec, as an experiment builds it (the trims' cache key has the source).
    model = fp.load_prototype(fp.load_spec("icarus"), fixed_base=False)
    coefficients = stall_coefficients()
    aero = QuasiSteadyAero(model, wind=(-AIRSPEED, 0.0, 0.0))
    flight = FlightConfig()
    analysis = trim_for(model, aero.sections, coefficients, AIRSPEED, flight.frequency_hz,
                        aero.rho, flight.state_weights, flight.input_weight,
                        flight.updates_per_stroke)
    return analysis, CompiledBodyDynamics(model, aero, coefficients)


@pytest.fixture(scope="session")
def e9_build():
    """``build(*overrides)``: a fresh e9 simulation, all of them on one trim analysis.

    The first build, here, runs e9's trim (several seconds) or reads it from the experiments'
    cache of trims on disk (:func:`flapwing_pin.experiment.flight.trim_for`); every later build
    with the same airspeed, truth, flight weights, updates, speed reference and gust model
    (another duration, seed, intensity or backend of e9's Dryden wind) reads it back, in a
    fraction of a second. Each test builds its own simulation: the stroke law and the outer
    loop are stateful.
    """
    from flapwing_pin.experiment import build_simulation, load_experiment

    def build(*overrides):
        return build_simulation(load_experiment("e9", list(overrides)))

    build("simulation.duration=0.01")
    return build


@pytest.fixture(scope="session")
def e9_analysis(e9_build):
    """The trim analysis e9's simulations fly about (the tailed Icarus holding its airspeed)."""
    from flapwing_pin.experiment import load_experiment
    from flapwing_pin.experiment.flight import prepare_flight

    overrides = ["simulation.duration=0.01"]
    cfg, sim = load_experiment("e9", overrides), e9_build(*overrides)
    plant = sim.plant
    return prepare_flight(cfg.flight, plant.model, plant.aero, plant.coefficients,
                          sim.settings.dt).analysis


# Warnings a process prints on its standard error (Python's default filters hide the rest).
HIDDEN_WARNINGS = (DeprecationWarning, PendingDeprecationWarning, ImportWarning, ResourceWarning)


@pytest.fixture
def flapwing(capfd, caplog):
    """``flapwing(*argv)``: the command line in this process; ``(exit status, stdout, stderr)``.

    ``stderr`` holds what a process's would: what the command printed, the log records at the
    level the command line sets (errors only with ``--quiet``) and the warnings shown. A usage
    error (argparse's ``SystemExit``) gives its exit status.
    """
    def run(*argv):
        argv = [str(a) for a in argv]
        level = logging.ERROR if "--quiet" in argv else logging.WARNING
        capfd.readouterr()
        with caplog.at_level(level), warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("default")
            caplog.clear()
            try:
                code = cli_main(argv)
            except SystemExit as exit_:
                code = 0 if exit_.code is None else exit_.code
            logged = [f"{r.levelname} {r.name}: {r.getMessage()}\n" for r in caplog.records]
        out, err = capfd.readouterr()
        shown = [f"{w.filename}:{w.lineno}: {w.category.__name__}: {w.message}\n"
                 for w in caught if not issubclass(w.category, HIDDEN_WARNINGS)]
        return code, out, err + "".join(logged + shown)

    return run
