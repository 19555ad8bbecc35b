"""Layout bars of issue 14: no private name crosses a module line, and ``trajectory/`` holds only
the minimum-derivative bases and the QP, importing nothing from the hybrid package above it."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[2] / "slung_ctrl"


#: Standard-library names that look private but are documented public API.
PUBLIC_UNDERSCORE = {("os", "_exit")}


def _private(name: str) -> bool:
    return name.startswith("_") and not name.startswith("__")


def private_crossings(path: Path) -> list[str]:
    """Every ``from x import _y`` and every ``x._y`` with ``x`` a name the module imported."""
    tree = ast.parse(path.read_text(), filename=str(path))
    imported: set[str] = set()
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            for alias in node.names:
                if _private(alias.name):
                    found.append(f"{path.name}:{node.lineno}: from {'.' * node.level}{node.module or ''} "
                                 f"import {alias.name}")
                imported.add(alias.asname or alias.name)
        elif isinstance(node, ast.Import):
            for alias in node.names:
                imported.add(alias.asname or alias.name.split(".")[0])
    for node in ast.walk(tree):
        if (isinstance(node, ast.Attribute) and _private(node.attr) and isinstance(node.value, ast.Name)
                and node.value.id in imported and (node.value.id, node.attr) not in PUBLIC_UNDERSCORE):
            found.append(f"{path.name}:{node.lineno}: {node.value.id}.{node.attr}")
    return found


def test_the_scan_finds_a_crossing(tmp_path):
    """The scan itself can fail: both forms are caught, module-local private names are not."""
    src = tmp_path / "m.py"
    src.write_text("from .a import _b, c\nimport numpy as np\nfrom . import d\nx = d._e + np._f + _g._h\n"
                   "def _g():\n    return 1\n")
    assert private_crossings(src) == ["m.py:1: from .a import _b", "m.py:4: d._e", "m.py:4: np._f"]


def test_no_module_imports_a_private_name_of_another():
    found = [hit for path in sorted(PACKAGE.rglob("*.py")) for hit in private_crossings(path)]
    assert found == [], "private names cross module lines:\n" + "\n".join(found)


def test_trajectory_holds_only_bases_and_the_qp():
    modules = {p.name for p in (PACKAGE / "trajectory").glob("*.py")}
    aliases = {"hybrid.py", "hybrid_spatial.py", "hybrid_phases.py", "hybrid_obstacles.py", "hybrid_search.py"}
    assert modules - aliases == {"__init__.py", "_base.py", "polynomial.py", "sinusoidal.py", "qp.py"}
    for name in aliases:   # deprecation aliases only: no code of their own
        tree = ast.parse((PACKAGE / "trajectory" / name).read_text())
        assert not any(isinstance(n, (ast.FunctionDef, ast.ClassDef)) for n in tree.body), name


def test_trajectory_init_has_no_late_or_local_imports():
    """No bottom-of-file imports (``noqa: E402``) and no function-local import dodging a cycle."""
    text = (PACKAGE / "trajectory" / "__init__.py").read_text()
    assert "E402" not in text
    tree = ast.parse(text)
    body_imports = [n for n in tree.body if isinstance(n, (ast.Import, ast.ImportFrom))]
    first_def = next(i for i, n in enumerate(tree.body) if isinstance(n, (ast.FunctionDef, ast.ClassDef, ast.Assign)))
    assert all(tree.body.index(n) < first_def for n in body_imports)
    for fn in (n for n in ast.walk(tree) if isinstance(n, ast.FunctionDef)):
        local = [n for n in ast.walk(fn) if isinstance(n, (ast.Import, ast.ImportFrom))]
        assert local == [], f"function-local import in {fn.name}"


def test_lower_layers_do_not_import_the_hybrid_package():
    """params -> models -> flatness/trajectory -> control -> sim -> hybrid: nothing below imports it
    (the deprecation aliases reach it only on attribute access, through slung_ctrl.deprecation)."""
    for layer in ("models", "flatness", "trajectory", "control", "sim"):
        for path in (PACKAGE / layer).glob("*.py"):
            for node in ast.walk(ast.parse(path.read_text())):
                if isinstance(node, ast.ImportFrom):
                    assert not (node.module or "").startswith(("hybrid", "slung_ctrl.hybrid")), path
                    assert not (node.level == 2 and node.module is None
                                and any(a.name == "hybrid" for a in node.names)), path
