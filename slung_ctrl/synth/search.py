"""Search the six cascade gains for the largest smallest normalised margin of the verification gate.

What is maximised
-----------------
The score of a gain set is ``min_k w_k m_k`` over normalised margins m_k (> 0 passes, as the
checks of :mod:`slung_ctrl.verify.checks`; w_k the weights of ``synthesis.weights``):

* ``linear.<point>.<tier>.phase_margin`` (PM - PM_req) / PM_req and ``.gain_margin`` likewise,
  for the four loops of :func:`slung_ctrl.verify.linear.analyse` (weights ``phase_margin``,
  ``gain_margin``); an unstable loop has no margins and counts as -1 - max Re(eig)/rate_req;
* ``linear.<point>.separation.<inner>_over_<outer>`` (r - r_req) / r_req (``separation``);
* ``linear.closed_loop.max_real_eig``: -max Re(eig) / decay_rate_req of the 8-state hover
  closed loop (``stability``);
* ``linear.hover.mass_error_offset`` (when ``requirements.mass_error`` is given):
  (max_offset - dm_L g / k_p^x) / max_offset (``stability``);
* ``synth.linear_decay``: (-max Re(eig) - decay_rate_req) / decay_rate_req (``region``): a
  necessary condition of the region certificate (its LDI contains the linearisation), so the
  cheap stage does not drift to loops too slow to certify, and no SDP is spent where it fails;
* ``roa.contains_region``: t - 1, with t the factor by which requirements.region fits in the
  certified set of :func:`slung_ctrl.verify.roa.certify_hover` **at the required decay rate**
  (``region``). The verifier then trades the surplus t > 1 for a higher certified rate (its
  rate bisection), so maximising t at the required rate maximises both. Without a
  certificate the margin is graded in (-2, -1) by the linear score (:func:`region_margins`):
  still below every certified point, but with a slope for the compass search to climb;
* constraints as margins: ``synth.inner_bandwidth`` (cap - bw_1) / cap (``bandwidth``), the
  thrust and moment commanded at the 64 vertices of requirements.region, (limit - peak) / limit
  (``actuator``). Inside the certified set the thrust limits are also proved by the
  certificate (its box assumptions), so the vertex check only guides the cheap stage.

Method (and why)
----------------
The score is a minimum of margins, so it has kinks wherever the binding margin changes, and
the certificate is the outcome of a grid-plus-golden-section box search: no useful gradient.
The margins depend on ratios of gains (loop crossovers, bandwidth ratios), so the search runs
over log-gains, mapped onto the unit cube of the bounds. A derivative-free, two-stage search:

1. **Linear stage** (about 25 ms per evaluation): Nelder-Mead (scipy, bounded) on the score of
   the linear margins and constraints only, from the starting gains and from quasi-random
   starts (scrambled Sobol points, seeded), within ``budget.linear`` evaluations.
2. **Certificate stage** (1-3 s per evaluation): the certified region margin joins the score.
   The best linear point, then the start, then other distinct good linear points are certified
   (each only if its linear score can beat the incumbent), then a compass
   (pattern) search polls the coordinate directions around the incumbent with a halving step.
   Because score = min(linear part, region part) <= linear part, a poll point whose linear
   score does not beat the incumbent is rejected without an SDP: the expensive certificate is
   only computed where it can matter. ``budget.roa`` certificates at most; the polls' linear
   screening uses the last third of ``budget.linear`` (at most 16 per searched gain).
3. **Shell stage** (full mode only; up to the gate's ``--roa-budget``, 180 s, per finalist):
   the LDI certificate is capped at millimetres, so where the region margin binds, the
   ``budget.shell`` distinct certified candidates whose other margins could beat the incumbent
   and that promise most (ranked by their score if the shell reached ``SHELL_REACH`` x the LDI's
   region factor) are scored with the gate's own region evidence: the LDI certificate with the gate's rate
   search, grown by the shell certificate (:func:`slung_ctrl.verify.checks.shell_region`) within
   the gate's budget. Its budget is work, not time, so the gate's final run reaches the same
   level: a finalist that passes here passes there. ``--quick``'s gate has no shell stage, so
   neither has a quick search.

Every candidate is rounded to 4 significant digits before it is evaluated, so the gains that
are written are exactly the gains that were scored. With the same seed, bounds and budget the
search makes the same evaluations in the same order (no threads, no clock): same gains.

The proof constants (c_Q, c1, c2 of Props. 1-3; P, tau, the box and the rate of the region
certificate) are not outer search variables: for fixed gains each is the solution of a convex
problem (an SDP) or a concave 1-D maximisation that the verify layer solves exactly
(:func:`slung_ctrl.verify.conditions.derive_constants`, :func:`slung_ctrl.verify.roa.certify_hover`),
so the search is bilevel: gains outside, constants inside.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Callable, Mapping

import numpy as np

from ..errors import ConfigError
from ..params import Gains, Region, Requirements
from .settings import SynthesisSettings
from .vector import gains_to_vector, round_sig, vector_to_gains

__all__ = ["Evaluation", "SearchResult", "Problem", "linear_margins", "region_margins", "score_of", "optimise",
           "synthesis_roa_settings", "group_of", "GROUP_OF"]

#: Floors of the normalising denominators: a requirement of 0 deg / 0 dB / 0 1/s still normalises.
FLOORS = {"phase_margin": 1.0, "gain_margin": 1.0, "separation": 1.0, "rate": 1e-2}
#: Largest margin that enters the score (an infinite gain margin must not dominate anything).
MARGIN_CAP = 100.0
#: Shortlist size of the certificate stage (distinct linear points, plus the start).
SHORTLIST = 3
#: Two shortlisted points are distinct when they differ by more than this in the unit cube.
DISTINCT = 0.08
#: Shell stage: the finalists are ranked by their score if the shell certificate reached this
#: multiple of the LDI's region factor (measured 5.3x on hummingbird-certified.yaml's gains, 5x on
#: hummingbird-robust.yaml's, 20x on fail-mass-error.yaml's: analysis/bench/bench_roa_shell.py).
SHELL_REACH = 5.0
#: Compass search: first step (fraction of each log-bound range) and the step it stops at.
STEP0, STEP_MIN = 0.125, 1.0 / 256


# ------------------------------------------------------------------------------ margins

GROUP_OF = {"phase_margin": "phase_margin", "gain_margin": "gain_margin", "separation": "separation",
            "max_real_eig": "stability", "stable": "stability", "mass_error_offset": "stability", "contains_region": "region",
            "certificate": "region", "linear_decay": "region", "inner_bandwidth": "bandwidth", "thrust_max": "actuator",
            "thrust_min": "actuator", "moment_max": "actuator"}


def group_of(margin_id: str) -> str:
    """The weight group (``synthesis.weights`` key) of a margin id, '' if none.

    Parameters
    ----------
    margin_id : str
        A margin id, e.g. ``linear.hover.quad_attitude.phase_margin``.

    Returns
    -------
    str
        The group (e.g. ``"separation"``), or ''.
    """
    if ".separation." in margin_id:
        return "separation"
    return GROUP_OF.get(margin_id.rsplit(".", 1)[-1], "")


def _rel(value: float, threshold: float, floor: float) -> float:
    """(value - threshold) / max(|threshold|, floor); NaN stays NaN, +inf stays +inf."""
    return (value - threshold) / max(abs(threshold), floor)


def linear_margins(loop, requirements: Requirements, *, inner_bandwidth_max: float,
                   region: Region | None = None) -> dict:
    """Normalised margins of the linear checks at hover and of the synthesis constraints.

    Parameters
    ----------
    loop : Cascade
        The closed-loop spec (:func:`slung_ctrl.verify.checks.build_closed_loop`, with the
        candidate gains): vehicle, gains, split and the actuator limits thrust_max,
        thrust_min, moment_max [N], [N], [N m] (None: no constraint).
    requirements
        As in :mod:`slung_ctrl.verify.checks`.
    inner_bandwidth_max : float
        Cap on the tier-1 closed-loop bandwidth [rad/s].
    region : Region, optional
        Where the actuator demand is checked (its 64 vertices, angle rates zero; default
        ``requirements.region``).

    Returns
    -------
    dict
        id -> normalised margin (> 0 passes; NaN: not computable, e.g. an unstable loop),
        plus ``"_max_real_eig"`` [1/s] and ``"_inner_bandwidth"`` [rad/s] for reporting.
    """
    from ..verify import linear
    from ..verify.closed_loop import NUMPY_OPS, hover_closed_loop_array, hover_quantities
    from ..verify.roa import region_vertices

    vehicle, gains, split = loop.vehicle, loop.gains, loop.split
    thrust_max, thrust_min, moment_max = loop.thrust_max, loop.thrust_min, loop.moment_max
    req = requirements
    out: dict = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")       # python-control chatter on marginal loops
        rep = linear.analyse(vehicle, gains, split=split, backend="numpy")  # = python-control's to 1e-6
    for label, (_, loops) in rep.points.items():
        for tier, tier_loop in loops.items():
            a = tier_loop.analysis
            pre = f"linear.{label}.{tier}"
            out[f"{pre}.phase_margin"] = _rel(a.pm_deg, req.phase_margin_deg, FLOORS["phase_margin"]) if a.stable else np.nan
            out[f"{pre}.gain_margin"] = _rel(a.gm_db, req.gain_margin_db, FLOORS["gain_margin"]) if a.stable else np.nan
        for pair, r in rep.separation[label].items():
            out[f"linear.{label}.separation.{pair.replace('/', '_over_')}"] = _rel(r, req.tier_separation,
                                                                                   FLOORS["separation"])
    A = linear.hover_state_matrix(vehicle, gains, split)
    max_re = float(np.max(np.linalg.eigvals(A).real)) if np.all(np.isfinite(A)) else np.inf
    out["linear.closed_loop.max_real_eig"] = -max_re / max(req.decay_rate, FLOORS["rate"])
    # necessary for the region certificate: its LDI contains the hover linearisation, so
    # V' <= -2 lambda V needs every eigenvalue left of -lambda (a cheap screen for the SDP)
    out["synth.linear_decay"] = _rel(-max_re, req.decay_rate, FLOORS["rate"])
    out["_max_real_eig"] = max_re
    if req.mass_error is not None:
        from ..verify.checks import mass_error_offset

        off = mass_error_offset(vehicle, gains, req.mass_error.load_fraction)
        out["linear.hover.mass_error_offset"] = (req.mass_error.max_offset - off) / req.mass_error.max_offset
    bw1 = rep.points["hover"][1]["quad_attitude"].analysis.bandwidth
    out["synth.inner_bandwidth"] = _rel(inner_bandwidth_max, bw1, 1e-9) if np.isfinite(bw1) else np.nan
    out["_inner_bandwidth"] = bw1
    if thrust_max is not None or thrust_min is not None or moment_max is not None:
        V = region_vertices(req.region if region is None else region)
        q = hover_quantities([V[:, i] for i in range(8)], vehicle, gains, NUMPY_OPS, split)
        f = np.asarray(q.f, float)
        if thrust_max is not None:
            out["synth.thrust_max"] = (thrust_max - f.max()) / thrust_max
        if thrust_min is not None:
            out["synth.thrust_min"] = (f.min() - thrust_min) / max(thrust_min, 1e-9 * vehicle.hover_thrust) \
                if thrust_min > 0 else f.min() / vehicle.hover_thrust
        if moment_max is not None:
            M = vehicle.planar_inertia * hover_closed_loop_array(V, vehicle, gains, split)[:, 7]
            out["synth.moment_max"] = (moment_max - np.abs(M).max()) / moment_max
    return out


def region_margins(cert, requirements: Requirements, linear_score: float = -math.inf) -> dict:
    """Normalised margins of a region-of-attraction certificate at the required rate.

    A certified set scores ``t - 1 > -1`` (t its region factor). Without a certificate the
    margin is graded, ``-1.5 + 0.49 tanh(linear_score / 4)`` in (-2, -1): below every certified
    point, but ordered by the linear score, so that the compass search has a slope to climb
    out of an uncertifiable basin (a flat -1 would stop it at the first uncertified start).

    Parameters
    ----------
    cert : RoaCertificate or None
        The certificate at the required rate (None: not computed).
    requirements : Requirements
        The gate's requirements.
    linear_score : float
        The candidate's linear score, which grades an uncertified one (default -inf).

    Returns
    -------
    dict of str to float
        ``roa.contains_region`` (and ``roa.certificate`` when not certified); empty for None.
    """
    if cert is None:
        return {}
    if not cert.certified:
        graded = -1.5 + 0.49 * math.tanh(max(min(linear_score, 50.0), -50.0) / 4.0)
        return {"roa.certificate": graded, "roa.contains_region": graded}
    return {"roa.contains_region": float(cert.region_factor) - 1.0}


def score_of(margins: Mapping, weights: Mapping) -> tuple[float, str]:
    """``min_k w_k m_k`` over the margins (ids starting with '_' are reports, not margins).

    A NaN margin (an unstable loop) scores -1 - max(0, max Re(eig)) / rate-floor, so that the
    search is still led out of instability. Returns ``(score, binding id)``.

    Parameters
    ----------
    margins : mapping of str to float
        Margin id -> normalised margin; ids starting with '_' are ignored (``_max_real_eig``
        grades NaN margins).
    weights : mapping of str to float
        Group -> weight w_k (default 1).

    Returns
    -------
    score : float
        The weighted smallest margin (each capped at ``MARGIN_CAP``).
    binding : str
        The id that attains it.
    """
    max_re = margins.get("_max_real_eig", 0.0)
    nan_value = -1.0 - max(0.0, max_re if np.isfinite(max_re) else 1e3) / FLOORS["rate"]
    best, which = math.inf, ""
    for k, m in margins.items():
        if k.startswith("_"):
            continue
        w = weights.get(group_of(k), 1.0)
        v = nan_value if not np.isfinite(m) and not (np.isinf(m) and m > 0) else min(float(m), MARGIN_CAP)
        v = w * v
        if v < best:
            best, which = v, k
    return best, which


# ------------------------------------------------------------------------------ records

@dataclass(frozen=True, slots=True)
class Evaluation:
    """One scored gain set.

    Attributes
    ----------
    gains : Gains
        Rounded to :data:`.vector.SIG_DIGITS` significant digits.
    margins : mapping
        id -> normalised margin (see the module docstring).
    score : float
        ``min_k w_k m_k``; the binding margin is ``binding``.
    binding : str
        Id of the margin that attains ``score``.
    stage : "linear", "roa" or "shell"
        Whether the certificate was computed (``roa``), grown by the shell certificate as the
        gate grows it (``shell``), or only the linear part (``linear``).
    certificate : RoaCertificate, ShellRegion or None
    """

    gains: Gains
    margins: Mapping
    score: float
    binding: str
    stage: str
    certificate: object = None

    @property
    def vector(self) -> np.ndarray:
        """The (6,) gains (not logs), order :data:`GAIN_NAMES`.
        """
        return gains_to_vector(self.gains, log=False)


@dataclass(frozen=True, slots=True)
class SearchResult:
    """Outcome of :func:`optimise`: the best evaluation, the start's, and the work done.

    Attributes
    ----------
    best : Evaluation
        The best evaluation.
    start : Evaluation
        The starting gains'.
    n_linear, n_roa : int
        Linear evaluations and certificate searches spent.
    history : tuple
        (stage, score) of each improvement, in order.
    """

    best: Evaluation
    start: Evaluation
    n_linear: int
    n_roa: int
    history: tuple = field(default_factory=tuple)   # (stage, score) of each improvement, in order


def synthesis_roa_settings(quick: bool) -> dict:
    """Keyword arguments of :func:`slung_ctrl.verify.roa.certify_hover` as the gate uses them
    (:func:`slung_ctrl.verify.checks.roa_settings`), with ``rate_steps=0`` (the region factor at
    the required rate, see the module docstring).

    Parameters
    ----------
    quick : bool
        The ``--quick`` search.

    Returns
    -------
    dict
        Keyword arguments of ``certify_hover``.
    """
    from ..verify import checks

    return {**checks.roa_settings(quick), "rate_steps": 0}


class _Budget(Exception):
    """Raised inside an objective when its evaluation budget is spent (stops the optimiser)."""


class Problem:
    """The synthesis problem of one config: bounds, cached evaluations, budgets.

    Parameters
    ----------
    config : VerifyConfig
        Vehicle, limits, requirements and starting gains (hover reference only).
    settings : SynthesisSettings
    quick : bool
        Use the certificate settings of ``slung-verify --quick`` (the final verification's).
    executor : slung_ctrl.parallel executor, optional
        Where certificates are computed ahead (:meth:`prefetch`; a Dask cluster's workers).
        Without it, or with one worker, nothing is computed ahead. The search is the same
        either way: a certificate computed ahead is only used, and counted against
        ``budget.roa``, when the serial search asks for it.
    roa_budget : float, optional
        The shell stage's budget per finalist [s] (default the gate's,
        :data:`slung_ctrl.verify.checks.ROA_BUDGET`); the final verification must use the same.
    """

    def __init__(self, config, settings: SynthesisSettings, *, quick: bool = False, executor=None,
                 roa_budget: float | None = None):
        if config.reference.kind != "hover":
            raise ConfigError(f"{config.source}: synthesis needs `reference.kind: hover`, got "
                              f"{config.reference.kind!r}: the region-of-attraction certificate covers hover only.")
        for name in ("quad_mass", "load_mass", "cable_length", "gravity"):
            if np.ndim(getattr(config.vehicle, name)) != 0:
                raise ConfigError(f"{config.source}: synthesis needs a scalar `vehicle.{name}`.")
        from ..verify.checks import build_closed_loop

        self.config = config
        self.loop = build_closed_loop(config)   # the spec every candidate is evaluated in (its gains replaced)
        self.settings = settings
        self.quick = quick
        self.roa_kw = synthesis_roa_settings(quick)
        lo, hi = settings.log_bounds
        self.free = settings.free
        self.lo, self.hi = lo, hi
        self._cache: dict = {}
        self.executor = executor
        self._ahead: dict = {}          # gains key -> certificate computed ahead, not yet asked for
        self.linear_budget = settings.budget_linear
        self.n_linear = 0
        self.n_roa = 0
        self.n_shell = 0
        from ..verify.checks import ROA_BUDGET

        self.roa_budget = ROA_BUDGET if roa_budget is None else float(roa_budget)

    # -- coordinates
    def to_unit(self, logk: np.ndarray) -> np.ndarray:
        """Free coordinates of log-gains in the unit cube of the bounds (clipped).

        Parameters
        ----------
        logk : (6,) array
            Log-gains.

        Returns
        -------
        1-D array
            Coordinates in [0, 1] of the free gains.
        """
        f = self.free
        return np.clip((logk[f] - self.lo[f]) / (self.hi[f] - self.lo[f]), 0.0, 1.0)

    def from_unit(self, u: np.ndarray) -> np.ndarray:
        """Rounded gains (not logs) of unit-cube coordinates (fixed gains at their bound).

        Parameters
        ----------
        u : 1-D array
            Unit-cube coordinates of the free gains (clipped to [0, 1]).

        Returns
        -------
        (6,) array
            Gains, rounded to ``SIG_DIGITS`` and inside the bounds.
        """
        logk = self.lo.copy()
        f = self.free
        logk[f] = self.lo[f] + np.clip(u, 0.0, 1.0) * (self.hi[f] - self.lo[f])
        k = round_sig(np.exp(logk))
        lo, hi = np.array(self.settings.bounds).T
        # rounding must not leave the bounds; a fixed gain is its bound exactly
        k = np.where(k < lo, round_sig(lo * (1 + 1e-3)), np.where(k > hi, round_sig(hi * (1 - 1e-3)), k))
        return np.where(f, k, lo)

    # -- evaluations
    def linear(self, k: np.ndarray) -> Evaluation:
        """The linear part of the score of gains ``k`` (not logs), cached; counts against budget.linear.

        Parameters
        ----------
        k : (6,) array
            Gains (not logs).

        Returns
        -------
        Evaluation
            Stage ``"linear"`` (or the cached one).
        """
        key = tuple(float(v) for v in k)
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        if self.n_linear >= self.linear_budget:
            raise _Budget
        self.n_linear += 1
        cfg = self.config
        g = vector_to_gains(np.asarray(k), log=False)
        m = linear_margins(self.loop.with_gains(g), cfg.requirements,
                           inner_bandwidth_max=self.settings.inner_bandwidth_max)
        s, b = score_of(m, self.settings.weights)
        ev = Evaluation(g, MappingProxyType(m), s, b, "linear")
        self._cache[key] = ev
        return ev

    def full(self, k: np.ndarray) -> Evaluation:
        """Linear part plus the certificate at the required rate; counts against budget.roa.

        Parameters
        ----------
        k : (6,) array
            Gains (not logs).

        Returns
        -------
        Evaluation
            Stage ``"roa"``: linear margins plus the region margins.
        """
        from ..verify import roa

        ev = self.linear(k)
        if ev.stage == "roa":
            return ev
        cfg = self.config
        if not ev.margins["synth.linear_decay"] > 0:
            # no certificate at the required rate can exist (see linear_margins): no SDP spent
            cert = roa.RoaCertificate("not_certified",
                                      detail="the hover linearisation decays slower than the required rate")
        else:
            if self.n_roa >= self.settings.budget_roa:
                raise _Budget
            self.n_roa += 1
            cert = self._ahead.pop(tuple(float(v) for v in k), None)
            if cert is None:
                cert = _certify_task(self._job(ev.gains))
        m = dict(ev.margins)
        m.update(region_margins(cert, cfg.requirements, ev.score))
        s, b = score_of(m, self.settings.weights)
        full = Evaluation(ev.gains, MappingProxyType(m), s, b, "roa", cert)
        self._cache[tuple(float(v) for v in k)] = full
        return full


    def shell(self, ev: Evaluation) -> Evaluation:
        """The gate's own region evidence for a certified candidate
        (:func:`slung_ctrl.verify.checks.region_evidence`, full mode, budget ``roa_budget``): the
        LDI certificate with the gate's rate search, grown by the shell certificate when its set
        misses the region, so the region margin is what the gate's final run finds. Not cached
        (one call per finalist).

        Parameters
        ----------
        ev : Evaluation
            A stage ``"roa"`` evaluation.

        Returns
        -------
        Evaluation
            Stage ``"shell"``: its margins with the region margin of the grown certificate (the
            shell's certified reach when it falls short of the region).
        """
        import dataclasses

        from ..verify import checks

        self.n_shell += 1
        cfg = dataclasses.replace(self.config, gains=ev.gains)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            cert, region = checks.region_evidence(cfg, self.loop.with_gains(ev.gains), quick=False,
                                                  roa_budget=self.roa_budget)
        m = dict(ev.margins)
        m.update(region_margins(cert, cfg.requirements, ev.score))
        attempt = region.get("shell_attempt")
        if cert.certified and attempt is not None:   # the shell's certified reach, short of the region too
            m["roa.contains_region"] = max(float(cert.region_factor), float(attempt["region_factor"])) - 1.0
        s, b = score_of(m, self.settings.weights)
        return Evaluation(ev.gains, MappingProxyType(m), s, b, "shell", cert)

    def _job(self, gains: Gains) -> tuple:
        cfg = self.config
        return (self.loop.with_gains(gains), cfg.requirements.region, cfg.requirements.decay_rate, self.roa_kw)

    def _peek(self, k: np.ndarray) -> Evaluation:
        """The linear evaluation of ``k`` without caching or counting it (for :meth:`prefetch`)."""
        hit = self._cache.get(tuple(float(v) for v in k))
        if hit is not None:
            return hit
        g = vector_to_gains(np.asarray(k), log=False)
        m = linear_margins(self.loop.with_gains(g), self.config.requirements,
                           inner_bandwidth_max=self.settings.inner_bandwidth_max)
        s, b = score_of(m, self.settings.weights)
        return Evaluation(g, MappingProxyType(m), s, b, "linear")

    def prefetch(self, ks, floor: float = -math.inf) -> int:
        """Compute ahead, in parallel on the executor's workers, the certificates the serial
        search may ask for next: of ``ks`` in order, the first (at most the number of workers and
        the budget left) with a linear score above ``floor`` that need an SDP and have none.
        Returns how many were computed.

        Parameters
        ----------
        ks : iterable of (6,) array
            Candidate gain vectors (not logarithms, order of :data:`GAIN_NAMES`), most likely first.
        floor : float
            Only candidates whose linear score exceeds it (default -inf) and whose linear decay
            margin is > 0 are computed.

        Returns
        -------
        int
            Certificates computed ahead (0 without an executor of two or more workers, or with
            fewer than two candidates).
        """
        ex = self.executor
        if ex is None or ex.workers < 2:
            return 0
        room = min(ex.workers, self.settings.budget_roa - self.n_roa)
        picked: list = []
        for k in ks:
            if len(picked) >= room:
                break
            key = tuple(float(v) for v in k)
            if key in self._ahead or any(key == p[0] for p in picked):
                continue
            ev = self._peek(k)
            if ev.stage == "roa" or ev.score <= floor or not ev.margins["synth.linear_decay"] > 0:
                continue
            picked.append((key, ev.gains))
        if len(picked) < 2:         # one certificate is as fast here
            return 0
        certs = ex.map(_certify_task, [self._job(g) for _, g in picked],
                       labels=[f"certificate of gains {list(key)}" for key, _ in picked])
        self._ahead.update((key, c) for (key, _), c in zip(picked, certs))
        return len(picked)


def _certify_task(job: tuple):
    """The region certificate at the required rate of one candidate (a task of :meth:`Problem.prefetch`)."""
    from ..verify.checks import certify

    loop, region, rate, roa_kw = job
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return certify(loop, region, rate, **roa_kw)


# ------------------------------------------------------------------------------ the search

def _nelder_mead(fun, u0: np.ndarray, maxfev: int, step: float = 0.1) -> None:
    """Bounded Nelder-Mead on [0, 1]^d from u0 (its own initial simplex, reflected into the cube)."""
    from scipy.optimize import minimize

    d = u0.size
    simplex = [u0]
    for i in range(d):
        v = u0.copy()
        v[i] = v[i] + step if v[i] + step <= 1.0 else v[i] - step
        simplex.append(v)
    minimize(fun, u0, method="Nelder-Mead", bounds=[(0.0, 1.0)] * d,
             options={"maxfev": maxfev, "initial_simplex": np.array(simplex), "xatol": 2e-3, "fatol": 1e-4,
                      "adaptive": d > 4})


def optimise(problem: Problem, *, progress: Callable[[str, float], None] | None = None) -> SearchResult:
    """Run the two-stage search of the module docstring.

    Parameters
    ----------
    problem : Problem
    progress : callable, optional
        ``progress(stage, fraction)`` (a :class:`slung_ctrl.verify.output.ProgressBar`).

    Returns
    -------
    SearchResult
        ``best`` is never worse than ``start`` in score when the start lies inside the bounds
        and ``budget.roa`` >= 2: the start is certified unless its linear score (an upper bound
        of its full score) already loses to the incumbent. (The driver,
        :func:`slung_ctrl.synth.core.synthesise`, guarantees it on the gate's reports always.)
    """
    from scipy.stats import qmc

    st = problem.settings
    cfg = problem.config
    history: list = []
    start_k = gains_to_vector(cfg.gains, log=False)
    inside = st.contains(cfg.gains) and bool(np.all(start_k > 0))
    # a start outside the bounds (or with a gain <= 0) is projected onto them
    u_start = problem.to_unit(np.log(np.where(start_k > 0, start_k, np.exp(problem.lo))))
    start_vec = start_k if inside else problem.from_unit(u_start)

    def tick(stage, frac):
        if progress:
            progress(stage, frac)

    # ---- stage 1: linear
    best_lin: list = []

    def f_lin(u):
        ev = problem.linear(problem.from_unit(np.asarray(u)))
        tick("synth: linear", problem.n_linear / problem.linear_budget)
        if not best_lin or ev.score > best_lin[0].score:
            best_lin[:] = [ev]
            history.append(("linear", ev.score))
        return -ev.score

    d = int(problem.free.sum())
    # the compass search of stage 2 screens its polls with linear evaluations: keep them a share
    reserve = min(st.budget_linear // 2, 40 * d) if st.budget_roa > 0 else 0
    problem.linear_budget = max(1, st.budget_linear - reserve)
    n_starts = max(2, min(8, st.budget_linear // 80))
    sob = qmc.Sobol(d, scramble=True, seed=st.seed).random(1 << int(math.ceil(math.log2(max(2, n_starts - 1)))))
    starts = [u_start] + [s for s in sob[: n_starts - 1]]
    share = max(d + 2, problem.linear_budget // (len(starts) + 1))
    try:
        f_lin(u_start)
        for i, u0 in enumerate(starts):
            # the start's basin gets twice the share: it is where "never worse" is anchored
            _nelder_mead(f_lin, np.asarray(u0, float), maxfev=(2 * share if i == 0 else share))
    except _Budget:
        pass
    tick("synth: linear", 1.0)
    start_ev = problem._cache.get(tuple(float(v) for v in start_vec))
    if start_ev is None:                              # the budget ran out before the start was scored
        problem.linear_budget += 1
        start_ev = problem.linear(start_vec)

    # ---- stage 2: certificate
    if st.budget_roa == 0:
        best = best_lin[0]
        return SearchResult(best, start_ev, problem.n_linear, problem.n_roa, tuple(history))
    evals = sorted((e for e in problem._cache.values()), key=lambda e: -e.score)
    short, units = [], []
    for e in evals:
        if len(short) >= SHORTLIST:
            break
        u = problem.to_unit(np.log(e.vector))
        if all(np.max(np.abs(u - v)) > DISTINCT for v in units):
            short.append(e.vector)
            units.append(u)
    # certify the best linear point first (the likeliest winner), then the start unless it is
    # dominated (its linear score bounds its full score), then the rest of the shortlist
    order = short[:1] + [start_vec] + short[1:]
    problem.linear_budget = max(st.budget_linear, problem.n_linear)
    incumbent = None
    try:
        for j, k in enumerate(order):
            problem.prefetch(order[j:], -math.inf if incumbent is None else incumbent.score)
            tick("synth: certificate", problem.n_roa / max(st.budget_roa, 1))
            if incumbent is not None and problem.linear(k).score <= incumbent.score:
                continue                                # cannot beat the incumbent: no SDP needed
            ev = problem.full(k)
            if incumbent is None or ev.score > incumbent.score:
                incumbent = ev
                history.append(("roa", ev.score))
        axes = [((i, s),) for i in range(d) for s in (1.0, -1.0)]
        # at a kink of the min-of-margins score no single gain helps: then two at once
        pairs = [((i, si), (j, sj)) for i in range(d) for j in range(i + 1, d)
                 for si, sj in ((1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0))]

        def compass(local):
            """Compass search on the full score from the certified point ``local``: axis polls,
            then pairwise polls, first improvement taken, the step halved when none."""
            nonlocal incumbent
            step = STEP0
            u = problem.to_unit(np.log(local.vector))

            def poll(moves_list):
                nonlocal local, u, incumbent
                cands = []
                for moves in moves_list:
                    v = u.copy()
                    for i, s in moves:
                        v[i] = np.clip(v[i] + s * step, 0.0, 1.0)
                    if not np.array_equal(v, u):
                        cands.append((v, problem.from_unit(v)))
                for j, (v, k) in enumerate(cands):
                    if problem.linear(k).score <= local.score:
                        continue                        # cannot beat it: no SDP needed
                    problem.prefetch([c[1] for c in cands[j:]], local.score)
                    ev = problem.full(k)
                    if ev.score > local.score:
                        local, u = ev, v
                        if ev.score > incumbent.score:
                            incumbent = ev
                            history.append(("roa", ev.score))
                        return True
                return False

            while step >= STEP_MIN:
                tick("synth: certificate", problem.n_roa / max(st.budget_roa, 1))
                if not (poll(axes) or poll(pairs)):
                    step *= 0.5

        # first around the start (a near-miss gain set is usually one or two gains off and its
        # region certificate is the one most likely to survive), then around the incumbent
        start_full = problem.full(start_vec)  # cached when it was certified above
        if start_full is not incumbent:
            compass(start_full)
        compass(incumbent)
    except _Budget:
        pass
    tick("synth: certificate", 1.0)
    start_ev = problem._cache[tuple(float(v) for v in start_vec)]   # certified if it was competitive
    if incumbent is None:
        incumbent = start_ev
    incumbent = _shell_stage(problem, incumbent, history, tick)
    return SearchResult(incumbent, start_ev, problem.n_linear, problem.n_roa, tuple(history))


def _shell_stage(problem: Problem, incumbent: Evaluation, history: list, tick) -> Evaluation:
    """Stage 3 of the module docstring: the best ``budget.shell`` distinct certified candidates
    whose region margin binds and whose other margins beat the incumbent, scored by
    :meth:`Problem.shell`; the best of them and the incumbent."""
    st = problem.settings
    if problem.quick or st.budget_shell == 0:
        return incumbent

    def ceiling(e):     # the score with the region margin out: what a larger region can give
        return score_of({k: v for k, v in e.margins.items() if not k.startswith("roa.")}, st.weights)[0]

    def promise(e):     # the score if the shell reaches SHELL_REACH x the LDI's region factor
        reach = SHELL_REACH * (1.0 + e.margins["roa.contains_region"]) - 1.0
        return min(ceiling(e), st.weights.get("region", 1.0) * reach)

    cands = sorted((e for e in problem._cache.values() if e.stage == "roa" and e.binding.startswith("roa.")
                    and e.certificate is not None and e.certificate.certified), key=lambda e: (-promise(e), -e.score))
    picked, units = [], []
    for e in cands:
        if len(picked) >= st.budget_shell:
            break
        u = problem.to_unit(np.log(e.vector))
        if ceiling(e) > incumbent.score and all(np.max(np.abs(u - v)) > DISTINCT for v in units):
            picked.append(e)
            units.append(u)
    for j, e in enumerate(picked):
        tick("synth: shell certificate", j / len(picked))
        ev = problem.shell(e)
        if ev.score > incumbent.score:
            incumbent = ev
            history.append(("shell", ev.score))
    tick("synth: shell certificate", 1.0)
    return incumbent
