"""Icarus's body along the stroke (eqs. F1, F2): stroke law, compiled dynamics, flow maps.

The compiled body dynamics are checked against the NumPy reference (1e-12), the stroke law
against finite differences of itself, and the one-stroke flow Jacobian (the monodromy matrix on
an orbit) against an independent integration by scipy's DOP853 of the NumPy equations.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from flapwing_pin.aero.coefficients import stall_coefficients
from flapwing_pin.aero.quasi_steady import QuasiSteadyAero
from flapwing_pin.errors import FlapwingValueError
from flapwing_pin.flight.orbit import (
    CYCLIC,
    BodyDynamics,
    CompiledBodyDynamics,
    Orbit,
    body_state,
    local,
    monodromy,
    retract,
)
from flapwing_pin.flight.stroke import StrokeParameters, StrokeTrajectory
from flapwing_pin.model import load_prototype

FREQ = 3.8  # [Hz]


@pytest.fixture(scope="module")
def icarus():
    model = load_prototype("icarus")
    aero = QuasiSteadyAero(model, wind=(-8.0, 0.0, 0.0))
    coefficients = stall_coefficients()
    return (model, BodyDynamics(model, aero, coefficients),
            CompiledBodyDynamics(model, aero, coefficients))


def _scheduled(model, updates=1):
    """A stroke law whose parameters change at update 1 and again, differently, at 3."""
    law = StrokeTrajectory(model, FREQ, StrokeParameters(amplitude=0.3, twist=-0.05,
                                                         sweep=0.1), updates)
    law.set_update(1, StrokeParameters(amplitude=0.4, bias=0.05, sweep=0.0, twist=0.02,
                                       sweep_diff=0.04, twist_diff=-0.03, pronation=0.1,
                                       pronation_diff=-0.06))
    law.set_update(3, StrokeParameters(amplitude=0.35, bias=-0.02, sweep=0.05, twist=0.0,
                                       sweep_diff=-0.02, twist_diff=0.04, pronation=-0.1,
                                       pronation_diff=0.05))
    return law


@pytest.mark.parametrize("updates", [1, 4])
def test_stroke_law_is_smooth_and_its_derivatives_match(icarus, updates):
    """Velocities and accelerations are the derivatives of the positions, across blends."""
    model = icarus[0]
    law = _scheduled(model, updates)
    h = 1e-6
    # Away from the update times by more than h: there the jerk jumps, which central
    # differences straddling one would see as an error of order h times the jump.
    for t in np.linspace(0.0, 3 / FREQ, 37)[1:] + 1e-3:
        ref = law(t)
        np.testing.assert_allclose(ref.v, (law(t + h).q - law(t - h).q) / (2 * h), atol=1e-6)
        np.testing.assert_allclose(ref.a, (law(t + h).v - law(t - h).v) / (2 * h), atol=1e-3)
    # Continuous at the update times (each blend starts and ends with zero slope).
    for k in range(1, 5):
        t = k * law.update_period
        before, after = law(t - 1e-9), law(t + 1e-9)
        np.testing.assert_allclose(before.q, after.q, atol=1e-7)
        np.testing.assert_allclose(before.v, after.v, atol=1e-6 * updates)


def test_updates_blend_within_their_interval(icarus):
    """With N updates per stroke, interval j flies p_j from its end: the blend is T/N long."""
    model = icarus[0]
    law = _scheduled(model, 4)
    names = list(model.joint_names)
    i4, i6 = names.index("theta4"), names.index("theta6")
    home = law.home
    # At the end of interval 1 (t = 2 T/4) the parameters of update 1 are in force: θ4 − θ6 is
    # 2 (Δw + ΔW cos 2πft), whatever the flapping does.
    t = 2 * law.update_period - 1e-6
    ref = law(t)
    expected = 2 * (-0.03 + (-0.06) * math.cos(2 * math.pi * FREQ * t))
    assert (ref.q[i4] - home[i4]) - (ref.q[i6] - home[i6]) == pytest.approx(expected, abs=1e-9)
    assert law.update_index(t) == 1 and law.stroke_index(t) == 0


def test_mirror_symmetric_stroke_gives_mirror_joints(icarus):
    model = icarus[0]
    law = StrokeTrajectory(model, FREQ, StrokeParameters(amplitude=0.3, sweep=0.1, twist=0.2))
    names = list(model.joint_names)
    ref = law(0.1)
    assert ref.q[names.index("theta3")] == ref.q[names.index("theta5")]
    assert ref.q[names.index("theta4")] == ref.q[names.index("theta6")]


def test_bad_stroke_input_is_refused(icarus):
    model = icarus[0]
    with pytest.raises(FlapwingValueError, match="finite"):
        StrokeParameters(amplitude=float("nan"))
    with pytest.raises(FlapwingValueError, match="frequency"):
        StrokeTrajectory(model, 0.0, StrokeParameters())
    with pytest.raises(FlapwingValueError, match="Icarus"):
        StrokeTrajectory(load_prototype("daedalus"), FREQ, StrokeParameters())
    for bad in (0, -2, 1.5, True):
        with pytest.raises(FlapwingValueError, match="updates per stroke"):
            StrokeTrajectory(model, FREQ, StrokeParameters(), bad)


@pytest.mark.parametrize("updates", [1, 4])
def test_compiled_body_dynamics_equal_the_numpy_reference(icarus, updates):
    model, reference, compiled = icarus
    assert_compiled_matches(reference, compiled, _scheduled(model, updates), seed=3)


def assert_compiled_matches(reference, compiled, law, seed):
    """The compiled rate and RK4 flow of (F2) equal the NumPy reference's along ``law``."""
    rng = np.random.default_rng(seed)
    for t in rng.uniform(0.0, 3 / FREQ, 6):
        x = body_state(rng.uniform(-0.3, 0.3), rng.normal(0, 0.5, 3), rng.normal(0, 0.5, 3),
                       rng.normal(0, 1.0, 3))
        x = retract(x, np.concatenate([np.zeros(3), rng.normal(0, 0.2, 3), np.zeros(6)]))
        a, b = reference.rate(t, x, law), compiled.rate(t, x, law)
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-12 * (1 + np.abs(a).max()))
    x0 = body_state(0.1, (0.2, 0.1, -0.1), (0.1, 0.2, 0.3))
    a = reference.flow(x0, 0.0, 2 / FREQ, law, 200)
    b = compiled.flow(x0, 0.0, 2 / FREQ, law, 200)
    np.testing.assert_allclose(b, a, rtol=0, atol=1e-11)
    # Steps that straddle the update times (a grid not aligned with them): the compiled flow
    # must see both blends within such a step, as the NumPy law does.
    a = reference.flow(x0, 0.0123, 2 / FREQ, law, 173)
    b = compiled.flow(x0, 0.0123, 2 / FREQ, law, 173)
    np.testing.assert_allclose(b, a, rtol=0, atol=1e-11)


