"""The stroke-to-stroke flight controller (docs/icarus.md eqs. F4–F6).

Sampled at the start of every stroke, the body's deviation from the orbit ``δx_k`` (the 12
chart coordinates of :mod:`.orbit`) evolves, to first order, as::

    δx_{k+1} = A δx_k + B_old u_{k−1} + B_new u_k                               (F4)

with ``A`` the monodromy matrix, ``u_k = p_k − p*`` the change of the stroke parameters in
stroke k, and ``B_old``, ``B_new`` the sensitivities of one stroke to the parameters it blends
from and to (eq. F1). With ``z_k = (δx_k, u_{k−1}, s_k)``, where ``s_k`` sums the altitude
and fore-aft position errors of the strokes so far (integral action, so that a steady
disturbance such as the inner loop's tracking error leaves no steady offset)::

    z_{k+1} = A_z z_k + B_z u_k,
    A_z = [[A, B_old, 0], [0, 0, 0], [E, 0, I]],   B_z = [[B_new], [I], [0]],            (F5)

``E`` picking ``(δz, δx)`` out of ``δx_k``.

The controller is the discrete LQR of (F5): ``u_k = −K z_k`` minimising
``Σ z_kᵀ Q z_k + u_kᵀ R u_k`` (scipy's discrete Riccati solver), with ``u_k`` clipped to
:attr:`StrokeController.limits`. Closed-loop multipliers are the eigenvalues of
``A_z − B_z K`` (F6).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_discrete_are

from ..errors import FlapwingValueError
from .orbit import Orbit, local, monodromy
from .stroke import PARAMETER_NAMES, StrokeParameters, StrokeTrajectory

N_STATE, N_INPUT = 12, len(PARAMETER_NAMES)
#: Chart coordinates whose stroke-start errors are summed (altitude z, fore-aft x).
INTEGRATED = (2, 0)
N_AUGMENTED = N_STATE + N_INPUT + len(INTEGRATED)

#: Default LQR weights: per chart coordinate (x, y, z, θx, θy, θz, u, v, w, p, q, r), then per
#: stroke parameter of the previous stroke. Position is held loosely, attitude and altitude
#: firmly; parameter changes cost by the square of radians.
DEFAULT_STATE_WEIGHTS = (0.1, 0.1, 10.0, 10.0, 10.0, 10.0, 1.0, 1.0, 1.0, 0.1, 0.1, 0.1)
#: Weights of the summed altitude and fore-aft errors.
DEFAULT_INTEGRAL_WEIGHTS = (1.0, 0.01)
DEFAULT_INPUT_WEIGHT = 1000.0
#: Largest change of each stroke parameter from the trim [rad].
#: Order: amplitude, bias, sweep, twist, sweep_diff, twist_diff, pronation. With the trim's
#: sweep (17°) and pronation (−12°) these keep θ3, θ5 below 120° and θ4, θ6 within ±45°.
DEFAULT_LIMITS = tuple(math.radians(d) for d in (15.0, 10.0, 5.0, 8.0, 5.0, 8.0, 10.0))


@dataclass(frozen=True)
class StrokeMap:
    """The linearised stroke-to-stroke map (F4) of an orbit."""

    A: np.ndarray  # (12, 12) monodromy
    B_old: np.ndarray  # (12, 7)
    B_new: np.ndarray  # (12, 7)

    def augmented(self) -> tuple[np.ndarray, np.ndarray]:
        """``(A_z, B_z)`` of eq. F5."""
        n, m, r = N_STATE, N_INPUT, len(INTEGRATED)
        pick = np.zeros((r, n))
        pick[np.arange(r), INTEGRATED] = 1.0
        az = np.block([[self.A, self.B_old, np.zeros((n, r))],
                       [np.zeros((m, n)), np.zeros((m, m)), np.zeros((m, r))],
                       [pick, np.zeros((r, m)), np.eye(r)]])
        bz = np.vstack([self.B_new, np.eye(m), np.zeros((r, m))])
        return az, bz


def _stroke_end(dyn, orbit: Orbit, old: np.ndarray, new: np.ndarray) -> np.ndarray:
    """The state after one stroke from the orbit's start, blending ``old`` → ``new``."""
    law = StrokeTrajectory(dyn.model, orbit.frequency, StrokeParameters.from_vector(old))
    law.set_stroke(1, new)
    return dyn.flow(orbit.initial_state, orbit.period, orbit.period, law,
                    orbit.steps_per_period)


