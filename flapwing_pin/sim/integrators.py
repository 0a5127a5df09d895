"""Fixed-step integration schemes, pluggable by name.

``step(system, t, x, dt, k1)`` advances ``ẋ = f(t, x)`` by ``dt`` given the first stage
``k1 = f(t, x)``, which the simulator evaluates itself because that evaluation is also what it
logs. ``system`` has ``f(t, x)`` and, for the linearly implicit scheme, ``velocity_jacobian``.

Explicit Runge–Kutta schemes are Butcher tableaus. The thesis's gains make the closed loop
stiff (``G_D = I`` on joint inertias of ~1e-5 kg m² gives poles near −7e4 s⁻¹), which limits
explicit steps to a few tens of µs; :class:`Rosenbrock2` treats the stiff velocity block
implicitly and allows steps a hundred times longer (docs/simulation.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ..errors import FlapwingValueError


@dataclass(frozen=True)
class ExplicitRungeKutta:
    """An explicit RK scheme: ``a`` (strictly lower triangular), weights ``b``, nodes ``c``."""

    name: str
    a: tuple
    b: tuple
    c: tuple
    order: int

    def step(self, system, t: float, x: np.ndarray, dt: float, k1: np.ndarray) -> np.ndarray:
        """One step from ``(t, x)`` with first stage ``k1``."""
        f = system.f
        stages = [k1]
        for i in range(1, len(self.b)):
            xi = x.copy()
            for j, aij in enumerate(self.a[i][:i]):
                if aij:
                    xi += (dt * aij) * stages[j]
            stages.append(f(t + self.c[i] * dt, xi))
        out = x.copy()
        for bi, ki in zip(self.b, stages, strict=True):
            if bi:
                out += (dt * bi) * ki
        return out


@dataclass(frozen=True)
class Rosenbrock2:
    """Verwer's two-stage Rosenbrock W-method ROS2, order 2 for any Jacobian approximation.

    ``W = I − γ h J``, ``W k1 = f(t, x)``, ``W k2 = f(t + h, x + h k1) − 2 k1``,
    ``x⁺ = x + h (3 k1 + k2)/2``, ``γ = 1 + 1/√2`` (L-stable with the exact Jacobian).
    ``J`` keeps only the block ``∂q̈/∂q̇`` (and ``∂q/∂t = q̇``'s identity), where the stiffness
    is, and is refreshed every ``refresh`` steps; being a W-method, the order holds with a
    stale or partial Jacobian.
    """

    name: str = "ros2"
    refresh: int = 10
    order: int = 2
    gamma: float = 1.0 + 1.0 / np.sqrt(2.0)

    def step(self, system, t, x, dt, k1):
        """One step; ``system.velocity_jacobian(t, x, fx)`` gives ``∂q̈/∂q̇``."""
        cache = system.integrator_cache
        count = cache.get("count", 0)
        if count % self.refresh == 0 or "lu" not in cache or cache.get("dt") != dt:
            jac = system.velocity_jacobian(t, x, k1)
            n = jac.shape[0]
            cache["lu"] = scipy.linalg.lu_factor(np.eye(n) - self.gamma * dt * jac)
            cache["dt"] = dt
        cache["count"] = count + 1
        s1 = self._solve(system, cache["lu"], k1, dt)
        r2 = system.f(t + dt, x + dt * s1) - 2.0 * s1
        s2 = self._solve(system, cache["lu"], r2, dt)
        return x + dt * (1.5 * s1 + 0.5 * s2)

    def _solve(self, system, lu, rhs, dt):
        # W = [[I, −γh G, 0], [0, I − γh J_vv, 0], [0, 0, I]] in (q, v, Ω̂) blocks, with
        # G = ∂q̇/∂v (identity for fixed bases): solve the v block, then back-substitute.
        q_sl, v_sl = system.q_slice, system.v_slice
        out = rhs.copy()
        out[v_sl] = scipy.linalg.lu_solve(lu, rhs[v_sl])
        out[q_sl] = rhs[q_sl] + self.gamma * dt * system.configuration_rate_of(out[v_sl])
        return out


INTEGRATORS = {
    "euler": ExplicitRungeKutta("euler", ((),), (1.0,), (0.0,), 1),
    "heun": ExplicitRungeKutta("heun", ((), (1.0,)), (0.5, 0.5), (0.0, 1.0), 2),
    "midpoint": ExplicitRungeKutta("midpoint", ((), (0.5,)), (0.0, 1.0), (0.0, 0.5), 2),
    "rk4": ExplicitRungeKutta(
        "rk4", ((), (0.5,), (0.0, 0.5), (0.0, 0.0, 1.0)), (1 / 6, 1 / 3, 1 / 3, 1 / 6),
        (0.0, 0.5, 0.5, 1.0), 4,
    ),
    "rk38": ExplicitRungeKutta(
        "rk38", ((), (1 / 3,), (-1 / 3, 1.0), (1.0, -1.0, 1.0)), (1 / 8, 3 / 8, 3 / 8, 1 / 8),
        (0.0, 1 / 3, 2 / 3, 1.0), 4,
    ),
    "ros2": Rosenbrock2(),
}


def get_integrator(name_or_scheme):
    """A scheme by name (``euler``, ``heun``, ``midpoint``, ``rk4``, ``rk38``, ``ros2``)."""
    if isinstance(name_or_scheme, (ExplicitRungeKutta, Rosenbrock2)):
        return name_or_scheme
    try:
        return INTEGRATORS[name_or_scheme]
    except KeyError as err:
        raise FlapwingValueError(
            f"unknown integrator {name_or_scheme!r}; expected one of {sorted(INTEGRATORS)}"
        ) from err
