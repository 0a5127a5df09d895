"""The flight controller: stroke parameters updated N times a stroke (docs/icarus.md F4–F6).

The controller acts at the update times ``t_j = j T / N`` (``N`` updates per stroke; ``N = 1``
is once per stroke). Sampled there, the body's deviation from the orbit ``δx_j`` (the 12 chart
coordinates of :mod:`.orbit`, against the orbit's state at the same stroke phase) evolves, to
first order, as::

    δx_{j+1} = A_i δx_j + B_old,i u_{j−1} + B_new,i u_j,     i = j mod N          (F4)

with ``A_i`` the transition matrix of the orbit from phase ``i`` to ``i + 1`` (their product
over a stroke is the monodromy matrix), ``u_j = p_j − p*`` the change of the stroke
parameters in interval ``j``, and ``B_old,i``, ``B_new,i`` the sensitivities of that interval
to the parameters it blends from and to (eq. F1). With ``z_j = (δx_j, u_{j−1}, s_j)``, where
``s_j`` sums the altitude and fore-aft position errors so far, each weighted by ``1/N`` so that
it counts strokes (integral action, so that a steady disturbance such as the inner loop's
tracking error leaves no steady offset)::

    z_{j+1} = A_z,i z_j + B_z,i u_j,
    A_z,i = [[A_i, B_old,i, 0], [0, 0, 0], [E/N, 0, I]],   B_z,i = [[B_new,i], [I], [0]],   (F5)

``E`` picking ``(δz, δx)`` out of ``δx_j``: a linear system whose matrices repeat with period
``N``.

The controller is its periodic discrete LQR: ``u_j = −K_i z_j`` minimising
``Σ z_jᵀ Q z_j + u_jᵀ R u_j`` (the periodic Riccati equation, solved by sweeping it backwards
over the phases until it repeats; for ``N = 1`` scipy's discrete Riccati solver), with ``u_j``
clipped to :attr:`StrokeController.limits`. The closed-loop Floquet multipliers are the
eigenvalues of the product over one stroke ``Π_i (A_z,i − B_z,i K_i)`` (F6).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_discrete_are

from ..errors import FlapwingValueError
from . import defaults
from .orbit import Orbit, local, retract
from .stroke import PARAMETER_NAMES, StrokeParameters, StrokeTrajectory

N_STATE, N_INPUT = 12, len(PARAMETER_NAMES)
#: Chart coordinates whose errors are summed (altitude z, fore-aft x).
INTEGRATED = (2, 0)
N_AUGMENTED = N_STATE + N_INPUT + len(INTEGRATED)

#: Default LQR weights (:mod:`.defaults`): per chart coordinate, then per stroke parameter of
#: the previous interval (the input weight); parameter changes cost by the square of radians.
DEFAULT_STATE_WEIGHTS = defaults.STATE_WEIGHTS
#: Weights of the summed altitude and fore-aft errors.
DEFAULT_INTEGRAL_WEIGHTS = (1.0, 0.01)
DEFAULT_INPUT_WEIGHT = defaults.INPUT_WEIGHT
#: Largest change of each stroke parameter from the trim [rad].
#: Order: amplitude, bias, sweep, twist, sweep_diff, twist_diff, pronation, pronation_diff.
#: With the trim's sweep (17°) and pronation (−12°) these keep θ3, θ5 below 120° and θ4, θ6
#: within ±45° (8 + 8 + 12 + 8 + 6 = 42°) whatever the controller asks.
DEFAULT_LIMITS = tuple(math.radians(d) for d in (15.0, 10.0, 5.0, 8.0, 5.0, 8.0, 8.0, 6.0))


@dataclass(frozen=True)
class StrokeMap:
    """The linearised map (F4) between update times: one ``A_i, B_old,i, B_new,i`` per phase."""

    A: np.ndarray  # (N, 12, 12) transition matrices from phase i to i + 1
    B_old: np.ndarray  # (N, 12, 8)
    B_new: np.ndarray  # (N, 12, 8)

    @property
    def updates(self) -> int:
        """``N``, the updates per stroke."""
        return self.A.shape[0]

    @property
    def monodromy(self) -> np.ndarray:
        """``A_{N−1} ⋯ A_0``: the monodromy matrix of the orbit (12 × 12)."""
        out = np.eye(N_STATE)
        for a in self.A:
            out = a @ out
        return out

    def augmented(self) -> tuple[np.ndarray, np.ndarray]:
        """``(A_z, B_z)`` of eq. F5, stacked over the phases: (N, 22, 22) and (N, 22, 8)."""
        n, m, r = N_STATE, N_INPUT, len(INTEGRATED)
        pick = np.zeros((r, n))
        pick[np.arange(r), INTEGRATED] = 1.0 / self.updates
        az = np.stack([np.block([[a, b, np.zeros((n, r))],
                                 [np.zeros((m, n)), np.zeros((m, m)), np.zeros((m, r))],
                                 [pick, np.zeros((r, m)), np.eye(r)]])
                       for a, b in zip(self.A, self.B_old, strict=True)])
        bz = np.stack([np.vstack([b, np.eye(m), np.zeros((r, m))]) for b in self.B_new])
        return az, bz


def phase_states(dyn, orbit: Orbit, updates: int) -> np.ndarray:
    """The orbit's states at the ``N + 1`` update times ``i T/N`` of one stroke (13 columns)."""
    steps = orbit.steps_per_period
    if steps % updates:
        raise FlapwingValueError(f"the orbit's steps per period ({steps}) must be a multiple "
                                 f"of the updates per stroke ({updates})")
    law = dyn.law(orbit.frequency, orbit.parameters)
    tau = orbit.period / updates
    states = [np.array(orbit.initial_state, dtype=float)]
    for i in range(updates):
        states.append(dyn.flow(states[-1], i * tau, tau, law, steps // updates))
    return np.array(states)


def _interval_end(dyn, orbit: Orbit, updates: int, phase: int, x: np.ndarray,
                  old: np.ndarray, new: np.ndarray) -> np.ndarray:
    """The state after update interval ``phase`` from ``x``, blending ``old`` → ``new``."""
    law = StrokeTrajectory(dyn.model, orbit.frequency, StrokeParameters.from_vector(old),
                           updates)
    j = updates + phase  # an interval of the second stroke, so that it has a predecessor
    law.set_update(j, new)
    tau = orbit.period / updates
    return dyn.flow(x, j * tau, tau, law, orbit.steps_per_period // updates)


def linearise(dyn, orbit: Orbit, updates: int = 1, eps: float = 1e-6) -> StrokeMap:
    """``A_i``, ``B_old,i``, ``B_new,i`` of eq. F4 by central differences (one interval each)."""
    trim = orbit.parameters.vector()
    xs = phase_states(dyn, orbit, updates)
    a = np.empty((updates, N_STATE, N_STATE))
    b_old = np.empty((updates, N_STATE, N_INPUT))
    b_new = np.empty((updates, N_STATE, N_INPUT))
    for i in range(updates):
        for j in range(N_STATE):
            d = np.zeros(N_STATE)
            d[j] = eps
            ends = [_interval_end(dyn, orbit, updates, i, retract(xs[i], sign * d), trim, trim)
                    for sign in (1.0, -1.0)]
            a[i, :, j] = (local(xs[i + 1], ends[0]) - local(xs[i + 1], ends[1])) / (2 * eps)
        for j in range(N_INPUT):
            step = np.zeros(N_INPUT)
            step[j] = eps
            for out, which in ((b_old, "old"), (b_new, "new")):
                ends = []
                for sign in (1.0, -1.0):
                    changed = trim + sign * step
                    old, new = (changed, trim) if which == "old" else (trim, changed)
                    ends.append(_interval_end(dyn, orbit, updates, i, xs[i], old, new))
                out[i, :, j] = (local(xs[i + 1], ends[0]) - local(xs[i + 1], ends[1])) / (2 * eps)
    return StrokeMap(a, b_old, b_new)


def lifted(az: np.ndarray, bz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The stroke-to-stroke map of the periodic system (F5): ``(Φ, [Φ_1 B_0, …, B_{N−1}])``.

    ``Φ = A_{N−1} ⋯ A_0``; column block ``i`` of the input matrix carries the update of phase
    ``i`` to the stroke's end.
    """
    n = az.shape[1]
    phi = np.eye(n)
    blocks = []
    for a, b in zip(az, bz, strict=True):
        phi = a @ phi
        blocks = [a @ blk for blk in blocks] + [b]
    return phi, np.hstack(blocks)


def controllability(az: np.ndarray, bz: np.ndarray, tol: float = 1e-8) -> dict:
    """Rank of the controllability matrix and the PBH rank at every multiplier ``|λ| ≥ 1``.

    ``az``, ``bz`` are one phase's matrices or, stacked (N, ...), a periodic system, which is
    judged by its stroke-to-stroke map (:func:`lifted`). The pair is stabilisable when every
    PBH rank is full (``n``).
    """
    if az.ndim == 3:
        az, bz = lifted(az, bz)
    n = az.shape[0]
    blocks, power = [], np.eye(n)
    for _ in range(n):
        blocks.append(power @ bz)
        power = az @ power
    ctrb = np.hstack(blocks)
    sv = np.linalg.svd(ctrb, compute_uv=False)
    rank = int(np.sum(sv > tol * sv[0]))
    pbh = []
    for lam in np.linalg.eigvals(az):
        if abs(lam) >= 1.0 - 1e-6:
            mat = np.hstack([lam * np.eye(n) - az, bz])
            s = np.linalg.svd(mat, compute_uv=False)
            pbh.append({"multiplier": [float(lam.real), float(lam.imag)],
                        "rank": int(np.sum(s > tol * s[0]))})
    return {"n": n, "rank": rank, "smallest_singular_value": float(sv[-1] / sv[0]),
            "pbh": pbh, "controllable": rank == n,
            "stabilisable": all(p["rank"] == n for p in pbh)}


def _weights(state_weights, input_weight, integral_weights) -> tuple[np.ndarray, np.ndarray]:
    w = np.asarray(state_weights, dtype=float)
    if w.shape != (N_STATE,) or np.any(~np.isfinite(w)) or np.any(w < 0):
        raise FlapwingValueError(f"state weights must be {N_STATE} numbers >= 0, got {w}")
    if not (math.isfinite(input_weight) and input_weight > 0):
        raise FlapwingValueError(f"input weight must be > 0, got {input_weight}")
    wi = np.asarray(integral_weights, dtype=float)
    if wi.shape != (len(INTEGRATED),) or np.any(~np.isfinite(wi)) or np.any(wi < 0):
        raise FlapwingValueError(f"integral weights must be {len(INTEGRATED)} numbers >= 0, "
                                 f"got {wi}")
    q = np.diag(np.concatenate([w, np.full(N_INPUT, input_weight), wi]))
    return q, input_weight * np.eye(N_INPUT)


def lqr_gain(az, bz, state_weights=DEFAULT_STATE_WEIGHTS,
             input_weight: float = DEFAULT_INPUT_WEIGHT,
             integral_weights=DEFAULT_INTEGRAL_WEIGHTS, tol: float = 1e-11,
             max_strokes: int = 20000) -> np.ndarray:
    """``K_i`` (N, 8, 22) of the periodic discrete LQR of (F5), stacked over the phases.

    ``Q = diag(state_weights, input_weight · 1, integral_weights)``, ``R = input_weight · I``
    at every phase. One phase (``N = 1``): scipy's discrete Riccati solver. Several: the
    periodic Riccati recursion ``P_i = Q + A_iᵀ P_{i+1} (A_i − B_i K_i)``,
    ``K_i = (R + B_iᵀ P_{i+1} B_i)⁻¹ B_iᵀ P_{i+1} A_i``, swept backwards over the phases from
    ``P = Q`` until a sweep changes ``P_0`` by less than ``tol`` (relative).
    """
    q, r = _weights(state_weights, input_weight, integral_weights)
    az, bz = np.asarray(az, float), np.asarray(bz, float)
    if az.ndim == 2:
        az, bz = az[None], bz[None]
    if az.shape[0] == 1:
        p = solve_discrete_are(az[0], bz[0], q, r)
        return np.linalg.solve(r + bz[0].T @ p @ bz[0], bz[0].T @ p @ az[0])[None]
    n_phase = az.shape[0]
    gains = np.empty((n_phase, N_INPUT, az.shape[1]))
    p = q.copy()
    for _ in range(max_strokes):
        first = p
        for i in reversed(range(n_phase)):
            a, b = az[i], bz[i]
            gains[i] = np.linalg.solve(r + b.T @ p @ b, b.T @ p @ a)
            p = q + a.T @ p @ (a - b @ gains[i])
            p = 0.5 * (p + p.T)
        if np.linalg.norm(p - first) <= tol * np.linalg.norm(p):
            return gains
    raise FlapwingValueError(
        f"the periodic Riccati recursion did not converge to {tol:g} in {max_strokes} strokes: "
        "the flight may not be stabilisable with these inputs and weights (or raise "
        "max_strokes, loosen tol)")


def closed_loop_multipliers(az: np.ndarray, bz: np.ndarray, gains: np.ndarray) -> np.ndarray:
    """Eigenvalues of ``Π_i (A_z,i − B_z,i K_i)`` over one stroke (F6), largest first."""
    phi = np.eye(az.shape[1])
    for a, b, k in zip(az, bz, gains, strict=True):
        phi = (a - b @ k) @ phi
    lam = np.linalg.eigvals(phi)
    return lam[np.argsort(-np.abs(lam))]


class StrokeController:
    """The outer loop: at each update, ``p_j = p* − K_i z_j`` (clipped, eq. F5).

    Plugs into :class:`~flapwing_pin.sim.Simulation` as its ``supervisor``: the loop calls it
    before every step with the step's time and state; it acts on the step before each update
    interval starts, measuring the body's state there, and sets that interval's parameters on
    the stroke law (whose ``updates`` must equal the gain's phases). ``history`` keeps
    ``(interval, time, u)`` of every decision.
    """

    def __init__(self, orbit: Orbit, gain: np.ndarray, trajectory: StrokeTrajectory, dt: float,
                 reference, limits=DEFAULT_LIMITS):
        self.orbit, self.trajectory = orbit, trajectory
        gain = np.asarray(gain, float)
        self.gain = gain[None] if gain.ndim == 2 else gain
        # The orbit's states over one period (times, states): the deviation is measured
        # against the orbit at the same stroke phase.
        self.reference = reference
        if self.gain.shape != (trajectory.updates, N_INPUT, N_AUGMENTED):
            raise FlapwingValueError(
                f"gain must be {trajectory.updates} x {N_INPUT} x {N_AUGMENTED} (one "
                f"{N_INPUT} x {N_AUGMENTED} matrix per update of the stroke law), got "
                f"{self.gain.shape}")
        self.dt = float(dt)
        self.limits = np.asarray(limits, dtype=float)
        self.trim = orbit.parameters.vector()
        self.u_prev = np.zeros(N_INPUT)
        self.sums = np.zeros(len(INTEGRATED))
        self.history: list[tuple[int, float, np.ndarray]] = []
        self._next = 1  # the next update interval to decide

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> None:
        """Decide interval ``j`` on the last step before it starts."""
        start = self._next * self.trajectory.update_period
        if t + self.dt < start - 1e-12:
            return
        body = np.concatenate([q[:7], v[:6]])
        deviation = local(self.orbit_state(t), body)
        n = self.trajectory.updates
        u = -self.gain[self._next % n] @ np.concatenate([deviation, self.u_prev, self.sums])
        u = np.clip(u, -self.limits, self.limits)
        self.sums += deviation[list(INTEGRATED)] / n
        self.trajectory.set_update(self._next, self.trim + u)
        self.history.append((self._next, float(t), u.copy()))
        self.u_prev = u
        self._next += 1

    def orbit_state(self, time: float) -> np.ndarray:
        """The orbit's state at the stroke phase of ``time`` (linear interpolation)."""
        times, states = self.reference
        t = time % self.orbit.period
        i = min(int(np.searchsorted(times, t, side="right")) - 1, times.size - 2)
        w = (t - times[i]) / (times[i + 1] - times[i])
        x = (1 - w) * states[i] + w * states[i + 1]
        x[3:7] /= np.linalg.norm(x[3:7])
        return x

    def settings(self) -> dict:
        """The gain's size and the limits, for result files."""
        return {"kind": "stroke_lqr", "updates_per_stroke": self.trajectory.updates,
                "limits_deg": np.degrees(self.limits).tolist(),
                "gain_norm": float(np.linalg.norm(self.gain))}
