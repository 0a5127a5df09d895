"""The interface every controller implements (docs/controllers.md).

A controller maps time, state ``(q, q̇)``, the desired trajectory ``(q_d, q̇_d, q̈_d)`` and, for
adaptive laws, the current estimate Ω̂ to the actuator torques τ and the update ``dΩ̂/dt``. It
also evaluates its Lyapunov function so a simulation can log it.

Sign convention (docs/model.md, eq. M1): ``M q̈ + h = B τ + Q_a`` with ``h = C q̇ + g``, the
thesis's ``−n``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import numpy as np

from .._validate import as_vector
from ..errors import FlapwingTypeError, FlapwingValueError
from ..model import RobotModel


@dataclass(frozen=True)
class Reference:
    """Desired joint trajectory at one instant: ``q_d``, ``q̇_d``, ``q̈_d``."""

    q: np.ndarray  # [rad]
    v: np.ndarray  # [rad/s]
    a: np.ndarray  # [rad/s²]


@dataclass(frozen=True)
class ModelTerms:
    """A model's terms at one state, computed once per evaluation and handed to a law.

    The simulation computes them for the plant and passes them to a controller whose model
    (and aerodynamic model) is the plant's and which measures the true state, so nothing is
    computed twice; a law handed ``None`` computes its own.
    """

    mass: np.ndarray  # M(q)
    bias: np.ndarray  # h = C q̇ + g
    sections: object = None  # aero.SectionState of the law's aerodynamic model, or None


@dataclass(frozen=True)
class ControlOutput:
    """What a controller returns at one instant."""

    tau: np.ndarray  # actuator torques [N m]
    omega_rate: np.ndarray  # dΩ̂/dt (empty for non-adaptive controllers)
    lyapunov: float = float("nan")  # the controller's Lyapunov function (nan if unavailable)
    extras: dict = field(default_factory=dict)  # law-specific signals (e.g. switching term u)


class Controller(ABC):
    """Base class of all controllers.

    Parameters
    ----------
    model
        The rigid-body model the law uses (exact or predicted), a fixed-base
        :class:`~flapwing_pin.model.RobotModel`: every coordinate is actuated.
    """

    #: Whether the law estimates Ω online.
    adaptive = False
    #: Whether the law handles a floating base (unactuated base coordinates).
    floating_base = False
    #: The law's aerodynamic model (:class:`~flapwing_pin.aero.QuasiSteadyAero`), or ``None``
    #: for a law that knows none.
    aero = None
    #: The coefficients the law cancels as known (computed torque), or ``None``.
    coefficients = None

    def __init__(self, model: RobotModel):
        if not isinstance(model, RobotModel):
            raise FlapwingTypeError(f"model must be a RobotModel, got {type(model).__name__}")
        if model.floating and not self.floating_base:
            raise FlapwingValueError(
                f"{self.__class__.__name__} needs a fixed-base model (all coordinates actuated); "
                f"load {model.name!r} with fixed_base=True, or use FloatingBaseInversion"
            )
        self.model = model
        self.n = model.n_joints

    @property
    def n_params(self) -> int:
        """Length of Ω̂ (0 for non-adaptive laws)."""
        return 0

    @abstractmethod
    def control(self, t: float, q: np.ndarray, v: np.ndarray, ref: Reference,
                omega_hat: np.ndarray | None = None,
                omega_true: np.ndarray | None = None,
                terms: ModelTerms | None = None) -> ControlOutput:
        """Torques, estimate update and Lyapunov value at one instant.

        ``omega_true``, when the plant's coefficients are known (simulations), completes the
        parameter-error term of adaptive Lyapunov functions; without it that term is left out.
        ``terms``: the law's model terms at ``(q, q̇)`` when the caller has them already.
        """

    def velocity_jacobian(self, t: float, q: np.ndarray, v: np.ndarray, ref: Reference,
                          terms: ModelTerms | None = None) -> np.ndarray | None:
        """The cheap ``∂q̈_j/∂q̇_j`` (n × n) of the closed loop's stiff part, or ``None``.

        Rosenbrock W-methods use it in their matrix ``W`` (docs/simulation.md); ``None`` makes
        the simulation difference the closed loop instead.
        """
        return None

    def terms(self, t: float, q: np.ndarray, v: np.ndarray) -> ModelTerms:
        """The law's model terms at ``(q, q̇)`` (``M``, ``h`` and its aero section state)."""
        mass, bias = self.model.dynamics_terms(q, v)
        return ModelTerms(mass, bias, None if self.aero is None
                          else self.aero.kinematics(q, v, t, check=False))

    def compute(self, t: float, q, v, ref: Reference, omega_hat=None,
                omega_true=None) -> ControlOutput:
        """:meth:`control` with every input checked (for use outside a simulation loop).

        :meth:`control` itself does not check its inputs: the simulation validates the
        initial state once and watches every step for divergence.
        """
        q, v = self.model.check_q(q), self.model.check_v(v)
        ref = self.check_reference(ref)
        if self.adaptive:
            omega_hat = self.check_estimate(omega_hat)
            if omega_true is not None:
                omega_true = self.check_estimate(omega_true)
        return self.control(float(t), q, v, ref, omega_hat, omega_true)

    def check_reference(self, ref: Reference) -> Reference:
        """``ref`` with each entry a finite vector of length n."""
        return Reference(as_vector(ref.q, self.n, "q_d"), as_vector(ref.v, self.n, "qdot_d"),
                         as_vector(ref.a, self.n, "qddot_d"))

    def check_estimate(self, omega_hat) -> np.ndarray:
        """``omega_hat`` as a finite vector of length :attr:`n_params`."""
        return as_vector(omega_hat, self.n_params, "omega_hat")

    def settings(self) -> dict:
        """The law's gains and options, JSON-serialisable, for result files."""
        return {"law": self.__class__.__name__}


class AdaptiveController(Controller):
    """A law that estimates the aerodynamic coefficients Ω online through ``aero``'s regressor.

    ``estimated`` is a boolean mask over Ω of the entries the law adapts (default: all); the
    others keep their initial value.
    """

    adaptive = True

    def __init__(self, model: RobotModel, aero, estimated=None):
        super().__init__(model)
        if aero.model is not model and aero.model.nv != model.nv:
            raise FlapwingValueError(
                f"aero model has nv={aero.model.nv}, the controller's model {model.nv}")
        self.aero = aero
        self.estimated = estimate_mask(estimated, aero.layout.size)

    @property
    def n_params(self) -> int:
        """P = 2 N K."""
        return self.aero.layout.size


def errors(q, v, ref: Reference):
    """Tracking errors ``q̃ = q − q_d`` and ``q̃̇ = q̇ − q̇_d`` of the joint coordinates.

    The joints are the last entries of ``q`` and ``v`` (all of them on a fixed base).
    """
    n = ref.q.size
    return q[-n:] - ref.q, v[-n:] - ref.v


def estimate_mask(estimated, size: int) -> np.ndarray:
    """A boolean mask of length ``size`` (``None``: all True)."""
    if estimated is None:
        return np.ones(size, dtype=bool)
    mask = np.asarray(estimated, dtype=bool)
    if mask.shape != (size,):
        raise FlapwingValueError(f"estimated mask must have shape ({size},), got {mask.shape}")
    return mask
