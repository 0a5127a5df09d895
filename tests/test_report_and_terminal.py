"""The report's outputs and refusals, the terminal output of the verbs, and the CSV export."""

import hashlib
import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from flapwing_pin.cli import build_parser
from flapwing_pin.cli import main as cli_main
from flapwing_pin.errors import FlapwingError, ModelFileError
from flapwing_pin.experiment.run import run_experiment
from flapwing_pin.sim.result import SimulationResult, read_csv

ROOT = Path(__file__).resolve().parents[1]
ENV = dict(os.environ, PYTHONPATH=str(ROOT))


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


def test_every_verb_takes_quiet():
    parser = build_parser()
    verbs = parser._subparsers._group_actions[0].choices
    for name, verb in verbs.items():
        assert "--quiet" in verb.format_help(), name


def test_redirected_output_has_no_carriage_returns(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "flapwing_pin.cli", "run", "e3", "--duration",
                           "0.05", "--out", str(tmp_path / "e3")], capture_output=True,
                          text=True, env=ENV, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert "\r" not in proc.stderr and "\r" not in proc.stdout
    assert "nan" not in proc.stderr
    # A run of 1 s or less has no "last second" apart from its start: no ratio, not 100 %.
    assert "100 %" not in proc.stdout
    assert "pos. error last 1 s / initial" in proc.stdout


def test_a_diverged_run_says_so_once_and_writes_its_figures(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "flapwing_pin.cli", "run", "e3", "--duration",
                           "0.5", "--dt", "0.002", "--integrator", "rk4", "--out",
                           str(tmp_path / "d")], capture_output=True, text=True, env=ENV,
                          timeout=600)
    assert proc.returncode == 1
    assert (proc.stdout + proc.stderr).count("exceeded the velocity bound") == 1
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
