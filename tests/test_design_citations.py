"""Every citation of the design in the repository points to a section of ``docs/design.md``
(docs/design.md §1-§8), and none to a document outside it."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CITATION = re.compile(r"docs/design\.md §(\d+)")


def _tracked_text_files() -> list[Path]:
    try:
        listed = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True,
                                check=True, timeout=60).stdout.split()
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout: the tracked files are unknown")
    return [ROOT / name for name in listed
            if name.endswith((".py", ".md", ".yaml", ".toml", ".sh", ".js", ".html"))]


def _sections() -> set[int]:
    text = (ROOT / "docs" / "design.md").read_text()
    return {int(number) for number in re.findall(r"^## (\d+)\. ", text, flags=re.MULTILINE)}


def test_the_design_has_its_numbered_sections():
    assert _sections() == set(range(1, 9))


def test_every_citation_points_to_a_section_of_docs_design():
    sections = _sections()
    cited, outside = 0, []
    for path in _tracked_text_files():
        text = path.read_text(errors="replace")
        for number in CITATION.findall(text):
            cited += 1
            assert int(number) in sections, f"{path.relative_to(ROOT)}: §{number}"
        for old in ("DESIGN §", "DESIGN.md", "STYLE.md", "../shared/"):
            if old in text and path.name != Path(__file__).name:
                outside.append(f"{path.relative_to(ROOT)}: {old}")
    assert cited > 100  # the code cites the design throughout
    assert outside == []