def test_chart_round_trip():
    rng = np.random.default_rng(0)
    x = body_state(0.3, (1.0, 0.0, 0.5), (0.1, -0.2, 0.3), (1.0, 2.0, 3.0))
    for _ in range(5):
        d = rng.normal(0, 0.3, 12)
        np.testing.assert_allclose(local(x, retract(x, d)), d, atol=1e-12)


def test_flow_jacobian_matches_an_independent_integration(icarus):
    """The package's one-stroke flow Jacobian (RK4, central differences) against DOP853.

    On an orbit this is the monodromy matrix; here it is taken at a state that is not on one,
    which checks the same code. The position columns are unit vectors: the dynamics do not
    depend on where the body is (uniform wind and gravity), the source of the neutral
    multipliers.
    """
    compiled = icarus[2]
    params = StrokeParameters(amplitude=math.radians(12.0), sweep=math.radians(19.0))
    x0 = body_state(math.radians(4.0), (0.0, 0.0, 0.0))
    orbit = Orbit(FREQ, params, x0, float("nan"), 800, 0)
    jac = monodromy(compiled, orbit)
    law = compiled.law(FREQ, params)
    eps = 1e-5
    # All 24 perturbed states in one system, so that DOP853 takes the same steps for each
    # (finite differences of separately adapted runs would carry their step-size noise).
    starts = np.concatenate([retract(x0, sign * eps * np.eye(12)[j])
                             for j in range(12) for sign in (1.0, -1.0)])

    def rate(t, xs):
        return np.concatenate([compiled.rate(t, x, law) for x in xs.reshape(-1, 13)])

    sol = solve_ivp(rate, (0.0, 1 / FREQ), starts, method="DOP853", rtol=1e-11, atol=1e-11)
    ends = sol.y[:, -1].reshape(12, 2, 13)
    independent = np.column_stack([(local(x0, ends[j, 0]) - local(x0, ends[j, 1])) / (2 * eps)
                                   for j in range(12)])
    np.testing.assert_allclose(jac, independent, rtol=0, atol=1e-5 * np.abs(independent).max())
    for j in CYCLIC:
        np.testing.assert_allclose(jac[:, j], np.eye(12)[j], atol=1e-6)
