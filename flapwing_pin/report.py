"""``flapwing report``: run e1–e4 and the ruling variants, write docs/reproduction.md.

Every number in the report comes from the runs it makes; the thesis's numbers come from
``shared/spec/thesis-digest.md`` §6 and are only compared with, never used to choose a setting.
The "agree?" column applies the criterion stated in its row.
"""

from __future__ import annotations

import datetime
import json
import logging
import math
import shutil
from pathlib import Path

import numpy as np

from .errors import ModelFileError
from .runner import ExperimentRun, run_experiment
from .schema import as_dict
from .sim.experiment import load_experiment
from .sim.result import SimulationResult, run_info
from .sim.store import atomic_write_text, json_text

log = logging.getLogger(__name__)

REL_TOL = 0.15  # numbers within 15 % count as agreeing (the thesis gives no uncertainty)

# (name, overrides, what it changes) — each ruling of the digest and its alternative, on e3.
VARIANTS = (
    ("e3_omega_3rad", ["trajectory.omega=3.0"],
     "ω = 3 rad/s instead of 2π·3 rad/s (the thesis writes \"ω = 3 Hz\")"),
    ("e3_thesis_frames", ['aero.section_frames="thesis_literal"'],
     "section frames B as the thesis prints them, R = [[0,−1,0],[0,0,−1],[1,0,0]]"),
    ("e3_inverse_update", ['controller.update="inverse"'],
     "update dΩ̂/dt = G_Ω⁻¹ Yᵀσ (the derivation) instead of G_Ω Yᵀσ (the thesis's Table 3.1)"),
    ("e3_zero_ends", ['aero.basis.end_policy="zero"'],
     "hat basis falling to zero outside ±22.5° instead of clamping at the end nodes"),
)


def _fmt(x, digits=4):
    if x is None:
        return "—"
    if isinstance(x, (list, tuple)):
        return " … ".join(_fmt(v, digits) for v in x)
    return f"{x:.{digits}g}"


def _close(ours, thesis, tol=REL_TOL):
    if ours is None:
        return False
    return abs(ours - thesis) <= tol * abs(thesis)


def _cell(text: str) -> str:
    """Table-cell text: a literal ``|`` (as in ``|q̃|``) must not end the cell."""
    return str(text).replace("|", "\\|")


def _yes(flag: bool) -> str:
    return "yes" if flag else "**no**"


def _counts(metrics, sections=("section2", "section3", "section4")):
    upd = metrics.get("params_updated", {})
    return [upd.get(s, {}).get("total", 0) for s in sections], upd.get("section1", {}).get(
        "total", 0)


