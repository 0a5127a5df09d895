"""Figures of a simulation result (the thesis's Figures 3.7–3.27 from our runs), as PNG files.

Uses Matplotlib's object API with the Agg canvas: no window, no global pyplot state.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from .sim.result import SimulationResult

DPI = 110


def _figure(rows=1, height=3.2):
    fig = Figure(figsize=(8.0, height * rows), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _save(fig, path: Path) -> Path:
    tmp = path.with_name(f".{path.stem}.tmp.png")
    fig.savefig(tmp)
    tmp.replace(path)
    return path


def _joint_labels(result):
    names = result.config.get("joint_names")
    n = result["q_d"].shape[1]
    return names if names else [f"θ{i + 1}" for i in range(n)]


def plot_result(result: SimulationResult, folder, prefix: str = "", section_names=None,
                layout=None) -> list[Path]:
    """Write the standard figures of a run into ``folder``; return the paths."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    t = result.t
    n = result["q_d"].shape[1]
    labels = _joint_labels(result)
    paths = []

    def series_figure(name, data, ylabel, title, scale=1.0, legend=labels):
        fig = _figure()
        ax = fig.add_subplot()
        for i in range(data.shape[1]):
            ax.plot(t, data[:, i] * scale, lw=1.0, label=legend[i] if legend else None)
        ax.set_xlabel("t [s]")
        ax.set_ylabel(ylabel)
        ax.set_title(title)
        ax.grid(alpha=0.3)
        if legend:
            ax.legend(loc="upper right", fontsize=8, ncol=min(4, len(legend)))
        paths.append(_save(fig, folder / f"{prefix}{name}.png"))

    q_err = result["q"][:, -n:] - result["q_d"]
    v_err = result["v"][:, -n:] - result["v_d"]
    series_figure("joint_errors", q_err, r"$q - q_d$ [deg]", "Joint position errors",
                  180 / math.pi)
    series_figure("velocity_errors", v_err, r"$\dot q - \dot q_d$ [deg/s]", "Joint velocity errors",
                  180 / math.pi)
    series_figure("control_effort", result["tau"], r"$\tau$ [N m]", "Control effort")
    if np.all(np.isfinite(result["lyapunov"])):
        fig = _figure()
        ax = fig.add_subplot()
        ax.plot(t, result["lyapunov"], lw=1.0)
        ax.set_xlabel("t [s]")
        ax.set_ylabel("V")
        ax.set_title("Lyapunov function")
        ax.grid(alpha=0.3)
        paths.append(_save(fig, folder / f"{prefix}lyapunov.png"))
    if "alpha" in result.series:
        names = section_names or [f"section {i + 1}" for i in range(result["alpha"].shape[1])]
        series_figure("angle_of_attack", result["alpha"], r"$\alpha$ [deg]", "Angle of attack",
                      180 / math.pi, legend=names)
        fig = _figure()
        ax = fig.add_subplot()
        ax.plot(t, result["total_lift"], lw=1.0, label=r"$\sum L_i$")
        ax.plot(t, result["total_drag"], lw=1.0, label=r"$\sum D_i$")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("force [N]")
        ax.set_title("Total lift and drag")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        paths.append(_save(fig, folder / f"{prefix}total_lift.png"))
        if "lift_hat" in result.series:
            active = [i for i in range(result["lift"].shape[1])
                      if np.abs(result["lift"][:, i]).max() > 0]
            fig = _figure(rows=max(1, len(active)), height=2.4)
            for k, i in enumerate(active):
                ax = fig.add_subplot(len(active), 1, k + 1)
                ax.plot(t, result["lift"][:, i], lw=1.0, label=f"L ({names[i]})")
                ax.plot(t, result["lift_hat"][:, i], lw=1.0, ls="--", label=r"estimated $\hat L$")
                ax.set_ylabel("[N]")
                ax.grid(alpha=0.3)
                ax.legend(fontsize=8, loc="upper right")
            ax.set_xlabel("t [s]")
            fig.suptitle("Lift and estimated lift")
            paths.append(_save(fig, folder / f"{prefix}lift_vs_estimate.png"))
    if "mount_wrench" in result.series:
        fig = _figure(rows=2, height=2.8)
        labels_f, labels_m = ("x (thrust)", "y", "z (lift)"), ("x (roll)", "y (pitch)", "z (yaw)")
        for row, (sl, labels_k, unit) in enumerate(((slice(0, 3), labels_f, "N"),
                                                   (slice(3, 6), labels_m, "N m"))):
            ax = fig.add_subplot(2, 1, row + 1)
            for k, lab in enumerate(labels_k):
                ax.plot(t, result["aero_wrench"][:, sl][:, k], lw=1.0, label=f"aero {lab}")
            ax.plot(t, result["mount_wrench"][:, sl][:, 2 if row == 0 else 1], lw=1.0, ls="--",
                    label="mount z" if row == 0 else "mount y")
            ax.set_ylabel(f"[{unit}]")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7, ncol=4, loc="upper right")
        fig.axes[-1].set_xlabel("t [s]")
        fig.suptitle("Wind tunnel: aerodynamic and mount loads (body axes)")
        paths.append(_save(fig, folder / f"{prefix}mount_loads.png"))
    if "body_rpy" in result.series:
        fig = _figure(rows=3, height=2.4)
        q, v = result["q"], result["v"]
        for row, (data, names_k, ylabel, scale) in enumerate((
                (q[:, :3], ("x", "y", "z"), "position [m]", 1.0),
                (result["body_rpy"], ("roll", "pitch", "yaw"), "attitude [deg]", 180 / math.pi),
                (v[:, :3], ("u", "v", "w"), "velocity, body axes [m/s]", 1.0))):
            ax = fig.add_subplot(3, 1, row + 1)
            for k, lab in enumerate(names_k):
                ax.plot(t, data[:, k] * scale, lw=1.0, label=lab)
            ax.set_ylabel(ylabel)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7, ncol=3, loc="upper right")
        fig.axes[-1].set_xlabel("t [s]")
        fig.suptitle("Free flight: body motion")
        paths.append(_save(fig, folder / f"{prefix}body_motion.png"))
    omega_true = result.config.get("omega_true")
    if "omega_hat" in result.series and omega_true is not None and layout is not None:
        err = np.asarray(omega_true) - result["omega_hat"]
        active = [i for i, name in enumerate(layout.section_names)
                  if np.abs(err[:, layout.block(i, "L")] - err[0, layout.block(i, "L")]).max()
                  + np.abs(err[:, layout.block(i, "D")] - err[0, layout.block(i, "D")]).max()
                  > 0]
        active = active or list(range(layout.n_sections))
        fig = _figure(rows=len(active), height=2.6)
        for k, i in enumerate(active):
            ax = fig.add_subplot(len(active), 1, k + 1)
            for kind, style in (("L", "-"), ("D", ":")):
                block = err[:, layout.block(i, kind)]
                for j in range(block.shape[1]):
                    ax.plot(t, block[:, j], ls=style, lw=0.9,
                            label=f"{kind}[{j}]" if k == 0 else None)
            ax.set_ylabel(r"$\tilde\Omega$ " + layout.section_names[i])
            ax.grid(alpha=0.3)
        fig.axes[0].legend(fontsize=6, ncol=9, loc="upper right")
        fig.axes[-1].set_xlabel("t [s]")
        fig.suptitle(r"Parameter errors $\Omega - \hat\Omega$ (solid: lift, dotted: drag)")
        paths.append(_save(fig, folder / f"{prefix}parameter_errors.png"))
    return paths
