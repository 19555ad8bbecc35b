"""The example JSONs are byte-identical to the stored golden files (issue 14's bar).

``tests/golden/<example>.json`` holds what ``slung-verify examples/<example>.yaml --quick --json``
wrote before the results became typed records; a refactor must not change one byte. An
intended change regenerates them with ``python analysis/golden.py`` (and says so in the commit).
The JSON holds no wall-clock time (``timings`` only with ``--timings``); the runs use the numpy
kernel and the ``versions`` section is emptied (:func:`golden.mask_versions`), so the files do
not depend on numba being installed or on the package versions CI installs.
"""

from __future__ import annotations

import difflib
import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("golden", ROOT / "analysis" / "golden.py")
golden = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(golden)

# Cheap examples for the default suite (a few seconds each in --quick mode): a pass with its region
# and Monte Carlo, and a fail; the others are slow (tests/test_cli.py checks their quick verdicts).
CHEAP = ("fail-unstable", "hummingbird-certified")
EXAMPLES = golden.examples()


def _params():
    for ex in EXAMPLES:
        marks = () if ex.stem in CHEAP else (pytest.mark.slow,)
        yield pytest.param(ex, id=ex.stem, marks=marks)


def test_every_example_has_a_golden_file():
    missing = [ex.name for ex in EXAMPLES if not golden.golden_path(ex).exists()]
    assert not missing, f"no golden JSON for {missing}: run `python analysis/golden.py`"
    assert all(name in {ex.stem for ex in EXAMPLES} for name in CHEAP)


@pytest.mark.parametrize("example", list(_params()))
def test_example_json_is_byte_identical(example):
    want = golden.golden_path(example).read_bytes()
    got = golden.run_json(example)
    if got != want:
        diff = "".join(difflib.unified_diff(want.decode().splitlines(True), got.decode().splitlines(True),
                                            "golden", "now", n=2))
        pytest.fail(f"{example.name}: JSON differs from {golden.golden_path(example).name}:\n{diff[:4000]}")
