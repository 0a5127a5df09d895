"""Cost of watching a run live, and how closely a paced run keeps to the wall clock.

Prints figures, asserts nothing. For e3 (Daedalus, 3 sections drawn) and e8 (Icarus in free
flight, the view following the body):

- streaming overhead: wall time of ``sim.run()`` against ``sim.run(observer=viewer,
  speed=1000)`` (what ``flapwing run --live --speed 1000`` does: frames at 30 per simulated
  second, as fast as the display allows), with a websocket client connected as a browser
  would be; the overhead per frame and the slowdown factor;
- pacing: at ``speed`` 1 and 0.5, the wall time of the last frame (from the first) against
  simulated time / speed, and the run's whole wall time.

Usage: python benchmarks/bench_live.py [--duration S] [--only e3 e8] [--backend compiled]
"""

from __future__ import annotations

import argparse
import asyncio
import re
import sys
import threading
import time

from flapwing_pin.experiment.build import build_simulation, load_experiment
from flapwing_pin.viewer import Viewer


def _sim(name, duration, backend):
    return build_simulation(load_experiment(name, [f"simulation.duration={duration}",
                                                   f'simulation.backend="{backend}"']))


def _timed(sim, **kwargs):
    start = time.perf_counter()
    result = sim.run(**kwargs)
    return time.perf_counter() - start, result


def _browser(url: str) -> threading.Thread:
    """A websocket client that reads everything the server sends, as a browser tab does."""
    from tornado.websocket import websocket_connect

    port = int(re.search(r":(\d+)/", url).group(1))
    ready = threading.Event()

    async def read():
        connection = await websocket_connect(f"ws://127.0.0.1:{port}/")
        ready.set()
        while await connection.read_message() is not None:
            pass

    thread = threading.Thread(target=lambda: asyncio.run(read()), daemon=True)
    thread.start()
    ready.wait(10)
    return thread


def bench_overhead(names, duration, backend):
    print(f"== streaming overhead, {backend} backend, {duration:g} s simulated "
          f"(best of 3 plain runs; one live run)")
    print(f"{'exp':<5}{'plain [s]':>11}{'live [s]':>10}{'frames':>8}{'ms/frame':>10}"
          f"{'slowdown':>10}{'live RTF':>10}")
    for name in names:
        sim = _sim(name, duration, backend)
        plain = min(_timed(sim)[0] for _ in range(3))
        with Viewer(sim.model) as viewer:
            _browser(viewer.url)
            viewer.wait_for_browser()
            live, _ = _timed(sim, observer=viewer, speed=1000.0)
            frames = viewer.frames_shown
        print(f"{name:<5}{plain:>11.3f}{live:>10.3f}{frames:>8d}"
              f"{1e3 * (live - plain) / frames:>10.2f}{live / plain:>10.1f}"
              f"{duration / live:>10.1f}")


def bench_pacing(duration, backend):
    print(f"\n== pacing: e3, {duration:g} s simulated, {backend} backend; the clock runs from "
          f"the first frame (t = 0), the run's wall time includes building the loop and the "
          f"result")
    print(f"{'speed':>6}{'expected [s]':>14}{'last frame [s]':>16}{'error [ms]':>12}"
          f"{'run wall [s]':>14}")
    sim = _sim("e3", duration, backend)
    sim.run()
    for speed in (1.0, 0.5):
        frames = []
        wall, _ = _timed(sim, observer=frames.append, speed=speed)
        expected = duration / speed
        last = frames[-1].wall_time
        print(f"{speed:>6g}{expected:>14.3f}{last:>16.3f}{1e3 * (last - expected):>12.1f}"
              f"{wall:>14.3f}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=2.0,
                        help="simulated time of each run [s] (default: %(default)s)")
    parser.add_argument("--only", nargs="+", choices=["e3", "e8"], default=["e3", "e8"],
                        help="experiments of the overhead table (default: both)")
    parser.add_argument("--backend", choices=["compiled", "numpy"], default="compiled",
                        help="simulation backend (default: %(default)s)")
    args = parser.parse_args(argv)
    _sim("e3", 0.01, args.backend).run()  # load (or compile) the kernel first
    bench_overhead(args.only, args.duration, args.backend)
    bench_pacing(args.duration, args.backend)
    return 0


if __name__ == "__main__":
    sys.exit(main())
