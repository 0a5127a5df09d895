"""The report's outputs and refusals, the terminal output of the verbs, and the CSV export."""

import hashlib
import importlib.util
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

from flapwing_pin import cli
from flapwing_pin.cli import main as cli_main
from flapwing_pin.errors import FlapwingError, ModelFileError
from flapwing_pin.experiment.run import run_experiment
from flapwing_pin.sim.result import SimulationResult, read_csv

ROOT = Path(__file__).resolve().parents[1]


def check_clean_tree(repo):
    """scripts/update_reproduction.py's check, loaded from the script."""
    spec = importlib.util.spec_from_file_location("update_reproduction",
                                                  ROOT / "scripts" / "update_reproduction.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    return script.check_clean_tree(repo)


def _tree_hash(folder: Path) -> str:
    digest = hashlib.sha256()
    for path in sorted(folder.rglob("*")):
        if path.is_file():
            digest.update(str(path.relative_to(folder)).encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()


@pytest.mark.slow  # e1-e4, each refining its start at a 10 µs step, with figures
def test_report_out_leaves_docs_untouched(tmp_path, capsys):
    before = _tree_hash(ROOT / "docs")
    out = tmp_path / "report"
    code = cli_main(["report", "--out", str(out), "--duration", "0.05", "--quick"])
    assert code == 0
    page = (out / "reproduction.md").read_text(encoding="utf-8")
    assert "Shortened: every run lasts 0.05 s" in page
    assert (out / "figures" / "reproduction" / "e3_joint_errors.png").is_file()
    assert str(out / "reproduction.md") in capsys.readouterr().out
    assert _tree_hash(ROOT / "docs") == before


def test_update_reproduction_refuses_a_dirty_tree(tmp_path):
    def git(*args):
        subprocess.run(["git", *args], cwd=tmp_path, check=True, capture_output=True)

    git("init", "-q")
    (tmp_path / "a.txt").write_text("a")
    git("add", "a.txt")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "a")
    check_clean_tree(repo=tmp_path)  # clean: accepted
    (tmp_path / "a.txt").write_text("changed")
    with pytest.raises(FlapwingError, match="needs a clean git tree"):
        check_clean_tree(repo=tmp_path)


def _help(capsys, *argv) -> str:
    """What ``flapwing ARGV --help`` prints (it exits 0)."""
    with pytest.raises(SystemExit) as exit_:
        cli_main([*argv, "--help"])
    assert exit_.value.code == 0, argv
    return capsys.readouterr().out


def test_every_verb_takes_quiet(capsys):
    # The verbs as `flapwing --help` lists them: one per line, four spaces in, under COMMAND.
    listing = _help(capsys).split("COMMAND\n", 1)[1].split("\n\n", 1)[0]
    verbs = re.findall(r"^ {4}([a-z][a-z-]*)\b", listing, flags=re.M)
    # The reading of the listing misses none that the module's docstring names.
    documented = re.findall(r"``([a-z-]+)``", cli.__doc__.split("Verbs:", 1)[1].split(".")[0])
    assert len(documented) >= 12 and set(verbs) >= set(documented), verbs
    for verb in verbs:
        assert re.search(r"^ +-q, --quiet\b", _help(capsys, verb), flags=re.M), verb


def test_redirected_output_has_no_carriage_returns(tmp_path, flapwing):
    # Standard output and error are files here (not a terminal), as when redirected.
    code, out, err = flapwing("run", "e3", "--duration", "0.05", "--out", tmp_path / "e3",
                              "--no-figures")
    assert code == 0, err
    assert "\r" not in err and "\r" not in out
    assert "nan" not in err
    # A run of 1 s or less has no "last second" apart from its start: no ratio, not 100 %.
    assert "100 %" not in out
    assert "pos. error last 1 s / initial" in out


DIVERGING = ["run", "e3", "--duration", "0.5", "--dt", "0.002", "--integrator", "rk4"]


def test_a_diverged_run_says_so_once(tmp_path, flapwing):
    """The message of the test below, without drawing the figures."""
    code, out, err = flapwing(*DIVERGING, "--out", tmp_path / "d", "--no-figures")
    assert code == 1
    assert (out + err).count("exceeded the velocity bound") == 1


@pytest.mark.slow  # draws the figures of the run (seconds, the first time matplotlib's too)
def test_a_diverged_run_says_so_once_and_writes_its_figures(tmp_path, flapwing):
    code, out, err = flapwing(*DIVERGING, "--out", tmp_path / "d")
    assert code == 1
    assert (out + err).count("exceeded the velocity bound") == 1
    assert (tmp_path / "d" / "joint_errors.png").is_file()


def test_csv_round_trip(tmp_path):
    run = run_experiment("e3", ["simulation.duration=0.02"], out_dir=tmp_path / "e3",
                         progress=False, figures=False)
    path = run.result.to_csv(tmp_path / "series.csv")
    back = read_csv(path)
    assert set(back) == set(run.result.series)
    for name, data in run.result.series.items():
        np.testing.assert_array_equal(back[name].reshape(data.shape), data)
    # The verb writes the same table next to the result by default.
    assert cli_main(["export-csv", str(tmp_path / "e3"), "--quiet"]) == 0
    assert (tmp_path / "e3" / "series.csv").read_text() == path.read_text()
    SimulationResult.load(tmp_path / "e3")  # the result folder still verifies


def test_read_csv_refuses_another_table(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("x,y\n1,2\n")
    with pytest.raises(ModelFileError, match="no time column first"):
        read_csv(bad)
