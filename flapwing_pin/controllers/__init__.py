"""Controllers of the thesis's Chapter 3, behind one interface (:class:`Controller`)."""

from .adaptive_dissipative import UPDATE_FORMS, AdaptiveDissipative
from .adaptive_inversion import AdaptiveInversion
from .approximate_inversion import SWITCHING_MODES, ApproximateInversion
from .base import AdaptiveController, Controller, ControlOutput, ModelTerms, Reference
from .computed_torque import ComputedTorque
from .floating_base import FloatingBaseInversion

__all__ = [
    "SWITCHING_MODES",
    "UPDATE_FORMS",
    "AdaptiveController",
    "AdaptiveDissipative",
    "AdaptiveInversion",
    "ApproximateInversion",
    "ComputedTorque",
    "ControlOutput",
    "FloatingBaseInversion",
    "Controller",
    "ModelTerms",
    "Reference",
]
