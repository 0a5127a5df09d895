"""Closed-loop behaviour of the control laws (short simulations, accurate fixed steps)."""

import math

import numpy as np
import pytest

import flapwing_pin as fp
from flapwing_pin.aero import BasisCoefficients, QuasiSteadyAero
from flapwing_pin.controllers import (
    AdaptiveDissipative,
    AdaptiveInversion,
    ApproximateInversion,
    ComputedTorque,
    Reference,
)
from flapwing_pin.sim import (
    Plant,
    Simulation,
    SimulationSettings,
    SinusoidTrajectory,
    thesis_flapping,
)

E2_AREAS = (0.0, 0.25, 0.1, 0.05)


def _setup(name="daedalus", areas=E2_AREAS, fixed_base=None):
    spec = fp.load_spec(name)
    if areas is not None:
        spec = spec.with_areas(areas)
    model = fp.load_prototype(spec, fixed_base=fixed_base)
    # The thesis's wind blows along −y0: a head wind for Daedalus and Larus; Icarus flies +x.
    wind = (-5.0, 0.0, 0.0) if name == "icarus" else (0.0, -5.0, 0.0)
    aero = QuasiSteadyAero(model, wind=wind)
    truth = BasisCoefficients.thesis(aero.layout.section_names)
    return model, aero, truth


def test_computed_torque_follows_linear_error_dynamics():
    """Exact model and known aero: each joint's error solves e'' + g1 e' + g0 e = 0."""
    model, aero, truth = _setup()
    g0, g1 = 50.0, 50.0
    ctrl = ComputedTorque(model, g0, g1, aero, truth)
    traj = thesis_flapping(4)
    q0 = np.radians([5.0, -3.0, 2.0, 4.0])
    settings = SimulationSettings(duration=1.0, dt=2e-4, integrator="rk4", log_dt=1e-2)
    res = Simulation(Plant(model, aero, truth), ctrl, traj, settings, q0=q0).run()
    assert res.status == "ok"
    t = res.t
    e0 = q0 - traj(0.0).q
    ed0 = -traj(0.0).v
    r1, r2 = np.roots([1.0, g1, g0])
    c2 = (ed0 - r1 * e0) / (r2 - r1)
    c1 = e0 - c2
    analytic = c1 * np.exp(np.outer(t, np.ones(4)) * r1) + c2 * np.exp(np.outer(t, np.ones(4)) * r2)
    np.testing.assert_allclose(res["q"] - res["q_d"], analytic, atol=1e-8)
    assert np.abs(analytic).max() > 0.1  # the check is not trivially about zeros


def _adaptive_run(law, duration=3.0, name="daedalus", fixed_base=None, **gains):
    model, aero, truth = _setup(name, areas=None if name == "icarus" else E2_AREAS,
                                fixed_base=fixed_base)
    if law == "inversion":
        ctrl = AdaptiveInversion(model, aero, gains.get("G0", 50.0), gains.get("G1", 50.0),
                                 gains.get("gamma", 100.0))
    else:
        ctrl = AdaptiveDissipative(model, aero, gains.get("Lambda", 1.0), gains.get("GD", 1.0),
                                   gains.get("GOmega", 50.0), update=gains.get("update", "inverse"))
    if name == "icarus":  # flap θ1 about the spread pose; the wings' other joints hold
        amplitudes = np.zeros(model.n_joints)
        amplitudes[0] = np.radians(15.0)
        traj = SinusoidTrajectory(model.home(), amplitudes, np.zeros(model.n_joints),
                                  2 * np.pi * 3.0)
    else:
        traj = thesis_flapping(model.n_joints)
    q0 = model.home()
    settings = SimulationSettings(duration=duration, dt=2.5e-4, integrator="ros2", log_dt=2e-3)
    sim = Simulation(Plant(model, aero, truth), ctrl, traj, settings, q0=q0,
                     omega0=0.9 * truth.omega, omega_true=truth.omega)
    return sim, sim.run(), truth


def _assert_lyapunov_nonincreasing(res, rel=3e-5):
    """V never increases by more than integration error. With ROS2 at 0.25 ms the largest
    step-to-step increases measured 2e-6 to 1.2e-5 V(0) in these runs, and at most 8e-7 V(0)
    (or none) at half the step: they are integration error, not the law."""
    V = res["lyapunov"]
    assert np.all(np.isfinite(V))
    increase = np.max(np.diff(V))
    assert increase <= rel * V[0], (increase, V[0])
    assert V[-1] < V[0]


