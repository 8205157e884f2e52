"""Every citation of the method document resolves: docs/METHOD.md exists and has each cited section.

Docstrings, tests, page text and asset notes cite the method as ``docs/METHOD.md §N`` (or ``METHOD.md section N``);
this test fails when a citation names a section the document does not have, or names a document that is not in the
repository (the old ``MODEL.md``, which lived outside it).
"""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
METHOD = ROOT / "docs" / "METHOD.md"
SKIP_DIRS = {".git", "artifacts", "build", "dist", ".venv", "__pycache__", ".pytest_cache", ".hypothesis"}
CITATION = re.compile(r"METHOD\.md(?:'s)?\s*(?:§|section )(\d+)")


def _text_files():
    for path in ROOT.rglob("*"):
        if path.suffix in {".py", ".md", ".csv", ".toml", ".sh"} and not SKIP_DIRS.intersection(path.parts):
            yield path


def _sections() -> set[str]:
    return set(re.findall(r"^## (\d+)\. ", METHOD.read_text(encoding="utf-8"), flags=re.MULTILINE))


def test_method_document_has_numbered_sections():
    sections = _sections()
    # §1-§9 are the method and the thesis's reference data; later sections are added after them.
    assert {str(n) for n in range(1, 10)} <= sections, sorted(sections, key=int)


def test_every_citation_names_an_existing_section():
    sections = _sections()
    bad = []
    for path in _text_files():
        text = path.read_text(encoding="utf-8", errors="replace")
        rel = path.relative_to(ROOT).as_posix()
        for number in CITATION.findall(text):
            if number not in sections:
                bad.append(f"{rel}: §{number}")
        if "MODEL.md" in text and path != Path(__file__).resolve():
            bad.append(f"{rel}: cites MODEL.md, which is not in the repository (use docs/METHOD.md)")
    assert not bad, bad
    assert any(CITATION.search(p.read_text(encoding="utf-8", errors="replace")) for p in _text_files())
