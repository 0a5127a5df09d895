"""A saved simulation result, resampled for display: poses, lift and drag vectors, wing tips.

The result logs lift ``L_i`` and drag ``D_i`` of each section as scalars. Their directions
follow from the section kinematics (docs/aero.md, eqs. A1–A4): with the wind axes ``s_1`` (along
the air-relative velocity) and ``s_3`` of section frame B,

    lift vector = −L_i R_0B s_3,    drag vector = −D_i R_0B s_1,

whose sum is the section force ``F_i = −D_i s_1 − L_i s_3`` of eq. A4 in world axes. The
kinematics come from the same aerodynamic model the simulation used: the experiment's
configuration rebuilt with :func:`~flapwing_pin.sim.experiment.build_simulation`.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..aero.quasi_steady import AIR_DENSITY, QuasiSteadyAero
from ..errors import FlapwingTypeError, FlapwingValueError, ModelFileError
from ..model import load_prototype
from ..sim.experiment import build_simulation
from ..sim.live import check_frame_rate, check_speed
from ..sim.result import SimulationResult
from ..spec import load_spec
from .scene import RobotScene

log = logging.getLogger(__name__)

MAX_TRACE_POINTS = 2000  # points of a drawn wing-tip trace


def check_fps(fps) -> float:
    """``fps`` as a finite float > 0 [frames/s]."""
    return check_frame_rate(fps, "fps")


def load_result(result_or_folder) -> SimulationResult:
    """Return a :class:`SimulationResult` as is, or load the one saved in a folder."""
    if isinstance(result_or_folder, SimulationResult):
        return result_or_folder
    if isinstance(result_or_folder, (str, Path)):
        return SimulationResult.load(result_or_folder)
    raise FlapwingTypeError(
        f"expected a SimulationResult or a result folder, got {type(result_or_folder).__name__}"
    )


@dataclass(frozen=True)
class ReplayFrames:
    """A result sampled at display times; arrays over frames F and drawn sections N."""

    times: np.ndarray  # (F,) simulated time of each frame [s]
    q: np.ndarray  # (F, nq) configurations
    ac_positions: np.ndarray  # (F, N, 3) aerodynamic centres, world [m]
    lift: np.ndarray  # (F, N, 3) lift vectors, world [N]
    drag: np.ndarray  # (F, N, 3) drag vectors, world [N]

    def __len__(self) -> int:
        return self.times.size


def _interpolate(t: np.ndarray, values: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Rows of ``values`` (first axis over ``t``) linearly interpolated at ``times``."""
    if t.size == 1:
        return np.repeat(values[:1], times.size, axis=0)
    idx = np.clip(np.searchsorted(t, times, side="right") - 1, 0, t.size - 2)
    span = t[idx + 1] - t[idx]
    w = np.divide(times - t[idx], span, out=np.zeros_like(times), where=span > 0)
    w = np.clip(w, 0.0, 1.0).reshape((-1,) + (1,) * (values.ndim - 1))
    return (1.0 - w) * values[idx] + w * values[idx + 1]


def section_vectors(aero, drawn, q, v, t: float, lift, drag):
    """Aerodynamic centres, lift and drag vectors in world axes of the sections ``drawn``.

    ``lift`` and ``drag`` are the logged magnitudes ``L_i``, ``D_i`` of every section [N];
    returns three ``(len(drawn), 3)`` arrays [m], [N], [N] (eqs. A1–A4 in the module doc).
    """
    state = aero.kinematics(q, v, t)
    # Rows s_1, s_3 of R_BS are B-axis vectors; R_0B takes them to world axes.
    s1 = np.einsum("nij,nj->ni", state.rot_world_b[drawn], state.rot_b_s[drawn, 0, :])
    s3 = np.einsum("nij,nj->ni", state.rot_world_b[drawn], state.rot_b_s[drawn, 2, :])
    lift_vectors = -np.asarray(lift, dtype=float)[drawn, None] * s3
    drag_vectors = -np.asarray(drag, dtype=float)[drawn, None] * s1
    return (state.positions[drawn], np.nan_to_num(lift_vectors), np.nan_to_num(drag_vectors))


def _constant_wind(description) -> list | None:
    """The vector of a logged steady wind (``Wind.describe()``), or None for any other wind."""
    if not isinstance(description, dict) or description.get("kind") != "steady":
        return None
    mean = description.get("mean")
    try:
        values = [float(x) for x in mean]
    except (TypeError, ValueError):
        return None
    return values if len(values) == 3 else None