def _rows(runs) -> list[tuple]:
    """(experiment, quantity, thesis, ours, agree?, criterion) rows."""
    rows = []
    e1, e2, e3, e4 = (runs[k] for k in ("e1", "e2", "e3", "e4"))

    r = e1.result
    n = r["q_d"].shape[1]
    q_err = r["q"][:, -n:] - r["q_d"]
    v_err = r["v"][:, -n:] - r["v_d"]
    last = r.t >= r.t[-1] - 1.0
    first = r.t <= 1.0
    bounded = np.abs(q_err).max() <= 1.5 * np.abs(q_err[0]).max()
    rows.append(("E1", "‖q̃‖ bounded", "yes", f"max {math.degrees(np.abs(q_err).max()):.3g}°",
                 _yes(bounded), "max |q̃| ≤ 1.5 × initial"))
    v_ratio = np.abs(v_err[last]).max() / np.abs(v_err[first]).max()
    rows.append(("E1", "q̃̇ → 0 (residual oscillation)", "yes",
                 f"last-second / first-second max |q̃̇| = {v_ratio:.3g}", _yes(v_ratio < 0.1),
                 "ratio < 0.1"))
    gap = np.abs(r["lift_hat"][:, 1] - r["lift"][:, 1])
    gap_ratio = gap[last].max() / gap[first].max()
    rows.append(("E1", "estimated lift on body 2 → true lift", "converges",
                 f"last-second / first-second max |L̂₂ − L₂| = {gap_ratio:.3g}",
                 _yes(gap_ratio < 0.1), "ratio < 0.1"))
    upd = e1.metrics["params_updated"]["section2"]["L"]
    a_lo, a_hi = e1.metrics["alpha_range_deg"][1]
    rows.append(("E1", "α of body 2", "within about ±5.6°", f"{a_lo:.3g}° … {a_hi:.3g}°",
                 _yes(max(abs(a_lo), abs(a_hi)) <= 5.625 * (1 + REL_TOL)),
                 "|α| ≤ 5.625° (+15 %)"))
    visited = sum(1 for k in range(9) if -22.5 + 5.625 * (k - 1) < a_hi
                  and -22.5 + 5.625 * (k + 1) > a_lo)
    rows.append(("E1", "only visited hats update", "yes",
                 f"{upd} of 9 lift parameters moved > 1 %; {visited} hats visited",
                 _yes(upd <= visited), "moved ≤ visited"))

    counts2, none2 = _counts(e2.metrics)
    rows.append(("E2", "parameters updated, bodies 2/3/4", "6 / 10 / 14",
                 " / ".join(map(str, counts2)), _yes(counts2 == [6, 10, 14]), "equal"))
    rows.append(("E2", "body 1 (zero area) parameters updated", "none", str(none2),
                 _yes(none2 == 0), "equal"))
    th1_e1 = np.abs(e1.result["q"][:, 0] - e1.result["q_d"][:, 0]).max()
    th1_e2 = np.abs(e2.result["q"][:, 0] - e2.result["q_d"][:, 0]).max()
    rows.append(("E2", "drag raises the θ1 response", "yes",
                 f"max |θ̃1|: {math.degrees(th1_e2):.3g}° (E2) vs {math.degrees(th1_e1):.3g}° (E1)",
                 _yes(th1_e2 > th1_e1), "E2 > E1"))

    m = e3.metrics
    rows.append(("E3", "errors converge", "yes",
                 f"final error ratio {_fmt(100 * m['final_error_ratio']['position'], 3)} %",
                 _yes(m["final_error_ratio"]["position"] < 0.01), "< 1 %"))
    settle = m["settling_time_s"]
    rows.append(("E3", "5 % settling time, all joints", "< 2.985 s", _fmt(settle) + " s",
                 _yes(settle is not None and settle < 2.985 * (1 + REL_TOL)),
                 "< 2.985 s (+15 %)"))
    peak = m["peak_torque_Nm"]["all"]
    rows.append(("E3", "peak |τ2|", "3.852 N m", _fmt(peak[1]) + " N m",
                 _yes(_close(peak[1], 3.852)), "±15 %"))
    rows.append(("E3", "peak |τ3|", "1.5 N m", _fmt(peak[2]) + " N m",
                 _yes(_close(peak[2], 1.5)), "±15 %"))
    lift = m["steady_lift_N"]
    rows.append(("E3", "steady total lift range", "1.874 … 9.548 N", _fmt(lift) + " N",
                 _yes(_close(lift[0], 1.874) and _close(lift[1], 9.548)), "both ends ±15 %"))
    counts3, _ = _counts(m)
    rows.append(("E3", "parameters updated, bodies 2/3/4", "6 / 10 / 14",
                 " / ".join(map(str, counts3)), _yes(counts3 == [6, 10, 14]), "equal"))
    after = m.get("error_ratio_after_5s", {})
    rows.append(("E3", "error after 5 s, position", "< 0.7 %",
                 _fmt(100 * after.get("position", math.nan), 3) + " %",
                 _yes(after.get("position", 1.0) < 0.007), "< 0.7 %"))
    rows.append(("E3", "error after 5 s, velocity", "< 0.1 %",
                 _fmt(100 * after.get("velocity", math.nan), 3) + " %",
                 _yes(after.get("velocity", 1.0) < 0.001), "< 0.1 %"))

    m4 = e4.metrics
    rows.append(("E4", "errors converge", "yes",
                 f"final error ratio {_fmt(100 * m4['final_error_ratio']['position'], 3)} %",
                 _yes(m4["final_error_ratio"]["position"] < 0.01), "< 1 %"))
    ss3, ss4 = m["peak_torque_Nm"]["steady_state"], m4["peak_torque_Nm"]["steady_state"]
    tr3, tr4 = m["peak_torque_Nm"]["transient"], m4["peak_torque_Nm"]["transient"]
    rows.append(("E4", "steady-state torques smaller than Daedalus (E3)", "yes",
                 f"max steady |τ|: {_fmt(max(ss4))} vs {_fmt(max(ss3))} N m",
                 _yes(ss4 is not None and max(ss4) < max(ss3)), "Larus < Daedalus"))
    rows.append(("E4", "transient peak larger than Daedalus (E3)", "yes",
                 f"max transient |τ|: {_fmt(max(tr4))} vs {_fmt(max(tr3))} N m",
                 _yes(max(tr4) > max(tr3)), "Larus > Daedalus"))
    return rows


