"""Icarus flight study for docs/icarus.md: trim, Floquet multipliers, e9 with and without LQR.

e9 runs in a steady head wind and in Dryden turbulence. Writes
docs/figures/icarus_floquet_multipliers.png and icarus_e9_stroke_means.png, the trim
analysis to OUT/trim/trim.json, the runs to OUT/<case>/, and prints the numbers the chapter
quotes.

Usage: python scripts/flight_study.py [--out DIR] [--figures DIR] [--duration S]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from flapwing_pin.flight.loads import FLIGHT_GOALS, wind_speed_changes
from flapwing_pin.flight.trim import analyse, multipliers_figure, write_trim
from flapwing_pin.runner import run_experiment
from flapwing_pin.sim.experiment import build_simulation, load_experiment

ROOT = Path(__file__).resolve().parent.parent
STEADY = 'aero.wind={kind="steady", mean=[-11.0, 0.0, 0.0]}'
CASES = (  # name, overrides, label
    ("steady_lqr", [STEADY], "steady wind, LQR"),
    ("steady_off", [STEADY, 'flight.outer_loop="off"'], "steady wind, outer loop off"),
    ("dryden_lqr", [], "Dryden σ = 0.5 m/s, LQR 16 × per stroke (e9)"),
    ("dryden_once", ["flight.updates_per_stroke=1"], "Dryden σ = 0.5 m/s, LQR once per stroke"),
    ("dryden_off", ['flight.outer_loop="off"'], "Dryden σ = 0.5 m/s, outer loop off"),
)


def main(argv=None) -> int:
    """Run the study and write the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="out/flight", help="run folder (default: %(default)s)")
    parser.add_argument("--figures", default=str(ROOT / "docs" / "figures"),
                        help="figure folder (default: docs/figures)")
    parser.add_argument("--duration", type=float, default=10.0,
                        help="simulated time of each e9 run [s] (default: %(default)s)")
    args = parser.parse_args(argv)
    out, figs = Path(args.out), Path(args.figures)
    figs.mkdir(parents=True, exist_ok=True)

    analysis = analyse(progress=lambda m: print(f"trim: {m}", file=sys.stderr))
    write_trim(analysis, out / "trim")
    multipliers_figure(analysis, figs / "icarus_floquet_multipliers.png")
    data = analysis.to_json()
    print(json.dumps({k: data[k] for k in ("period_s", "parameters", "pitch_deg",
                                           "orbit_residual", "periodicity_defect",
                                           "stroke_means", "timings_s")}, indent=1))
    for mode in data["modes"]:
        print(f"  |λ| = {mode['modulus']:.4f}  {mode['kind']}  {mode['shape']}")
    print("neutral (diagonal of the restricted map):", data["neutral"]["multipliers"],
          "heading drift", data["neutral"]["heading_drift_m"])
    print("controllability:", {k: data["controllability"][k] for k in
                               ("n", "rank", "controllable", "stabilisable")})
    print("closed loop: largest |λ| =",
          max(abs(complex(*z)) for z in data["floquet_closed_loop"]))

    fig = Figure(figsize=(9.0, 6.4), dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    axes = [fig.add_subplot(2, 2, k + 1) for k in range(4)]
    columns = (("altitude_m", "stroke-mean altitude [m]"), ("pitch_deg", "stroke-mean pitch [°]"),
               ("roll_deg", "stroke-mean roll [°]"), ("airspeed_mps", "stroke-mean airspeed [m/s]"))
    for name, overrides, label in CASES:
        run = run_experiment("e9", overrides + [f"simulation.duration={args.duration}"],
                             out_dir=out / name, progress=False, figures=False)
        flight = run.metrics["flight"]
        keys = tuple(FLIGHT_GOALS) + ("airspeed_gust_max_mps",)
        print(f"{name}: status {run.result.status}, holds goals {flight['holds_goals']}, "
              + ", ".join(f"{k} {flight[k]:.3g}" if flight[k] is not None else f"{k} —"
                          for k in keys)
              + (f" ({run.result.message})" if run.result.message else ""))
        rows = np.array(flight["stroke_means"]["rows"])
        if rows.size == 0:
            continue
        for ax, col in zip(axes, range(1, 5), strict=True):
            ax.plot(rows[:, 0], rows[:, col], marker="o", ms=2, label=label)
    orbit = analysis.means
    # The airspeed of a bird that held its orbit's ground track: the gusts' own share.
    wind = build_simulation(load_experiment("e9")).plant.aero.wind
    period = analysis.orbit.period
    starts = np.arange(int(args.duration / period)) * period
    held = orbit["airspeed_mps"] + wind_speed_changes(wind, starts, period)
    axes[3].plot(starts, held, color="black", lw=0.9, ls="-.",
                 label="orbit's ground track held, e9's gusts")
    for ax, (key, ylabel), goal in zip(axes, columns, FLIGHT_GOALS.values(), strict=True):
        ax.axhline(orbit[key], color="0.4", lw=0.8, ls="--", label="orbit")
        ax.axhspan(orbit[key] - goal, orbit[key] + goal, color="0.85", zorder=0,
                   label="goal band")
        ax.axvline(2.0, color="0.7", lw=0.8, ls=":")
        ax.set_xlabel("stroke start [s]")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    axes[0].set_ylim(orbit["altitude_m"] - 1.0, orbit["altitude_m"] + 1.0)
    axes[1].set_ylim(orbit["pitch_deg"] - 20, orbit["pitch_deg"] + 20)
    axes[2].set_ylim(-20, 20)
    axes[3].set_ylim(orbit["airspeed_mps"] - 2, orbit["airspeed_mps"] + 2)
    handles, labels = axes[3].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=3, fontsize=8)
    fig.suptitle("e9: Icarus's stroke means from 5° nose up and 0.5 m/s slow (goals after 2 s)",
                 fontsize=10)
    fig.savefig(figs / "icarus_e9_stroke_means.png")
    print(f"wrote {figs / 'icarus_floquet_multipliers.png'} and "
          f"{figs / 'icarus_e9_stroke_means.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
