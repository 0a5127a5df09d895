"""Quasi-steady aerodynamics: wing sections, hat bases, lift and drag, Ψ, Φ and Ω."""

from ..spec import SectionSpec as WingSection
from .basis import END_POLICIES, HatBasis
from .coefficients import (
    THESIS_OMEGA_DRAG,
    THESIS_OMEGA_LIFT,
    BasisCoefficients,
    CallableCoefficients,
    CoefficientModel,
    CombinedCoefficients,
    OmegaLayout,
    StallCoefficients,
    stall_coefficients,
)
from .quasi_steady import (
    AIR_DENSITY,
    THESIS_WIND,
    AeroForces,
    QuasiSteadyAero,
    SectionState,
    Wind,
    wind_rotation,
)

__all__ = [
    "AIR_DENSITY",
    "END_POLICIES",
    "THESIS_OMEGA_DRAG",
    "THESIS_OMEGA_LIFT",
    "THESIS_WIND",
    "AeroForces",
    "BasisCoefficients",
    "CallableCoefficients",
    "CoefficientModel",
    "CombinedCoefficients",
    "HatBasis",
    "OmegaLayout",
    "QuasiSteadyAero",
    "SectionState",
    "StallCoefficients",
    "Wind",
    "WingSection",
    "stall_coefficients",
    "wind_rotation",
]