def _assert_parameter_learning(sim, res, truth):
    """Hats the angle of attack never reaches keep their parameters exactly; visited ones move;
    the most visited node's parameter is, over the last second, on average closer to its true
    value than at the start. (Without persistent excitation a gradient law promises no more:
    single estimates oscillate with the stroke and only the Lyapunov function is monotone.)
    Returns how many never-visited parameters were checked."""
    layout = sim.controller.aero.layout
    alpha, omega = res["alpha"], res["omega_hat"]
    nodes = np.array(layout.basis.nodes)
    h = nodes[1] - nodes[0]
    last = res.t >= res.t[-1] - 1.0
    still = moved = 0
    for i in range(layout.n_sections):
        blocks = [layout.block(i, kind) for kind in ("D", "L")]
        if sim.plant.aero.areas[i] == 0.0:
            for b in blocks:
                assert np.all(omega[:, b] == omega[0, b]), "a zero-area section's parameters moved"
            continue
        lo, hi = alpha[:, i].min(), alpha[:, i].max()
        for b in blocks:
            for k, p in enumerate(range(b.start, b.stop)):
                if nodes[k] + h <= lo or nodes[k] - h >= hi:  # the hat's support is never visited
                    assert np.all(omega[:, p] == omega[0, p]), layout.names()[p]
                    still += 1
                elif sim.controller.estimated[p]:
                    moved += np.abs(omega[:, p] - omega[0, p]).max() > 0.01 * abs(omega[0, p])
        k_most = int(np.argmax(layout.basis(alpha[:, i]).sum(axis=0)))
        p = layout.index(i, "L", k_most)
        err0 = abs(truth.omega[p] - omega[0, p])
        assert np.abs(truth.omega[p] - omega[last, p]).mean() < err0, layout.names()[p]
    assert moved >= 3
    return still


def test_adaptive_inversion_on_daedalus():
    """The thesis's first experiment, lift on body 2 only (A_2 = 1 m²), nine lift parameters;
    γ = 100 instead of 1000 so that 2.5 s show what the thesis's 10 s do."""
    model, aero, truth = _setup(areas=(0.0, 1.0, 0.0, 0.0))
    layout = aero.layout
    lift_only = BasisCoefficients(layout, layout.from_blocks(truth.layout.split(truth.omega)[0][0],
                                                              np.zeros(9)))
    mask = np.zeros(layout.size, dtype=bool)
    mask[layout.block("section2", "L")] = True
    ctrl = AdaptiveInversion(model, aero, 50.0, 50.0, gamma=100.0, estimated=mask)
    settings = SimulationSettings(duration=2.5, dt=2.5e-4, integrator="ros2", log_dt=2e-3)
    sim = Simulation(Plant(model, aero, lift_only), ctrl, thesis_flapping(4), settings,
                     omega0=0.9 * lift_only.omega, omega_true=lift_only.omega)
    res = sim.run()
    assert res.status == "ok"
    _assert_lyapunov_nonincreasing(res)
    ed = res["v"] - res["v_d"]
    assert np.abs(ed[-100:]).max() < 0.05 * np.abs(ed[:50]).max()  # q̃̇ → 0
    assert _assert_parameter_learning(sim, res, lift_only) >= 4  # never-visited hats stay put
    # The estimated lift on body 2 approaches the true lift.
    gap = np.abs(res["lift_hat"][:, 1] - res["lift"][:, 1])
    assert gap[-100:].max() < 0.05 * gap[:100].max()


def test_adaptive_dissipative_on_daedalus():
    sim, res, truth = _adaptive_run("dissipative", duration=2.5, Lambda=3.0, GD=1.0,
                                    update="thesis_table")
    assert res.status == "ok"
    _assert_lyapunov_nonincreasing(res)
    e = res["q"] - res["q_d"]
    ed = res["v"] - res["v_d"]
    assert np.abs(e[-100:]).max() < 0.05 * np.abs(e[0]).max()  # q̃ → 0
    assert np.abs(ed[-100:]).max() < 0.05 * np.abs(ed[:50]).max()  # q̃̇ → 0
    assert _assert_parameter_learning(sim, res, truth) >= 4


def test_dissipative_update_forms_share_lyapunov_function():
    """Both update forms decrease the logged V (with its own Γ⁻¹ weight)."""
    for update in ("inverse", "thesis_table"):
        _, res, _ = _adaptive_run("dissipative", duration=0.5, update=update)
        _assert_lyapunov_nonincreasing(res)


def _switching_run(mode, k, epsilon=0.5, duration=2.0, q0_deg=(0.0, 0.0, 0.0, 0.0)):
    model = fp.load_prototype("daedalus")
    predicted = fp.load_prototype(model.spec.scaled(mass=1.2))
    ctrl = ApproximateInversion(predicted, 50.0, 50.0, k=k, mode=mode, epsilon=epsilon)
    traj = thesis_flapping(4)
    settings = SimulationSettings(duration=duration, dt=2.5e-4, integrator="ros2", log_dt=1e-3)
    sim = Simulation(Plant(model), ctrl, traj, settings, q0=np.radians(q0_deg))
    return sim, sim.run()


