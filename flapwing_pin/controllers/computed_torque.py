"""Ideal dynamic inversion (computed torque), docs/controllers.md eq. C1.

``τ = M(q) ν + h(q, q̇) − Q_a``,  ``ν = q̈_d − G0 q̃ − G1 q̃̇``; with the exact model the error
obeys ``q̃̈ + G1 q̃̇ + G0 q̃ = 0``. Without the aero term (``aero=None``) ``Q_a`` is left out and
acts on the loop as a disturbance.
"""

from __future__ import annotations

import numpy as np

from .._validate import as_spd_matrix
from ..aero.coefficients import CoefficientModel
from ..aero.quasi_steady import QuasiSteadyAero
from ..errors import FlapwingValueError
from .base import Controller, ControlOutput, Reference, errors


class ComputedTorque(Controller):
    """Computed torque with gains ``G0`` (stiffness) and ``G1`` (damping), SPD n × n.

    Parameters
    ----------
    model
        Rigid-body model used for ``M`` and ``h``.
    G0, G1
        Gains; a scalar means that multiple of the identity, a vector a diagonal.
    aero, coefficients
        When both are given, the known aerodynamic force ``Q_a`` is cancelled.
    """

    def __init__(self, model, G0, G1, aero: QuasiSteadyAero | None = None,
                 coefficients: CoefficientModel | None = None):
        super().__init__(model)
        self.G0 = as_spd_matrix(G0, self.n, "G0")
        self.G1 = as_spd_matrix(G1, self.n, "G1")
        if (aero is None) != (coefficients is None):
            raise FlapwingValueError("give both aero and coefficients to cancel Q_a, or neither")
        self.aero = aero
        self.coefficients = coefficients

    def control(self, t, q, v, ref: Reference, omega_hat=None, omega_true=None, terms=None):
        """Eq. C1."""
        e, ed = errors(q, v, ref)
        nu = ref.a - self.G0 @ e - self.G1 @ ed
        terms = terms or self.terms(t, q, v)
        tau = terms.mass @ nu + terms.bias
        if self.aero is not None:
            state = terms.sections
            tau -= self.aero.generalized_force(state, self.aero.forces(state, self.coefficients))
        lyap = 0.5 * ed @ ed + 0.5 * e @ self.G0 @ e
        return ControlOutput(tau=tau, omega_rate=np.empty(0), lyapunov=float(lyap))

    def velocity_jacobian(self, t, q, v, ref, terms=None):
        """``−G1``: the error dynamics ``q̃̈ + G1 q̃̇ + G0 q̃ = 0``."""
        return -self.G1

    def settings(self):
        """Gains as lists."""
        return {"law": "computed_torque", "G0": self.G0.tolist(), "G1": self.G1.tolist(),
                "aero_known": self.aero is not None}
