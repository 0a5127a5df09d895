"""``python -m flapwing_pin.experiment.warmup``: compile the kernels now (as the install does).

One short run compiles the closed loop: every experiment uses the same kernel, whatever its
model, law or integrator. One step of Icarus's body along the stroke compiles the flight
kernel (``flapwing trim``, e9's trim).
"""

import sys
import time

from .build import build_simulation, load_experiment


def main() -> int:
    """Compile (or load) the kernel and report how long it took."""
    start = time.perf_counter()
    result = build_simulation(load_experiment("e3", ["simulation.duration=0.002"])).run()
    print(f"simulation kernel ready ({result.info['backend']['name']}) in "
          f"{time.perf_counter() - start:.1f} s")
    if result.info["backend"]["name"] != "compiled":
        return 1
    start = time.perf_counter()
    _flight_step()
    print(f"flight kernel ready in {time.perf_counter() - start:.1f} s")
    return 0


def _flight_step() -> None:
    from ..aero.coefficients import stall_coefficients
    from ..aero.quasi_steady import QuasiSteadyAero
    from ..flight import defaults
    from ..flight.orbit import CompiledBodyDynamics, body_state
    from ..flight.stroke import StrokeParameters
    from ..model import load_prototype

    model = load_prototype("icarus", fixed_base=False)
    dyn = CompiledBodyDynamics(model, QuasiSteadyAero(model, wind=(-defaults.AIRSPEED, 0.0, 0.0)),
                               stall_coefficients())
    law = dyn.law(defaults.FREQUENCY, StrokeParameters())
    dyn.rate(0.0, body_state(), law)
    dyn.flow(body_state(), 0.0, 1e-3, law, 1)


if __name__ == "__main__":
    sys.exit(main())
