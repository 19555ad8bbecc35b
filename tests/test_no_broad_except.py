"""The library catches what it means: no bare ``except:`` and no ``except Exception`` in slung_ctrl/.

An AST scan of every module. The only exception is the process boundary of the two command-line
entry points (``slung_ctrl/cli.py``, ``slung_ctrl/synth/cli.py``), whose contract turns any
internal error into one line on stderr and exit code 3; each of those handlers says so with a
``# noqa: BLE001`` comment. ``except BaseException`` that re-raises (clean-up of temporary files)
is allowed everywhere.
"""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "slung_ctrl"
# process boundaries: an internal error -> exit 3 (cli); a failing task -> ShardError, so the
# Monte-Carlo row is inconclusive, never a pass (parallel)
BOUNDARY = {"cli.py", "synth/cli.py", "parallel.py"}
BROAD = {"Exception", "BaseException"}


def _names(node: ast.expr | None) -> set[str]:
    if node is None:
        return {"<bare>"}
    if isinstance(node, ast.Tuple):
        return set().union(*(_names(e) for e in node.elts))
    if isinstance(node, ast.Name):
        return {node.id}
    if isinstance(node, ast.Attribute):
        return {node.attr}
    return set()


def _reraises(handler: ast.ExceptHandler) -> bool:
    return any(isinstance(n, ast.Raise) and n.exc is None for n in ast.walk(handler))


def broad_handlers(path: Path) -> list[tuple[int, str]]:
    """(line, caught names) of every handler of ``path`` that catches everything or ``Exception``
    without re-raising."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ExceptHandler):
            names = _names(node.type)
            if "<bare>" in names or (names & BROAD and not _reraises(node)):
                out.append((node.lineno, ", ".join(sorted(names))))
    return out


def test_no_broad_except_in_the_library():
    bad = []
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE).as_posix()
        lines = path.read_text(encoding="utf-8").splitlines()
        for line, names in broad_handlers(path):
            if rel in BOUNDARY and "noqa: BLE001" in lines[line - 1] and "<bare>" not in names:
                continue
            bad.append(f"slung_ctrl/{rel}:{line}: except {names}")
    assert not bad, "broad exception handlers (catch the exception you mean):\n" + "\n".join(bad)


def test_the_scan_finds_broad_handlers(tmp_path):
    """The scan is able to fail: it flags a bare except and an except Exception, not a re-raise."""
    src = tmp_path / "m.py"
    src.write_text("try:\n    pass\nexcept:\n    pass\n"
                   "try:\n    pass\nexcept (ValueError, Exception):\n    pass\n"
                   "try:\n    pass\nexcept BaseException:\n    raise\n"
                   "try:\n    pass\nexcept ValueError:\n    pass\n")
    assert [line for line, _ in broad_handlers(src)] == [3, 7]