def _variant_rows(base, variants):
    out = []
    keys = (("settling [s]", lambda m: m["settling_time_s"]),
            ("final err (pos)", lambda m: m["final_error_ratio"]["position"]),
            ("peak τ2 [N m]", lambda m: m["peak_torque_Nm"]["all"][1]),
            ("steady lift [N]", lambda m: m.get("steady_lift_N")),
            ("params 2/3/4", lambda m: "/".join(map(str, _counts(m)[0]))),
            ("α range body 4 [°]", lambda m: m["alpha_range_deg"][3]))
    header = "| run | change | status | " + " | ".join(k for k, _ in keys) + " |"
    out.append(header)
    out.append("|" + "---|" * (3 + len(keys)))
    for name, change, run in [("e3", "— (the rulings)", base)] + variants:
        m = run.metrics
        cells = []
        for _, fn in keys:
            try:
                value = fn(m)
            except (KeyError, TypeError, IndexError):
                value = None
            cells.append(value if isinstance(value, str) else _fmt(value))
        out.append(f"| {name} | {_cell(change)} | {m['status']} | "
                   + " | ".join(_cell(c) for c in cells) + " |")
    return out


FIGURES = (("e1", "lift_vs_estimate", "E1: lift and estimated lift on body 2 (thesis Fig. 3.9)"),
           ("e1", "angle_of_attack", "E1: angles of attack (Fig. 3.11)"),
           ("e2", "parameter_errors", "E2: parameter errors (Fig. 3.15)"),
           ("e3", "joint_errors", "E3: joint position errors (Fig. 3.17)"),
           ("e3", "velocity_errors", "E3: joint velocity errors (Fig. 3.18)"),
           ("e3", "control_effort", "E3: control effort (Fig. 3.19)"),
           ("e3", "parameter_errors", "E3: parameter errors (Fig. 3.20)"),
           ("e3", "angle_of_attack", "E3: angles of attack (Fig. 3.23)"),
           ("e3", "total_lift", "E3: total lift and drag (Fig. 3.24)"),
           ("e3", "lyapunov", "E3: Lyapunov function"),
           ("e4", "joint_errors", "E4: Larus joint errors (Fig. 3.25)"),
           ("e4", "control_effort", "E4: Larus control effort (Fig. 3.27)"))


def _run_or_reuse(name, overrides, folder: Path, reuse: bool) -> ExperimentRun:
    """A run from ``folder`` when ``reuse`` and its configuration is the one asked for."""
    if reuse and (folder / "metrics.json").is_file():
        try:
            result = SimulationResult.load(folder)
            metrics = json.loads((folder / "metrics.json").read_text(encoding="utf-8"))
        except (ModelFileError, json.JSONDecodeError) as err:
            log.warning("not reusing %s: %s", folder, err)
        else:
            wanted = as_dict(load_experiment(name, overrides))
            if result.config.get("experiment") == json.loads(json_text(wanted)):
                return ExperimentRun(name, folder, result, metrics,
                                     sorted(folder.glob("*.png")))
            log.warning("not reusing %s: it was run with other settings", folder)
    return run_experiment(name, overrides, out_dir=folder)


