"""Lift and drag coefficient models ``c_L(α), c_D(α)``, one pair per wing section.

:class:`BasisCoefficients` is the thesis's hat-basis expansion, linear in the parameter vector
Ω (what the adaptive controllers estimate). A "true" plant may also have aerodynamics the
controller's basis cannot represent: :class:`StallCoefficients` (a smooth stall model),
:class:`CallableCoefficients` (any functions of α) and :class:`CombinedCoefficients` (lift of
one model, drag of another).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from ..errors import FlapwingTypeError, FlapwingValueError
from .basis import HatBasis

# The thesis's "true" coefficients at the nine nodes of HatBasis.thesis() (S1223 data,
# Section 3.3.2; drag: Figure 3.12), the same for every section.
THESIS_OMEGA_LIFT = (-0.5, -0.3, -0.2, 0.05, 1.1, 1.6, 1.95, 2.22, 1.9)
THESIS_OMEGA_DRAG = (0.5, 0.3, 0.13, 0.08, 0.04, 0.05, 0.1, 0.2, 0.4)


class CoefficientModel(ABC):
    """Lift and drag coefficients of every section as functions of its angle of attack."""

    @abstractmethod
    def coefficients(self, alpha: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(c_L, c_D)`` at angles of attack ``alpha`` (one per section) [rad]."""

    def describe(self) -> dict:
        """The model as JSON-serialisable data (for result files)."""
        return {"kind": type(self).__name__}


@dataclass(frozen=True)
class OmegaLayout:
    """Where each entry of Ω lives: ``Ω = (Ω_D1, Ω_L1, …, Ω_DN, Ω_LN)``, blocks of K.

    Entry ``p`` belongs to section ``p // (2K)``, to drag if ``(p // K) % 2 == 0`` else lift,
    and to node ``p % K``.
    """

    section_names: tuple
    basis: HatBasis

    @property
    def n_sections(self) -> int:
        """Number of sections N."""
        return len(self.section_names)

    @property
    def size(self) -> int:
        """``P = 2 N K``."""
        return 2 * self.n_sections * self.basis.size

    def index(self, section: str | int, kind: str, node: int) -> int:
        """Position in Ω of ``(section, "D" | "L", node)``."""
        i = section if isinstance(section, int) else self._section_index(section)
        if kind not in ("D", "L"):
            raise FlapwingValueError(f"kind must be 'D' or 'L', got {kind!r}")
        if not 0 <= node < self.basis.size:
            raise FlapwingValueError(f"node must be in 0..{self.basis.size - 1}, got {node}")
        return (2 * i + (kind == "L")) * self.basis.size + node

    def block(self, section: str | int, kind: str) -> slice:
        """The slice of Ω holding one section's drag or lift coefficients."""
        start = self.index(section, kind, 0)
        return slice(start, start + self.basis.size)

    def _section_index(self, name: str) -> int:
        if name not in self.section_names:
            raise FlapwingValueError(
                f"unknown section {name!r}; expected one of {list(self.section_names)}"
            )
        return self.section_names.index(name)

    def names(self) -> list[str]:
        """A readable name per entry, e.g. ``"section2.L[4]@0.0deg"``."""
        out = []
        for sec in self.section_names:
            for kind in ("D", "L"):
                for k, node in enumerate(self.basis.nodes):
                    out.append(f"{sec}.{kind}[{k}]@{math.degrees(node):g}deg")
        return out

    def entries(self) -> list[dict]:
        """One record per entry: ``{"index", "section", "kind", "node", "alpha_deg"}``."""
        return [
            {"index": self.index(i, kind, k), "section": sec, "kind": kind, "node": k,
             "alpha_deg": math.degrees(node)}
            for i, sec in enumerate(self.section_names)
            for kind in ("D", "L")
            for k, node in enumerate(self.basis.nodes)
        ]

    def from_blocks(self, lift, drag) -> np.ndarray:
        """Ω with the same lift and drag node values (length K each) on every section."""
        lift = np.asarray(lift, dtype=float)
        drag = np.asarray(drag, dtype=float)
        if lift.shape != (self.basis.size,) or drag.shape != (self.basis.size,):
            raise FlapwingValueError(
                f"lift and drag need {self.basis.size} node values each, got "
                f"{lift.shape} and {drag.shape}"
            )
        return np.tile(np.concatenate([drag, lift]), self.n_sections)

    def split(self, omega) -> tuple[np.ndarray, np.ndarray]:
        """``(Ω_L, Ω_D)`` as ``(N, K)`` arrays."""
        omega = np.asarray(omega, dtype=float)
        if omega.shape != (self.size,):
            raise FlapwingValueError(f"Ω must have shape ({self.size},), got {omega.shape}")
        blocks = omega.reshape(self.n_sections, 2, self.basis.size)
        return blocks[:, 1, :], blocks[:, 0, :]


