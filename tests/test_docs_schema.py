"""docs/configuration.md is generated from the schema classes and must be current."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_configuration_page_is_generated_from_the_schema():
    proc = subprocess.run([sys.executable, str(ROOT / "scripts" / "make_schema_doc.py"),
                           "--check"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
