"""Icarus flight study for docs/icarus.md: trims, Floquet multipliers, e9 with and without LQR.

Two birds. The tailless Icarus (sections 7-10): its trim analysis, and e9 as it was before the
tail (holding the ground track in 2 m turbulence). Icarus with a tail (section 12): its trim
analysis with e9's design, and e9 itself. Each flies in a steady head wind and in Dryden
turbulence, with the outer loop on, off and once per stroke. Writes
docs/figures/icarus_floquet_multipliers.png, icarus_tail_floquet_multipliers.png,
icarus_tailless_stroke_means.png and icarus_e9_stroke_means.png, the trim analyses to
OUT/trim/ and OUT/trim_tail/, the runs to OUT/<case>/, and prints the numbers the chapter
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

from flapwing_pin.experiment.build import build_simulation, load_experiment
from flapwing_pin.experiment.flight import design_gust_lengths
from flapwing_pin.experiment.run import run_experiment
from flapwing_pin.flight.defaults import STATE_WEIGHTS
from flapwing_pin.flight.loads import FLIGHT_GOALS, wind_speed_changes
from flapwing_pin.flight.trim import analyse, multipliers_figure, write_trim
from flapwing_pin.model import load_prototype

ROOT = Path(__file__).resolve().parent.parent
STEADY = 'aero.wind={kind="steady", mean=[-11.0, 0.0, 0.0]}'
#: e9 before the tail: the tailless Icarus holding its ground track, default weights, 2 m
#: turbulence lengths.
TAILLESS = ['prototype="icarus"', 'flight.speed_reference="ground"',
            "flight.state_weights=" + json.dumps(list(STATE_WEIGHTS)),
            'aero.wind={kind="dryden", mean=[-11.0, 0.0, 0.0], sigma=[0.5, 0.5, 0.5], seed=9}']
CASES = {  # bird: (name, overrides, label)
    "tailless": (
        ("steady_lqr", TAILLESS + [STEADY], "steady wind, LQR"),
        ("steady_off", TAILLESS + [STEADY, 'flight.outer_loop="off"'],
         "steady wind, outer loop off"),
        ("dryden_lqr", TAILLESS, "Dryden σ = 0.5 m/s, 2 m, LQR 16 × per stroke"),
        ("dryden_once", TAILLESS + ["flight.updates_per_stroke=1"],
         "Dryden σ = 0.5 m/s, 2 m, LQR once per stroke"),
        ("dryden_off", TAILLESS + ['flight.outer_loop="off"'],
         "Dryden σ = 0.5 m/s, 2 m, outer loop off"),
    ),
    "tail": (
        ("tail_steady_lqr", [STEADY], "steady wind, LQR"),
        ("tail_steady_off", [STEADY, 'flight.outer_loop="off"'], "steady wind, outer loop off"),
        ("tail_e9", [], "Dryden σ = 0.5 m/s at 10 m, LQR 16 × per stroke (e9)"),
        ("tail_once", ["flight.updates_per_stroke=1"],
         "Dryden σ = 0.5 m/s at 10 m, LQR once per stroke"),
        ("tail_off", ['flight.outer_loop="off"'], "Dryden σ = 0.5 m/s at 10 m, outer loop off"),
    ),
}


def _report(analysis) -> None:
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


def _e9_analysis():
    """Icarus with a tail: its trim and e9's design (weights, airspeed, gust model)."""
    cfg = load_experiment("e9")
    wind = build_simulation(cfg).plant.aero.wind
    return analyse(load_prototype(cfg.prototype, fixed_base=False),
                   state_weights=cfg.flight.state_weights, input_weight=cfg.flight.input_weight,
                   updates=cfg.flight.updates_per_stroke,
                   speed_reference=cfg.flight.speed_reference,
                   gust_lengths=design_gust_lengths(cfg.flight, wind),
                   progress=lambda m: print(f"trim (tail): {m}", file=sys.stderr))


def _stroke_means(cases, analysis, overrides, duration, out, path, title) -> None:
    """Fly ``cases`` and plot their stroke means against the orbit's, with the goal bands."""
    fig = Figure(figsize=(9.0, 6.4), dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    axes = [fig.add_subplot(2, 2, k + 1) for k in range(4)]
    columns = (("altitude_m", "stroke-mean altitude [m]"), ("pitch_deg", "stroke-mean pitch [°]"),
               ("roll_deg", "stroke-mean roll [°]"), ("airspeed_mps", "stroke-mean airspeed [m/s]"))
    for name, settings, label in cases:
        run = run_experiment("e9", settings + [f"simulation.duration={duration}"],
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
    wind = build_simulation(load_experiment("e9", overrides)).plant.aero.wind
    period = analysis.orbit.period
    starts = np.arange(int(duration / period)) * period
    held = orbit["airspeed_mps"] + wind_speed_changes(wind, starts, period)
    axes[3].plot(starts, held, color="black", lw=0.9, ls="-.",
                 label="orbit's ground track held, the same gusts")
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
    fig.suptitle(title, fontsize=10)
    fig.savefig(path)
    print(f"wrote {path}")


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
    _report(analysis)
    _stroke_means(CASES["tailless"], analysis, TAILLESS, args.duration, out,
                  figs / "icarus_tailless_stroke_means.png",
                  "Icarus without a tail (e9 before the tail): stroke means from 5° nose up and "
                  "0.5 m/s slow (goals after 2 s)")

    tail = _e9_analysis()
    write_trim(tail, out / "trim_tail")
    multipliers_figure(tail, figs / "icarus_tail_floquet_multipliers.png")
    print("Icarus with a tail:")
    _report(tail)
    _stroke_means(CASES["tail"], tail, [], args.duration, out, figs / "icarus_e9_stroke_means.png",
                  "e9, Icarus with a tail: stroke means from 5° nose up and 0.5 m/s slow "
                  "(goals after 2 s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
