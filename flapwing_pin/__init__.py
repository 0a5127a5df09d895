"""flapwing_pin: articulated flapping-wing robots on Pinocchio.

Rigid-body dynamics of the thesis prototypes (Daedalus, Larus, Icarus) from URDF, quasi-steady
aerodynamics with hat-function coefficient models, and adaptive controllers, simulated in a
fixed-step loop and shown in meshcat.

The subpackages ``fp.aero``, ``fp.controllers`` and ``fp.sim`` are imported with the package;
the most used entry points are here: :func:`load_prototype`, :func:`load_experiment`,
:func:`run_experiment`, :class:`SimulationResult` (the composition root, ``fp.experiment``,
holds the experiment-level ones; docs/architecture.md draws the layers).
"""

from . import aero, controllers, sim
from .errors import (
    FlapwingError,
    FlapwingTypeError,
    FlapwingValueError,
    ModelFileError,
)
from .experiment import (
    ExperimentConfig,
    ExperimentRun,
    build_simulation,
    experiment_names,
    load_experiment,
    run_experiment,
)
from .model import RobotModel, load_prototype
from .sim.result import SimulationResult
from .spec import PROTOTYPE_NAMES, PrototypeSpec, load_spec

__version__ = "0.1.0"

__all__ = [
    "PROTOTYPE_NAMES",
    "ExperimentConfig",
    "ExperimentRun",
    "FlapwingError",
    "FlapwingTypeError",
    "FlapwingValueError",
    "ModelFileError",
    "PrototypeSpec",
    "RobotModel",
    "SimulationResult",
    "aero",
    "build_simulation",
    "controllers",
    "experiment_names",
    "load_experiment",
    "load_prototype",
    "load_spec",
    "run_experiment",
    "sim",
]
