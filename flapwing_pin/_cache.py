"""The user's cache folder of the package: compiled kernels, trim analyses.

``FLAPWING_CACHE`` names the folder; else it is the platform's user cache folder
(platformdirs: ``~/.cache/flapwing_pin`` on Linux, ``~/Library/Caches/flapwing_pin`` on macOS,
``%LOCALAPPDATA%/flapwing_pin/Cache`` on Windows).
"""

from __future__ import annotations

import os
from pathlib import Path


def user_cache_folder() -> Path:
    """The package's cache folder (not created here)."""
    override = os.environ.get("FLAPWING_CACHE")
    if override:
        return Path(override)
    from platformdirs import user_cache_dir

    return Path(user_cache_dir("flapwing_pin", appauthor=False))
