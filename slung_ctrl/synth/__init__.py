"""Gain synthesis scored by the verification gate (``slung-verify synth``).

Layers: :mod:`.settings` (the ``synthesis:`` section, strictly), :mod:`.search` (the
derivative-free search over log-gains, and why), :mod:`.core` (verify before and after, never
worse than the start), :mod:`.tuned` (the tuned file, atomically), :mod:`.cli` (the command),
:mod:`.tracking` (Fig. 7 chirp metrics and a tracking-oriented second objective).
Imports are lazy: ``import slung_ctrl.synth`` does not load cvxpy or python-control.
"""

from __future__ import annotations

from .core import SynthesisResult, report_margins, smallest_margin, synthesise
from .search import Evaluation, Problem, SearchResult, optimise
from .settings import SynthesisSettings, TrackingSpec, default_bounds, load, loads
from .tuned import render_tuned, write_tuned
from .vector import GAIN_NAMES

__all__ = ["GAIN_NAMES", "Evaluation", "Problem", "SearchResult", "SynthesisResult", "SynthesisSettings",
           "TrackingSpec", "default_bounds", "load", "loads", "optimise", "render_tuned", "report_margins",
           "smallest_margin", "synthesise", "write_tuned"]
