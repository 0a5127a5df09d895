"""The periodic LQR of the flight controller (docs/icarus.md F5, F6) on small test systems.

The periodic Riccati recursion is checked against scipy's time-invariant solver (a periodic
system whose phases are all alike), against the cost it promises (the closed loop's summed
stage costs from a state equal ``z₀ᵀ P₀ z₀``, and they are their own policy improvement), and
the lifted stroke map against stepping the
phases one by one. Seeded random systems; tolerances relative.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import solve_discrete_are

from flapwing_pin.errors import FlapwingValueError
from flapwing_pin.flight.control import (
    LEFT_OUT_IN_AIR,
    N_AUGMENTED,
    N_INPUT,
    N_STATE,
    StrokeMap,
    closed_loop_multipliers,
    controllability,
    lifted,
    lqr_gain,
    speed_left_out,
)


def _map(rng, phases, alike=False):
    """A random periodic map of Icarus's sizes: 12 states, 8 inputs, ``phases`` phases."""
    a = rng.normal(0, 0.08, (N_STATE, N_STATE)) + 0.9 * np.eye(N_STATE)
    b_old = rng.normal(0, 0.2, (N_STATE, N_INPUT))
    b_new = rng.normal(0, 0.3, (N_STATE, N_INPUT))
    if alike:
        return StrokeMap(np.stack([a] * phases), np.stack([b_old] * phases),
                         np.stack([b_new] * phases))
    return StrokeMap(np.stack([a + rng.normal(0, 0.05, a.shape) for _ in range(phases)]),
                     rng.normal(0, 0.2, (phases, N_STATE, N_INPUT)),
                     rng.normal(0, 0.3, (phases, N_STATE, N_INPUT)))


def _weights():
    q = np.diag(np.concatenate([np.full(N_STATE, 2.0), np.full(N_INPUT, 5.0), [1.0, 0.5]]))
    return q, 5.0 * np.eye(N_INPUT)


KW = {"state_weights": (2.0,) * N_STATE, "input_weight": 5.0, "integral_weights": (1.0, 0.5)}


def test_alike_phases_give_the_time_invariant_gain():
    """Three identical phases: each phase's gain is the ordinary discrete LQR gain."""
    az, bz = _map(np.random.default_rng(1), 3, alike=True).augmented()
    gains = lqr_gain(az, bz, **KW)
    q, r = _weights()
    p = solve_discrete_are(az[0], bz[0], q, r)
    reference = np.linalg.solve(r + bz[0].T @ p @ bz[0], bz[0].T @ p @ az[0])
    for k in gains:
        np.testing.assert_allclose(k, reference, rtol=0, atol=1e-8 * np.abs(reference).max())


def test_periodic_gain_is_optimal():
    """The gains are their own policy improvement, and no nearby gains cost less.

    ``P_i`` is the closed loop's cost-to-go under the returned gains (the periodic Lyapunov
    recursion, independent of the Riccati sweep). Optimal gains are the greedy ones for their
    own cost-to-go, ``K_i = (R + B_iᵀ P_{i+1} B_i)⁻¹ B_iᵀ P_{i+1} A_i`` (any other stabilising
    gains change under this step); ``Σ z_jᵀ Q z_j + u_jᵀ R u_j`` summed along the closed loop
    equals ``z₀ᵀ P₀ z₀``; and gains scaled up or down by 5 %, in one phase or all, cost more.
    """
    rng = np.random.default_rng(2)
    az, bz = _map(rng, 4).augmented()
    gains = lqr_gain(az, bz, **KW)
    q, r = _weights()
    # P_0 by value iteration of the fixed closed loop (the Lyapunov recursion of these gains).
    p = np.zeros_like(q)
    for _ in range(4000):
        for i in reversed(range(4)):
            closed = az[i] - bz[i] @ gains[i]
            p = q + gains[i].T @ r @ gains[i] + closed.T @ p @ closed
    # p is P_0; the other phases' cost-to-go from one more backward sweep.
    to_go = [None] * 4
    nxt = p
    for i in reversed(range(4)):
        to_go[(i + 1) % 4] = nxt
        closed = az[i] - bz[i] @ gains[i]
        nxt = q + gains[i].T @ r @ gains[i] + closed.T @ nxt @ closed
    for i in range(4):
        ahead = to_go[(i + 1) % 4]
        greedy = np.linalg.solve(r + bz[i].T @ ahead @ bz[i], bz[i].T @ ahead @ az[i])
        np.testing.assert_allclose(greedy, gains[i], rtol=0,
                                   atol=1e-8 * np.abs(gains[i]).max())
    z0 = rng.normal(0, 1, N_AUGMENTED)
    cost = _closed_loop_cost(az, bz, gains, z0, q, r)
    assert cost == pytest.approx(z0 @ p @ z0, rel=1e-9)
    for scale in (0.95, 1.05):
        one, every = gains.copy(), gains * scale
        one[2] *= scale
        assert _closed_loop_cost(az, bz, one, z0, q, r) > cost
        assert _closed_loop_cost(az, bz, every, z0, q, r) > cost
    assert np.abs(closed_loop_multipliers(az, bz, gains)).max() < 1.0


