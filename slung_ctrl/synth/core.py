"""Synthesis driver: search, verify before and after, keep the start if nothing is better.

The search (:mod:`.search`) scores candidates with the cheap linear margins and the region
certificate; the driver then runs the real gate, :func:`slung_ctrl.verify.checks.run`, on the
starting gains and on the best candidate, and compares their smallest normalised margins
(:func:`smallest_margin`). If the candidate is worse than the start (possible in principle:
the search certifies at the required rate, the gate also raises the rate) the start is kept, so
the result is **never worse than the start** by the gate's own numbers. Whether the result
passes is a value (``SynthesisResult.passed``); the file-writing layer turns a result that does
not pass into an "unreachable target" error.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..params import Gains
from .search import FLOORS, Problem, SearchResult, optimise
from .vector import gains_to_vector
from .settings import SynthesisSettings

__all__ = ["SynthesisResult", "synthesise", "report_margins", "smallest_margin", "keep_start", "GATES"]

#: Required checks that are pass/fail gates (no graded margin): a failing gate counts as -1.
GATES = ("stable", "certificate", "inside")


def report_margins(report) -> dict:
    """Normalised margins (> 0 passes) of the required checks of a VerifyReport.

    Relative margins (phase and gain margins, separation, decay rate, region) are the checks'
    own; ``linear.closed_loop.max_real_eig`` is divided by the required decay rate (floor
    0.01 1/s) to make it dimensionless; pass/fail gates (``*.stable``, ``roa.certificate``,
    ``mc.inside``) count only when they do not pass, as -1. A required check that is not
    decided (inconclusive, or a NaN margin) counts as -1.

    Parameters
    ----------
    report : VerifyReport
        A gate report.

    Returns
    -------
    dict of str to float
        Check id -> normalised margin.
    """
    req = report.settings.requirements if report.settings is not None else {}
    rate = max(float(req.get("decay_rate", 0.05)), FLOORS["rate"])
    out = {}
    for c in report.checks:
        if not c.required:
            continue
        leaf = c.id.rsplit(".", 1)[-1]
        if c.status not in ("pass", "fail"):
            out[c.id] = -1.0
        elif leaf in GATES:
            if c.status != "pass":
                out[c.id] = -1.0
        elif leaf == "max_real_eig":
            out[c.id] = -float(c.value) / rate if np.isfinite(c.value) else -1.0
        else:
            m = float(c.margin)
            out[c.id] = m if not math.isnan(m) else -1.0
    return out


def smallest_margin(report) -> tuple[float, str]:
    """(smallest normalised margin, its check id) of a VerifyReport (see :func:`report_margins`).

    Parameters
    ----------
    report : VerifyReport
        A gate report.

    Returns
    -------
    margin : float
        The smallest normalised margin (inf when no required check has one).
    binding : str
        Its check id ('' when none).
    """
    m = report_margins(report)
    if not m:
        return math.inf, ""
    k = min(m, key=lambda i: m[i])
    return m[k], k


def keep_start(before, after) -> bool:
    """Whether a candidate's report ``after`` is worse than the start's ``before`` (smallest
    normalised margin), so that the start must be kept.

    Parameters
    ----------
    before : VerifyReport
        The gate's report of the starting gains.
    after : VerifyReport
        The gate's report of the candidate.

    Returns
    -------
    bool
        True when the candidate's smallest margin is below the start's.
    """
    return smallest_margin(after)[0] < smallest_margin(before)[0]


@dataclass(frozen=True, slots=True)
class SynthesisResult:
    """What :func:`synthesise` found and how it verified.

    Attributes
    ----------
    config : VerifyConfig
        The input (starting gains).
    gains : Gains
        The synthesised gains (the start's when nothing better was found).
    settings : SynthesisSettings
    search : SearchResult
    before, after : VerifyReport or None
        The gate's reports of the start and of ``gains`` (None without verification).
    kept_start : bool
        The best candidate verified worse than the start, so the start was kept.
    constants : dict
        Proof constants of Props. 1-3 for ``gains`` (from the ``after`` report).
    quick : bool
        Verification (and certificate search) in ``--quick`` mode.
    """

    config: object
    gains: Gains
    settings: SynthesisSettings
    search: SearchResult
    before: object = None
    after: object = None
    kept_start: bool = False
    constants: dict = dataclasses.field(default_factory=dict)
    quick: bool = False

    @property
    def passed(self) -> bool:
        """The synthesised gains pass the gate (needs verification)."""
        return self.after is not None and self.after.verdict == "pass"

    @property
    def unreachable(self) -> bool:
        """No gain set found within the bounds and budget passes: the search's best fails a gate
        check or a synthesis constraint (then the gate is not run), or the gate fails it."""
        return self.search.best.score < 0.0 or (self.after is not None and self.after.verdict != "pass")

    @property
    def margin_before(self) -> tuple[float, str]:
        """(smallest normalised margin, binding id) of the start: from the ``before`` report, else the search's score.
        """
        return smallest_margin(self.before) if self.before is not None else (self.search.start.score,
                                                                              self.search.start.binding)

    @property
    def margin_after(self) -> tuple[float, str]:
        """(smallest normalised margin, binding id) of ``gains``: from the ``after`` report, else the search's score.
        """
        return smallest_margin(self.after) if self.after is not None else (self.search.best.score,
                                                                            self.search.best.binding)

    @property
    def tuned_config(self):
        """The input config with the synthesised gains."""
        return dataclasses.replace(self.config, gains=self.gains)


def synthesise(config, settings: SynthesisSettings, *, quick: bool = False, verify: bool = True,
               progress: Callable[[str, float], None] | None = None, executor=None,
               roa_budget: float | None = None) -> SynthesisResult:
    """Search gains for ``config`` and verify them against the start.

    Parameters
    ----------
    config : VerifyConfig
        Hover reference; its gains are the start.
    settings : SynthesisSettings
    quick : bool
        Certificates and the gate as ``slung-verify --quick``.
    verify : bool
        Run :func:`slung_ctrl.verify.checks.run` on the start and the result (default). Without
        it the result carries the search's own scores only.
    progress : callable, optional
        ``progress(stage, fraction)``.
    executor : slung_ctrl.parallel executor, optional
        Where candidates' certificates (:meth:`.search.Problem.prefetch`) and the gate's
        Monte-Carlo blocks run; the result does not depend on it.
    roa_budget : float, optional
        The shell certificate's budget [s] in the search's shell stage and in the gate's runs
        (default :data:`slung_ctrl.verify.checks.ROA_BUDGET`, as ``slung-verify``'s).

    Returns
    -------
    SynthesisResult
    """
    import warnings

    problem = Problem(config, settings, quick=quick, executor=executor, roa_budget=roa_budget)
    res = optimise(problem, progress=progress)
    gains = res.best.gains
    # A negative search score is a failed gate check (computed as the gate computes it: the same
    # linear analysis, the same certificate at the required rate) or a violated synthesis
    # constraint: the target is unreachable and the gate need not run.
    if not verify or res.best.score < 0.0:
        return SynthesisResult(config, gains, settings, res, quick=quick)
    from ..verify import checks

    def run(cfg, stage):
        if progress:
            progress(stage, 0.0)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            rep = checks.run(cfg, quick=quick, roa_budget=problem.roa_budget,
                             **({} if executor is None else {"executor": executor}))
        if progress:
            progress(stage, 1.0)
        return rep

    before = run(config, "verify: start")
    same = np.array_equal(gains_to_vector(gains, log=False), gains_to_vector(config.gains, log=False))
    after = before if same else run(dataclasses.replace(config, gains=gains), "verify: result")
    kept = keep_start(before, after) and not same and settings.contains(config.gains)
    if kept:
        gains, after = config.gains, before
    consts = dict(after.settings.constants) if after.settings is not None else {}
    return SynthesisResult(config, gains, settings, res, before, after, kept, consts, quick)
