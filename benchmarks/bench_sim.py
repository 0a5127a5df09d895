"""Simulation speed and accuracy, both backends, every experiment: prints figures, asserts nothing.

For e1-e8 at their files' settings (one core; the process pins itself to CPU 0 where it can):

- wall time and real-time factor of the compiled kernel and of the NumPy path (the NumPy path
  over ``--numpy-duration`` seconds: its cost per simulated second does not change with the
  duration), microseconds per closed-loop evaluation and evaluations per step;
- the largest joint error over the whole run against explicit RK4 at 20 µs (the reference of
  each experiment), and that reference's own spread (RK4 at 10 µs against 20 µs) where the run
  is not smooth (e5's hard switching, e8's tumbling body with reverse flow);
- start-up: the kernel's first compilation (a subprocess with an empty cache) and a cached start.

Goals (issue 11): e1-e6 at >= 20x real time (aim 50x), e7/e8 at >= 5x; <= 1e-4 rad against the
reference; first compile <= 10 s, cached start <= 0.5 s.

Usage: python benchmarks/bench_sim.py [--only e3 ...] [--numpy-duration S] [--skip-accuracy]
       [--skip-startup]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile

import numpy as np

from flapwing_pin.experiment.build import build_simulation, load_experiment
from flapwing_pin.sim.integrators import get_integrator

EXPERIMENTS = [f"e{k}" for k in range(1, 9)]
# Runs whose right-hand side is discontinuous: the reference itself is uncertain.
ROUGH = {"e5": "hard switching", "e8": "reverse flow through the clamped basis"}


def _run(name, overrides=()):
    sim = build_simulation(load_experiment(name, list(overrides)))
    result = sim.run()
    return sim, result


def bench_speed(names, numpy_duration):
    print("== speed (one core): the experiments' own integrator, step and duration")
    header = (f"{'exp':<5}{'integrator':<12}{'dt [ms]':>8}{'sim [s]':>8}{'compiled [s]':>13}"
              f"{'RTF':>8}{'us/eval':>9}{'NumPy RTF':>11}{'us/eval':>9}{'speed-up':>10}"
              f"{'evals/step':>11}")
    print(header)
    for name in names:
        sim, res = _run(name)
        s = sim.settings
        stages = get_integrator(s.integrator).stages
        evals = stages * s.steps
        _, npy = _run(name, [f"simulation.duration={min(numpy_duration, s.duration)}",
                             'simulation.backend="numpy"'])
        npy_evals = stages * round(npy.duration / s.dt)
        rtf, npy_rtf = res.duration / res.wall_time_s, npy.duration / npy.wall_time_s
        print(f"{name:<5}{s.integrator:<12}{1e3 * s.dt:>8.3g}{res.duration:>8.3g}"
              f"{res.wall_time_s:>13.3f}{rtf:>8.1f}{1e6 * res.wall_time_s / evals:>9.2f}"
              f"{npy_rtf:>11.3f}{1e6 * npy.wall_time_s / npy_evals:>9.1f}"
              f"{rtf / npy_rtf:>10.0f}{stages:>11d}")


def _max_error(run, ref):
    """Largest joint error at the times both runs logged."""
    ka, kb = (np.round(r.t * 1e7).astype(np.int64) for r in (run, ref))
    _, ia, ib = np.intersect1d(ka, kb, return_indices=True)
    return np.abs(run["q"][ia] - ref["q"][ib]).max()


def bench_accuracy(names):
    print("\n== accuracy: max |q - q_ref| over the whole run, q_ref = RK4 at 20 us")
    print(f"{'exp':<5}{'default':>12}{'RK4 10 us':>12}  note")
    for name in names:
        _, res = _run(name)
        _, ref = _run(name, ['simulation.integrator="rk4"', "simulation.dt=2e-5"])
        err = _max_error(res, ref)
        spread, note = "", ""
        if name in ROUGH:
            _, fine = _run(name, ['simulation.integrator="rk4"', "simulation.dt=1e-5"])
            spread = f"{_max_error(fine, ref):.2e}"
            note = f"{ROUGH[name]}: the reference's own spread is the RK4 10 us column"
        print(f"{name:<5}{err:>12.2e}{spread:>12}  {note}")


_STARTUP = ("import time; t0 = time.perf_counter(); "
            "from flapwing_pin.experiment.build import build_simulation, load_experiment; "
            "sim = build_simulation(load_experiment('e3', ['simulation.duration=0.01'])); "
            "t1 = time.perf_counter(); sim.run(); print(t1 - t0, time.perf_counter() - t1)")


def bench_startup():
    print("\n== start-up of `e3` for 10 ms in a fresh process [s]")
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, FLAPWING_KERNEL_CACHE=cache)
        for label in ("first compile (empty cache)", "cached"):
            out = subprocess.run([sys.executable, "-c", _STARTUP], env=env, check=True,
                                 capture_output=True, text=True).stdout.split()
            print(f"  {label:<28} imports + build {float(out[0]):6.2f}   "
                  f"first run (kernel load) {float(out[1]):6.2f}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="+", choices=EXPERIMENTS, help="these experiments only")
    parser.add_argument("--numpy-duration", type=float, default=1.0,
                        help="simulated time of the NumPy runs [s] (default: %(default)s)")
    parser.add_argument("--skip-accuracy", action="store_true", help="no RK4 references")
    parser.add_argument("--skip-startup", action="store_true", help="no start-up timing")
    args = parser.parse_args(argv)
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {0})
    names = args.only or EXPERIMENTS
    _run("e3", ["simulation.duration=0.01"])  # load (or compile) the kernel first
    bench_speed(names, args.numpy_duration)
    if not args.skip_accuracy:
        bench_accuracy(names)
    if not args.skip_startup:
        bench_startup()
    return 0


if __name__ == "__main__":
    sys.exit(main())
