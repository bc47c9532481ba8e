"""Every pointer a reader follows resolves: ``docs/<name>.md §n`` to a numbered heading of that page,
"section n" in a notebook to one of its own numbered headings, and every repository path in backticks to
a file or folder that is there (or that the kit makes at run time, under a folder named below).

The texts read are what a person reads: README.md, docs/*.md, pretrained/README.md, the markdown cells of
every notebook (course and solutions), and heartkit's docstrings and comments.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: a backticked path is a pointer into the repository when it starts at one of these top-level folders (other
#: paths name the on-disk layout the kit writes, ``phase_00/``, ``OUT/mesh-complete/``, or a user's files)
REPO_ROOTS = {"docs", "templates", "notebooks", "scripts", "benchmarks", "tests", "pretrained", "results",
              "data_synthetic", "heartkit", ".ci"}

SECTION = re.compile(r"(docs/[\w\-]+\.md|(?<![\w/])[\w\-]+\.md)\s*§\s*(\d+(?:\.\d+)*)")
NB_SECTION = re.compile(r"\bsection (\d+) (?:below|above)", re.I)
BACKTICK = re.compile(r"`([^`\s]+)`")
EXTENSIONS = (".py", ".md", ".ipynb", ".vtp", ".vtu", ".npz", ".json", ".yaml", ".yml", ".pt", ".png", ".csv",
              ".nii.gz", ".txt", ".toml", ".cfg", ".sh")


def _texts():
    """(label, text, folder) of every text a reader meets."""
    for p in [ROOT / "README.md", ROOT / "pretrained" / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        yield str(p.relative_to(ROOT)), p.read_text(), p.parent
    for p in sorted((ROOT / "notebooks").rglob("*.ipynb")):
        nb = json.loads(p.read_text())
        md = "\n\n".join("".join(c["source"]) for c in nb["cells"] if c["cell_type"] == "markdown")
        yield str(p.relative_to(ROOT)), md, ROOT / "notebooks"
    for p in sorted((ROOT / "heartkit").rglob("*.py")):
        yield str(p.relative_to(ROOT)), p.read_text(), p.parent


def _headings(path: Path) -> set[str]:
    """The section numbers of ``path``'s headings (``## 8.4 Segment, then fit`` -> ``"8.4"``)."""
    out = set()
    for line in path.read_text().splitlines():
        m = re.match(r"#+\s+(\d+(?:\.\d+)*)[.\s]", line + " ")
        if m:
            out.add(m.group(1))
    return out


def _looks_like_path(s: str) -> bool:
    s = s.rstrip(".,:;)")
    if "/" not in s or any(ch in s for ch in "<>{}*[]|=()'\"$") or s.startswith(("http", "-", "@")):
        return False
    if s.startswith("heartkit.") or "::" in s:
        return False
    return s.endswith("/") or s.endswith(EXTENSIONS)


TEXTS = list(_texts())


def test_section_references_resolve():
    bad = []
    cache: dict[Path, set[str]] = {}
    for label, text, _ in TEXTS:
        for m in SECTION.finditer(text):
            name, num = m.group(1), m.group(2).rstrip(".")
            doc = ROOT / name if name.startswith("docs/") else ROOT / "docs" / name
            if not doc.exists():
                bad.append(f"{label}: {m.group(0)!r} names a page that is not there")
                continue
            heads = cache.setdefault(doc, _headings(doc))
            if num not in heads:
                bad.append(f"{label}: {m.group(0)!r}: {doc.name} has no section {num}")
    assert not bad, "\n".join(bad)


def test_notebook_section_pointers_resolve():
    bad = []
    for label, text, _ in TEXTS:
        if not label.endswith(".ipynb"):
            continue
        heads = set(re.findall(r"^#+\s+(\d+)\s*[·.]", text, re.M))
        for m in NB_SECTION.finditer(text):
            if m.group(1) not in heads:
                bad.append(f"{label}: {m.group(0)!r}, but its numbered sections are {sorted(heads, key=int)}")
    assert not bad, "\n".join(bad)


def test_backticked_paths_exist():
    """Every backticked path that starts at a top-level folder of the repository is there."""
    bad = []
    for label, text, folder in TEXTS:
        for m in BACKTICK.finditer(text):
            s = m.group(1).rstrip(".,:;")
            if not _looks_like_path(s):
                continue
            if s.split("/")[0] not in REPO_ROOTS:
                continue
            if (ROOT / s).exists():
                continue
            bad.append(f"{label}: `{s}` is not in the repository")
    assert not bad, "\n".join(sorted(set(bad)))


@pytest.mark.parametrize("text, ok", [("docs/method.md §8.4", True), ("docs/method.md §99.1", False)])
def test_the_checker_sees_a_bad_section(text, ok):
    heads = _headings(ROOT / "docs" / "method.md")
    m = SECTION.search(text)
    assert (m.group(2) in heads) is ok
