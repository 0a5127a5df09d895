"""flapwing_pin: articulated flapping-wing robots on Pinocchio.

Rigid-body dynamics of the thesis prototypes (Daedalus, Larus, Icarus) from URDF, quasi-steady
aerodynamics with hat-function coefficient models, and adaptive controllers, simulated in a
fixed-step loop and shown in meshcat.
"""

from .errors import (
    DivergenceError,
    FlapwingError,
    FlapwingTypeError,
    FlapwingValueError,
    ModelFileError,
)
from .model import RobotModel, load_prototype
from .spec import PROTOTYPE_NAMES, PrototypeSpec, load_spec

__version__ = "0.1.0"

__all__ = [
    "PROTOTYPE_NAMES",
    "DivergenceError",
    "FlapwingError",
    "FlapwingTypeError",
    "FlapwingValueError",
    "ModelFileError",
    "PrototypeSpec",
    "RobotModel",
    "load_prototype",
    "load_spec",
]