def _closed_loop_cost(az, bz, gains, z0, q, r, strokes=4000) -> float:
    """``Σ z_jᵀ Q z_j + u_jᵀ R u_j`` stepping ``u_j = −K_i z_j`` for ``strokes`` strokes."""
    z, cost = z0.copy(), 0.0
    for _ in range(strokes):
        for i in range(az.shape[0]):
            u = -gains[i] @ z
            cost += z @ q @ z + u @ r @ u
            z = az[i] @ z + bz[i] @ u
    return cost


def test_lifted_map_steps_the_phases():
    rng = np.random.default_rng(3)
    az, bz = _map(rng, 3).augmented()
    phi, big_b = lifted(az, bz)
    z0, us = rng.normal(0, 1, N_AUGMENTED), rng.normal(0, 1, (3, N_INPUT))
    z = z0.copy()
    for i in range(3):
        z = az[i] @ z + bz[i] @ us[i]
    np.testing.assert_allclose(phi @ z0 + big_b @ us.ravel(), z, rtol=1e-12, atol=1e-12)
    assert controllability(az, bz)["controllable"]


def test_bad_weights_are_refused():
    az, bz = _map(np.random.default_rng(4), 2).augmented()
    with pytest.raises(FlapwingValueError, match="input weight"):
        lqr_gain(az, bz, input_weight=0.0)
    with pytest.raises(FlapwingValueError, match="state weights"):
        lqr_gain(az, bz, state_weights=(1.0,) * 11)
    with pytest.raises(FlapwingValueError, match="integral weights"):
        lqr_gain(az, bz, integral_weights=(float("nan"), 1.0))


@pytest.mark.parametrize("phases", [1, 3])
def test_free_position_is_left_out_exactly(phases):
    """Holding the airspeed: a cyclic fore-aft position (nothing depends on it) and its sum
    are left out of the design. Their gain columns are zero, the rest is the LQR of the system
    without them, and the whole closed loop's multipliers are the reduced ones and two 1s."""
    rng = np.random.default_rng(7)
    m = _map(rng, phases)
    a = m.A.copy()
    a[:, :, 0] = 0.0
    a[:, 0, 0] = 1.0  # x moves with the others, nothing moves with x
    az, bz = StrokeMap(a, m.B_old, m.B_new).augmented()
    free = speed_left_out("air")
    assert free == LEFT_OUT_IN_AIR and speed_left_out("ground") == ()
    gains = lqr_gain(az, bz, **KW, left_out=free)
    assert gains.shape == (phases, N_INPUT, N_AUGMENTED)
    assert np.all(gains[:, :, list(free)] == 0.0)
    keep = [i for i in range(N_AUGMENTED) if i not in free]
    weights = dict(KW, state_weights=(0.0,) + KW["state_weights"][1:],
                   integral_weights=(KW["integral_weights"][0], 0.0))
    q = np.diag(np.concatenate([weights["state_weights"], np.full(N_INPUT, 5.0),
                                weights["integral_weights"]]))[np.ix_(keep, keep)]
    if phases == 1:  # independent: scipy's solver on the reduced matrices
        ar, br = az[0][np.ix_(keep, keep)], bz[0][keep]
        p = solve_discrete_are(ar, br, q, 5.0 * np.eye(N_INPUT))
        reference = np.linalg.solve(5.0 * np.eye(N_INPUT) + br.T @ p @ br, br.T @ p @ ar)
        np.testing.assert_allclose(gains[0][:, keep], reference, rtol=0,
                                   atol=1e-8 * np.abs(reference).max())
    reduced = closed_loop_multipliers(az, bz, gains, free)
    assert reduced.size == N_AUGMENTED - 2 and np.abs(reduced).max() < 1.0
    whole = closed_loop_multipliers(az, bz, gains)
    expected = np.concatenate([reduced, [1.0, 1.0]])
    # The same spectrum. The pair at 1 is a Jordan block (the sum integrates the position), so
    # its computed eigenvalues are off by about the square root of rounding: 1e-6.
    for lam in expected:
        assert np.abs(whole - lam).min() < 1e-6, lam


def test_bad_free_coordinates_are_refused():
    az, bz = _map(np.random.default_rng(2), 2).augmented()
    with pytest.raises(FlapwingValueError, match="left-out coordinates"):
        lqr_gain(az, bz, **KW, left_out=(N_AUGMENTED,))
    with pytest.raises(FlapwingValueError, match="speed_reference"):
        speed_left_out("wind")
