"""Adaptive dynamic inversion, docs/controllers.md eq. C3.

``τ = M ν + h``,  ``ν = q̈_d − G0 q̃ − G1 q̃̇ − M⁻¹ Y Ω̂``,  ``dΩ̂/dt = γ⁻¹ Yᵀ M⁻¹ q̃̇``.
Closed loop ``q̃̈ + G1 q̃̇ + G0 q̃ = M⁻¹ Y Ω̃``; with
``V = ½ q̃̇ᵀq̃̇ + ½ γ Ω̃ᵀΩ̃ + ½ q̃ᵀG0 q̃``, ``V̇ = −q̃̇ᵀ G1 q̃̇ ≤ 0``: q̃̇ → 0, q̃ and Ω̃ bounded.
"""

from __future__ import annotations

import numpy as np

from .._validate import as_spd_matrix
from ..aero.quasi_steady import QuasiSteadyAero
from ..errors import FlapwingValueError
from .base import AdaptiveController, ControlOutput, Reference, errors


class AdaptiveInversion(AdaptiveController):
    """Adaptive dynamic inversion with learning gain γ (> 0).

    Parameters
    ----------
    model
        Rigid-body model (``M``, ``h``).
    aero
        Aerodynamic model whose regressor ``Y`` the law uses; Ω̂ follows ``aero.layout``.
    G0, G1
        SPD gains.
    gamma
        Learning gain γ; the update rate scales as 1/γ.
    estimated
        Boolean mask over Ω of the entries the law adapts (default: all); the others keep
        their initial value (e.g. lift only, as the thesis's first experiment).
    """

    def __init__(self, model, aero: QuasiSteadyAero, G0, G1, gamma: float, estimated=None):
        super().__init__(model, aero, estimated)
        self.G0 = as_spd_matrix(G0, self.n, "G0")
        self.G1 = as_spd_matrix(G1, self.n, "G1")
        if not (np.isfinite(gamma) and gamma > 0.0):
            raise FlapwingValueError(f"learning gain gamma must be > 0, got {gamma}")
        self.gamma = float(gamma)

    def control(self, t, q, v, ref: Reference, omega_hat=None, omega_true=None, terms=None):
        """Eq. C3."""
        e, ed = errors(q, v, ref)
        M, h, Y = self.joint_dynamics(t, q, v, terms)
        minv_ed = np.linalg.solve(M, ed)
        tau = M @ (ref.a - self.G0 @ e - self.G1 @ ed) - Y @ omega_hat + h
        rate = np.where(self.estimated, Y.T @ minv_ed, 0.0) / self.gamma
        lyap = 0.5 * ed @ ed + 0.5 * e @ self.G0 @ e
        if omega_true is not None:
            err = omega_true - omega_hat
            lyap += 0.5 * self.gamma * err @ err
        return ControlOutput(tau=tau, omega_rate=rate, lyapunov=float(lyap),
                             extras={"Y_omega_hat": Y @ omega_hat})

    def joint_dynamics(self, t, q, v, terms=None):
        """``(M, h, Y)`` of the joint equations ``M q̈ + h = τ + Y Ω`` the law inverts."""
        terms = terms or self.terms(t, q, v)
        return terms.mass, terms.bias, self.aero.regressor(terms.sections)

    def velocity_jacobian(self, t, q, v, ref, terms=None):
        """``−G1``: the error dynamics ``q̃̈ + G1 q̃̇ + G0 q̃ = M⁻¹ Y Ω̃``."""
        return -self.G1

    def settings(self):
        """Gains."""
        return {"law": "adaptive_inversion", "G0": self.G0.tolist(), "G1": self.G1.tolist(),
                "gamma": self.gamma, "estimated": int(self.estimated.sum())}
