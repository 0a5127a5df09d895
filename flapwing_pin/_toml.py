"""Reading the package's TOML files (prototypes, experiments, sweeps) with one error policy."""

from __future__ import annotations

import sys
from pathlib import Path

from .errors import ModelFileError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

TOMLDecodeError = tomllib.TOMLDecodeError


def read_toml(path, what: str) -> dict:
    """Parse ``path``; an unreadable or malformed file raises :class:`ModelFileError`."""
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except (OSError, tomllib.TOMLDecodeError) as err:
        raise ModelFileError(f"cannot read {what} {path}: {err}") from err
    except UnicodeDecodeError as err:
        raise ModelFileError(f"cannot read {what} {path}: it is not UTF-8 text ({err.reason} "
                             f"at byte {err.start})") from err


def parse_value(text: str):
    """A TOML value written alone (``3``, ``[1, 2]``, ``"x"``), or ``None`` if it is not one."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return None
