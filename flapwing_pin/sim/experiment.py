"""Experiments as data files: ``flapwing_pin/experiments/<name>.toml`` → a :class:`Simulation`.

An experiment file has the tables ``[simulation]``, ``[trajectory]``, ``[aero]``,
``[controller]`` and optionally ``[predicted]`` (the perturbed model of approximate
inversion) and ``[plant]`` (torque limits). Any value can be overridden with
``section.key=value`` strings (TOML syntax for the value), as ``flapwing run --set`` does.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from pathlib import Path

import numpy as np

from .._toml import parse_value, read_toml
from .._validate import check_choice
from ..aero.basis import HatBasis
from ..aero.coefficients import (
    THESIS_OMEGA_DRAG,
    THESIS_OMEGA_LIFT,
    BasisCoefficients,
    CombinedCoefficients,
    OmegaLayout,
    stall_coefficients,
)
from ..aero.quasi_steady import QuasiSteadyAero
from ..aero.wind import wind_from_config
from ..controllers import (
    AdaptiveDissipative,
    AdaptiveInversion,
    ApproximateInversion,
    ComputedTorque,
    FloatingBaseInversion,
)
from ..errors import FlapwingValueError
from ..model import load_prototype
from ..spec import load_spec
from .flight import body_pose, flapping_trajectory
from .plant import Plant
from .simulator import Simulation, SimulationSettings
from .trajectory import SinusoidTrajectory, thesis_flapping

EXPERIMENT_DIR = Path(__file__).resolve().parent.parent / "experiments"
LAWS = ("computed_torque", "approximate_inversion", "adaptive_inversion",
        "adaptive_dissipative")
TRUTHS = ("thesis", "zero", "stall")
SECTION_FRAMES = ("physical", "thesis_literal")
# fixed: a fixed-base prototype; mounted: a floating prototype held in a wind tunnel;
# free_flight: a floating prototype under gravity and aerodynamics.
MODES = ("fixed", "mounted", "free_flight")
# The link-to-B rotation the thesis prints for every Daedalus section (Section 3.3.2), read as
# v_B = R v_link. With the digest's conventions it gives β = ±90° at rest in the wind
# (docs/aero.md); offered only to measure what the ruling changes.
THESIS_LITERAL_B = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])


def list_experiments() -> list[dict]:
    """Name, title and thesis reference of every packaged experiment."""
    out = []
    for path in sorted(EXPERIMENT_DIR.glob("*.toml")):
        cfg = load_experiment(path)
        out.append({"name": cfg["name"], "title": cfg.get("title", ""),
                    "thesis": cfg.get("thesis", ""), "path": str(path)})
    return out


def load_experiment(name_or_path, overrides=()) -> dict:
    """The configuration of an experiment with ``overrides`` applied.

    Raises
    ------
    FlapwingValueError
        Unknown experiment name or malformed override.
    ModelFileError
        A file that cannot be parsed.
    """
    path = Path(name_or_path)
    if not path.is_file():
        path = EXPERIMENT_DIR / f"{name_or_path}.toml"
    if not path.is_file():
        names = sorted(p.stem for p in EXPERIMENT_DIR.glob("*.toml"))
        raise FlapwingValueError(
            f"unknown experiment {str(name_or_path)!r}; expected one of {names} or a .toml path"
        )
    cfg = read_toml(path, "experiment file")
    cfg.setdefault("name", path.stem)
    for item in overrides:
        apply_override(cfg, item)
    return cfg


def apply_override(cfg: dict, item: str) -> None:
    """Set ``cfg[a][b] = value`` from ``"a.b=value"`` (value in TOML syntax, else a string)."""
    if "=" not in item:
        raise FlapwingValueError(f"override {item!r} must look like section.key=value")
    key, raw = item.split("=", 1)
    parts = [p for p in key.strip().split(".") if p]
    if not parts:
        raise FlapwingValueError(f"override {item!r} has an empty key")
    value = parse_value(raw.strip())
    if value is None:
        value = raw.strip()
    node = cfg
    for part in parts[:-1]:
        node = node.setdefault(part, {})
        if not isinstance(node, dict):
            raise FlapwingValueError(f"override {item!r}: {part!r} is not a table")
    node[parts[-1]] = value


def _basis(aero_cfg: dict) -> HatBasis:
    b = aero_cfg.get("basis", {})
    return HatBasis.uniform(float(b.get("start_deg", -22.5)), float(b.get("stop_deg", 22.5)),
                            float(b.get("step_deg", 5.625)), str(b.get("end_policy", "clamp")))


def _truth(aero: QuasiSteadyAero, aero_cfg: dict):
    """The plant's coefficient model and, when it is a hat expansion, its Ω."""
    lift = check_choice(str(aero_cfg.get("lift", "thesis")), TRUTHS, "lift truth")
    drag = check_choice(str(aero_cfg.get("drag", "thesis")), TRUTHS, "drag truth")
    k = aero.basis.size
    if "stall" in (lift, drag):
        stall = stall_coefficients(**aero_cfg.get("stall", {}))
        layout = aero.layout

        def pick(kind):
            if kind == "stall":
                return stall
            return BasisCoefficients(layout, layout.from_blocks(
                THESIS_OMEGA_LIFT if kind == "thesis" else np.zeros(k),
                THESIS_OMEGA_DRAG if kind == "thesis" else np.zeros(k)))

        if lift == drag:
            return stall, None
        return CombinedCoefficients(pick(lift), pick(drag)), None
    node_lift = np.asarray(THESIS_OMEGA_LIFT if lift == "thesis" else np.zeros(k))
    node_drag = np.asarray(THESIS_OMEGA_DRAG if drag == "thesis" else np.zeros(k))
    if node_lift.size != k:
        raise FlapwingValueError(
            f"the thesis's true coefficients have 9 nodes; this basis has {k}: use lift/drag "
            "= 'stall' or the thesis basis"
        )
    layout = aero.layout
    omega = layout.from_blocks(node_lift, node_drag)
    return BasisCoefficients(layout, omega), omega


