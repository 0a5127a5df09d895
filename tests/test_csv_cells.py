"""CSV cells a spreadsheet would run as formulas are written as text (OWASP's CSV injection).

Every CSV the package writes: sweep.csv holds text from sweep files and messages; the series
CSV of a result holds numbers and series names only (checked too).
"""

import csv

import numpy as np
import pytest

from flapwing_pin.experiment import build_simulation, load_experiment
from flapwing_pin.sweep import load_sweep, read_table, run_sweep, write_table

FORMULAS = ["=1+1", "+cmd|' /C calc'!A0", "-2+3", "@SUM(1)", '=HYPERLINK("x")', "\tx", "\ry"]


def _cells(path):
    with open(path, newline="", encoding="utf-8") as fh:
        return [cell for row in csv.reader(fh) for cell in row]


def test_formula_cells_are_text_and_read_back_as_written(tmp_path):
    rows = [{"case_id": f"c{i}", "index": i, "in.title": text, "value": -1.5}
            for i, text in enumerate(FORMULAS)]
    write_table(tmp_path / "sweep.csv", rows)
    cells = _cells(tmp_path / "sweep.csv")
    for text in FORMULAS:
        assert "'" + text in cells and text not in cells
    assert "-1.5" in cells  # a number stays a number
    back = read_table(tmp_path / "sweep.csv")
    assert [r["in.title"] for r in back] == FORMULAS
    assert all(r["value"] == -1.5 for r in back)


def test_a_sweep_of_formula_values_writes_them_as_text(tmp_path):
    sweep = tmp_path / "s.toml"
    values = ", ".join(f'"{v}"' for v in ("=1+1", "@SUM(1)"))
    sweep.write_text(f'base = "e3"\nset = ["simulation.duration=0.01"]\n[grid]\n'
                     f'"title" = [{values}]\n', encoding="utf-8")
    rows = run_sweep(load_sweep(sweep), tmp_path / "out", workers=0, progress=False)
    assert sorted(r["in.title"] for r in rows) == ["=1+1", "@SUM(1)"]
    cells = _cells(tmp_path / "out" / "sweep.csv")
    assert "'=1+1" in cells and "'@SUM(1)" in cells
    assert not [c for c in cells if c[:1] in ("=", "+", "@")]


def test_a_result_csv_holds_only_numbers_and_series_names(tmp_path):
    result = build_simulation(load_experiment("e3", ["simulation.duration=0.01"])).run()
    header, *rows = list(csv.reader(open(result.to_csv(tmp_path / "s.csv"), encoding="utf-8")))
    assert all(name[:1].isalpha() for name in header)
    for row in rows:
        for cell in row:
            float(cell)  # a number, never text


@pytest.mark.parametrize("text", ["plain", "a=b", "1e-3", ""])
def test_other_text_is_written_as_it_is(tmp_path, text):
    write_table(tmp_path / "t.csv", [{"case_id": "a", "index": 0, "x": text}])
    assert read_table(tmp_path / "t.csv")[0]["x"] == (None if text == "" else
                                                      (1e-3 if text == "1e-3" else text))


def test_csv_headers_name_each_entry_and_its_unit(tmp_path):
    from flapwing_pin.sim.result import read_csv

    result = build_simulation(load_experiment("e3", ["simulation.duration=0.01"])).run()
    path = result.to_csv(tmp_path / "s.csv")
    header = open(path, encoding="utf-8").readline().strip().split(",")
    for column in ("t [s]", "q[1] theta2 [rad]", "v[1] theta2 [rad/s]",
                   "tau[3] theta4 [N m]", "lift[1] section2 [N]", "alpha[2] section3 [rad]",
                   "total_lift [N]"):
        assert column in header, column
    back = read_csv(path)
    np.testing.assert_array_equal(back["q"], result["q"])
    np.testing.assert_array_equal(back["total_lift"], result["total_lift"])


def test_a_floating_base_has_its_coordinates_named(tmp_path):
    result = build_simulation(load_experiment("e8", ["simulation.duration=0.01"])).run()
    header = open(result.to_csv(tmp_path / "s.csv"), encoding="utf-8").readline().split(",")
    assert {"q[0] x [m]", "q[6] qw [-]", "q[7] theta1 [rad]", "v[3] wx [rad/s]"} <= set(header)
