"""Rewrite docs/reproduction.md and its figures from full runs of e1-e4 and the ruling variants.

``python scripts/update_reproduction.py`` runs what ``flapwing report`` runs (into ``--out``,
default ``out/report``) and writes the page into ``--docs`` (default: the repository's docs/).
It refuses a git tree with uncommitted changes: the page is stamped with the revision it was
made from, so that revision must be the code that made it.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from flapwing_pin.errors import FlapwingValueError
from flapwing_pin.sim.result import git_revision
from flapwing_pin.studies.report import build_report

ROOT = Path(__file__).resolve().parent.parent


def check_clean_tree(repo: Path = ROOT) -> None:
    """Refuse a folder outside a git checkout, or a checkout with uncommitted changes.

    Raises
    ------
    FlapwingValueError
        Naming what is refused and what to do instead.
    """
    revision = git_revision(repo)
    if revision is None:
        raise FlapwingValueError("updating docs/ needs a git checkout (to stamp the page with "
                                 "its revision); none found")
    if revision.endswith("-dirty"):
        raise FlapwingValueError(
            "updating docs/ needs a clean git tree (the page is stamped with the revision it "
            "was made from): commit or stash your changes first (git status lists them)")


def main(argv=None) -> int:
    """Check the tree, run the report, write it into docs/."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "out" / "report",
                        help="folder of the runs (default: out/report)")
    parser.add_argument("--docs", type=Path, default=ROOT / "docs",
                        help="where the page and its figures go (default: docs/)")
    parser.add_argument("--reuse", action="store_true",
                        help="read runs already in --out instead of rerunning them")
    args = parser.parse_args(argv)
    try:
        check_clean_tree()
    except FlapwingValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    return build_report(args.out, target=args.docs, reuse=args.reuse)


if __name__ == "__main__":
    sys.exit(main())
