"""Regenerate the packaged URDFs (urdf/*.urdf) from the prototype data files.

Usage: python scripts/build_urdf.py [--out DIR] [NAME ...]
"""

import argparse
import sys

from flapwing_pin.spec import PROTOTYPE_NAMES
from flapwing_pin.urdfgen import URDF_DIR, build_all


def main(argv=None) -> int:
    """Parse the arguments and write the URDFs."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", default=list(PROTOTYPE_NAMES),
                        help=f"prototypes to build (default: all of {', '.join(PROTOTYPE_NAMES)})")
    parser.add_argument("--out", default=str(URDF_DIR), help="output folder (default: %(default)s)")
    args = parser.parse_args(argv)
    for path in build_all(args.out, args.names):
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
