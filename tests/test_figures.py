"""Every figure names its experiment and labels each axis with a unit (read from Matplotlib's
objects, not from pixels); legends stay outside the data; no colour repeats within a panel."""

import re

import numpy as np
import pytest

from flapwing_pin.errors import FlapwingError
from flapwing_pin.experiment.run import run_experiment
from flapwing_pin.plots import plot_result, result_figures
from flapwing_pin.sweep import key_label, summary_plots

UNIT = re.compile(r"\[[^\]]+\]")


@pytest.fixture(scope="module", params=["e1", "e3"])
def run(request, tmp_path_factory):
    out = tmp_path_factory.mktemp(request.param)
    return run_experiment(request.param, ["simulation.duration=0.3"], out_dir=out / "run",
                          progress=False, figures=False)


def _check_figure(name, fig, experiment):
    title = fig._suptitle.get_text() if fig._suptitle is not None else ""
    assert title.startswith(f"{experiment}: "), (name, title)
    for ax in fig.axes:
        if ax.get_label() == "<colorbar>":
            assert UNIT.search(ax.get_ylabel()), (name, "colour bar", ax.get_ylabel())
            continue
        assert UNIT.search(ax.get_ylabel()), (name, ax.get_ylabel())
        if ax.get_subplotspec().is_last_row():
            assert UNIT.search(ax.get_xlabel()), (name, ax.get_xlabel())
        assert ax.get_legend() is None, (name, "a legend inside the data")
        colours = [tuple(line.get_color()) if not isinstance(line.get_color(), str)
                   else line.get_color() for line in ax.get_lines()]
        if name != "parameter_errors":  # lift and drag share their node's colour bar
            assert len(set(colours)) == len(colours), (name, "repeated colours")


def test_every_figure_has_a_title_and_units(run):
    figs = result_figures(run.result, layout=run.result.layout())
    expected = {"joint_errors", "velocity_errors", "control_effort", "lyapunov",
                "angle_of_attack", "total_lift", "lift_vs_estimate", "parameter_errors"}
    assert expected <= set(figs)
    for name, fig in figs.items():
        _check_figure(name, fig, run.name)
    # Errors have a log-magnitude panel under the linear one.
    assert figs["joint_errors"].axes[1].get_yscale() == "log"


@pytest.mark.slow  # every figure twice: 5 to 7 s
def test_svg_on_request(run, tmp_path):
    paths = plot_result(run.result, tmp_path, layout=run.result.layout(),
                        formats=("png", "svg"))
    svg = [p for p in paths if p.suffix == ".svg"]
    assert len(svg) == len(paths) // 2 and svg[0].read_text().lstrip().startswith("<?xml")
    with pytest.raises(FlapwingError, match="figure formats must be among"):
        plot_result(run.result, tmp_path, formats=("jpg",))


def test_an_unknown_figure_format_is_refused(tmp_path):
    """The refusal of test_svg_on_request, in the fast tier (refused before any drawing)."""
    result = run_experiment("e3", ["simulation.duration=0.01"], out_dir=tmp_path / "run",
                            progress=False, figures=False).result
    with pytest.raises(FlapwingError, match="figure formats must be among"):
        plot_result(result, tmp_path, formats=("jpg",))


def test_sweep_plots_use_the_schema_labels(tmp_path):
    assert key_label("aero.wind.amplitude") == "gust amplitude (aero.wind.amplitude) [m/s]"
    assert key_label("plant.torque_limit").endswith("[N m]")
    rows = [{"in.aero.wind.amplitude": a, "status": "ok", "final_error_position": 0.01 + a}
            for a in (0.0, 1.0, 2.0)]
    (path,) = summary_plots(rows, ["aero.wind.amplitude"], tmp_path, name="gusts")
    assert path.is_file()


def test_lift_panels_show_the_first_and_last_second(tmp_path):
    long = run_experiment("e1", ["simulation.duration=2.5"], out_dir=tmp_path / "e1",
                          progress=False, figures=False)
    fig = result_figures(long.result, layout=long.result.layout())["lift_vs_estimate"]
    first, last = fig.axes[0], fig.axes[1]
    assert first.get_title() == "first second" and last.get_title() == "last second"
    t_first = np.concatenate([line.get_xdata() for line in first.get_lines()])
    assert t_first.max() <= 1.0 + 1e-9 and last.get_lines()[0].get_xdata().min() >= 1.5 - 1e-9


def test_flight_sweep_plots_the_goal_fraction_against_vector_inputs(tmp_path):
    """Turbulence intensities are vectors in the table; flight rows plot the goals held."""
    from flapwing_pin.sweep import _scalar

    assert _scalar("[0.25, 0.25, 0.25]") == 0.25 and _scalar(3) == 3 and _scalar("x") is None
    rows = [{"in.aero.wind.sigma": f"[{s}, {s}, {s}]", "status": "ok",
             "holds_goals": s < 0.2, "altitude_error_max_m": 0.1 + s}
            for s in (0.0, 0.1, 0.25, 0.5)]
    (path,) = summary_plots(rows, ["aero.wind.sigma"], tmp_path, name="flight")
    assert path.name == "sweep_aero_wind_sigma.png" and path.stat().st_size > 5000
