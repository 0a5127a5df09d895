"""Independent symbolic Lagrange reference for serial revolute DH chains.

This module derives the rigid-body dynamics of a serial chain of revolute
joints described by standard Denavit-Hartenberg (DH) parameters, following
the textbook Euler-Lagrange route (Spong, Hutchinson & Vidyasagar, *Robot
Modeling and Control*, ch. 3, 4 and 7):

1. forward kinematics ``T_0^i = A_1 ... A_i`` with
   ``A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``;
2. centre-of-mass (COM) linear-velocity Jacobians by symbolic
   differentiation of the world COM position, angular-velocity Jacobians
   from the joint axes ``z_{j-1}``;
3. ``M(q) = sum_i m_i J_vi^T J_vi + J_wi^T R_i I_i R_i^T J_wi``;
4. Coriolis matrix from Christoffel symbols of the first kind of ``M``;
5. gravity vector ``g(q) = dV/dq`` with ``V = sum_i m_i g z_ci``.

Joint angles may be linear functions of the generalised coordinates,
``theta = G q`` with a constant coupling matrix ``G``, which models closed
sub-chains such as a parallelogram four-bar (``theta_5 = -theta_4``).

It deliberately imports neither Pinocchio nor ``flapwing_pin``: it is the
yardstick against which the project's model layer is validated.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import sympy as sp

__all__ = ["DHLink", "LagrangeModel", "lagrange_model"]

# cos/sin of an alpha that is a multiple of pi/2 in exact arithmetic come out
# as ~6e-17 in floating point; snapping these to exact 0/+-1 prunes whole
# branches of the symbolic trees (big win in derivation time) and is *more*
# faithful to the intended geometry, not less.
_SNAP_TOL = 1e-15


@dataclass(frozen=True)
class DHLink:
    """One link of a serial revolute chain in standard DH convention.

    Attributes
    ----------
    d : float
        Offset along ``z_{i-1}`` [m].
    a : float
        Length along ``x_i`` [m].
    alpha : float
        Twist about ``x_i`` [rad].
    mass : float
        Link mass [kg].
    inertia : tuple
        3x3 nested tuple, inertia tensor about the COM with axes parallel to
        DH frame ``i`` [kg m^2].
    com : tuple
        ``(x, y, z)`` COM position expressed in DH frame ``i`` (the distal
        frame of link ``i``) [m].
    """

    d: float
    a: float
    alpha: float
    mass: float
    inertia: tuple
    com: tuple


class _ParameterTable:
    """Turn numeric constants into exact sympy numbers or named symbols.

    Zeros and small integers become exact sympy integers so that they prune
    the expression trees; every other value becomes a symbol whose double
    value is passed to the lambdified functions at call time. Embedding
    ``sympy.Float`` constants instead would round them to 15 significant
    digits when lambdify prints the code, which is not bit-faithful.
    """

    def __init__(self) -> None:
        self._entries: dict[str, tuple[sp.Symbol, float]] = {}

    @property
    def symbols(self) -> tuple[sp.Symbol, ...]:
        return tuple(sym for sym, _ in self._entries.values())

    @property
    def values(self) -> np.ndarray:
        return np.array([val for _, val in self._entries.values()], dtype=float)

    def const(self, value: float, name: str) -> sp.Expr:
        value = float(value)
        if not np.isfinite(value):
            raise ValueError(f"parameter {name} is not finite: {value!r}")
        if value == round(value) and abs(value) <= 16:
            return sp.Integer(round(value))
        if name in self._entries:
            sym, known = self._entries[name]
            if known != value:
                raise ValueError(f"parameter {name} registered twice with different values")
            return sym
        sym = sp.Symbol(name, real=True)
        self._entries[name] = (sym, value)
        return sym

    def trig(self, angle: float, name: str) -> tuple[sp.Expr, sp.Expr]:
        """Return ``(cos, sin)`` of a constant angle as exact numbers or symbols."""
        c, s = float(np.cos(angle)), float(np.sin(angle))
        c = float(np.round(c)) if abs(c - np.round(c)) < _SNAP_TOL else c
        s = float(np.round(s)) if abs(s - np.round(s)) < _SNAP_TOL else s
        return self.const(c, f"cos_{name}"), self.const(s, f"sin_{name}")


def _rot_z(c: sp.Expr, s: sp.Expr) -> sp.Matrix:
    return sp.Matrix([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])


def _rot_x(c: sp.Expr, s: sp.Expr) -> sp.Matrix:
    return sp.Matrix([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1]])


def _trans(x: sp.Expr, y: sp.Expr, z: sp.Expr) -> sp.Matrix:
    return sp.Matrix([[1, 0, 0, x], [0, 1, 0, y], [0, 0, 1, z], [0, 0, 0, 1]])


class LagrangeModel:
    """Numerically evaluable Lagrange model of a DH chain.

    Instances are produced by :func:`lagrange_model`; all methods take and
    return numpy ``float`` arrays.

    Attributes
    ----------
    n_links : int
        Number of DH links (rigid bodies).
    n_q : int
        Number of generalised coordinates.
    coupling : numpy.ndarray
        The ``(n_links, n_q)`` matrix ``G`` with ``theta = G q``.
    gravity_magnitude : float
        Magnitude of gravity, acting along ``-z0`` [m/s^2].
    """

    def __init__(
        self,
        *,
        n_links: int,
        coupling: np.ndarray,
        gravity: float,
        masses: np.ndarray,
        inertias: np.ndarray,
        param_values: np.ndarray,
        f_mass: object,
        f_dmass: object,
        f_gravity: object,
        f_potential: object,
        f_kin: object,
    ) -> None:
        self.n_links = n_links
        self.n_q = coupling.shape[1]
        self.coupling = coupling
        self.gravity_magnitude = gravity
        self._masses = masses
        self._inertias = inertias
        self._p = param_values
        self._f_mass = f_mass
        self._f_dmass = f_dmass
        self._f_gravity = f_gravity
        self._f_potential = f_potential
        self._f_kin = f_kin

    # -- helpers ---------------------------------------------------------

    def _vec(self, x: np.ndarray, name: str) -> np.ndarray:
        arr = np.asarray(x, dtype=float).reshape(-1)
        if arr.shape != (self.n_q,):
            raise ValueError(f"{name} must have shape ({self.n_q},), got {np.shape(x)}")
        return arr

    def _kinematics(self, q: np.ndarray) -> tuple[list, list, list, list]:
        """Return per-link ``(T_0^i, p_ci, J_vi, J_wi)`` evaluated at ``q``."""
        groups = self._f_kin(q, self._p)
        frames, coms, jv, jw = ([np.asarray(x, dtype=float) for x in grp] for grp in groups)
        return frames, coms, jv, jw

    # -- public API ------------------------------------------------------

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Joint-space mass matrix ``M(q)``, shape ``(n_q, n_q)`` [kg m^2]."""
        q = self._vec(q, "q")
        return np.asarray(self._f_mass(q, self._p), dtype=float).reshape(self.n_q, self.n_q)

    def mass_matrix_derivatives(self, q: np.ndarray) -> np.ndarray:
        """Partial derivatives ``D[i] = dM/dq_i``, shape ``(n_q, n_q, n_q)``."""
        q = self._vec(q, "q")
        mats = self._f_dmass(q, self._p)
        return np.array([np.asarray(m, dtype=float) for m in mats]).reshape(
            self.n_q, self.n_q, self.n_q
        )

    def coriolis_matrix(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Coriolis/centrifugal matrix ``C(q, v)`` from Christoffel symbols.

        ``C_kj = sum_i c_ijk v_i`` with
        ``c_ijk = 0.5 (dM_kj/dq_i + dM_ki/dq_j - dM_ij/dq_k)``, so that
        ``dM/dt - 2 C`` is skew-symmetric.
        """
        q = self._vec(q, "q")
        v = self._vec(v, "v")
        d = self.mass_matrix_derivatives(q)  # d[i, k, j] = dM_kj / dq_i
        term1 = np.einsum("i,ikj->kj", v, d)  # sum_i v_i dM_kj/dq_i
        term2 = np.einsum("i,jki->kj", v, d)  # sum_i v_i dM_ki/dq_j
        term3 = np.einsum("i,kij->kj", v, d)  # sum_i v_i dM_ij/dq_k
        return 0.5 * (term1 + term2 - term3)

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """Generalised gravity vector ``g(q) = dV/dq``, shape ``(n_q,)`` [N m]."""
        q = self._vec(q, "q")
        return np.asarray(self._f_gravity(q, self._p), dtype=float).reshape(self.n_q)

    def potential_energy(self, q: np.ndarray) -> np.float64:
        """Gravitational potential ``V = sum_i m_i g z_ci`` [J]."""
        q = self._vec(q, "q")
        return np.float64(self._f_potential(q, self._p))

    def kinetic_energy(self, q: np.ndarray, v: np.ndarray) -> np.float64:
        """Kinetic energy summed link by link from COM and angular velocities [J].

        Evaluated from the per-link Jacobians rather than ``0.5 v^T M v`` so
        that it is a second route to the same quantity.
        """
        q = self._vec(q, "q")
        v = self._vec(v, "v")
        frames, _, jv, jw = self._kinematics(q)
        energy = 0.0
        for m, inertia, t, jvi, jwi in zip(
            self._masses, self._inertias, frames, jv, jw, strict=True
        ):
            vc = jvi @ v
            w = jwi @ v
            r = t[:3, :3]
            energy += 0.5 * m * vc @ vc + 0.5 * w @ (r @ inertia @ r.T) @ w
        return np.float64(energy)

    def com_positions(self, q: np.ndarray) -> list[np.ndarray]:
        """World COM positions ``p_ci`` of links ``1..n``, each shape ``(3,)`` [m]."""
        q = self._vec(q, "q")
        return [c.reshape(3) for c in self._kinematics(q)[1]]

    def frame_transforms(self, q: np.ndarray) -> list[np.ndarray]:
        """Homogeneous transforms ``T_0^i`` for ``i = 1..n``, each ``(4, 4)``."""
        q = self._vec(q, "q")
        return self._kinematics(q)[0]


def lagrange_model(
    links: Sequence[DHLink], coupling: np.ndarray, gravity: float = 9.81
) -> LagrangeModel:
    """Derive the Lagrange dynamics of a DH chain symbolically and lambdify it.

    Parameters
    ----------
    links : Sequence[DHLink]
        The links ``1..n`` in order from the base.
    coupling : numpy.ndarray
        Constant ``(n_links, n_q)`` matrix ``G`` mapping generalised
        coordinates to DH joint angles, ``theta = G q``.
    gravity : float, optional
        Gravity magnitude [m/s^2], acting along ``-z0``.

    Returns
    -------
    LagrangeModel
        Fast numeric evaluators of ``M``, ``C``, ``g``, energies and
        kinematics.

    Raises
    ------
    ValueError
        If shapes are inconsistent or an inertia tensor is not symmetric.
    """
    links = list(links)
    n = len(links)
    if n == 0:
        raise ValueError("at least one link is required")
    G = np.asarray(coupling, dtype=float)
    if G.ndim != 2 or G.shape[0] != n:
        raise ValueError(f"coupling must have shape ({n}, n_q), got {G.shape}")
    n_q = G.shape[1]

    masses = np.array([float(link.mass) for link in links])
    inertias = np.array([np.asarray(link.inertia, dtype=float) for link in links])
    coms = np.array([np.asarray(link.com, dtype=float).reshape(-1) for link in links])
    if inertias.shape != (n, 3, 3):
        raise ValueError("every inertia must be a 3x3 nested tuple")
    if coms.shape != (n, 3):
        raise ValueError("every com must be a 3-tuple")
    if np.any(masses < 0):
        raise ValueError("masses must be non-negative")
    for i, inertia in enumerate(inertias):
        tol = 1e-12 * max(1.0, float(np.abs(inertia).max()))
        if not np.allclose(inertia, inertia.T, rtol=0.0, atol=tol):
            raise ValueError(f"inertia of link {i + 1} is not symmetric")

    table = _ParameterTable()
    q = sp.symbols(f"q0:{n_q}", real=True)
    qvec = sp.Matrix(q)
    # Integer couplings (the common case: 0, +-1) stay exact, so that e.g.
    # cos(-q3) auto-simplifies to cos(q3).
    G_sym = sp.Matrix(n, n_q, lambda r, c: table.const(G[r, c], f"G_{r + 1}_{c}"))
    theta = G_sym * qvec
    g_sym = table.const(gravity, "g")

    # --- forward kinematics and Jacobians ----------------------------------
    T = sp.eye(4)
    # z_{j-1}: the axis of joint j in world coordinates; z_0 is the base z.
    joint_axes = []
    frames, com_world, jac_v, jac_w, local_rotations = [], [], [], [], []
    for i, link in enumerate(links, start=1):
        joint_axes.append(T[:3, 2])
        ca, sa = table.trig(link.alpha, f"alpha_{i}")
        d = table.const(link.d, f"d_{i}")
        a = table.const(link.a, f"a_{i}")
        th = theta[i - 1]
        A = _rot_z(sp.cos(th), sp.sin(th)) * _trans(0, 0, d) * _trans(a, 0, 0) * _rot_x(ca, sa)
        T = T * A
        frames.append(T)
        R = T[:3, :3]
        local_rotations.append(A[:3, :3])

        c_local = sp.Matrix([table.const(coms[i - 1, k], f"c_{i}_{k}") for k in range(3)])
        p_c = R * c_local + T[:3, 3]
        com_world.append(p_c)
        jac_v.append(p_c.jacobian(qvec))

        # Angular velocity w_i = sum_{j<=i} z_{j-1} dtheta_j, and dtheta = G dq.
        z_mat = sp.zeros(3, n)
        for j in range(i):
            z_mat[:, j] = joint_axes[j]
        jac_w.append(z_mat * G_sym)

    # --- mass matrix ---------------------------------------------------------
    M = sp.zeros(n_q, n_q)
    for i in range(n):
        m_i = table.const(masses[i], f"m_{i + 1}")
        # Only the upper triangle is read, so the symbolic tensor is exactly
        # symmetric even if the input is symmetric only to rounding.
        I_sym = sp.Matrix(
            [
                [
                    table.const(
                        inertias[i][min(r, c), max(r, c)], f"I_{i + 1}_{min(r, c)}{max(r, c)}"
                    )
                    for c in range(3)
                ]
                for r in range(3)
            ]
        )
        jv = jac_v[i]
        # J_w^T R I R^T J_w = (R^T J_w)^T I (R^T J_w). Column j of R_i^T J_w
        # is z_{j-1} expressed in frame i, i.e. the third row of the relative
        # rotation R_{j-1}^i = rot(A_j) ... rot(A_i). Building it from the
        # relative product rather than R_i^T R_{j-1} keeps the expressions
        # free of joint angles j' < j that only cancel via cos^2 + sin^2 = 1,
        # which sympy does not apply unprompted; that roughly halves build
        # time. kinetic_energy() uses the world-frame route instead, so the
        # two are cross-checked by the self-tests.
        z_body = sp.zeros(3, n)
        rel = sp.eye(3)
        for j in range(i, -1, -1):
            # rel is now the rotation from frame i+1 to frame j (DH frame
            # numbers; loop indices are 0-based), i.e. R_j^{i+1}.
            rel = local_rotations[j] * rel
            z_body[:, j] = rel[2, :].T
        jwb = z_body * G_sym
        for k in range(n_q):
            for j in range(k, n_q):
                lin = sum((jv[r, k] * jv[r, j] for r in range(3)), sp.Integer(0))
                rot = sum(
                    (jwb[r, k] * I_sym[r, s] * jwb[s, j] for r in range(3) for s in range(3)),
                    sp.Integer(0),
                )
                M[k, j] += m_i * lin + rot
    # Mirror the upper triangle so that M is exactly symmetric and the
    # derivatives below are only computed once per unordered pair.
    for k in range(n_q):
        for j in range(k):
            M[k, j] = M[j, k]

    dM = []
    for i in range(n_q):
        D = sp.zeros(n_q, n_q)
        for k in range(n_q):
            for j in range(k, n_q):
                D[k, j] = sp.diff(M[k, j], q[i])
                D[j, k] = D[k, j]
        dM.append(D)

    # --- potential and gravity --------------------------------------------------
    V = sum(
        (table.const(masses[i], f"m_{i + 1}") * g_sym * com_world[i][2] for i in range(n)),
        sp.Integer(0),
    )
    g_vec = sp.Matrix([sp.diff(V, qi) for qi in q])

    # --- lambdify --------------------------------------------------------------
    params = table.symbols
    p_values = table.values
    args = (q, params)

    def _lam(expr: object) -> object:
        return sp.lambdify(args, expr, modules="numpy", cse=True, use_imps=False)

    return LagrangeModel(
        n_links=n,
        coupling=G,
        gravity=float(gravity),
        masses=masses,
        inertias=inertias,
        param_values=p_values,
        f_mass=_lam(M),
        f_dmass=_lam(dM),
        f_gravity=_lam(g_vec),
        f_potential=_lam(V),
        f_kin=_lam([frames, com_world, jac_v, jac_w]),
    )
