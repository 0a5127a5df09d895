"""Write URDFs from prototype data files: the packaged ones (urdf/*.urdf) or your own.

Usage: python scripts/build_urdf.py [--out DIR] [NAME_OR_PATH ...]

A packaged prototype's name writes ``<DIR>/<name>.urdf`` (default DIR: the package's urdf/
folder). The path of your own data file (``my_wing.toml``) writes ``<DIR>/my_wing.urdf``, or
with no --out the URDF beside the data file.
"""

import argparse
import sys
from pathlib import Path

from flapwing_pin.spec import PROTOTYPE_NAMES, load_spec
from flapwing_pin.urdfgen import URDF_DIR, write_urdf


def target(name: str, out: str | None) -> Path:
    """Where the URDF of ``name`` (a packaged name or a data file's path) goes."""
    if name in PROTOTYPE_NAMES:
        return Path(out or URDF_DIR) / f"{name}.urdf"
    path = Path(name)
    return (Path(out) / f"{path.stem}.urdf") if out else path.with_suffix(".urdf")


def main(argv=None) -> int:
    """Parse the arguments and write the URDFs."""
    parser = argparse.ArgumentParser(
        description=__doc__.splitlines()[0],
        epilog="NAME_OR_PATH: a packaged prototype's name or the path of a .toml data file")
    parser.add_argument("names", nargs="*", default=list(PROTOTYPE_NAMES),
                        metavar="NAME_OR_PATH",
                        help=f"prototypes to build (default: all of {', '.join(PROTOTYPE_NAMES)})")
    parser.add_argument("-o", "--out", default=None,
                        help=f"output folder (default: {URDF_DIR} for a packaged prototype, "
                             "beside the data file for a path)")
    args = parser.parse_args(argv)
    for name in args.names:
        path = write_urdf(load_spec(name), target(name, args.out))
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
