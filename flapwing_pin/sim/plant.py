"""The simulated robot: rigid-body model plus its "true" aerodynamics and actuator limits."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..aero.coefficients import CoefficientModel
from ..aero.quasi_steady import AeroForces, QuasiSteadyAero, SectionState
from ..controllers.base import ModelTerms
from ..errors import FlapwingTypeError, FlapwingValueError
from ..model import RobotModel


@dataclass(frozen=True)
class PlantStep:
    """What the plant computed at one evaluation (for logging)."""

    acceleration: np.ndarray  # q̈ (nv) [rad/s², m/s²]
    tau: np.ndarray  # applied torques after saturation [N m]
    aero_force: np.ndarray | None  # Q_a (nv)
    state: SectionState | None
    forces: AeroForces | None


class Plant:
    """``M q̈ + h = B sat(τ) + Q_a``: the truth the controller acts on.

    Parameters
    ----------
    model
        The true rigid-body model.
    aero, coefficients
        The true aerodynamics (both or neither).
    torque_limit
        Actuator saturation [N m]: ``None`` (no limit), a scalar, or one value per joint.
    """

    def __init__(self, model: RobotModel, aero: QuasiSteadyAero | None = None,
                 coefficients: CoefficientModel | None = None, torque_limit=None):
        if not isinstance(model, RobotModel):
            raise FlapwingTypeError(f"model must be a RobotModel, got {type(model).__name__}")
        if (aero is None) != (coefficients is None):
            raise FlapwingValueError("a plant needs both aero and coefficients, or neither")
        if aero is not None and aero.model is not model:
            raise FlapwingValueError("the plant's aero model must be built on the plant's model")
        self.model = model
        self.aero = aero
        self.coefficients = coefficients
        self.torque_limit = None
        if torque_limit is not None:
            limit = np.broadcast_to(np.asarray(torque_limit, dtype=float), (model.n_joints,))
            if not np.all(limit > 0):
                raise FlapwingValueError(f"torque limits must be > 0 N m, got {limit}")
            self.torque_limit = limit.copy()

    def terms(self, t: float, q: np.ndarray, v: np.ndarray) -> ModelTerms:
        """``M``, ``h`` and the section state at ``(t, q, q̇)``, no input checks (hot path)."""
        mass, bias = self.model.dynamics_terms(q, v)
        state = None if self.aero is None else self.aero.kinematics(q, v, t, check=False)
        return ModelTerms(mass, bias, state)

    def step(self, t: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray,
             terms: ModelTerms | None = None) -> PlantStep:
        """Accelerations and aerodynamic outputs at one state, no input checks (hot path).

        ``terms``: :meth:`terms` at the same state, when the caller has computed them.
        """
        if self.torque_limit is not None:
            tau = np.clip(tau, -self.torque_limit, self.torque_limit)
        terms = terms or self.terms(t, q, v)
        rhs = self.model.actuation_matrix @ tau - terms.bias
        forces = q_a = None
        if self.aero is not None:
            forces = self.aero.forces(terms.sections, self.coefficients)
            q_a = self.aero.generalized_force(terms.sections, forces)
            rhs = rhs + q_a
        return PlantStep(np.linalg.solve(terms.mass, rhs), tau, q_a, terms.sections, forces)
