"""Run an experiment end to end: simulate, save the result, metrics and figures."""

from __future__ import annotations

import logging
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from .sim.experiment import build_simulation, load_experiment
from .sim.flight import flight_metrics
from .sim.metrics import compute_metrics, write_metrics
from .sim.result import SimulationResult
from .sim.store import ResultFolder, check_writable_folder

log = logging.getLogger(__name__)


@dataclass
class ExperimentRun:
    """What :func:`run_experiment` produced."""

    name: str
    folder: Path
    result: SimulationResult
    metrics: dict
    figures: list


class ProgressBar:
    """A one-line text progress bar with an ETA, on a stream (standard error by default)."""

    def __init__(self, label: str, stream=None, width: int = 30):
        self.label, self.stream, self.width = label, stream or sys.stderr, width
        self.start = time.perf_counter()

    def __call__(self, fraction: float) -> None:
        """Redraw the bar at ``fraction`` (0 to 1) done."""
        elapsed = time.perf_counter() - self.start
        eta = elapsed * (1 - fraction) / fraction if fraction > 0 else float("nan")
        filled = int(self.width * fraction)
        bar = "#" * filled + "-" * (self.width - filled)
        self.stream.write(f"\r{self.label} [{bar}] {100 * fraction:5.1f}% "
                          f"elapsed {elapsed:6.1f} s  eta {eta:6.1f} s")
        if fraction >= 1.0:
            self.stream.write("\n")
        self.stream.flush()


def run_experiment(name_or_path, overrides=(), out_dir=None, progress=True,
                   figures=True, html=False, observer=None, speed=None) -> ExperimentRun:
    """Simulate an experiment and write its folder: result, metrics, figures (and animation).

    ``out_dir`` defaults to ``out/<name>``. The folder is written whole or not at all
    (:mod:`.sim.store`): an earlier result there is replaced in one step, together with its
    figures; a folder holding anything else is refused before the run. A run that diverges or
    fails is saved too (its status and message, the series up to the fault, its figures).

    ``observer`` and ``speed`` watch and pace the run as in :meth:`~.sim.Simulation.run` (a
    :class:`~.viewer.Viewer` streams it live).
    """
    cfg = load_experiment(name_or_path, overrides)
    name = cfg.name
    folder = Path(out_dir) if out_dir is not None else Path("out") / name
    check_writable_folder(folder)
    sim = build_simulation(cfg)
    bar = ProgressBar(name) if progress else None
    result = sim.run(progress=bar, observer=observer, speed=speed)
    if bar is not None and result.status != "ok":
        sys.stderr.write("\n")
    layout = getattr(sim.controller, "aero", None)
    layout = layout.layout if layout is not None else None
    extra_metrics = {}
    if sim.model.spec is not None and sim.model.spec.base == "floating" and result.t.size > 1:
        extra_metrics, extra_series = flight_metrics(sim, result)
        result.series.update(extra_series)
    metrics = compute_metrics(result, layout)
    metrics.update(extra_metrics)
    with ResultFolder(folder) as out:
        write_metrics(metrics, out.path)
        paths = []
        if figures and result.t.size > 1:
            from .plots import plot_result  # matplotlib: imported when figures are drawn

            names = [s.name for s in sim.plant.aero.sections] if sim.plant.aero else None
            paths = plot_result(result, out.path, section_names=names, layout=layout)
        if html and result.t.size > 1:
            from .viewer import export_html

            export_html(result, out.file("animation.html"))
        result.write(out)
    return ExperimentRun(name, folder, result, metrics,
                         [folder / Path(p).name for p in paths])
