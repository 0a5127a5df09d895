"""Figures of a simulation result (the thesis's Figures 3.7–3.27 from our runs), PNG or SVG.

Uses Matplotlib's object API with the Agg canvas: no window, no global pyplot state. Every
figure is drawn in the package's style sheet (``flapwing.mplstyle``: a colour-blind-safe
palette, grids, legends without frames), names its experiment in its title, labels every axis
with its quantity and unit, and keeps its legend outside the data.
"""

from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np
from matplotlib import style
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.cm import ScalarMappable
from matplotlib.colors import BoundaryNorm
from matplotlib.figure import Figure

from ._files import atomic_write_bytes
from .errors import FlapwingValueError
from .sim.result import SimulationResult

STYLE = Path(__file__).with_name("flapwing.mplstyle")
FORMATS = ("png", "svg")
TIME = "time t [s]"
DEG = 180 / math.pi
WINDOW_S = 1.0  # [s] lift_vs_estimate shows the first and the last second of a run
# Units of each law's Lyapunov function (docs/controllers.md): σᵀMσ is an energy; the
# inversion laws' ½q̃̇ᵀq̃̇ + ½q̃ᵀG0q̃ is in (rad/s)²; XᵀPX mixes rad² and (rad/s)².
LYAPUNOV_UNITS = {"adaptive_dissipative": "J", "adaptive_inversion": "rad²/s²",
                  "computed_torque": "rad²/s²", "approximate_inversion": "rad², rad²/s² mixed"}


def style_context():
    """The package's Matplotlib style, as a context manager."""
    return style.context(STYLE)


def _figure(rows=1, cols=1, height=2.4, width=8.0):
    fig = Figure(figsize=(width, 0.6 + height * rows))
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, cols, sharex="col", squeeze=False)
    return fig, axes


