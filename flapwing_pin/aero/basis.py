"""Piecewise-linear hat basis functions over the angle of attack (docs/aero.md, eq. A6).

``φ_k(α) = max(0, 1 − |α − α_k| / h_k)``, where ``h_k`` is the spacing to the neighbouring node
on the side of ``α``. Inside ``[α_1, α_K]`` the hats sum to one and interpolate the node values
linearly, so ``c(α) = Σ_k Ω_k φ_k(α)`` is the piecewise-linear curve through ``(α_k, Ω_k)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._validate import check_choice
from ..errors import FlapwingValueError

END_POLICIES = ("clamp", "zero", "extend")
THESIS_NODES_DEG = (-22.5, 22.5, 5.625)  # [deg] first node, last node, spacing (Section 3.3.2)


@dataclass(frozen=True)
class HatBasis:
    """Hat functions on increasing nodes ``α_1 < … < α_K`` [rad].

    Parameters
    ----------
    nodes
        Node angles [rad], strictly increasing, at least two.
    end_policy
        What the basis does outside ``[α_1, α_K]``:
        ``"clamp"`` (thesis ruling, default) evaluates at the nearest end node, so the end
        coefficient holds; ``"zero"`` lets the end hats fall to zero over one spacing and
        vanish beyond (no force outside the range); ``"extend"`` extrapolates the end
        segments linearly.
    """

    nodes: tuple
    end_policy: str = "clamp"

    def __post_init__(self):
        nodes = np.asarray(self.nodes, dtype=float)
        if nodes.ndim != 1 or nodes.size < 2:
            raise FlapwingValueError(f"a hat basis needs at least two nodes, got {self.nodes!r}")
        if not np.all(np.isfinite(nodes)):
            raise FlapwingValueError(f"hat basis nodes must be finite, got {nodes}")
        if not np.all(np.diff(nodes) > 0.0):
            raise FlapwingValueError(
                f"hat basis nodes must be strictly increasing, got {np.degrees(nodes)} deg"
            )
        check_choice(self.end_policy, END_POLICIES, "end policy")
        object.__setattr__(self, "nodes", tuple(float(x) for x in nodes))
        object.__setattr__(self, "_nodes", nodes)

    @classmethod
    def uniform(cls, start_deg: float, stop_deg: float, step_deg: float,
                end_policy: str = "clamp") -> HatBasis:
        """Nodes from ``start_deg`` to ``stop_deg`` inclusive every ``step_deg`` [deg]."""
        if not step_deg > 0.0:
            raise FlapwingValueError(f"step must be > 0 deg, got {step_deg}")
        count = round((stop_deg - start_deg) / step_deg) + 1
        if count < 2 or not math.isclose(start_deg + (count - 1) * step_deg, stop_deg,
                                         abs_tol=1e-9 * max(1.0, abs(stop_deg))):
            raise FlapwingValueError(
                f"range {start_deg}..{stop_deg} deg is not a whole number of {step_deg} deg steps"
            )
        return cls(tuple(np.radians(np.linspace(start_deg, stop_deg, count))), end_policy)

    @classmethod
    def thesis(cls, end_policy: str = "clamp") -> HatBasis:
        """The thesis's nine hats, −22.5° … 22.5° every 5.625° (Section 3.3.2)."""
        return cls.uniform(*THESIS_NODES_DEG, end_policy)

    def describe(self) -> dict:
        """Nodes [deg] and end policy, JSON-serialisable."""
        return {"nodes_deg": [math.degrees(x) for x in self.nodes],
                "end_policy": self.end_policy}

    @property
    def size(self) -> int:
        """Number of basis functions K."""
        return len(self.nodes)

    def __call__(self, alpha) -> np.ndarray:
        """``φ(α)``: shape ``alpha.shape + (K,)``."""
        return self._evaluate(np.asarray(alpha, dtype=float))

    def _evaluate(self, a: np.ndarray) -> np.ndarray:
        nodes = self._nodes
        if self.end_policy == "clamp" and a.ndim == 1:
            return self._clamped(a)
        if self.end_policy == "clamp":
            a = np.clip(a, nodes[0], nodes[-1])
        flat = a.reshape(-1)
        # Index of the segment [α_j, α_{j+1}] holding α; the ends extend the first/last one.
        j = np.clip(np.searchsorted(nodes, flat, side="right") - 1, 0, nodes.size - 2)
        left = nodes[j]
        t = (flat - left) / (nodes[j + 1] - left)
        out = np.zeros((flat.size, nodes.size))
        rows = np.arange(flat.size)
        if self.end_policy == "zero":
            below, above = t < 0.0, t > 1.0
            lo_w = np.where(below, np.clip(1.0 + t, 0.0, 1.0), 1.0 - t)
            hi_w = np.where(above, np.clip(2.0 - t, 0.0, 1.0), t)
            lo_w = np.where(above, 0.0, lo_w)
            hi_w = np.where(below, 0.0, hi_w)
        else:
            lo_w, hi_w = 1.0 - t, t
        out[rows, j] = lo_w
        out[rows, j + 1] = hi_w
        return out.reshape(a.shape + (nodes.size,))

    def _clamped(self, a: np.ndarray) -> np.ndarray:
        """The clamp policy for a vector of angles, with few NumPy calls (the hot path)."""
        nodes = self._nodes
        a = np.minimum(np.maximum(a, nodes[0]), nodes[-1])
        j = np.searchsorted(nodes, a, side="right") - 1
        j = np.minimum(j, nodes.size - 2)
        left = nodes[j]
        t = (a - left) / (nodes[j + 1] - left)
        out = np.zeros((a.size, nodes.size))
        rows = np.arange(a.size)
        out[rows, j] = 1.0 - t
        out[rows, j + 1] = t
        return out

    def evaluate(self, alpha, omega) -> np.ndarray:
        """``c(α) = Σ_k Ω_k φ_k(α)`` for coefficients ``omega`` of length K."""
        omega = np.asarray(omega, dtype=float)
        if omega.shape[-1] != self.size:
            raise FlapwingValueError(f"expected {self.size} coefficients, got {omega.shape[-1]}")
        return np.sum(self(alpha) * omega, axis=-1)
