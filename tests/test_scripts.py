"""Scripts and benchmarks stay runnable: --help for all, short real runs for the studies."""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SCRIPTS = sorted((ROOT / "scripts").glob("*.py")) + sorted((ROOT / "benchmarks").glob("*.py"))


@pytest.mark.parametrize("path", SCRIPTS, ids=lambda p: p.name)
def test_help(path):
    out = subprocess.run([sys.executable, str(path), "--help"], capture_output=True, text=True,
                         timeout=120, cwd=ROOT)
    assert out.returncode == 0, out.stderr[-1500:]
    assert "usage" in out.stdout.lower()


def test_icarus_study_runs(tmp_path):
    out = subprocess.run([sys.executable, str(ROOT / "scripts" / "icarus_study.py"), "--out",
                          str(tmp_path / "runs"), "--figures", str(tmp_path / "figs"),
                          "--duration", "0.1"], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-1500:]
    assert "trim found" in out.stdout
    for name in ("icarus_sweep.png", "icarus_e7_mount_loads.png", "icarus_e8_body_motion.png"):
        assert (tmp_path / "figs" / name).stat().st_size > 5000


def test_robustness_study_runs(tmp_path):
    (tmp_path / "docs").mkdir()
    out = subprocess.run([sys.executable, str(ROOT / "scripts" / "robustness_study.py"),
                          "--out", str(tmp_path / "runs"), "--docs", str(tmp_path / "docs"),
                          "--workers", "0", "--duration", "0.05", "--only", "saturation"],
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-1500:]
    page = (tmp_path / "docs" / "robustness.md").read_text()
    assert "### saturation" in page and "| 0.5 |" in page


def test_readme_library_example_runs(tmp_path):
    """The README's library example, as written (run in a scratch folder)."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    code = text.split("## As a library", 1)[1].split("```python", 1)[1].split("```", 1)[0]
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=600, cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-1500:]
    assert (tmp_path / "out" / "my_run" / "result.json").is_file()
    assert (tmp_path / "out" / "my_run" / "joint_errors.png").is_file()
    assert (tmp_path / "out" / "e3_short" / "metrics.json").is_file()


def test_flight_study_runs(tmp_path):
    out = subprocess.run([sys.executable, str(ROOT / "scripts" / "flight_study.py"), "--out",
                          str(tmp_path / "runs"), "--figures", str(tmp_path / "figs"),
                          "--duration", "0.6"], capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr[-1500:]
    assert "controllability" in out.stdout and "steady_lqr" in out.stdout
    assert (tmp_path / "runs" / "trim" / "trim.json").is_file()
    for name in ("icarus_floquet_multipliers.png", "icarus_e9_stroke_means.png"):
        assert (tmp_path / "figs" / name).stat().st_size > 5000
