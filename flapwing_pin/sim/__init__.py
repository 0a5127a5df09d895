"""Fixed-step simulation of the closed loop: plant, controller, trajectory, results.

Building a simulation from an experiment file is the composition root's job
(:mod:`flapwing_pin.experiment`); this package knows nothing of experiments or of flight.
"""

from .integrators import INTEGRATORS, ExplicitRungeKutta, RosenbrockW, get_integrator
from .live import Frame, Observer
from .plant import Plant, PlantStep
from .result import SimulationResult
from .simulator import Simulation, SimulationSettings
from .supervisor import Supervisor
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
    "Supervisor",
    "Trajectory",
    "get_integrator",
    "thesis_flapping",
]
