"""Screenshot the viewer with headless Chromium: an exported replay, or a live run.

By default runs experiment e3 for one simulated second and writes docs/figures/viewer_e3.png
from its HTML replay. With --live the run is streamed to a live viewer (as ``flapwing run
--live`` does) and its page is captured when the run ends, legend and time readout included:

    python scripts/viewer_screenshot.py
    python scripts/viewer_screenshot.py --result out/e3 --time 0.5 --out /tmp/e3.png
    python scripts/viewer_screenshot.py --live                    # docs/figures/viewer_live_e3.png
    python scripts/viewer_screenshot.py --live --experiment e8 --duration 0.6

Needs the Debian package ``chromium`` (``apt-get install -y chromium``).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

from flapwing_pin.experiment.build import build_simulation, load_experiment
from flapwing_pin.viewer import ResultReplay, Viewer, export_html
from flapwing_pin.viewer.browser import file_url, screenshot

ROOT = Path(__file__).resolve().parent.parent
FIGURES = ROOT / "docs" / "figures"


def most_deflected_time(replay: ResultReplay) -> float:
    """Return the logged time at which the joints are farthest from their first sample [s]."""
    deflection = np.linalg.norm(replay.q_log - replay.q_log[0], axis=1)
    return float(replay.t[int(np.argmax(deflection))])


def simulation(experiment: str, duration: float):
    """The experiment's closed loop, shortened to ``duration`` simulated seconds."""
    return build_simulation(load_experiment(experiment, [f"simulation.duration={duration}"]))


def live_shot(experiment: str, duration: float, speed: float, png, width: int,
              height: int) -> Path:
    """Stream a run to a live viewer at ``speed``, then capture the page it ends on."""
    sim = simulation(experiment, duration)
    with Viewer(sim.model) as viewer:
        print(f"live viewer: {viewer.url} ({experiment}, {duration:g} s at {speed:g}x)")
        result = sim.run(observer=viewer, speed=speed)
        print(f"streamed {viewer.frames_shown} frames; the run is {result.status}")
        return screenshot(viewer.url, png, width=width, height=height, budget_ms=3000)


def main(argv=None) -> int:
    """Run the script; return the exit code."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--live", action="store_true",
                        help="screenshot a live run instead of an exported replay")
    parser.add_argument("--experiment", default="e3",
                        help="experiment to run (default: %(default)s)")
    parser.add_argument("--result", help="result folder (replay only; default: run "
                                         "--experiment for --duration s)")
    parser.add_argument("--duration", type=float, default=1.0,
                        help="simulated time of the run [s] (default: %(default)s)")
    parser.add_argument("--speed", type=float, default=4.0,
                        help="speed of a live run (default: %(default)s)")
    parser.add_argument("--out", help="PNG file (default: docs/figures/viewer_<exp>.png, or "
                                      "viewer_live_<exp>.png with --live)")
    parser.add_argument("--html", help="also keep the exported HTML here (replay only)")
    parser.add_argument("--time", type=float,
                        help="simulated time shown [s] (replay only; default: the most "
                             "deflected pose)")
    parser.add_argument("--width", type=int, default=800, help="[px] (default: %(default)s)")
    parser.add_argument("--height", type=int, default=600, help="[px] (default: %(default)s)")
    args = parser.parse_args(argv)
    kind = "viewer_live" if args.live else "viewer"
    out = args.out or FIGURES / f"{kind}_{args.experiment}.png"

    if args.live:
        png = live_shot(args.experiment, args.duration, args.speed, out, args.width,
                        args.height)
        print(f"wrote {png} (the live page at the end of the run)")
        return 0
    with tempfile.TemporaryDirectory(prefix="viewer-screenshot-") as tmp:
        if args.result:
            folder = Path(args.result)
        else:
            folder = simulation(args.experiment, args.duration).run().save(Path(tmp) / "run")
        replay = ResultReplay(folder)
        html = Path(args.html) if args.html else Path(tmp) / "replay.html"
        export_html(replay, html)
        when = most_deflected_time(replay) if args.time is None else args.time
        png = screenshot(file_url(html, when), out, width=args.width, height=args.height)
    print(f"wrote {png} (t = {when:.3f} s)")
    if args.html:
        print(f"wrote {html}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
