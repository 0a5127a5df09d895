"""docs/configuration.md is generated from the schema classes and must be current."""

import runpy
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_configuration_page_is_generated_from_the_schema(monkeypatch, capsys):
    """``python scripts/make_schema_doc.py --check``, run in this process as ``__main__``."""
    script = ROOT / "scripts" / "make_schema_doc.py"
    monkeypatch.setattr(sys, "argv", [str(script), "--check"])
    try:
        runpy.run_path(str(script), run_name="__main__")
        code = 0
    except SystemExit as exit_:
        code = 0 if exit_.code is None else exit_.code
    out, err = capsys.readouterr()
    assert code == 0, out + err
