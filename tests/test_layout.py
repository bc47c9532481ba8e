"""The package reads one way: every import (inside functions too) points up the dependency order of docs/DESIGN.md."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "heartkit"

#: docs/DESIGN.md "Layout": each name may import only names earlier in this list
ORDER = ["errors", "_log", "labels", "frames", "io", "geometry", "viz", "phantom", "template", "space", "nn", "data",
         "losses", "metrics", "training", "roi", "prediction", "cfd", "demo", "study", "cli"]
#: the package root re-exports a few leaves and the space
ROOT_OK = {"errors", "_log", "frames", "labels", "space", "__version__"}


def _unit(path: Path) -> str:
    rel = path.relative_to(PKG).with_suffix("")
    return rel.parts[0]


def _imports(path: Path):
    """(line, imported top-level heartkit unit) of every heartkit import in ``path``."""
    tree = ast.parse(path.read_text())
    parts = list(path.relative_to(PKG).with_suffix("").parts)
    pkg_parts = parts[:-1] if path.name != "__init__.py" else parts[:-1]
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg_parts[: len(pkg_parts) - (node.level - 1)] if node.level > 1 else pkg_parts
                mod = base + (node.module.split(".") if node.module else [])
                if not mod:  # "from .. import x": x is a unit
                    for a in node.names:
                        yield node.lineno, a.name
                    continue
            elif (node.module or "").split(".")[0] == "heartkit":
                mod = node.module.split(".")[1:]
                if not mod:
                    for a in node.names:
                        yield node.lineno, a.name
                    continue
            else:
                continue
            yield node.lineno, mod[0]
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("heartkit."):
                    yield node.lineno, a.name.split(".")[1]


def _files():
    return sorted(p for p in PKG.rglob("*.py") if p.parent == PKG and p.name != "__init__.py" or p.parent != PKG)


def test_every_unit_is_placed():
    units = {_unit(p) for p in PKG.rglob("*.py") if p.name != "__init__.py" or p.parent != PKG}
    assert units - {"__main__"} <= set(ORDER), f"add these to ORDER and docs/DESIGN.md: {sorted(units - set(ORDER))}"


@pytest.mark.parametrize("path", _files(), ids=lambda p: str(p.relative_to(PKG)))
def test_imports_point_up_the_order(path):
    me = _unit(path)
    if me == "__main__":
        return
    bad = []
    for line, other in _imports(path):
        if other == me or other not in ORDER:
            continue
        if ORDER.index(other) > ORDER.index(me):
            bad.append(f"{path.relative_to(PKG)}:{line} imports {other} (later than {me})")
    assert not bad, "\n".join(bad)


def test_root_package_reexports_only_leaves_and_the_space():
    got = {u for _, u in _imports(PKG / "__init__.py")}
    assert got <= ROOT_OK, sorted(got - ROOT_OK)


def test_geometry_is_a_leaf():
    for p in (PKG / "geometry").rglob("*.py"):
        got = {u for _, u in _imports(p)} - {"geometry"}
        assert got <= {"errors", "_log", "labels"}, (p.name, sorted(got))
