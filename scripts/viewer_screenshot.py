"""Export a result's HTML replay and screenshot it with headless Chromium.

By default runs experiment e3 for one simulated second and writes docs/figures/viewer_e3.png:

    python scripts/viewer_screenshot.py
    python scripts/viewer_screenshot.py --result out/e3 --time 0.5 --out /tmp/e3.png

Needs the Debian package ``chromium`` (``apt-get install -y chromium``).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

from flapwing_pin.sim.experiment import build_simulation, load_experiment
from flapwing_pin.viewer import ResultReplay, export_html
from flapwing_pin.viewer.browser import file_url, screenshot

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_OUT = ROOT / "docs" / "figures" / "viewer_e3.png"


def most_deflected_time(replay: ResultReplay) -> float:
    """Return the logged time at which the joints are farthest from their first sample [s]."""
    deflection = np.linalg.norm(replay.q_log - replay.q_log[0], axis=1)
    return float(replay.t[int(np.argmax(deflection))])


def run_e3(folder: Path, duration: float) -> Path:
    """Run experiment e3 for ``duration`` simulated seconds and save it in ``folder``."""
    sim = build_simulation(load_experiment("e3", [f"simulation.duration={duration}"]))
    return sim.run().save(folder)


def main(argv=None) -> int:
    """Run the script; return the exit code."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--result", help="result folder (default: run e3 for --duration s)")
    parser.add_argument("--duration", type=float, default=1.0,
                        help="simulated time of the e3 run [s] (default: %(default)s)")
    parser.add_argument("--out", default=str(DEFAULT_OUT), help="PNG file (default: %(default)s)")
    parser.add_argument("--html", help="also keep the exported HTML here")
    parser.add_argument("--time", type=float,
                        help="simulated time shown [s] (default: the most deflected pose)")
    parser.add_argument("--width", type=int, default=800, help="[px] (default: %(default)s)")
    parser.add_argument("--height", type=int, default=600, help="[px] (default: %(default)s)")
    args = parser.parse_args(argv)

    with tempfile.TemporaryDirectory(prefix="viewer-screenshot-") as tmp:
        folder = Path(args.result) if args.result else run_e3(Path(tmp) / "e3", args.duration)
        replay = ResultReplay(folder)
        html = Path(args.html) if args.html else Path(tmp) / "replay.html"
        export_html(replay, html)
        when = most_deflected_time(replay) if args.time is None else args.time
        png = screenshot(file_url(html, when), args.out, width=args.width, height=args.height)
    print(f"wrote {png} (t = {when:.3f} s)")
    if args.html:
        print(f"wrote {html}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