def linearise(dyn, orbit: Orbit, eps: float = 1e-6) -> StrokeMap:
    """``A``, ``B_old``, ``B_new`` of eq. F4 by central differences (one stroke each)."""
    trim = orbit.parameters.vector()
    b_old, b_new = np.empty((N_STATE, N_INPUT)), np.empty((N_STATE, N_INPUT))
    x0 = orbit.initial_state
    for j in range(N_INPUT):
        step = np.zeros(N_INPUT)
        step[j] = eps
        for out, which in ((b_old, "old"), (b_new, "new")):
            ends = []
            for sign in (1.0, -1.0):
                changed = trim + sign * step
                old, new = (changed, trim) if which == "old" else (trim, changed)
                ends.append(_stroke_end(dyn, orbit, old, new))
            out[:, j] = (local(x0, ends[0]) - local(x0, ends[1])) / (2 * eps)
    return StrokeMap(monodromy(dyn, orbit), b_old, b_new)


def controllability(az: np.ndarray, bz: np.ndarray, tol: float = 1e-8) -> dict:
    """Rank of the controllability matrix and the PBH rank at every multiplier ``|λ| ≥ 1``.

    The pair is stabilisable when every such rank is full (``n``).
    """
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


def lqr_gain(az, bz, state_weights=DEFAULT_STATE_WEIGHTS,
             input_weight: float = DEFAULT_INPUT_WEIGHT,
             integral_weights=DEFAULT_INTEGRAL_WEIGHTS) -> np.ndarray:
    """``K`` of the discrete LQR of (F5).

    ``Q = diag(state_weights, input_weight · 1, integral_weights)``, ``R = input_weight · I``.
    """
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
    r = input_weight * np.eye(N_INPUT)
    p = solve_discrete_are(az, bz, q, r)
    return np.linalg.solve(r + bz.T @ p @ bz, bz.T @ p @ az)


class StrokeController:
    """The outer loop: at each stroke start, ``p_k = p* − K z_k`` (clipped, eq. F5).

    Plugs into :class:`~flapwing_pin.sim.Simulation` as its ``supervisor``: the loop calls it
    before every step with the step's time and state; it acts on the step before each stroke
    starts, measuring the body's state there, and sets that stroke's parameters on the stroke
    law. ``history`` keeps ``(stroke, time, u)`` of every decision.
    """

    def __init__(self, orbit: Orbit, gain: np.ndarray, trajectory: StrokeTrajectory, dt: float,
                 reference, limits=DEFAULT_LIMITS):
        self.orbit, self.gain, self.trajectory = orbit, np.asarray(gain, float), trajectory
        # The orbit's states over one period (times, states): the deviation is measured
        # against the orbit at the same stroke phase.
        self.reference = reference
        if self.gain.shape != (N_INPUT, N_AUGMENTED):
            raise FlapwingValueError(f"gain must be {N_INPUT} x {N_AUGMENTED}, got "
                                     f"{self.gain.shape}")
        self.dt = float(dt)
        self.limits = np.asarray(limits, dtype=float)
        self.trim = orbit.parameters.vector()
        self.u_prev = np.zeros(N_INPUT)
        self.sums = np.zeros(len(INTEGRATED))
        self.history: list[tuple[int, float, np.ndarray]] = []
        self._next = 1  # the next stroke to decide

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> None:
        """Decide stroke ``k`` on the last step before it starts."""
        start = self._next * self.trajectory.period
        if t + self.dt < start - 1e-12:
            return
        body = np.concatenate([q[:7], v[:6]])
        deviation = local(self.orbit_state(t - start), body)
        u = -self.gain @ np.concatenate([deviation, self.u_prev, self.sums])
        u = np.clip(u, -self.limits, self.limits)
        self.sums += deviation[list(INTEGRATED)]
        self.trajectory.set_stroke(self._next, self.trim + u)
        self.history.append((self._next, float(t), u.copy()))
        self.u_prev = u
        self._next += 1

    def orbit_state(self, phase_time: float) -> np.ndarray:
        """The orbit's state at ``phase_time`` after a stroke start (linear interpolation)."""
        times, states = self.reference
        t = phase_time % self.orbit.period
        i = min(int(np.searchsorted(times, t, side="right")) - 1, times.size - 2)
        w = (t - times[i]) / (times[i + 1] - times[i])
        x = (1 - w) * states[i] + w * states[i + 1]
        x[3:7] /= np.linalg.norm(x[3:7])
        return x

    def settings(self) -> dict:
        """The gain's size and the limits, for result files."""
        return {"kind": "stroke_lqr", "limits_deg": np.degrees(self.limits).tolist(),
                "gain_norm": float(np.linalg.norm(self.gain))}
