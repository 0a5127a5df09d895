"""Fixed-step simulation of the closed loop: plant, controller, trajectory, results."""

from .config import ExperimentConfig
from .experiment import build_simulation, load_experiment
from .integrators import INTEGRATORS, ExplicitRungeKutta, RosenbrockW, get_integrator
from .live import Frame, Observer
from .plant import Plant, PlantStep
from .result import SimulationResult
from .simulator import Simulation, SimulationSettings
from .trajectory import (
    ConstantTrajectory,
    FunctionTrajectory,
    SinusoidTrajectory,
    SplineTrajectory,
    Trajectory,
    thesis_flapping,
)

__all__ = [
    "INTEGRATORS",
    "ConstantTrajectory",
    "ExperimentConfig",
    "ExplicitRungeKutta",
    "Frame",
    "FunctionTrajectory",
    "Observer",
    "Plant",
    "PlantStep",
    "RosenbrockW",
    "Simulation",
    "SimulationResult",
    "SimulationSettings",
    "SinusoidTrajectory",
    "SplineTrajectory",
    "Trajectory",
    "build_simulation",
    "get_integrator",
    "load_experiment",
    "thesis_flapping",
]
