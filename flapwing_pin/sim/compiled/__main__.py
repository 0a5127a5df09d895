"""``python -m flapwing_pin.sim.compiled``: compile the kernel now (the Makefile's install does).

One short run compiles everything: every experiment uses the same kernel, whatever its model,
law or integrator.
"""

import sys
import time

from ..experiment import build_simulation, load_experiment


def main() -> int:
    """Compile (or load) the kernel and report how long it took."""
    start = time.perf_counter()
    result = build_simulation(load_experiment("e3", ["simulation.duration=0.002"])).run()
    print(f"simulation kernel ready ({result.info['backend']['name']}) in "
          f"{time.perf_counter() - start:.1f} s")
    return 0 if result.info["backend"]["name"] == "compiled" else 1


if __name__ == "__main__":
    sys.exit(main())
