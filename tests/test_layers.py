"""The import graph of src/ablate: every module in a package on a floor, no package importing one
above it or beside it, and no two packages importing each other (README: Layout)."""

from __future__ import annotations

import ast
import shutil
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "ablate"

# A package imports only packages on lower floors (and itself).
FLOORS = {
    "core": 0,
    "runs": 1, "geometry": 1,
    "model": 2, "data": 2,
    "pipeline": 3, "report": 3,
    "cli": 4,
}
ENTRY_POINTS = {"__init__.py", "__main__.py"}  # the only modules outside the packages


def _module(root: Path, path: Path) -> list[str]:
    parts = list(path.relative_to(root.parent).with_suffix("").parts)
    return parts[:-1] if parts[-1] == "__init__" else parts


def _imports(root: Path, path: Path) -> set[str]:
    """The ablate modules or packages that ``path`` imports, anywhere in it (functions included)."""
    module, found = _module(root, path), set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.ImportFrom):
            base = module if path.name == "__init__.py" else module[:-1]
            name = ".".join([*base[: len(base) - node.level + 1], *([node.module] if node.module else [])]) \
                if node.level else node.module or ""
            found |= {name, *(f"{name}.{alias.name}" for alias in node.names)}
        elif isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names}
        elif isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(node.func, "id", "")) == "import_module":
            if node.args and isinstance(node.args[0], ast.Constant):  # importlib.import_module("ablate.x")
                found.add(node.args[0].value)
    return {name for name in found if name.split(".")[0] == "ablate"}


def _package(name: str) -> str | None:
    parts = name.split(".")
    return parts[1] if len(parts) > 1 and parts[1] in FLOORS else None


def package_ties(root: Path = PACKAGE) -> dict[tuple[str, str], set[str]]:
    """(importing package, imported package) -> the importing files, for every import between two packages."""
    ties: dict[tuple[str, str], set[str]] = {}
    for path in sorted(root.rglob("*.py")):
        source = _package(".".join(_module(root, path)))
        for target in {_package(name) for name in _imports(root, path)} - {None, source}:
            ties.setdefault((source, target), set()).add(str(path.relative_to(root)))
    return ties


def wrong_ties(root: Path = PACKAGE) -> list[str]:
    ties = package_ties(root)
    upward = [f"{source} (floor {FLOORS[source]}) imports {target} (floor {FLOORS[target]}): {', '.join(sorted(files))}"
              for (source, target), files in sorted(ties.items(), key=str)
              if source is not None and FLOORS[target] >= FLOORS[source]]
    both = [f"{a} and {b} import each other" for a, b in sorted(ties, key=str) if a is not None and (b, a) in ties and a < b]
    return upward + both


def test_every_module_is_in_a_package_on_a_floor():
    strays = sorted(p.name for p in PACKAGE.glob("*.py") if p.name not in ENTRY_POINTS)
    unplaced = sorted(p.name for p in PACKAGE.iterdir() if (p / "__init__.py").exists() and p.name not in FLOORS)
    assert strays == [] and unplaced == []


def test_no_package_imports_one_above_or_beside_it_and_no_two_import_each_other():
    assert wrong_ties() == []


def test_the_walk_finds_a_planted_upward_import_and_a_two_way_tie(tmp_path):
    # The checker on a copy with two planted faults: a check of the graph that could not fail would pass anyway.
    copy = tmp_path / "ablate"
    shutil.copytree(PACKAGE, copy, ignore=shutil.ignore_patterns("conf", "shipped", "__pycache__"))
    with (copy / "core" / "statistics.py").open("a") as f:
        f.write("\n\ndef _planted():\n    from ablate.report.tables import significance\n")
    with (copy / "report" / "claims.py").open("a") as f:
        f.write("\n\ndef _planted():\n    from ..pipeline import scoring\n")
    assert wrong_ties(copy) == [
        "core (floor 0) imports report (floor 3): core/statistics.py",
        "report (floor 3) imports pipeline (floor 3): report/claims.py",
        "core and report import each other",  # report stands on core
    ]
    with (copy / "pipeline" / "scoring.py").open("a") as f:
        f.write("\n\nimport ablate.report.claims\n")
    assert "pipeline and report import each other" in wrong_ties(copy)
