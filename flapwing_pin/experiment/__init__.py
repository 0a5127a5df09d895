"""The composition root: a validated experiment configuration → a running simulation.

The one place that knows every stage: :mod:`.config` is the schema of an experiment file (parsed
and validated once, at the edge), :mod:`.build` turns an :class:`~.config.ExperimentConfig`
into the plant, controller, trajectory and settings of a :class:`~flapwing_pin.sim.Simulation`
(with :mod:`.flight` for a flight run's trim, stroke law and outer loop), and :mod:`.run` runs
it end to end into a result folder. It stands above :mod:`flapwing_pin.sim` and
:mod:`flapwing_pin.flight`, which know nothing of it.
"""

from .build import (
    build_simulation,
    experiment_names,
    experiment_path,
    list_experiments,
    load_experiment,
)
from .config import ExperimentConfig
from .run import ExperimentRun, run_experiment

__all__ = [
    "ExperimentConfig",
    "ExperimentRun",
    "build_simulation",
    "experiment_names",
    "experiment_path",
    "list_experiments",
    "load_experiment",
    "run_experiment",
]
