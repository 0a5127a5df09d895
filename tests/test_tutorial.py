"""docs/tutorial.md runs as written: every code block, in order, in an empty folder."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
BLOCK = re.compile(r"^```(sh|python)\n(.*?)^```", re.MULTILINE | re.DOTALL)


def blocks():
    return BLOCK.findall((ROOT / "docs" / "tutorial.md").read_text(encoding="utf-8"))


def test_the_tutorial_has_its_steps():
    kinds = [kind for kind, _ in blocks()]
    assert kinds.count("sh") >= 5 and kinds.count("python") >= 3


@pytest.mark.slow
@pytest.mark.subprocess  # the shell commands are the command line as a user runs it
def test_every_block_of_the_tutorial_runs(tmp_path, monkeypatch, capsys):
    env = dict(os.environ, FLAPWING_REPO=str(ROOT), PYTHONPATH=str(ROOT),
               PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}")
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    for kind, code in blocks():
        if kind == "sh":
            proc = subprocess.run(["bash", "-euo", "pipefail", "-c", code], cwd=tmp_path,
                                  env=env, capture_output=True, text=True, timeout=600)
            assert proc.returncode == 0, f"{code}\n{proc.stdout[-2000:]}{proc.stderr[-2000:]}"
        else:
            exec(compile(code, "docs/tutorial.md", "exec"), namespace)
    assert (tmp_path / "urdf" / "my_wing.urdf").is_file()
    assert (tmp_path / "out" / "my_wing" / "series.csv").is_file()
    printed = capsys.readouterr().out
    assert "theta2 spans" in printed and "controller.GD" in printed
