"""Simulation speed and accuracy: prints figures, asserts nothing.

1. Wall time and real-time factor of e1-e4 at their default settings.
2. Cost per step of e3, split into dynamics (Pinocchio), aerodynamics, the control law and the
   integration overhead.
3. The same e3 loop with the sympy-derived dynamics (tests/reference) in place of Pinocchio.
4. Accuracy of e3 at its default step against one tenth of the step, against explicit RK4 at
   20 µs, and against scipy's solve_ivp (BDF, rtol 1e-10) as the reference. (Radau at that
   tolerance fails here: its Newton iterations diverge on this 80-state stiff loop; BDF and
   LSODA agree with each other.)

Goal (issue 5): e3 at default settings at >= 20x real time on one core, joint angles within
1e-4 rad of a run at a tenth of the step.

Usage: python benchmarks/bench_sim.py [--duration S] [--accuracy-duration S] [--skip-sympy]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

from flapwing_pin.sim.experiment import build_simulation, load_experiment

ROOT = Path(__file__).resolve().parent.parent


def _timed_run(name, overrides):
    sim = build_simulation(load_experiment(name, overrides))
    result = sim.run()
    return sim, result


def bench_experiments(duration):
    print(f"== 1. e1-e4 at default settings ({duration:g} s simulated)")
    print(f"{'exp':<5}{'status':<10}{'wall [s]':>10}{'RTF':>8}{'steps':>9}{'us/step':>10}")
    for name in ("e1", "e2", "e3", "e4"):
        sim, res = _timed_run(name, [f"simulation.duration={duration}"])
        steps = sim.settings.steps
        print(f"{name:<5}{res.status:<10}{res.wall_time_s:>10.2f}"
              f"{res.duration / res.wall_time_s:>8.3f}{steps:>9d}"
              f"{1e6 * res.wall_time_s / steps:>10.1f}")


def _states(sim, count, rng):
    """Distinct realistic states (so no one-entry cache hits between calls)."""
    res = sim.run()
    idx = rng.integers(0, res.t.size, count)
    return [(res.t[i], res["q"][i], res["v"][i], res["omega_hat"][i]) for i in idx]


def bench_split(reps=2000):
    print("\n== 2. e3: cost of one closed-loop evaluation, by part")
    sim = build_simulation(load_experiment("e3", ["simulation.duration=0.2"]))
    rng = np.random.default_rng(0)
    states = _states(sim, reps, rng)
    model, aero, plant = sim.model, sim.plant.aero, sim.plant

    def per_call(fn):
        start = time.perf_counter()
        for s in states:
            fn(*s)
        return 1e6 * (time.perf_counter() - start) / len(states)

    def dyn(t, q, v, w):
        model._mass_cache = None
        model.dynamics_terms(q, v)
        model._mass_cache = None
        model.control_terms(q, v)

    def aero_part(t, q, v, w):
        aero._last = None
        object.__setattr__(aero.basis, "_last", None)
        st = aero.kinematics(q, v, t, check=False)
        aero.regressor(st)
        object.__setattr__(aero.basis, "_last", None)
        plant.coefficients.coefficients(st.alpha)

    def full(t, q, v, w):
        aero._last = None
        model._mass_cache = None
        object.__setattr__(aero.basis, "_last", None)
        sim._evaluate(t, np.concatenate([q, v, w]))

    t_dyn, t_aero, t_full = per_call(dyn), per_call(aero_part), per_call(full)
    print(f"  rigid-body terms (M, h for the plant; M, C, g for the law): {t_dyn:8.1f} us")
    print(f"  aerodynamics (kinematics, regressor, true coefficients):    {t_aero:8.1f} us")
    print(f"  control law and plant bookkeeping (the rest of one f):      "
          f"{t_full - t_dyn - t_aero:8.1f} us")
    print(f"  one evaluation of f:                                        {t_full:8.1f} us")
    sim2 = build_simulation(load_experiment("e3", ["simulation.duration=1.0"]))
    res = sim2.run()
    steps = sim2.settings.steps
    per_step = 1e6 * res.wall_time_s / steps
    evals = 2.0 + sim2.model.nv / 10.0  # ROS2: two stages + a Jacobian every 10 steps
    print(f"  one ROS2 step ({evals:.1f} evaluations):                          {per_step:8.1f} us")
    print(f"  integration and logging overhead per step:                  "
          f"{per_step - evals * t_full:8.1f} us")


def bench_sympy(duration):
    print(f"\n== 3. e3 with sympy-derived dynamics in place of Pinocchio ({duration:g} s)")
    sys.path.insert(0, str(ROOT / "tests"))
    from reference.dh_lagrange import DHLink, lagrange_model

    sim = build_simulation(load_experiment("e3", [f"simulation.duration={duration}"]))
    spec = sim.model.spec
    links = []
    for link in spec.links:
        prox = np.array([link.a, link.d * np.sin(link.alpha), link.d * np.cos(link.alpha)])
        links.append(DHLink(link.d, link.a, link.alpha, link.mass, link.inertia,
                            tuple(np.array(link.com) - prox)))
    start = time.perf_counter()
    ref = lagrange_model(links, np.eye(4), gravity=9.81)
    print(f"  symbolic derivation and lambdify: {time.perf_counter() - start:.1f} s")
    model = sim.model

    def dynamics_terms(q, v):
        C = ref.coriolis_matrix(q, v)
        return ref.mass_matrix(q), C @ v + ref.gravity(q)

    def control_terms(q, v):
        return ref.mass_matrix(q), ref.coriolis_matrix(q, v), ref.gravity(q)

    base = build_simulation(load_experiment("e3", [f"simulation.duration={duration}"])).run()
    model.dynamics_terms, model.control_terms = dynamics_terms, control_terms
    res = sim.run()
    rtf = base.duration / base.wall_time_s
    print(f"  Pinocchio: wall {base.wall_time_s:7.2f} s, RTF {rtf:.3f}")
    print(f"  sympy:     wall {res.wall_time_s:7.2f} s, RTF {res.duration / res.wall_time_s:.3f}")
    print(f"  max |q_sympy - q_pinocchio| = {np.abs(res['q'] - base['q']).max():.3e} rad")


def bench_accuracy(duration):
    print(f"\n== 4. e3 accuracy over {duration:g} s (joint angles at the logged times)")
    runs = {}
    for label, overrides in (
        ("ros2 0.25 ms (default)", []),
        ("ros2 25 us (step / 10)", ["simulation.dt=2.5e-5"]),
        ("rk4 20 us", ['simulation.integrator="rk4"', "simulation.dt=2e-5"]),
    ):
        sim, res = _timed_run("e3", overrides + [f"simulation.duration={duration}",
                                                  "simulation.log_dt=0.01"])
        runs[label] = (sim, res)
        print(f"  {label:<24} wall {res.wall_time_s:8.2f} s")
    sim, base = runs["ros2 0.25 ms (default)"]
    t_eval = base.t
    x0 = np.concatenate([sim.q0, sim.v0, sim.omega0])
    start = time.perf_counter()
    ivp = solve_ivp(sim.f, (0.0, t_eval[-1]), x0, method="BDF", t_eval=t_eval, rtol=1e-10,
                    atol=1e-12)
    print(f"  solve_ivp BDF rtol 1e-10: wall {time.perf_counter() - start:8.2f} s, "
          f"{ivp.nfev} evaluations, status {ivp.status}")
    q_ref = ivp.y[: sim.model.nq].T
    for label, (_, res) in runs.items():
        print(f"  max |q - q_solve_ivp|  {label:<24} {np.abs(res['q'] - q_ref).max():.3e} rad")
    diff = np.abs(base["q"] - runs["ros2 25 us (step / 10)"][1]["q"]).max()
    print(f"  default vs a tenth of the step: {diff:.3e} rad (goal: < 1e-4)")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=10.0,
                        help="simulated time of the e1-e4 runs [s] (default: %(default)s)")
    parser.add_argument("--accuracy-duration", type=float, default=1.0,
                        help="simulated time of the accuracy runs [s] (default: %(default)s)")
    parser.add_argument("--skip-sympy", action="store_true", help="skip the sympy comparison")
    parser.add_argument("--only", choices=("experiments", "split", "sympy", "accuracy"),
                        help="run one part only")
    args = parser.parse_args(argv)
    parts = {"experiments": lambda: bench_experiments(args.duration), "split": bench_split,
             "sympy": lambda: bench_sympy(min(args.duration, 2.0)),
             "accuracy": lambda: bench_accuracy(args.accuracy_duration)}
    for name, part in parts.items():
        if args.only in (None, name) and not (name == "sympy" and args.skip_sympy):
            part()
    return 0


if __name__ == "__main__":
    sys.exit(main())