def uncertainty_factors(spec, cfg: dict):
    """Per-link scale factors of the plant, drawn uniformly in ``[1 − δ, 1 + δ]`` (seeded).

    ``cfg`` holds relative spreads ``mass``, ``length``, ``com``, ``inertia`` and a ``seed``;
    ``None`` when every spread is zero (the plant is the nominal model).
    """
    keys = ("mass", "length", "com", "inertia")
    unknown = set(cfg) - set(keys) - {"seed"}
    if unknown:
        raise FlapwingValueError(f"unknown uncertainty keys {sorted(unknown)}; expected "
                                 f"{list(keys)} and seed")
    spreads = {k: float(cfg.get(k, 0.0)) for k in keys}
    for k, d in spreads.items():
        if not (0.0 <= d < 1.0):
            raise FlapwingValueError(f"uncertainty.{k} must be in [0, 1), got {d}")
    if not any(spreads.values()):
        return None
    rng = np.random.default_rng(int(cfg.get("seed", 0)))
    names = [link.name for link in spec.links]
    return {k: {n: float(rng.uniform(1.0 - d, 1.0 + d)) for n in names}
            for k, d in spreads.items()}


def _estimate_mask(layout: OmegaLayout, kinds) -> np.ndarray:
    mask = np.zeros(layout.size, dtype=bool)
    for kind in kinds:
        kind = check_choice(str(kind), ("D", "L"), "estimated kind")
        for i in range(layout.n_sections):
            mask[layout.block(i, kind)] = True
    return mask


def _trajectory(cfg: dict, model):
    t = cfg.get("trajectory", {})
    kind = str(t.get("kind", "thesis_flapping"))
    omega = float(t["omega"]) if "omega" in t else 2 * math.pi * float(t.get("frequency_hz", 3))
    if kind == "thesis_flapping":
        names = list(model.joint_names)
        flap, lag = (str(t.get("flap_joint", "theta2")), str(t.get("lag_joint", "theta3")))
        for joint in (flap, lag):
            check_choice(joint, names, f"trajectory joint of {model.name}")
        flap, lag = names.index(flap), names.index(lag)
        return thesis_flapping(model.n_joints, math.radians(float(t.get("amplitude_deg", 15.0))),
                               omega, flap, lag)
    if kind == "icarus_flapping":
        return flapping_trajectory(model, math.radians(float(t.get("amplitude_deg", 20.0))),
                                   float(t.get("frequency_hz", 3.8)),
                                   math.radians(float(t.get("twist_deg", 0.0))))
    if kind == "sinusoid":
        return SinusoidTrajectory(np.radians(t["offsets_deg"]), np.radians(t["amplitudes_deg"]),
                                  np.radians(t["phases_deg"]), omega)
    raise FlapwingValueError(f"unknown trajectory kind {kind!r}; expected thesis_flapping or "
                             "sinusoid")


