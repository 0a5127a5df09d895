"""Names from data files never cost a run: maths-looking names are drawn as text, a name too
long for a folder is refused before any work, and a figure that fails keeps the result."""


from flapwing_pin.cli import main as cli_main
from flapwing_pin.experiment import run as run_module
from flapwing_pin.sim.result import SimulationResult
from flapwing_pin.spec import PROTOTYPE_DIR

DAEDALUS = (PROTOTYPE_DIR / "daedalus.toml").read_text(encoding="utf-8")


def test_a_joint_named_like_maths_is_drawn_as_text(tmp_path, capsys):
    odd = r"$\foo{$"
    (tmp_path / "p.toml").write_text(DAEDALUS.replace('joint = "theta4"', f"joint = '{odd}'"),
                                     encoding="utf-8")
    out = tmp_path / "run"
    code = cli_main(["run", "e3", "--duration", "0.02", "--set", f'prototype="{tmp_path}/p.toml"',
                     "--out", str(out), "--quiet"])
    assert code == 0, capsys.readouterr().err
    assert (out / "joint_errors.png").is_file()
    assert odd in SimulationResult.load(out).config["joint_names"]


def test_a_name_too_long_for_a_folder_is_refused_before_any_work(tmp_path, capsys):
    out = tmp_path / "run"
    code = cli_main(["run", "e3", "--duration", "0.02", "--set", f"name={'a' * 300}",
                     "--out", str(out)])
    assert code == 2 and "at most 100 characters" in capsys.readouterr().err
    assert not out.exists()


def test_a_figure_that_fails_keeps_the_result_and_says_so(tmp_path, monkeypatch, caplog):
    import flapwing_pin.plots as plots

    def broken(*args, **kwargs):
        (args[1] / "joint_errors.png").write_bytes(b"half")  # one figure, then a failure
        raise RuntimeError("no font")

    monkeypatch.setattr(plots, "plot_result", broken)
    run = run_module.run_experiment("e3", [("simulation.duration", 0.02)],
                                    out_dir=tmp_path / "run", progress=False)
    assert run.figures == [] and "figures could not be drawn" in caplog.text
    assert run.result.status == "ok"
    loaded = SimulationResult.load(tmp_path / "run")
    assert loaded.t.size == run.result.t.size
    assert not list((tmp_path / "run").glob("*.png"))