def build_report(out: Path, docs: Path, duration=None, quick=False, reuse=False) -> int:
    """Run everything, copy the figures to ``docs/figures/reproduction`` and write the page.

    With ``reuse``, runs already in ``out`` (with their metrics) are read instead of rerun.
    """
    extra = [] if duration is None else [f"simulation.duration={duration}"]
    runs = {name: _run_or_reuse(name, extra, out / name, reuse)
            for name in ("e1", "e2", "e3", "e4")}
    variants = []
    if not quick:
        for name, overrides, change in VARIANTS:
            variants.append((name, change, _run_or_reuse("e3", overrides + extra, out / name,
                                                         reuse)))
    fig_dir = docs / "figures" / "reproduction"
    fig_dir.mkdir(parents=True, exist_ok=True)
    figure_lines = []
    for exp, fig, caption in FIGURES:
        src = runs[exp].folder / f"{fig}.png"
        if src.is_file():
            dst = fig_dir / f"{exp}_{fig}.png"
            shutil.copyfile(src, dst)
            figure_lines.append(f"![{caption}](figures/reproduction/{dst.name})\n\n*{caption}*\n")
    rows = _rows(runs)
    agree = sum(1 for r in rows if r[4] == "yes")
    info = run_info()
    lines = [
        "# Reproduction of the thesis's numerical experiments",
        "",
        "Generated by `flapwing report` — do not edit by hand; rerun it. "
        f"Generated {datetime.date.today().isoformat()} at revision "
        f"`{info['git_revision']}`, pin {info['versions']['pin']}, numpy "
        f"{info['versions']['numpy']}.",
        "",
        "Each experiment runs from its data file (`flapwing_pin/experiments/e1.toml` …) exactly "
        "as the digest's §5 sets it, with the rulings below; nothing was adjusted to move a "
        "number towards the thesis's. The thesis's values come from its text (digest §6); its "
        "figures are not available to us, so only what its text states is compared. The "
        f"criterion of each row is in its last column (numbers: within {int(REL_TOL * 100)} %, "
        "since the thesis states no uncertainty).",
        "",
        f"**{agree} of {len(rows)} outcomes agree.**",
        "",
        "| exp. | quantity | thesis | ours | agree? | criterion |",
        "|---|---|---|---|---|---|",
    ]
    lines += ["| " + " | ".join(_cell(c) for c in r) + " |" for r in rows]
    lines += ["", "## Run summary", "", "| exp. | status | wall time [s] | real-time factor |",
              "|---|---|---|---|"]
    for name, run in runs.items():
        m = run.metrics
        lines.append(f"| {name} | {m['status']} | {_fmt(m['wall_time_s'], 3)} | "
                     f"{_fmt(m['real_time_factor'], 3)} |")
    if variants:
        lines += ["", "## What each ruling changes (measured on e3)", "",
                  "Each row reruns e3 with one ruling replaced by its alternative.", ""]
        lines += _variant_rows(runs["e3"], variants)
    lines += ["", "## Figures", ""] + figure_lines
    lines += ["", "## Notes", "", NOTES]
    atomic_write_text(docs / "reproduction.md", "\n".join(lines) + "\n")
    print(f"wrote {docs / 'reproduction.md'} ({agree}/{len(rows)} outcomes agree)")
    return 0


NOTES = """\
- **Update law.** e3 and e4 use dΩ̂/dt = G_Ω Yᵀσ, the update of the function the thesis's
  Table 3.1 documents as its dissipative simulation. The derivation (digest §4) writes G_Ω⁻¹; the
  two are the same law with adaptation gains differing by G_Ω² = 2500, and each has its Lyapunov
  function (docs/controllers.md). The library's default is the derivation's form; the variant
  table shows what it does on e3.
- **Integrator.** The thesis ran Simulink's ode113. Its gains make the loop stiff (G_D = I on
  joint inertias near 1.5e-5 kg m²), so our runs use the Rosenbrock W-method ROS34PW2 at 1 ms,
  within 7e-5 rad of RK4 at 20 µs over the whole run (benchmarks/bench_sim.py).
- **Total lift** is Σ L_i, the sum of the sections' lift magnitudes, as the thesis plots it.
- **Parameters updated** counts Ω̂ entries that moved by more than 1 % of their initial value at
  any time of the run.
"""
