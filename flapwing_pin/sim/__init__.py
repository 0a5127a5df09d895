"""Fixed-step simulation of the closed loop: plant, controller, trajectory, results."""

from .integrators import INTEGRATORS, ExplicitRungeKutta, get_integrator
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
    "ExplicitRungeKutta",
    "FunctionTrajectory",
    "Plant",
    "PlantStep",
    "Simulation",
    "SimulationResult",
    "SimulationSettings",
    "SinusoidTrajectory",
    "SplineTrajectory",
    "Trajectory",
    "get_integrator",
    "thesis_flapping",
]
