"""The built wheel carries the data files: an installed package needs no source checkout."""

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
# pip and the installed package in processes of their own; the demo's animation is exported
# through a meshcat server process.
pytestmark = pytest.mark.subprocess


@pytest.mark.slow  # builds a wheel with pip
def test_wheel_contains_data_and_works_without_the_checkout(tmp_path):
    build = subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w",
                            str(tmp_path / "dist"), str(ROOT)], capture_output=True, text=True,
                           timeout=600)
    assert build.returncode == 0, build.stderr[-2000:]
    wheel = next((tmp_path / "dist").glob("flapwing_pin-*.whl"))
    names = zipfile.ZipFile(wheel).namelist()
    for name in ("daedalus", "larus", "icarus"):
        assert f"flapwing_pin/urdf/{name}.urdf" in names
        assert f"flapwing_pin/prototypes/{name}.toml" in names
    assert {f"flapwing_pin/experiments/e{k}.toml" for k in range(1, 9)} <= set(names)
    site = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(site)
    code = ("import flapwing_pin as fp, numpy as np; m = fp.load_prototype('larus'); "
            "print(fp.__file__); print(m.mass_matrix(np.zeros(4))[0, 0]); "
            "from flapwing_pin.experiment.build import load_experiment; "
            "print(load_experiment('e3').name)")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=tmp_path, env={"PYTHONPATH": str(site), "PATH": "/usr/bin:/bin"},
                         timeout=120)
    assert run.returncode == 0, run.stderr[-2000:]
    lines = run.stdout.split()
    assert lines[0].startswith(str(site))  # the wheel's copy, not the checkout
    assert float(lines[1]) > 0 and lines[2] == "e3"


@pytest.mark.slow  # compiles the simulation kernel from scratch
def test_read_only_install_compiles_the_kernel_into_the_user_cache(tmp_path):
    """Without a writable package folder the kernel is cached in the user's cache folder.

    The package's ``__pycache__`` is made a file, so no folder can be made there whoever runs
    the test (root ignores a read-only mode, which is set as well).
    """
    build = subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w",
                            str(tmp_path / "dist"), str(ROOT)], capture_output=True, text=True,
                           timeout=600)
    assert build.returncode == 0, build.stderr[-2000:]
    site = tmp_path / "site"
    zipfile.ZipFile(next((tmp_path / "dist").glob("flapwing_pin-*.whl"))).extractall(site)
    (site / "flapwing_pin" / "kernel" / "__pycache__").write_text("not a folder")
    for path in sorted(site.rglob("*"), reverse=True):
        path.chmod(0o555 if path.is_dir() else 0o444)
    user_cache = tmp_path / "user-cache"
    code = ("from flapwing_pin.experiment.build import build_simulation, load_experiment; "
            "r = build_simulation(load_experiment('e3', ['simulation.duration=0.005'])).run(); "
            "print(r.info['backend']['name'], r.status)")
    env = {"PYTHONPATH": str(site), "PATH": "/usr/bin:/bin", "HOME": str(tmp_path),
           "XDG_CACHE_HOME": str(user_cache)}
    try:
        run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             cwd=tmp_path, env=env, timeout=900)
    finally:
        for path in site.rglob("*"):
            path.chmod(0o755 if path.is_dir() else 0o644)
    assert run.returncode == 0, run.stderr[-2000:]
    assert run.stdout.split() == ["compiled", "ok"]
    assert list((user_cache / "flapwing_pin").rglob("*.nbi"))
    assert "compiling the simulation kernel" in run.stderr


@pytest.mark.slow  # figures and an HTML animation
def test_demo_command_writes_metrics_figures_and_animation(tmp_path):
    from flapwing_pin.cli import main

    assert main(["demo", "--duration", "0.1", "--out", str(tmp_path)]) == 0
    out = tmp_path / "e3"
    for name in ("metrics.json", "result.json", "result.npz", "animation.html",
                 "joint_errors.png", "lift_vs_estimate.png"):
        assert (out / name).is_file(), name
