"""What a killed writer leaves (temporary files named after their process) is tidied by the
next writer or reader of that folder, never while its writer lives; temporary names are unique,
so two writers of one file never share one."""

import os
import subprocess
import sys

import pytest

from flapwing_pin._files import LEFTOVER, atomic_write_text, remove_dead_leftovers
from flapwing_pin.experiment import build_simulation, load_experiment
from flapwing_pin.sim.result import SimulationResult
from flapwing_pin.sweep import load_sweep, run_sweep


@pytest.fixture(scope="module")
def dead_pid():
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def test_a_temporary_name_is_unique_and_names_its_writer(tmp_path, monkeypatch):
    seen = []
    real_replace = os.replace

    def replace(src, dst):
        seen.append(os.path.basename(src))
        return real_replace(src, dst)

    monkeypatch.setattr(os, "replace", replace)
    atomic_write_text(tmp_path / "a.txt", "1")
    atomic_write_text(tmp_path / "a.txt", "2")
    assert len(set(seen)) == 2
    for name in seen:
        match = LEFTOVER.match(name)
        assert match and match["name"] == "a.txt" and int(match["pid"]) == os.getpid()


def test_only_dead_writers_leftovers_are_removed(tmp_path, dead_pid):
    dead = tmp_path / f".a.txt.tmp-{dead_pid}-abc"
    live = tmp_path / f".a.txt.tmp-{os.getpid()}-abc"
    folder = tmp_path / f".run.tmp-{dead_pid}-xyz"
    other = tmp_path / ".notes.txt"
    for path in (dead, live, other):
        path.write_text("x")
    folder.mkdir()
    (folder / "result.npz").write_text("x")
    removed = remove_dead_leftovers(tmp_path)
    assert sorted(removed) == sorted([dead, folder])
    assert live.exists() and other.exists()


def test_reading_a_result_tidies_what_a_killed_export_left(tmp_path, dead_pid):
    result = build_simulation(load_experiment("e3", ["simulation.duration=0.01"])).run()
    out = tmp_path / "run"
    result.save(out)
    left = out / f".animation.html.tmp-{dead_pid}-q1w2"
    left.write_text("half an animation")
    SimulationResult.load(out)
    assert not left.exists()


def test_a_resumed_sweep_removes_what_its_killed_run_left(tmp_path, dead_pid):
    sweep = tmp_path / "s.toml"
    sweep.write_text('base = "e3"\nset = ["simulation.duration=0.01"]\n[grid]\n'
                     '"aero.rho" = [1.2, 1.1]\n', encoding="utf-8")
    out = tmp_path / "out"
    run_sweep(load_sweep(sweep), out, workers=0, progress=False, stop_after=1)
    leftovers = [out / f".sweep.csv.tmp-{dead_pid}-aa", out / "cases" /
                 f".0123456789ab.json.tmp-{dead_pid}-bb", out / f".sweep_x.png.tmp-{dead_pid}-c"]
    for path in leftovers:
        path.write_text("x")
    rows = run_sweep(load_sweep(sweep), out, workers=0, progress=False)
    assert len(rows) == 2
    assert not [p for p in leftovers if p.exists()]


def test_a_figure_does_not_depend_on_a_fixed_temporary_name(tmp_path):
    from flapwing_pin.plots import _figure, save_figure

    (tmp_path / ".f.tmp.png").mkdir()  # the old fixed name, taken
    fig, _ = _figure()
    assert save_figure(fig, tmp_path / "f.png").is_file()
