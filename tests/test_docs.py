"""Every citation of the method document resolves: docs/METHOD.md exists and has each cited section.

Docstrings, tests, page text and asset notes cite the method as ``docs/METHOD.md §N`` (or ``METHOD.md section N``),
or by a section's heading in quotes (``docs/METHOD.md "Uncertainty"``). This test fails when a citation names a
section the document does not have, or names a document that is not in the repository (the old ``MODEL.md``, which
lived outside it).
"""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
METHOD = ROOT / "docs" / "METHOD.md"
SKIP_DIRS = {".git", "artifacts", "build", "dist", ".venv", "__pycache__", ".pytest_cache", ".hypothesis"}
CITATION = re.compile(r"METHOD\.md(?:'s)?\s*(?:§|section )(\d+)")
#: A heading cited by name: docs/METHOD.md "Heading", `docs/METHOD.md`, "Heading", (docs/METHOD.md, "Heading").
NAMED = re.compile(r"METHOD\.md`?,?\s+\"([^\"\n]+)\"")


def _text_files():
    """The repository's text files, without this test (whose examples are not citations)."""
    for path in ROOT.rglob("*"):
        if path.suffix in {".py", ".md", ".csv", ".toml", ".sh"} and not SKIP_DIRS.intersection(path.parts):
            if path != Path(__file__).resolve():
                yield path


def _sections() -> set[str]:
    return set(re.findall(r"^## (\d+)\. ", METHOD.read_text(encoding="utf-8"), flags=re.MULTILINE))


def _headings() -> set[str]:
    """Every heading's text, without its section number ("1. Drive cycle" -> "Drive cycle")."""
    found = re.findall(r"^#+ (?:\d+\. )?(.+?)\s*$", METHOD.read_text(encoding="utf-8"), flags=re.MULTILINE)
    return set(found)


def test_method_document_has_numbered_sections():
    sections = _sections()
    # §1-§9 are the method and the thesis's reference data; later sections are added after them.
    assert {str(n) for n in range(1, 10)} <= sections, sorted(sections, key=int)


def test_every_citation_names_an_existing_section():
    sections, headings = _sections(), _headings()
    bad = []
    for path in _text_files():
        text = path.read_text(encoding="utf-8", errors="replace")
        rel = path.relative_to(ROOT).as_posix()
        for number in CITATION.findall(text):
            if number not in sections:
                bad.append(f"{rel}: §{number}")
        for name in NAMED.findall(text):
            if name not in headings:
                bad.append(f"{rel}: no heading {name!r}")
        if "MODEL.md" in text:
            bad.append(f"{rel}: cites MODEL.md, which is not in the repository (use docs/METHOD.md)")
    assert not bad, bad
    assert any(CITATION.search(p.read_text(encoding="utf-8", errors="replace")) for p in _text_files())


#: The README is what a newcomer reads first, in about five minutes; measurement logs live in docs/BENCHMARKS.md.
README_MAX_LINES = 180


def test_the_readme_is_short_and_every_file_it_links_is_in_the_repository():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert len(readme.splitlines()) <= README_MAX_LINES, f"README.md has {len(readme.splitlines())} lines"
    targets = re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", readme)
    local = [t for t in targets if not re.match(r"[a-z]+:", t)]
    assert local, "the README links the docs it relies on"
    missing = [t for t in local if not (ROOT / t).exists()]
    assert not missing, f"README.md links files that are not in the repository: {missing}"