def _discrepancy(sim, res):
    """‖d‖ along the run: d = q̈ − (q̈_d − G0 q̃ − G1 q̃̇) − u."""
    c = sim.controller
    out = []
    for i in range(0, res.t.size, 10):
        t, q, v = res.t[i], res["q"][i], res["v"][i]
        ref = sim.trajectory(t)
        u_out = c.control(t, q, v, ref)
        acc = sim.plant.step(t, q, v, u_out.tau).acceleration
        nu = ref.a - c.G0 @ (q - ref.q) - c.G1 @ (v - ref.v)
        out.append(np.linalg.norm(acc - nu - u_out.extras["u"]))
    return np.array(out)


def _sign_changes(sim, res):
    c = sim.controller
    u = np.array([c.switching_term(np.concatenate([res["q"][i] - res["q_d"][i],
                                                   res["v"][i] - res["v_d"][i]]))
                  for i in range(res.t.size)])
    return int(np.sum(np.diff(np.sign(u), axis=0) != 0))


def test_switching_controllers_with_mass_error():
    """20 % mass error, no aero, a 20° initial offset on every joint. k = 150 rad/s² bounds the
    discrepancy ‖d‖ along both runs (measured 107), the analysis' premise; then the error stays
    bounded, soft switching (ε = 0.01) enters {XᵀPX ≤ c*} and stays, and hard switching
    chatters: its u changes sign far more often."""
    k, offset = 150.0, (20.0, 20.0, 20.0, 20.0)
    soft_sim, soft = _switching_run("soft", k, epsilon=0.01, q0_deg=offset)
    hard_sim, hard = _switching_run("hard", k, epsilon=0.01, q0_deg=offset)
    for sim, res in ((soft_sim, soft), (hard_sim, hard)):
        assert res.status == "ok"
        assert _discrepancy(sim, res).max() <= k
        err = np.abs(res["q"] - res["q_d"]).max(axis=1)
        assert err.max() <= err[0] + 1e-9 and err[-100:].max() < 0.2 * err[0]
    c = soft_sim.controller
    X = np.hstack([soft["q"] - soft["q_d"], soft["v"] - soft["v_d"]])
    V = np.einsum("ti,ij,tj->t", X, c.P, X)
    level = c.invariant_level()
    assert V[0] > level  # it has to enter
    inside = np.flatnonzero(V <= level)
    assert inside.size, (V.min(), level)
    assert np.all(V[inside[0]:] <= level * (1 + 1e-6))
    soft_changes, hard_changes = _sign_changes(soft_sim, soft), _sign_changes(hard_sim, hard)
    assert hard_changes > 20 * max(soft_changes, 1), (hard_changes, soft_changes)


@pytest.mark.parametrize("name,fixed_base", [("larus", None), ("icarus", True)])
def test_controllers_run_unchanged_on_larus_and_mounted_icarus(name, fixed_base):
    for law in ("inversion", "dissipative"):
        sim, res, _ = _adaptive_run(law, duration=0.3, name=name, fixed_base=fixed_base)
        assert res.status == "ok", res.message
        _assert_lyapunov_nonincreasing(res)


def test_bad_gains():
    model, aero, truth = _setup()
    with pytest.raises(fp.FlapwingError, match="G0 must be positive definite"):
        ComputedTorque(model, -1.0, 50.0)
    with pytest.raises(fp.FlapwingError,
                       match=r"G1 must be a number, 4 numbers \(a diagonal\) or a 4 x 4 matrix"):
        ComputedTorque(model, 50.0, np.eye(3))
    with pytest.raises(fp.FlapwingError, match="Lambda must be finite"):
        AdaptiveDissipative(model, aero, np.full((4, 4), math.nan), 1.0, 50.0)
    with pytest.raises(fp.FlapwingError, match="GD must be symmetric"):
        AdaptiveDissipative(model, aero, 1.0, np.triu(np.ones((4, 4))), 50.0)
    with pytest.raises(fp.FlapwingError, match="gamma must be > 0"):
        AdaptiveInversion(model, aero, 50.0, 50.0, gamma=0.0)
    with pytest.raises(fp.FlapwingError, match="unknown switching mode 'medium'"):
        ApproximateInversion(model, 50.0, 50.0, k=1.0, mode="medium")
    with pytest.raises(fp.FlapwingError, match="epsilon must be > 0"):
        ApproximateInversion(model, 50.0, 50.0, k=1.0, epsilon=0.0)
    with pytest.raises(fp.FlapwingError, match="fixed-base model"):
        ComputedTorque(fp.load_prototype("icarus"), 50.0, 50.0)


def test_compute_checks_inputs():
    model, aero, truth = _setup()
    ctrl = ComputedTorque(model, 50.0, 50.0)
    ref = Reference(np.zeros(4), np.zeros(4), np.zeros(4))
    with pytest.raises(fp.FlapwingError, match="q must be finite"):
        ctrl.compute(0.0, [0, 0, math.nan, 0], np.zeros(4), ref)
    out = ctrl.compute(0.0, np.zeros(4), np.zeros(4), ref)
    np.testing.assert_allclose(out.tau, model.gravity(np.zeros(4)), atol=1e-15)
