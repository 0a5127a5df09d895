"""Icarus study for docs/icarus.md: wind-tunnel sweep, trim search, e7 and e8 runs.

Writes docs/figures/icarus_sweep.png, icarus_e7_mount_loads.png, icarus_e8_body_motion.png,
icarus_e8_joint_errors.png and prints the numbers the chapter quotes.

Usage: python scripts/icarus_study.py [--out DIR] [--figures DIR] [--duration S]
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import sys
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

import flapwing_pin as fp
from flapwing_pin.aero import (
    THESIS_OMEGA_DRAG,
    THESIS_OMEGA_LIFT,
    BasisCoefficients,
    QuasiSteadyAero,
)
from flapwing_pin.experiment.run import run_experiment
from flapwing_pin.studies.mount import sweep, trim_search

ROOT = Path(__file__).resolve().parent.parent


def main(argv=None) -> int:
    """Run the study and write the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="out/icarus", help="run folder (default: %(default)s)")
    parser.add_argument("--figures", default=str(ROOT / "docs" / "figures"),
                        help="figure folder (default: docs/figures)")
    parser.add_argument("--duration", type=float, default=2.0,
                        help="simulated time of e7 and e8 [s] (default: %(default)s)")
    args = parser.parse_args(argv)
    out, figs = Path(args.out), Path(args.figures)
    figs.mkdir(parents=True, exist_ok=True)

    free = fp.load_prototype("icarus")
    aero = QuasiSteadyAero(free, wind=(-5.0, 0.0, 0.0))
    truth = BasisCoefficients(aero.layout, aero.layout.from_blocks(THESIS_OMEGA_LIFT,
                                                                   THESIS_OMEGA_DRAG))
    weight = free.spec.mass * 9.81
    amplitudes = np.radians(np.arange(0.0, 45.1, 5.0))
    frequencies = np.array([1.0, 2.0, 3.0, 3.8, 5.0, 6.0])
    grid = sweep(free, aero, truth, amplitudes, frequencies, samples=90)
    fig = Figure(figsize=(8.0, 3.6), dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    for k, (key, label) in enumerate((("lift", "mean lift [N]"), ("thrust", "mean thrust [N]"))):
        ax = fig.add_subplot(1, 2, k + 1)
        for j, f in enumerate(frequencies):
            ax.plot(np.degrees(amplitudes), grid[key][:, j], marker="o", ms=3, label=f"{f:g} Hz")
        if key == "lift":
            ax.axhline(weight, color="k", ls=":", lw=1.0, label="weight")
        ax.set_xlabel("flapping amplitude of θ1 [deg]")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    fig.axes[0].legend(fontsize=7)
    fig.suptitle("Icarus on the mount, 5 m/s head wind, level body, no twist: stroke means")
    fig.savefig(figs / "icarus_sweep.png")
    print(f"wrote {figs / 'icarus_sweep.png'}")
    print(f"weight {weight:.4f} N")
    for j, f in enumerate(frequencies):
        print(f"  f = {f:g} Hz: lift {grid['lift'][0, j]:.3f} … {grid['lift'][-1, j]:.3f} N, "
              f"thrust {grid['thrust'][0, j]:.3f} … {grid['thrust'][-1, j]:.3f} N, "
              f"max |pitch| {np.abs(grid['pitching'][:, j]).max():.2e}, "
              f"max |roll| {np.abs(grid['rolling'][:, j]).max():.2e}, "
              f"max |yaw| {np.abs(grid['yawing'][:, j]).max():.2e} N m")

    trim = trim_search(free, aero, truth)
    print(f"trim: {trim.message}; amplitude {math.degrees(trim.amplitude):.2f} deg, frequency "
          f"{trim.frequency:.3f} Hz, body pitch {math.degrees(trim.pitch):.2f} deg, twist "
          f"{math.degrees(trim.twist):.2f} deg, residual {trim.residual.tolist()} (x, z)/W, "
          f"pitching moment {trim.loads.pitching_moment:.4f} N m")

    for name, figures in (("e7", ("mount_loads",)), ("e8", ("body_motion", "joint_errors"))):
        run = run_experiment(name, [f"simulation.duration={args.duration}"], out_dir=out / name,
                             progress=False)
        for figure in figures:
            shutil.copyfile(run.folder / f"{figure}.png", figs / f"icarus_{name}_{figure}.png")
        keys = ("stroke_mean", "body", "final_error_ratio", "status", "wall_time_s")
        print(name, json.dumps({k: run.metrics[k] for k in keys if k in run.metrics}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