class BasisCoefficients(CoefficientModel):
    """``c_{L_i}(α) = Σ_k Ω_{L_i,k} φ_k(α)``, ``c_{D_i}`` likewise (docs/aero.md, eq. A6)."""

    def __init__(self, layout: OmegaLayout, omega):
        self.layout = layout
        self.omega = np.array(omega, dtype=float)
        self._lift, self._drag = layout.split(self.omega)

    @classmethod
    def thesis(cls, section_names, basis: HatBasis | None = None) -> BasisCoefficients:
        """The thesis's true coefficients on every section."""
        layout = OmegaLayout(tuple(section_names), basis or HatBasis.thesis())
        return cls(layout, layout.from_blocks(THESIS_OMEGA_LIFT, THESIS_OMEGA_DRAG))

    def describe(self):
        """Basis and node values (lift and drag, one row per section)."""
        return {"kind": "basis", "basis": self.layout.basis.describe(),
                "lift": self._lift.tolist(), "drag": self._drag.tolist()}

    def coefficients(self, alpha):
        """Hat-basis lift and drag coefficients per section."""
        phi = self.layout.basis(alpha)  # (N, K)
        return np.sum(phi * self._lift, axis=1), np.sum(phi * self._drag, axis=1)


class CallableCoefficients(CoefficientModel):
    """Coefficients from plain functions ``c_L(α)``, ``c_D(α)`` (vectorised over sections).

    ``lift`` and ``drag`` are callables of an array of angles [rad] (the same model for every
    section), or sequences of callables, one per section.
    """

    def __init__(self, lift, drag):
        self.lift = lift
        self.drag = drag

    @staticmethod
    def _apply(funcs, alpha):
        if callable(funcs):
            return np.broadcast_to(np.asarray(funcs(alpha), dtype=float), alpha.shape)
        if len(funcs) != alpha.shape[0]:
            raise FlapwingValueError(f"expected {alpha.shape[0]} functions, got {len(funcs)}")
        return np.array([float(f(a)) for f, a in zip(funcs, alpha, strict=True)])

    def coefficients(self, alpha):
        """Coefficients from the stored functions."""
        alpha = np.asarray(alpha, dtype=float)
        return self._apply(self.lift, alpha), self._apply(self.drag, alpha)


@dataclass(frozen=True)
class StallCoefficients(CoefficientModel):
    """A smooth thin-aerofoil lift curve with stall and a flat-plate drag rise.

    ``c_L = (c_L0 + c_Lα α) σ + 2 sin α cos α (1 − σ)``, blending the attached-flow line into
    flat-plate lift with ``σ = 1 / (1 + exp(8 (|α| − α_s)/α_s))``; ``c_D = c_D0 + 2 sin² α``.
    Outside any hat basis (it is smooth and keeps changing past ±22.5°), it is the kind of truth
    a basis-limited controller cannot represent exactly. The same model on every section.
    """

    cl_alpha: float = 2 * math.pi  # [1/rad] lift slope of the attached flow
    alpha_stall: float = math.radians(15.0)  # [rad]
    cd0: float = 0.03  # zero-lift drag
    cl0: float = 0.2  # lift at α = 0

    def __post_init__(self):
        for name in ("cl_alpha", "alpha_stall", "cd0", "cl0"):
            if not math.isfinite(getattr(self, name)):
                raise FlapwingValueError(f"stall model: {name} must be finite, got "
                                         f"{getattr(self, name)!r}")
        if not self.alpha_stall > 0.0:
            raise FlapwingValueError(f"stall angle must be > 0 rad, got {self.alpha_stall}")

    def lift(self, alpha) -> np.ndarray:
        """``c_L(α)``."""
        alpha = np.asarray(alpha, dtype=float)
        sigma = 1.0 / (1.0 + np.exp(8.0 * (np.abs(alpha) - self.alpha_stall) / self.alpha_stall))
        return ((self.cl0 + self.cl_alpha * alpha) * sigma
                + 2.0 * np.sin(alpha) * np.cos(alpha) * (1 - sigma))

    def drag(self, alpha) -> np.ndarray:
        """``c_D(α)``."""
        alpha = np.asarray(alpha, dtype=float)
        return self.cd0 + 2.0 * np.sin(alpha) ** 2

    def describe(self):
        """Parameters."""
        return {"kind": "stall", "cl_alpha": self.cl_alpha, "alpha_stall": self.alpha_stall,
                "cd0": self.cd0, "cl0": self.cl0}

    def coefficients(self, alpha):
        """Stall-model lift and drag of every section."""
        return self.lift(alpha), self.drag(alpha)


class CombinedCoefficients(CoefficientModel):
    """Lift from one coefficient model and drag from another (e.g. stall lift, hat drag)."""

    def __init__(self, lift: CoefficientModel, drag: CoefficientModel):
        for name, model in (("lift", lift), ("drag", drag)):
            if not isinstance(model, CoefficientModel):
                raise FlapwingTypeError(
                    f"{name} must be a CoefficientModel, got {type(model).__name__}")
        self.lift_model, self.drag_model = lift, drag

    def describe(self):
        """The two models."""
        return {"kind": "combined", "lift": self.lift_model.describe(),
                "drag": self.drag_model.describe()}

    def coefficients(self, alpha):
        """``c_L`` of the lift model, ``c_D`` of the drag model."""
        return self.lift_model.coefficients(alpha)[0], self.drag_model.coefficients(alpha)[1]


def stall_coefficients(cl_alpha: float = 2 * math.pi, alpha_stall_deg: float = 15.0,
                       cd0: float = 0.03, cl0: float = 0.2) -> StallCoefficients:
    """:class:`StallCoefficients` with the stall angle in degrees."""
    return StallCoefficients(float(cl_alpha), math.radians(float(alpha_stall_deg)), float(cd0),
                             float(cl0))
