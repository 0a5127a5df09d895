"""A sweep folder belongs to one sweep: its fingerprint covers the resolved configuration of
every case (an edited base file is another sweep), and a damaged sweep.json is refused."""

import pytest

from flapwing_pin.errors import FlapwingValueError
from flapwing_pin.experiment.build import EXPERIMENT_DIR
from flapwing_pin.sweep import load_sweep, run_sweep

E3 = (EXPERIMENT_DIR / "e3.toml").read_text(encoding="utf-8")


def _files(tmp_path, amplitude: float):
    base = tmp_path / "base.toml"
    base.write_text(E3.replace("duration = 10.0", "duration = 0.01")
                    .replace("amplitude_deg = 15.0", f"amplitude_deg = {amplitude}"),
                    encoding="utf-8")
    assert f"amplitude_deg = {amplitude}" in base.read_text()
    sweep = tmp_path / "s.toml"
    sweep.write_text('base = "base.toml"\n[grid]\n"aero.rho" = [1.2, 1.1, 1.0]\n',
                     encoding="utf-8")
    return sweep


def test_a_base_edited_between_a_run_and_its_resume_is_another_sweep(tmp_path):
    sweep = _files(tmp_path, 15.0)
    run_sweep(load_sweep(sweep), tmp_path / "out", workers=0, progress=False, stop_after=1)
    _files(tmp_path, 40.0)  # the base file changes; the sweep file does not
    with pytest.raises(FlapwingValueError, match="holds the results of another sweep"):
        run_sweep(load_sweep(sweep), tmp_path / "out", workers=0, progress=False)


def test_the_same_sweep_resumes(tmp_path):
    sweep = _files(tmp_path, 15.0)
    run_sweep(load_sweep(sweep), tmp_path / "out", workers=0, progress=False, stop_after=1)
    rows = run_sweep(load_sweep(sweep), tmp_path / "out", workers=0, progress=False)
    assert sorted(r["in.aero.rho"] for r in rows) == [1.0, 1.1, 1.2]


@pytest.mark.parametrize("damage", ["", "{not json", '{"cases": 3}', "[1, 2]"])
def test_a_damaged_sweep_json_is_refused_not_taken_as_absent(tmp_path, damage):
    sweep = _files(tmp_path, 15.0)
    run_sweep(load_sweep(sweep), tmp_path / "out", workers=0, progress=False, stop_after=1)
    (tmp_path / "out" / "sweep.json").write_text(damage)
    with pytest.raises(FlapwingValueError, match="sweep.json is damaged"):
        run_sweep(load_sweep(sweep), tmp_path / "out", workers=0, progress=False)