def save_figure(fig: Figure, path: Path) -> Path:
    """Write ``fig`` to ``path`` (format from its suffix) whole or not at all."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format=path.suffix.lstrip("."))
    atomic_write_bytes(path, buffer.getvalue())
    return path


def plain(text: str) -> str:
    """``text`` from a data file as Matplotlib draws it literally (no ``$…$`` maths)."""
    return str(text).replace("$", r"\$")


def _joint_labels(result):
    names = result.config.get("joint_names")
    n = result["q_d"].shape[1]
    return [plain(x) for x in names] if names else [f"θ{i + 1}" for i in range(n)]


def run_title(result: SimulationResult, what: str) -> str:
    """``"<experiment>: <what>"``, with how the run ended when it did not finish."""
    exp = result.config.get("experiment") or {}
    name = exp.get("name") or result.config.get("prototype") or "run"
    title = f"{plain(name)}: {what}"
    if result.status != "ok":
        title += f" ({plain(result.message.split(':', 1)[0])})"
    return title


def _lines(ax, t, data, labels, scale=1.0, **kwargs):
    marker = "." if t.size < 50 else None  # a run stopped early: show its few samples
    for i in range(data.shape[1]):
        ax.plot(t, data[:, i] * scale, label=labels[i] if labels else None, marker=marker,
                **kwargs)


def _outside_legend(fig, ax, **kwargs):
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        fig.legend(handles, labels, loc="outside right upper", **kwargs)


def _error_figure(result, data, labels, quantity, unit, what):
    """An error series on a linear axis over its magnitude on a log axis."""
    t = result.t
    fig, axes = _figure(rows=2)
    top, bottom = axes[0, 0], axes[1, 0]
    _lines(top, t, data, labels)
    top.set_ylabel(f"{quantity} [{unit}]")
    magnitude = np.abs(data)
    floor = magnitude[magnitude > 0].min() if np.any(magnitude > 0) else 1.0
    _lines(bottom, t, np.where(magnitude > 0, magnitude, np.nan), None)
    bottom.set_yscale("log")
    bottom.set_ylim(bottom=max(floor, 1e-8 * np.nanmax(magnitude, initial=1.0)))
    bottom.set_ylabel(f"|{quantity}| [{unit}], log")
    bottom.set_xlabel(TIME)
    fig.suptitle(run_title(result, what))
    _outside_legend(fig, top)
    return fig


def _series_figure(result, data, labels, ylabel, what, scale=1.0):
    fig, axes = _figure(height=3.0)
    ax = axes[0, 0]
    _lines(ax, result.t, data, labels, scale)
    ax.set_xlabel(TIME)
    ax.set_ylabel(ylabel)
    fig.suptitle(run_title(result, what))
    _outside_legend(fig, ax)
    return fig


def _lift_figure(result, names):
    """Lift and its estimate per section, over the first and the last second."""
    t = result.t
    active = [i for i in range(result["lift"].shape[1]) if np.abs(result["lift"][:, i]).max() > 0]
    if not active:
        return None
    windows = [("first", t <= t[0] + WINDOW_S)]
    if t[-1] - t[0] > 2 * WINDOW_S:
        windows.append(("last", t >= t[-1] - WINDOW_S))
    fig, axes = _figure(rows=len(active), cols=len(windows), height=1.9)
    for row, i in enumerate(active):
        for col, (which, mask) in enumerate(windows):
            ax = axes[row, col]
            ax.plot(t[mask], result["lift"][mask, i], label="lift L (true)")
            ax.plot(t[mask], result["lift_hat"][mask, i], ls="--",
                    label=r"estimated lift $\hat L$")
            ax.set_ylabel(f"lift on {names[i]} [N]")  # names: plain() already
            if row == 0:
                ax.set_title(f"{which} second")
            if row == len(active) - 1:
                ax.set_xlabel(TIME)
    fig.suptitle(run_title(result, "lift and estimated lift per section"))
    _outside_legend(fig, axes[0, 0])
    return fig


def _parameter_figure(result, layout, omega_true):
    """Ω − Ω̂ per section: lift and drag side by side, one colour per hat node (a colour bar)."""
    t = result.t
    err = np.asarray(omega_true) - result["omega_hat"]
    moved = [i for i in range(layout.n_sections)
             if any(np.abs(err[:, layout.block(i, k)] - err[0, layout.block(i, k)]).max() > 0
                    for k in ("L", "D"))]
    sections = moved or list(range(layout.n_sections))
    nodes = np.degrees(np.asarray(layout.basis.nodes))
    step = float(np.diff(nodes).min()) if nodes.size > 1 else 1.0
    norm = BoundaryNorm(np.append(nodes - step / 2, nodes[-1] + step / 2), 256)
    mappable = ScalarMappable(norm=norm, cmap="cividis")
    fig, axes = _figure(rows=len(sections), cols=2, height=1.7)
    for row, i in enumerate(sections):
        for col, (kind, word) in enumerate((("L", "lift"), ("D", "drag"))):
            ax = axes[row, col]
            block = err[:, layout.block(i, kind)]
            for j in range(block.shape[1]):
                ax.plot(t, block[:, j], color=mappable.to_rgba(nodes[j]), lw=0.9)
            ax.set_ylabel(f"{plain(layout.section_names[i])} [–]")
            if row == 0:
                ax.set_title(f"{word} coefficients " + r"$\Omega - \hat\Omega$")
            if row == len(sections) - 1:
                ax.set_xlabel(TIME)
    bar = fig.colorbar(mappable, ax=axes, location="right", shrink=0.8, ticks=nodes[::2])
    bar.set_label("hat node α_k [deg]")
    fig.suptitle(run_title(result, "parameter errors (dimensionless coefficients)"))
    return fig


def _flight_figures(result, t):
    out = {}
    if "mount_wrench" in result.series:
        fig, axes = _figure(rows=2, height=2.6)
        labels_f, labels_m = ("x (thrust)", "y", "z (lift)"), ("x (roll)", "y (pitch)", "z (yaw)")
        for row, (sl, labels_k, quantity, unit) in enumerate((
                (slice(0, 3), labels_f, "force", "N"), (slice(3, 6), labels_m, "moment", "N m"))):
            ax = axes[row, 0]
            for k, lab in enumerate(labels_k):
                ax.plot(t, result["aero_wrench"][:, sl][:, k], label=f"aero {lab}")
            ax.plot(t, result["mount_wrench"][:, sl][:, 2 if row == 0 else 1], ls="--",
                    label="mount z" if row == 0 else "mount y")
            ax.set_ylabel(f"{quantity} [{unit}]")
            ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5))
        axes[-1, 0].set_xlabel(TIME)
        fig.suptitle(run_title(result, "wind tunnel: aerodynamic and mount loads (body axes)"))
        out["mount_loads"] = fig
    if "body_rpy" in result.series:
        fig, axes = _figure(rows=3, height=2.2)
        q, v = result["q"], result["v"]
        for row, (data, names_k, ylabel, scale) in enumerate((
                (q[:, :3], ("x", "y", "z"), "position [m]", 1.0),
                (result["body_rpy"], ("roll", "pitch", "yaw"), "attitude [deg]", DEG),
                (v[:, :3], ("u", "v", "w"), "velocity, body axes [m/s]", 1.0))):
            ax = axes[row, 0]
            for k, lab in enumerate(names_k):
                ax.plot(t, data[:, k] * scale, label=lab)
            ax.set_ylabel(ylabel)
            ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5))
        axes[-1, 0].set_xlabel(TIME)
        fig.suptitle(run_title(result, "free flight: body motion"))
        out["body_motion"] = fig
    return out


def result_figures(result: SimulationResult, section_names=None, layout=None) -> dict:
    """The standard figures of a run, by name (Matplotlib figures, not yet written)."""
    t = result.t
    n = result["q_d"].shape[1]
    labels = _joint_labels(result)
    figs = {}
    with style_context():
        q_err = result["q"][:, -n:] - result["q_d"]
        v_err = result["v"][:, -n:] - result["v_d"]
        figs["joint_errors"] = _error_figure(result, q_err * DEG, labels, r"$q - q_d$", "deg",
                                             "joint position errors")
        figs["velocity_errors"] = _error_figure(result, v_err * DEG, labels,
                                                r"$\dot q - \dot q_d$", "deg/s",
                                                "joint velocity errors")
        figs["control_effort"] = _series_figure(result, result["tau"], labels,
                                                r"applied torque $\tau$ [N m]", "control effort")
        lyapunov = result["lyapunov"]
        if lyapunov.size and np.all(np.isfinite(lyapunov)):
            law = (result.config.get("controller") or {}).get("law", "")
            unit = LYAPUNOV_UNITS.get(law, "law's units")
            fig = _series_figure(result, lyapunov[:, None], None, f"V [{unit}]",
                                 "Lyapunov function V of the law")
            if np.all(lyapunov > 0):
                fig.axes[0].set_yscale("log")
                fig.axes[0].set_ylabel(f"V [{unit}], log")
            figs["lyapunov"] = fig
        if "alpha" in result.series:
            names = ([plain(x) for x in section_names] if section_names else
                     [f"section {i + 1}" for i in range(result["alpha"].shape[1])])
            figs["angle_of_attack"] = _series_figure(result, result["alpha"], names,
                                                     r"angle of attack $\alpha$ [deg]",
                                                     "angle of attack per section", DEG)
            totals = np.stack([result["total_lift"], result["total_drag"]], axis=1)
            figs["total_lift"] = _series_figure(
                result, totals, [r"total lift $\sum L_i$", r"total drag $\sum D_i$"],
                "force [N]", "total lift and drag")
            if "lift_hat" in result.series:
                fig = _lift_figure(result, names)
                if fig is not None:
                    figs["lift_vs_estimate"] = fig
        figs.update(_flight_figures(result, t))
        omega_true = result.config.get("omega_true")
        if "omega_hat" in result.series and omega_true is not None and layout is not None:
            figs["parameter_errors"] = _parameter_figure(result, layout, omega_true)
    return figs


def plot_result(result: SimulationResult, folder, prefix: str = "", section_names=None,
                layout=None, formats=("png",)) -> list[Path]:
    """Write the standard figures of a run into ``folder`` in each of ``formats``.

    Returns the paths written. ``formats``: ``"png"`` and/or ``"svg"``. ``section_names`` and
    ``layout`` (the controller's Ω layout) default to what the result recorded.
    """
    unknown = [f for f in formats if f not in FORMATS]
    if unknown or not formats:
        raise FlapwingValueError(f"figure formats must be among {FORMATS}, got {formats!r}")
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    section_names = section_names or result.config.get("section_names") or None
    layout = layout if layout is not None else result.layout()
    paths = []
    figs = result_figures(result, section_names, layout)
    with style_context():
        for name, fig in figs.items():
            for fmt in formats:
                paths.append(save_figure(fig, folder / f"{prefix}{name}.{fmt}"))
    return paths
