"""The repository explains itself: nothing points at files outside it, rulings cited exist."""

import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# References to the notes the package was first written from, which are not in the repository.
OUTSIDE = re.compile(r"digest ?§|digest's|the digest|digest ruling|thesis-digest|"
                     r"pinocchio-notes|shared/spec|\.\./shared")
CITED = re.compile(r"(?:rulings\.md\)?|[Rr]ulings?) ((?:[RF]\d+(?:[–-][RF]?\d+)?(?:, )?)+)")
LABEL = re.compile(r"\*\*([RF]\d+)\.")


def _tracked_text_files():
    out = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard"],
                         cwd=ROOT, capture_output=True, text=True, check=True).stdout.split()
    for name in out:
        path = ROOT / name
        if path.suffix in {".png", ".urdf", ".npz"} or not path.is_file():
            continue
        if path == Path(__file__).resolve():
            continue
        yield path, path.read_text(encoding="utf-8")


def test_nothing_points_outside_the_repository():
    hits = [f"{path.relative_to(ROOT)}:{n}: {line.strip()}"
            for path, text in _tracked_text_files()
            for n, line in enumerate(text.splitlines(), 1) if OUTSIDE.search(line)]
    assert not hits, "references to files outside the repository:\n" + "\n".join(hits)


def test_every_cited_ruling_exists():
    labels = set(LABEL.findall((ROOT / "docs" / "rulings.md").read_text(encoding="utf-8")))
    assert {"R1", "R9", "R18", "R25", "F1"} <= labels
    missing, cited = [], 0
    for path, text in _tracked_text_files():
        for group in CITED.findall(text):
            cited += 1
            for part in filter(None, re.split(r", ", group)):
                ends = re.findall(r"[RF]?\d+", part)
                kind = ends[0][0]
                numbers = [int(e.lstrip("RF")) for e in ends]
                for k in range(numbers[0], numbers[-1] + 1):
                    if f"{kind}{k}" not in labels:
                        missing.append(f"{path.relative_to(ROOT)}: {kind}{k}")
    assert cited >= 20, f"only {cited} citations found: the pattern no longer matches them"
    assert not missing, missing


def test_the_docs_link_to_pages_that_exist():
    broken = []
    for page in (ROOT / "docs").glob("*.md"):
        for target in re.findall(r"\]\(([^)#:]+\.md)", page.read_text(encoding="utf-8")):
            if not (page.parent / target).is_file():
                broken.append(f"{page.name} -> {target}")
    assert not broken, broken
