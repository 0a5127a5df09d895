"""Robustness study of e3's controller, the tables and figures of docs/robustness.md.

Gusts, turbulence, plant uncertainty, basis mismatch and torque saturation: runs the sweeps in
flapwing_pin/sweeps/robustness_*.toml and writes the tables of docs/robustness.md (between its
GENERATED markers) and its figures.

Usage: python scripts/robustness_study.py [--out DIR] [--workers N] [--docs DIR]
"""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

from flapwing_pin.sim.store import atomic_write_text
from flapwing_pin.sweep import load_sweep, run_sweep, summary_plots, swept_keys

ROOT = Path(__file__).resolve().parent.parent
STUDIES = ("gusts", "turbulence", "uncertainty", "mismatch", "saturation")
BEGIN, END = "<!-- GENERATED: scripts/robustness_study.py -->", "<!-- END GENERATED -->"


def _fmt(x, digits=3):
    if x is None or x == "":
        return "—"
    if isinstance(x, float):
        return f"{x:.{digits}g}"
    return str(x)


def _table(rows, keys) -> list[str]:
    cols = [f"in.{k}" for k in keys]
    head = [k.split(".")[-1] for k in keys] + ["status", "final err (pos)", "final err (vel)",
                                               "settling [s]", "peak |τ| [N m]",
                                               "steady lift [N]"]
    lines = ["| " + " | ".join(h.replace("|", "\\|") for h in head) + " |",
             "|" + "---|" * len(head)]
    for r in rows:
        lift = (f"{_fmt(r.get('steady_lift_min_N'))} … {_fmt(r.get('steady_lift_max_N'))}"
                if r.get("steady_lift_min_N") is not None else "—")
        cells = [_fmt(r.get(c)) for c in cols] + [
            r["status"], _fmt(r.get("final_error_position")),
            _fmt(r.get("final_error_velocity")), _fmt(r.get("settling_time_s")),
            _fmt(r.get("peak_torque_Nm")), lift]
        lines.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    return lines


def main(argv=None) -> int:
    """Run the sweeps and write the generated part of docs/robustness.md."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="out/robustness", help="sweep folders (default: "
                        "%(default)s)")
    parser.add_argument("--workers", type=int, default=2, help="Dask workers (0: serial)")
    parser.add_argument("--docs", default=str(ROOT / "docs"), help="docs folder")
    parser.add_argument("--duration", type=float,
                        help="override every case's simulated time [s] (for quick checks)")
    parser.add_argument("--only", nargs="+", choices=STUDIES, help="run these studies only")
    args = parser.parse_args(argv)
    docs = Path(args.docs)
    figs = docs / "figures" / "robustness"
    figs.mkdir(parents=True, exist_ok=True)
    lines = [BEGIN, ""]
    for name in args.only or STUDIES:
        path = ROOT / "flapwing_pin" / "sweeps" / f"robustness_{name}.toml"
        cfg = load_sweep(path)
        if args.duration is not None:
            cfg["set"] = list(cfg.get("set", [])) + [f"simulation.duration={args.duration}"]
        out = Path(args.out) / name
        rows = run_sweep(cfg, out, workers=args.workers, progress=True)
        keys = swept_keys(cfg)
        plots = summary_plots(rows, keys, out, name=f"robustness {name}")
        lines += [f"### {name} (`flapwing sweep flapwing_pin/sweeps/{path.name}`)", ""]
        lines += _table(rows, keys) + [""]
        for p in plots:
            dst = figs / f"{name}_{p.name}"
            shutil.copyfile(p, dst)
            lines += [f"![{name}: {p.stem}](figures/robustness/{dst.name})", ""]
        print(f"{name}: {len(rows)} cases, "
              f"{sum(r['status'] == 'ok' for r in rows)} ok")
    lines.append(END)
    page = docs / "robustness.md"
    text = page.read_text(encoding="utf-8") if page.is_file() else f"{BEGIN}\n{END}\n"
    if BEGIN not in text or END not in text:
        text += f"\n{BEGIN}\n{END}\n"
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    atomic_write_text(page, head + "\n".join(lines) + tail)
    print(f"wrote {page}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
