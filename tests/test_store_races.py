"""Writers and readers of one result folder at the same time: two first writes to an absent
folder, and a reader that meets a folder in the middle of a rewrite."""

import os

import pytest

from flapwing_pin.errors import ModelFileError
from flapwing_pin.experiment import build_simulation, load_experiment
from flapwing_pin.sim import store
from flapwing_pin.sim.result import SimulationResult
from flapwing_pin.sim.store import ResultFolder


@pytest.fixture(scope="module")
def results():
    short = build_simulation(load_experiment("e3", ["simulation.duration=0.01"])).run()
    longer = build_simulation(load_experiment("e3", ["simulation.duration=0.02"])).run()
    return short, longer


def test_two_first_writes_to_an_absent_folder_both_finish(tmp_path, results, monkeypatch):
    """The loser of the race for an absent --out replaces the winner's result, as a rerun."""
    short, longer = results
    target = tmp_path / "run"
    first, second = ResultFolder(target), ResultFolder(target)
    first.write_series(short.series)
    second.write_series(longer.series)
    real_rename = os.rename
    raced = []

    def rename(src, dst):
        if os.fspath(dst) == os.fspath(target) and os.fspath(src) == os.fspath(first.path) \
                and not raced:
            raced.append(True)  # the other writer puts its result there in the gap
            monkeypatch.setattr(store.os, "rename", real_rename)
            second.commit(longer.record(), longer.series)
            monkeypatch.setattr(store.os, "rename", rename)
        return real_rename(src, dst)

    monkeypatch.setattr(store.os, "rename", rename)
    first.commit(short.record(), short.series)
    assert raced
    loaded = SimulationResult.load(target)
    assert loaded.t[-1] == pytest.approx(short.t[-1])  # the last writer's result, whole
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_a_reader_that_meets_a_rewrite_reads_again(tmp_path, results, monkeypatch):
    short, _ = results
    short.save(tmp_path / "run")
    real = store._sha256
    calls = []

    def sha256_mid_rewrite(path):
        calls.append(path)
        return "0" * 64 if len(calls) == 1 else real(path)  # the first read races a swap

    monkeypatch.setattr(store, "_sha256", sha256_mid_rewrite)
    assert SimulationResult.load(tmp_path / "run").t.size == short.t.size


def test_a_damaged_folder_is_still_refused_after_the_second_read(tmp_path, results):
    short, _ = results
    short.save(tmp_path / "run")
    npz = tmp_path / "run" / "result.npz"
    npz.write_bytes(npz.read_bytes()[:-10])
    with pytest.raises(ModelFileError, match="was cut or replaced"):
        SimulationResult.load(tmp_path / "run")


@pytest.mark.parametrize(("key", "value"), [("status", "ok"), ("message", "fine"),
                                             ("wall_time_s", 0.001)])
def test_a_hand_edited_record_is_refused(tmp_path, results, key, value):
    import json

    short, _ = results
    short.save(tmp_path / "run")
    meta = tmp_path / "run" / "result.json"
    record = json.loads(meta.read_text())
    record[key] = value if record.get(key) != value else "changed"
    meta.write_text(json.dumps(record, indent=2))
    with pytest.raises(ModelFileError, match="was changed after the run wrote it"):
        SimulationResult.load(tmp_path / "run")


def test_an_edited_configuration_is_refused(tmp_path, results):
    import json

    short, _ = results
    short.save(tmp_path / "run")
    meta = tmp_path / "run" / "result.json"
    record = json.loads(meta.read_text())
    record["config"]["settings"]["duration"] = 99.0
    meta.write_text(json.dumps(record))
    with pytest.raises(ModelFileError, match="was changed after the run wrote it"):
        SimulationResult.load(tmp_path / "run")
