"""Sweep throughput on this machine: prints figures, asserts nothing.

Cases per minute with a plain loop and with 1 and 2 local Dask workers (parallel efficiency),
and the per-case overhead of the cluster against the plain loop.

Usage: python benchmarks/bench_sweep.py [--cases N] [--duration S]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time

from flapwing_pin.sweep import run_sweep


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=16, help="number of cases (default: 16)")
    parser.add_argument("--duration", type=float, default=0.25,
                        help="simulated time per case [s] (default: 0.25)")
    args = parser.parse_args(argv)
    cfg = {"name": "bench", "base": "e3", "set": [f"simulation.duration={args.duration}"],
           "random": {"count": args.cases, "seed": 1,
                      "uncertainty.mass": {"kind": "uniform", "low": 0.0, "high": 0.2}}}
    times = {}
    for label, workers in (("plain loop", 0), ("dask, 1 worker", 1), ("dask, 2 workers", 2)):
        with tempfile.TemporaryDirectory() as tmp:
            start = time.perf_counter()
            rows = run_sweep(cfg, tmp, workers=workers, progress=False)
            times[label] = time.perf_counter() - start
            assert len(rows) == args.cases
    n = args.cases
    print(f"{n} cases of e3, {args.duration:g} s simulated each")
    for label, elapsed in times.items():
        print(f"  {label:<16} {elapsed:7.2f} s   {60 * n / elapsed:7.1f} cases/min")
    eff = times["dask, 1 worker"] / (2 * times["dask, 2 workers"])
    print(f"  parallel efficiency, 2 workers vs 1: {100 * eff:.0f} %")
    overhead = (times["dask, 1 worker"] - times["plain loop"]) / n
    print(f"  cluster overhead per case (1 worker vs plain loop, incl. start-up): "
          f"{1e3 * overhead:.0f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
