"""A derived file (an animation, a CSV table) never overwrites a file of the result it comes
from: the result's manifest would no longer match and every reader would refuse the folder."""

import pytest

from flapwing_pin.cli import main as cli_main
from flapwing_pin.errors import FlapwingValueError
from flapwing_pin.sim.result import SimulationResult
from flapwing_pin.viewer import export_html


@pytest.fixture
def folder(tmp_path):
    out = tmp_path / "run"
    assert cli_main(["run", "e3", "--duration", "0.02", "--out", str(out), "--quiet",
                     "--no-figures"]) == 0
    return out


@pytest.mark.parametrize("name", ["result.npz", "result.json", "metrics.json"])
def test_a_csv_over_a_file_of_the_result_is_refused(folder, name):
    before = (folder / name).read_bytes()
    with pytest.raises(FlapwingValueError, match="is part of the result"):
        SimulationResult.load(folder).to_csv(folder / name)
    assert (folder / name).read_bytes() == before
    SimulationResult.load(folder)  # still whole


def test_an_animation_over_a_file_of_the_result_is_refused_before_any_work(folder):
    with pytest.raises(FlapwingValueError, match="is part of the result"):
        export_html(folder, folder / "metrics.json")
    SimulationResult.load(folder)


def test_a_csv_beside_the_result_is_written(folder, capsys):
    assert cli_main(["export-csv", str(folder)]) == 0
    assert (folder / "series.csv").is_file()
    SimulationResult.load(folder)


@pytest.mark.subprocess  # the export starts a meshcat server
def test_export_html_of_a_run_with_its_animation_keeps_the_result(folder, tmp_path, capsys):
    html = tmp_path / "html"
    assert cli_main(["run", "e3", "--duration", "0.02", "--out", str(html), "--quiet",
                     "--no-figures", "--html"]) == 0
    before = (html / "animation.html").read_bytes()
    assert cli_main(["export-html", str(html)]) == 2
    assert "is part of the result" in capsys.readouterr().err
    assert (html / "animation.html").read_bytes() == before
    SimulationResult.load(html)
    assert cli_main(["export-html", str(html), "-o", str(tmp_path / "again.html")]) == 0


def test_a_rerun_keeps_the_files_that_are_not_the_results(folder):
    (folder / "notes.txt").write_text("mine")
    assert cli_main(["export-csv", str(folder), "--quiet"]) == 0
    (folder / "analysis").mkdir()
    (folder / "analysis" / "fit.py").write_text("print(1)")
    assert cli_main(["run", "e3", "--duration", "0.03", "--out", str(folder), "--quiet",
                     "--no-figures"]) == 0
    assert (folder / "notes.txt").read_text() == "mine"
    assert (folder / "series.csv").is_file()
    assert (folder / "analysis" / "fit.py").read_text() == "print(1)"
    result = SimulationResult.load(folder)
    assert result.t[-1] == pytest.approx(0.03)


def test_a_rerun_replaces_the_earlier_results_own_files(folder):
    assert cli_main(["run", "e3", "--duration", "0.02", "--out", str(folder), "--quiet"]) == 0
    assert list(folder.glob("*.png"))  # figures this time
    assert cli_main(["run", "e3", "--duration", "0.02", "--out", str(folder), "--quiet",
                     "--no-figures"]) == 0
    assert not list(folder.glob("*.png"))  # they were the earlier result's


def test_a_foreign_file_named_like_a_new_results_file_gives_way_with_a_warning(folder,
                                                                                   caplog):
    (folder / "joint_errors.png").write_bytes(b"my picture")
    assert cli_main(["run", "e3", "--duration", "0.02", "--out", str(folder)]) == 0
    assert (folder / "joint_errors.png").read_bytes() != b"my picture"
    assert "replaces a file of that name" in caplog.text
    SimulationResult.load(folder)
