"""Regenerate the golden JSON outputs of the examples: ``tests/golden/<example>.json``.

Each golden file is the exact bytes ``slung-verify examples/<example>.yaml --quick --json OUT``
writes, run from the repository root (so ``source`` reads ``examples/<example>.yaml``).
``tests/test_golden_json.py`` re-runs the same command and compares byte for byte, so a
refactor that changes any number or key of the JSON fails there.

The JSON carries no wall-clock time: ``timings`` enters it only with ``--timings``, which is
not given here. The runs use the numpy kernel (``SLUNG_CTRL_KERNEL=numpy``: every install has
it), and the ``versions`` section (the installed packages) is emptied before the comparison.

Run it only when a change of the JSON is intended, and say so in the commit::

    python analysis/golden.py                 # every example
    python analysis/golden.py hummingbird     # the examples whose name contains a word
    python analysis/golden.py --check         # compare only; exit 1 on a difference
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
GOLDEN = ROOT / "tests" / "golden"


def examples(words: list[str] | None = None) -> list[Path]:
    """The example gain files, sorted by name; with ``words``, those whose stem contains one."""
    paths = sorted(EXAMPLES.glob("*.yaml"))
    if words:
        paths = [p for p in paths if any(w in p.stem for w in words)]
    return paths


def golden_path(example: Path) -> Path:
    """Where the golden JSON of ``example`` is stored."""
    return GOLDEN / f"{example.stem}.json"


def run_json(example: Path, *, quick: bool = True) -> bytes:
    """The JSON bytes ``slung-verify <example> [--quick] --json OUT`` writes, run from the repository root.

    Parameters
    ----------
    example : Path
        A gain file under ``examples/``.
    quick : bool
        Pass ``--quick`` (the golden files are quick-mode runs).

    Returns
    -------
    bytes
        The content of the JSON file, whatever the verdict (the exit code is not checked here).
    """
    from slung_ctrl.cli import main
    from slung_ctrl.sim.batch import KERNEL_ENV

    rel = example.resolve().relative_to(ROOT).as_posix()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out.json"
        argv = [rel, "--json", str(out), "--no-progress"] + (["--quick"] if quick else [])
        cwd, kernel = os.getcwd(), os.environ.get(KERNEL_ENV)
        os.chdir(ROOT)
        # the numpy kernel, which every install has (the JSON names the kernel that ran)
        os.environ[KERNEL_ENV] = "numpy"
        try:
            with contextlib.redirect_stdout(io.StringIO()):    # the terminal table is not compared
                main(argv)
        finally:
            os.chdir(cwd)
            if kernel is None:
                os.environ.pop(KERNEL_ENV, None)
            else:
                os.environ[KERNEL_ENV] = kernel
        return mask_versions(out.read_bytes())


def mask_versions(data: bytes) -> bytes:
    """The JSON with its ``versions`` section (the installed packages) replaced by ``{}``: the
    golden files guard the code's numbers and keys, not the environment's package versions (CI
    installs the newest)."""
    doc = json.loads(data)
    if "versions" in doc:
        doc["versions"] = {}
    return (json.dumps(doc, indent=2, allow_nan=True) + "\n").encode()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("words", nargs="*", help="only the examples whose name contains one of these")
    ap.add_argument("--check", action="store_true", help="compare with the stored files instead of writing them")
    args = ap.parse_args(argv)
    bad = 0
    for ex in examples(args.words):
        data = run_json(ex)
        path = golden_path(ex)
        if args.check:
            same = path.exists() and path.read_bytes() == data
            bad += not same
            print(f"{ex.name}: {'same' if same else 'DIFFERS'}")
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(data)
            print(f"{ex.name}: wrote {path.relative_to(ROOT)} ({len(data)} bytes)")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
