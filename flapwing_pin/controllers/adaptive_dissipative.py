"""Adaptive dissipative control (Slotine–Li form), docs/controllers.md eq. C4.

``q̇_r = q̇_d − Λ q̃``, ``σ = q̇ − q̇_r = q̃̇ + Λ q̃``,
``τ = M q̈_r + C q̇_r + g − G_D σ − Y Ω̂``, ``dΩ̂/dt = G_Ω⁻¹ Yᵀ σ``.
Closed loop ``M σ̇ + (C + G_D) σ = Y Ω̃``; with ``V = ½ σᵀMσ + ½ Ω̃ᵀ G_Ω Ω̃``,
``V̇ = −σᵀ G_D σ`` (using ``Ṁ − 2C`` skew-symmetric): σ → 0, hence q̃, q̃̇ → 0.

The thesis's Table 3.1 writes the update as ``G_Ω Yᵀ σ``; ``update="thesis_table"`` selects
it. Both are ``dΩ̂/dt = Γ Yᵀ σ`` with adaptation gain ``Γ = G_Ω⁻¹`` or ``Γ = G_Ω``, and
``V = ½ σᵀMσ + ½ Ω̃ᵀ Γ⁻¹ Ω̃`` is the Lyapunov function of either; only the learning speed differs
(by a factor ``G_Ω²``: 2500 at the thesis's G_Ω = 50 I; docs/reproduction.md measures it).
"""

from __future__ import annotations

import numpy as np

from .._validate import as_spd_matrix, check_choice
from ..aero.quasi_steady import QuasiSteadyAero
from .base import AdaptiveController, ControlOutput, Reference, errors

UPDATE_FORMS = ("inverse", "thesis_table")


class AdaptiveDissipative(AdaptiveController):
    """Adaptive dissipative controller.

    Parameters
    ----------
    model
        Rigid-body model (``M``, ``C``, ``g``).
    aero
        Aerodynamic model whose regressor the law uses.
    Lambda, GD
        SPD n × n gains Λ and G_D.
    GOmega
        SPD P × P adaptation weight G_Ω (scalar: multiple of the identity).
    update
        ``"inverse"`` (derivation, default): ``G_Ω⁻¹ Yᵀ σ``; ``"thesis_table"``: ``G_Ω Yᵀ σ``.
    estimated
        Boolean mask over Ω of the entries the law adapts (default: all).
    """

    def __init__(self, model, aero: QuasiSteadyAero, Lambda, GD, GOmega,
                 update: str = "inverse", estimated=None):
        super().__init__(model, aero, estimated)
        self.Lambda = as_spd_matrix(Lambda, self.n, "Lambda")
        self.GD = as_spd_matrix(GD, self.n, "GD")
        self.GOmega = as_spd_matrix(GOmega, aero.layout.size, "GOmega")
        self.update = check_choice(update, UPDATE_FORMS, "update form")
        inverse = np.linalg.inv(self.GOmega)
        # Γ (adaptation gain) and Γ⁻¹ (weight of Ω̃ in V) of the chosen form.
        self._adapt, self._weight = ((inverse, self.GOmega) if update == "inverse"
                                     else (self.GOmega, inverse))

    def control(self, t, q, v, ref: Reference, omega_hat=None, omega_true=None, terms=None):
        """Eq. C4."""
        e, ed = errors(q, v, ref)
        v_r = ref.v - self.Lambda @ e
        a_r = ref.a - self.Lambda @ ed
        sigma = ed + self.Lambda @ e
        terms = terms or self.terms(t, q, v)
        M = terms.mass
        C, g = self.model.coriolis_gravity(q, v)
        Y = self.aero.regressor(terms.sections)
        tau = M @ a_r + C @ v_r + g - self.GD @ sigma - Y @ omega_hat
        rate = np.where(self.estimated, self._adapt @ (Y.T @ sigma), 0.0)
        lyap = 0.5 * sigma @ M @ sigma
        if omega_true is not None:
            err = omega_true - omega_hat
            lyap += 0.5 * err @ self._weight @ err
        return ControlOutput(tau=tau, omega_rate=rate, lyapunov=float(lyap),
                             extras={"sigma": sigma, "Y_omega_hat": Y @ omega_hat})

    def velocity_jacobian(self, t, q, v, ref, terms=None):
        """``−Λ − M⁻¹ G_D``: the closed loop ``M σ̇ + (C + G_D) σ = Y Ω̃`` without the small C."""
        mass = terms.mass if terms is not None else self.model.dynamics_terms(q, v)[0]
        return -self.Lambda - np.linalg.solve(mass, self.GD)

    def settings(self):
        """Gains (G_Ω summarised by its diagonal when it is diagonal)."""
        diag = np.diag(self.GOmega)
        g_omega = (diag.tolist() if np.allclose(self.GOmega, np.diag(diag))
                   else self.GOmega.tolist())
        return {"law": "adaptive_dissipative", "Lambda": self.Lambda.tolist(),
                "GD": self.GD.tolist(), "GOmega": g_omega, "update": self.update,
                "estimated": int(self.estimated.sum())}
