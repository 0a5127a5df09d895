"""Adaptive inversion of a floating-base robot's joints, docs/icarus.md eq. I3.

With the base (6 unactuated coordinates, index b) and the joints (index j),
``M q̈ + h = Bτ + Y Ω`` reads ``M_bb a_b + M_bj q̈_j + h_b = Y_b Ω`` and
``M_jb a_b + M_jj q̈_j + h_j = τ + Y_j Ω``. Eliminating the base acceleration gives the joints'
own equations, exact for any base motion::

    M̄ q̈_j + h̄ = τ + Ȳ Ω,   M̄ = M_jj − M_jb M_bb⁻¹ M_bj,
    h̄ = h_j − M_jb M_bb⁻¹ h_b,   Ȳ = Y_j − M_jb M_bb⁻¹ Y_b.

M̄ (a Schur complement of the SPD M) is SPD, so adaptive dynamic inversion (eq. C3) applies
with (M̄, h̄, Ȳ) in place of (M, h, Y), and keeps its Lyapunov function
``V = ½ q̃̇ᵀq̃̇ + ½ γ Ω̃ᵀΩ̃ + ½ q̃ᵀG0 q̃``, ``V̇ = −q̃̇ᵀG1 q̃̇``. It assumes the full state (base
pose and twist included) is measured and the aerodynamic regressor of the base-coupled system
is known; the base itself is not controlled (it moves as momentum and aerodynamics dictate).
"""

from __future__ import annotations

import numpy as np

from ..errors import FlapwingValueError
from .adaptive_inversion import AdaptiveInversion


class FloatingBaseInversion(AdaptiveInversion):
    """Adaptive inversion of the joints of a floating-base model (e.g. Icarus in free flight).

    Same parameters as :class:`AdaptiveInversion`; ``model`` must be a floating model. With
    ``estimated`` all False (or a huge γ) it is computed torque on the reduced dynamics.
    """

    floating_base = True

    def __init__(self, model, aero, G0, G1, gamma: float, estimated=None):
        if not model.floating:
            raise FlapwingValueError(
                f"FloatingBaseInversion needs a floating model; {model.name!r} has a fixed base "
                "(use AdaptiveInversion)")
        super().__init__(model, aero, G0, G1, gamma, estimated)

    def joint_dynamics(self, t, q, v, terms=None):
        """``(M̄, h̄, Ȳ)``: the joint equations after eliminating the base acceleration."""
        terms = terms or self.terms(t, q, v)
        M, h, Y = terms.mass, terms.bias, self.aero.regressor(terms.sections)
        Mbb, Mbj, Mjj = M[:6, :6], M[:6, 6:], M[6:, 6:]
        # One solve for all three couplings: M_bb⁻¹ [M_bj, h_b, Y_b].
        coupled = np.linalg.solve(Mbb, np.column_stack([Mbj, h[:6], Y[:6]]))
        n = Mjj.shape[0]
        Mjb = Mbj.T
        return (Mjj - Mjb @ coupled[:, :n], h[6:] - Mjb @ coupled[:, n],
                Y[6:] - Mjb @ coupled[:, n + 1:])

    def settings(self):
        """Gains."""
        out = super().settings()
        out["law"] = "floating_base_inversion"
        return out