def build_simulation(cfg: dict) -> Simulation:
    """Plant, controller, trajectory and settings of an experiment configuration."""
    cfg = copy.deepcopy(cfg)
    spec = load_spec(cfg.get("prototype", "daedalus"))
    aero_cfg = cfg.get("aero", {})
    if "areas" in aero_cfg:
        spec = spec.with_areas(aero_cfg["areas"])
    frames = check_choice(str(aero_cfg.get("section_frames", "physical")), SECTION_FRAMES,
                          "section frames")
    if frames == "thesis_literal":
        spec = dataclasses.replace(spec, sections=tuple(
            dataclasses.replace(sec, rotation=tuple(map(tuple, THESIS_LITERAL_B.T)))
            for sec in spec.sections))
    mode = check_choice(str(cfg.get("mode", "mounted" if spec.base == "floating" else "fixed")),
                        MODES, "mode")
    if mode in ("free_flight",) and spec.base != "floating":
        raise FlapwingValueError(f"free flight needs a floating prototype, not {spec.name!r}")
    model = load_prototype(spec, fixed_base=mode != "free_flight") if spec.base == "floating" \
        else load_prototype(spec)
    duration = float(cfg.get("simulation", {}).get("duration", 10.0))
    wind = wind_from_config(aero_cfg.get("wind"), duration=duration + 1.0)
    rho = float(aero_cfg.get("rho", 1.2))
    basis = _basis(aero_cfg)
    aero = QuasiSteadyAero(model, rho=rho, wind=wind, basis=basis)
    # The plant may differ from the model the controller knows (parameter uncertainty).
    plant_model, plant_aero = model, aero
    factors = uncertainty_factors(spec, cfg.get("uncertainty", {}))
    if factors is not None:
        plant_spec = spec.scaled(**factors)
        plant_model = (load_prototype(plant_spec, fixed_base=not model.floating)
                       if spec.base == "floating" else load_prototype(plant_spec))
        plant_aero = QuasiSteadyAero(plant_model, rho=rho, wind=wind, basis=basis)
    truth, omega_true = _truth(plant_aero, aero_cfg)
    plant_cfg = cfg.get("plant", {})
    plant = Plant(plant_model, plant_aero, truth, torque_limit=plant_cfg.get("torque_limit"))

    c = cfg.get("controller", {})
    law = check_choice(str(c.get("law", "adaptive_dissipative")), LAWS, "control law")
    omega0 = None
    if law == "computed_torque":
        known = bool(c.get("aero_known", True))
        controller = ComputedTorque(model, c.get("G0", 50.0), c.get("G1", 50.0),
                                    aero if known else None, truth if known else None)
    elif law == "approximate_inversion":
        pred = cfg.get("predicted", {})
        predicted = load_prototype(spec.scaled(mass=pred.get("mass", 1.0),
                                               length=pred.get("length", 1.0),
                                               com=pred.get("com", 1.0),
                                               inertia=pred.get("inertia", 1.0)),
                                   **({"fixed_base": True} if spec.base == "floating" else {}))
        controller = ApproximateInversion(predicted, c.get("G0", 50.0), c.get("G1", 50.0),
                                          k=float(c.get("k", 0.0)), Q=c.get("Q", 1.0),
                                          mode=str(c.get("mode", "soft")),
                                          epsilon=float(c.get("epsilon", 0.05)))
    else:
        mask = _estimate_mask(aero.layout, c.get("estimate", ["D", "L"]))
        if law == "adaptive_inversion":
            cls = FloatingBaseInversion if model.floating else AdaptiveInversion
            controller = cls(model, aero, c.get("G0", 50.0), c.get("G1", 50.0),
                             float(c.get("gamma", 100.0)), estimated=mask)
        else:
            controller = AdaptiveDissipative(model, aero, c.get("Lambda", 1.0), c.get("GD", 1.0),
                                             c.get("GOmega", 50.0),
                                             update=str(c.get("update", "inverse")),
                                             estimated=mask)
        scale = float(c.get("initial_estimate_scale", 0.9))
        base = omega_true if omega_true is not None else aero.layout.from_blocks(
            THESIS_OMEGA_LIFT, THESIS_OMEGA_DRAG)
        omega0 = np.where(mask, scale * base, 0.0)

    s = cfg.get("simulation", {})
    control_dt = s.get("control_dt")
    settings = SimulationSettings(
        duration=float(s.get("duration", 10.0)),
        dt=float(s.get("dt", 1e-3)),
        integrator=str(s.get("integrator", "ros34pw2")),
        control_dt=None if control_dt in (None, 0, 0.0) else float(control_dt),
        log_dt=float(s.get("log_dt", 1e-3)),
        velocity_bound=float(s.get("velocity_bound", 200.0)),
        stop_at_joint_limits=bool(s.get("stop_at_joint_limits", True)),
        backend=str(s.get("backend", "compiled")),
    )
    q0 = np.radians(s["q0_deg"]) if "q0_deg" in s else None
    v0 = None
    if spec.base == "floating":
        joints = model.home()[-model.n_joints:] if q0 is None else q0
        if model.floating:
            body = cfg.get("body", {})
            q0 = np.concatenate([body_pose(math.radians(float(body.get("pitch_deg", 0.0))),
                                           body.get("position", (0.0, 0.0, 0.0))), joints])
            v0 = np.concatenate([np.asarray(body.get("velocity", (0.0,) * 6), dtype=float),
                                 np.zeros(model.n_joints)])
        else:
            q0 = joints
    noise = cfg.get("noise", {})
    sim = Simulation(plant, controller, _trajectory(cfg, model), settings, q0=q0, v0=v0,
                     omega0=omega0, omega_true=omega_true,
                     noise=None if not noise else (float(noise.get("q_std", 0.0)),
                                                   float(noise.get("v_std", 0.0)),
                                                   int(noise.get("seed", 0))))
    sim.experiment = cfg
    return sim