class ResultReplay:
    """A :class:`SimulationResult` with the model and aerodynamics needed to draw it.

    Parameters
    ----------
    result
        A result, or the folder it was saved in.

    Raises
    ------
    ModelFileError
        A folder without a result, a result without samples, or one whose ``q`` does not fit
        its prototype.
    """

    def __init__(self, result):
        self.result = load_result(result)
        series = self.result.series
        if "t" not in series or "q" not in series or np.size(series["t"]) == 0:
            raise ModelFileError("the result has no logged samples (series 't' and 'q')")
        self.t = np.asarray(series["t"], dtype=float)
        self.q_log = np.asarray(series["q"], dtype=float)
        model, aero = self._model_and_aero()
        self.model = model
        self.scene = RobotScene(model)
        has_forces = aero is not None and all(k in series for k in ("v", "lift", "drag"))
        self._aero = aero if has_forces else None
        if has_forces:
            drawn = np.flatnonzero(aero.areas > 0.0)
            self.sections = tuple(aero.sections[i].name for i in drawn)
            self._drawn = drawn
        else:
            self.sections, self._drawn = (), np.zeros(0, dtype=int)

    def _model_and_aero(self):
        config = self.result.config or {}
        experiment = config.get("experiment")
        if experiment:
            sim = build_simulation(experiment)
            model, aero = sim.plant.model, sim.plant.aero
        else:
            name = config.get("prototype")
            if not name:
                raise ModelFileError("the result's configuration names no prototype")
            spec = load_spec(name)
            plant_aero = (config.get("plant") or {}).get("aero")
            if plant_aero and "areas" in plant_aero:
                spec = spec.with_areas(plant_aero["areas"])
            model = load_prototype(spec, fixed_base=True if spec.base == "floating" else None)
            aero = None
            wind = _constant_wind(plant_aero.get("wind")) if plant_aero else None
            if plant_aero and wind is not None:
                aero = QuasiSteadyAero(model, rho=float(plant_aero.get("rho", AIR_DENSITY)),
                                       wind=wind)
            elif plant_aero:
                log.warning("the result logs a wind %r that is not a constant vector: lift and "
                            "drag arrows are not drawn", plant_aero.get("wind"))
        width = self.q_log.shape[1] if self.q_log.ndim == 2 else -1
        if width == model.nq:
            return model, aero
        spec = model.spec
        if spec is not None and spec.base == "floating" and width == 7 + model.n_joints:
            floating = load_prototype(spec, fixed_base=False)
            if aero is not None:
                aero = QuasiSteadyAero(floating, rho=aero.rho, wind=aero.wind, basis=aero.basis)
            return floating, aero
        raise ModelFileError(
            f"the result's q has {width} columns; {model.name} has nq = {model.nq}"
            + (f" (or {7 + model.n_joints} floating)" if spec is not None
               and spec.base == "floating" else "")
        )

    @property
    def start(self) -> float:
        """First logged time [s]."""
        return float(self.t[0])

    @property
    def duration(self) -> float:
        """Logged time span [s]."""
        return float(self.t[-1] - self.t[0])

    def frame_count(self, *, fps=30, speed=1.0, frames=None) -> int:
        """Frames of a replay: ``frames``, else ``round(duration · fps / speed)`` (at least 2)."""
        if frames is not None:
            if isinstance(frames, bool) or not isinstance(frames, (int, np.integer)) or frames < 2:
                raise FlapwingValueError(f"frames must be an integer >= 2, got {frames!r}")
            return int(frames)
        fps, speed = check_fps(fps), check_speed(speed)
        return max(2, int(round(self.duration * fps / speed)))

    def frame_times(self, *, fps=30, speed=1.0, frames=None) -> np.ndarray:
        """Return the simulated times of a replay's frames, first to last logged time [s]."""
        count = self.frame_count(fps=fps, speed=speed, frames=frames)
        return np.linspace(self.t[0], self.t[-1], count)

    def configurations(self, times) -> np.ndarray:
        """``q`` interpolated at ``times`` ``(F, nq)`` (unit base quaternions)."""
        times = np.atleast_1d(np.asarray(times, dtype=float))
        q = _interpolate(self.t, self.q_log, times)
        return np.array([self.model.normalize(row) for row in q])

    def sample(self, times) -> ReplayFrames:
        """Sample configurations, aerodynamic centres, lift and drag vectors at ``times``."""
        times = np.atleast_1d(np.asarray(times, dtype=float))
        q = self.configurations(times)
        n = len(self.sections)
        positions = np.zeros((times.size, n, 3))
        lift = np.zeros((times.size, n, 3))
        drag = np.zeros((times.size, n, 3))
        if self._aero is not None:
            series = self.result.series
            v = _interpolate(self.t, np.asarray(series["v"], float), times)
            lift_mag = _interpolate(self.t, np.asarray(series["lift"], float), times)
            drag_mag = _interpolate(self.t, np.asarray(series["drag"], float), times)
            for k, time in enumerate(times):
                positions[k], lift[k], drag[k] = section_vectors(
                    self._aero, self._drawn, q[k], v[k], float(time), lift_mag[k], drag_mag[k])
        return ReplayFrames(times, q, positions, lift, drag)

    def body_path(self, times) -> np.ndarray:
        """Base positions ``(K, 3)`` [m] at ``times`` (floating base), else an empty array."""
        if not self.model.floating:
            return np.zeros((0, 3))
        return self.configurations(times)[:, :3]

    def tip_traces(self, max_points: int = MAX_TRACE_POINTS):
        """Each chain's wing-tip path over the whole result.

        Returns
        -------
        times : (K,)
            Simulated times of the points [s], ``K <= max_points``.
        traces : dict
            Chain name → ``(K, 3)`` tip positions in world axes [m].
        """
        count = min(self.t.size, max(2, int(max_points)))
        times = np.linspace(self.t[0], self.t[-1], count)
        traces = {chain: np.empty((count, 3)) for chain in self.scene.tips}
        for k, q in enumerate(self.configurations(times)):
            for chain, position in self.scene.tip_positions(q).items():
                traces[chain][k] = position
        return times, traces
