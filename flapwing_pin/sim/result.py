"""Simulation results: the logged series, the configuration, and atomic save/load.

On disk a result is a folder with ``result.npz`` (the series) and ``result.json`` (status,
configuration, versions, git revision, wall time). Both are written to temporary files first
and moved into place, JSON last, so a reader never sees a partial result: a folder whose
``result.json`` exists holds a complete result.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import tempfile
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path

import numpy as np

from ..errors import FlapwingValueError, ModelFileError

RESULT_JSON = "result.json"
RESULT_NPZ = "result.npz"
STATUSES = ("ok", "diverged", "interrupted")
_FILE_MODE = 0o644  # mkstemp creates 0600 files; results are meant to be shared


@dataclass
class SimulationResult:
    """A finished (or stopped) run.

    ``series`` maps names to arrays whose first axis is time: ``t``, ``q``, ``v``, ``q_d``,
    ``v_d``, ``tau``, ``omega_hat``, ``lyapunov``, ``alpha``, ``beta``, ``lift``, ``drag``,
    ``lift_hat``, ``drag_hat``, ``total_lift``, ``total_drag`` (those that apply).
    """

    series: dict
    config: dict
    status: str = "ok"
    message: str = ""
    wall_time_s: float = 0.0
    info: dict = field(default_factory=dict)

    def __post_init__(self):
        if self.status not in STATUSES:
            raise FlapwingValueError(f"status must be one of {STATUSES}, got {self.status!r}")

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.series[name]
        except KeyError as err:
            raise FlapwingValueError(
                f"result has no series {name!r}; it has {sorted(self.series)}"
            ) from err

    @property
    def t(self) -> np.ndarray:
        """Logged times [s]."""
        return self.series["t"]

    @property
    def diverged(self) -> bool:
        """Whether the run stopped early because it left its valid region."""
        return self.status == "diverged"

    @property
    def duration(self) -> float:
        """Simulated time covered [s]."""
        return float(self.t[-1] - self.t[0]) if self.t.size else 0.0

    def layout(self):
        """The controller's Ω layout (adaptive laws whose sections are the plant's), or None."""
        from ..aero.basis import HatBasis
        from ..aero.coefficients import OmegaLayout

        aero = (self.config.get("plant") or {}).get("aero")
        if "omega_hat" not in self.series or aero is None or "basis" not in aero:
            return None
        basis = HatBasis(tuple(np.radians(aero["basis"]["nodes_deg"])),
                         aero["basis"]["end_policy"])
        layout = OmegaLayout(tuple(aero["sections"]), basis)
        return layout if layout.size == self.series["omega_hat"].shape[1] else None

    def metrics(self) -> dict:
        """The run's metrics (docs/simulation.md §7), as ``flapwing run`` writes them."""
        from .metrics import compute_metrics

        return compute_metrics(self, self.layout())

    def plot(self, folder) -> list:
        """Write the run's figures into ``folder``; returns their paths."""
        from ..plots import plot_result

        folder = check_writable_folder(folder)
        folder.mkdir(parents=True, exist_ok=True)
        return plot_result(self, folder, section_names=self.config.get("section_names") or None,
                           layout=self.layout())

    def save(self, folder) -> Path:
        """Write ``result.npz`` and ``result.json`` into ``folder`` atomically."""
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        meta = {
            "status": self.status,
            "message": self.message,
            "wall_time_s": self.wall_time_s,
            "config": self.config,
            "info": self.info,
            "series": {k: list(np.shape(v)) for k, v in self.series.items()},
        }
        atomic_write_npz(folder / RESULT_NPZ, self.series)
        atomic_write_text(folder / RESULT_JSON, json.dumps(meta, indent=2, default=_json_default))
        return folder

    @classmethod
    def load(cls, folder) -> SimulationResult:
        """Read a result saved by :meth:`save`."""
        folder = Path(folder)
        meta_path, npz_path = folder / RESULT_JSON, folder / RESULT_NPZ
        if not meta_path.is_file() or not npz_path.is_file():
            raise ModelFileError(
                f"{folder} holds no simulation result (expected {RESULT_JSON} and {RESULT_NPZ})"
            )
        try:
            meta = json.loads(meta_path.read_text(encoding="utf-8"))
            with np.load(npz_path, allow_pickle=False) as data:
                series = {k: data[k] for k in data.files}
        except (OSError, ValueError, json.JSONDecodeError) as err:
            raise ModelFileError(f"cannot read the result in {folder}: {err}") from err
        return cls(series=series, config=meta["config"], status=meta["status"],
                   message=meta.get("message", ""), wall_time_s=meta.get("wall_time_s", 0.0),
                   info=meta.get("info", {}))


def check_writable_folder(folder) -> Path:
    """``folder`` as a path a result can be written to, or a :class:`FlapwingValueError`.

    The folder itself may not exist yet; its nearest existing ancestor must be a writable
    folder (checked before any simulation work, so a run never ends unable to save).
    """
    folder = Path(folder)
    probe = folder
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if probe.exists() and not probe.is_dir():
        raise FlapwingValueError(f"cannot write results to {folder}: {probe} is a file, "
                                 "not a folder")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise FlapwingValueError(f"cannot write results to {folder}: {probe} is not writable")
    return folder


def _json_default(obj):
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def _atomic_write(path: Path, write, binary: bool, suffix: str = "") -> None:
    """Call ``write(fh)`` on a temporary file in ``path``'s folder, then move it into place."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=path.parent)
    try:
        with os.fdopen(fd, "wb" if binary else "w", **({} if binary else
                                                       {"encoding": "utf-8"})) as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, _FILE_MODE)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file in the same folder."""
    _atomic_write(path, lambda fh: fh.write(text), binary=False)


def atomic_write_npz(path: Path, arrays: dict) -> None:
    """Write arrays to ``path`` (``.npz``) through a temporary file in the same folder."""
    _atomic_write(path, lambda fh: np.savez_compressed(fh, **arrays), binary=True, suffix=".npz")


def run_info() -> dict:
    """Package and dependency versions, Python, platform and the git revision (if any)."""
    versions = {}
    for dist in ("flapwing_pin", "pin", "numpy", "scipy", "yourdfpy", "meshcat", "matplotlib"):
        try:
            versions[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            versions[dist] = None
    return {"versions": versions, "python": platform.python_version(),
            "platform": platform.platform(), "git_revision": _git_revision()}


def _git_revision():
    here = Path(__file__).resolve().parent
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True,
                             text=True, timeout=5, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    if out.returncode != 0:
        return None
    dirty = subprocess.run(["git", "status", "--porcelain"], cwd=here, capture_output=True,
                           text=True, timeout=5, check=False).stdout.strip()
    return out.stdout.strip() + ("-dirty" if dirty else "")
