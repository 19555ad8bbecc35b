"""Command-line entry point ``slung-verify``."""

from __future__ import annotations

import sys

from . import __version__

USAGE = "usage: slung-verify GAINS.yaml [--json OUT] [--junit OUT] [--report DIR] [--quick] [--seed N]"


def main(argv: list[str] | None = None) -> int:
    """Run ``slung-verify``; returns the exit code (0 pass, 1 fail, 2 usage, 3 inconclusive)."""
    args = sys.argv[1:] if argv is None else list(argv)
    if "--version" in args:
        print(f"slung-verify {__version__}")
        return 0
    print(USAGE)
    print("verification is not implemented yet in this version.")
    return 0 if "--help" in args or "-h" in args else 2


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
