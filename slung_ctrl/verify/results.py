"""Result records of the verification layer: checks and certificates.

Every record is frozen and JSON-friendly through ``to_dict()``, which returns plain
Python floats, lists and strings. Non-finite floats are encoded as

* ``+inf`` -> ``"inf"``, ``-inf`` -> ``"-inf"`` (a bound that does not exist, e.g. a
  threshold when the denominator matrix is not positive definite),
* ``NaN`` -> ``None`` (a value that could not be computed, e.g. a gain <= 0 under a
  square root).

Status values (``STATUSES``):

``"pass"``          the condition holds with margin > 0;
``"fail"``          the condition is violated (margin <= 0) or cannot hold (gain <= 0);
``"inconclusive"``  a numerical method did not produce a verified answer (solver failure,
                    re-check failure): never read as a pass;
``"info"``          reported for context, never gates.

A failed or inaccurate solve is ``inconclusive``, never ``pass`` (house style).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Mapping

import numpy as np

from ..errors import ConfigError, ShapeError

__all__ = ["STATUSES", "CheckResult", "Certificate", "VerifyReport", "verdict_of", "jsonable", "headroom_of",
           "SCHEMA_VERSION", "EXIT_CODES", "RegionResult", "MonteCarloResult", "LinearResult", "RunSettings",
           "REGION_STATUSES"]

STATUSES = ("pass", "fail", "inconclusive", "info")


def jsonable(x: Any, digits: int | None = None, *, strict: bool = False) -> Any:
    """Convert numbers, arrays, mappings and sequences to JSON-friendly Python objects.

    Floats that are not finite become ``"inf"``, ``"-inf"`` or ``None`` (NaN); numpy
    arrays become nested lists; mappings become dicts with string keys. With ``digits``,
    finite floats are rounded to that many significant digits and ``-0.0`` becomes ``0.0``
    (stable bytes for the CLI's JSON). Other objects become ``str(x)``, or are left as they
    are with ``strict`` (the JSON encoder then rejects them).

    Parameters
    ----------
    x : object
        The value to convert (recursively).
    digits : int, optional
        Significant digits of finite floats (None: full precision).
    strict : bool
        Leave unknown objects unconverted instead of ``str(x)`` (default False).

    Returns
    -------
    object
        None, bool, int, float, str, list or dict.
    """
    if x is None or isinstance(x, (bool, str)):
        return x
    if isinstance(x, (np.bool_,)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        v = float(x)
        if math.isnan(v):
            return None
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        if digits is not None:
            v = float(f"{v:.{digits}g}")
            return 0.0 if v == 0.0 else v
        return v
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist(), digits, strict=strict) if x.ndim else jsonable(x.item(), digits, strict=strict)
    if isinstance(x, Mapping):
        return {str(k): jsonable(v, digits, strict=strict) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v, digits, strict=strict) for v in x]
    return x if strict else str(x)


def headroom_of(value: float, threshold: float, margin: float) -> float:
    """Absolute headroom of a check [its unit]: ``|value - threshold|`` with the sign of ``margin``.

    Every check's ``margin`` is signed so that > 0 passes, and is (value - threshold) or
    (threshold - value), absolute or divided by a positive scale; so its sign tells which side
    of the threshold is good, and the result is value - threshold where larger is better and
    threshold - value where smaller is better. NaN when any input is NaN, when the direction is
    unknown (margin 0 with value != threshold), and for pass/fail flags (value and threshold in
    {0, 1}, margin +-1: ``*.stable``, ``roa.certificate``), which have no distance to show.

    Parameters
    ----------
    value : float
        The check's measured value.
    threshold : float
        Its threshold.
    margin : float
        Its signed margin (> 0 passes).

    Returns
    -------
    float
        The headroom in the check's unit, or NaN.
    """
    v, t, m = float(value), float(threshold), float(margin)
    if math.isnan(v) or math.isnan(t) or math.isnan(m):
        return math.nan
    if t == 1.0 and v in (0.0, 1.0) and abs(m) == 1.0:
        return math.nan
    d = v - t
    if math.isnan(d):                          # inf - inf
        return math.nan
    if d == 0.0:
        return 0.0
    if m == 0.0:
        return math.nan
    return math.copysign(abs(d), m)


def _freeze_mapping(m: Mapping | None) -> Mapping:
    return MappingProxyType(dict(m or {}))


@dataclass(frozen=True, slots=True, kw_only=True)
class CheckResult:
    """Outcome of one scalar condition (a printed or corrected gain condition, a bound).

    Parameters
    ----------
    id : str
        Stable identifier, e.g. ``"prop2.W_L_pd"`` (as printed) or
        ``"prop2.W_L_pd.corrected"`` (corrected form). Acceptance checks read these.
    status : {"pass", "fail", "inconclusive", "info"}
    value : float
        The quantity tested (e.g. lambda_min of a matrix, or c_1) [unit].
    threshold : float
        What ``value`` is compared with [unit].
    margin : float
        Signed so that margin > 0 means pass. Whether it is absolute or relative is stated
        per check in ``detail`` (``"margin: relative ..."``); NaN when not computable.
    unit : str
        Unit of ``value`` and ``threshold`` ("" when dimensionless or mixed).
    detail : str
        One or two sentences: the formula, the equation number and, for corrected checks,
        the erratum that separates it from the printed one.
    required : bool
        True when the check must pass for a verification gate to pass. Checks of the
        paper's printed conditions are never required: several are wrong (errata P2-*, P3-*).
    headroom : float, optional
        Absolute headroom in ``unit``: value - threshold, signed so that > 0 is room to spare
        (threshold - value for checks where smaller is better). Default
        :func:`headroom_of` (value, threshold, margin); give it where the check is not a
        one-sided comparison of value with threshold (e.g. an interval).
    """

    id: str
    status: str
    value: float
    threshold: float
    margin: float
    unit: str = ""
    detail: str = ""
    required: bool = False
    headroom: float | None = None

    def __post_init__(self) -> None:
        if self.status not in STATUSES:
            raise ConfigError(f"`status` must be one of {STATUSES}, got {self.status!r}.")
        for name in ("value", "threshold", "margin"):
            object.__setattr__(self, name, float(getattr(self, name)))
        h = headroom_of(self.value, self.threshold, self.margin) if self.headroom is None else self.headroom
        object.__setattr__(self, "headroom", float(h))

    @property
    def passed(self) -> bool:
        """True only for status ``"pass"``."""
        return self.status == "pass"

    def to_dict(self) -> dict:
        """Plain-Python dict (non-finite floats encoded as in the module docstring).

        Returns
        -------
        dict
            Keys ``id``, ``status``, ``value``, ``threshold``, ``margin``, ``unit``, ``detail``,
            ``required``, ``headroom``.
        """
        return {
            "id": self.id, "status": self.status, "value": jsonable(self.value),
            "threshold": jsonable(self.threshold), "margin": jsonable(self.margin),
            "unit": self.unit, "detail": self.detail, "required": bool(self.required),
            "headroom": jsonable(self.headroom),
        }


@dataclass(frozen=True, slots=True, kw_only=True)
class Certificate:
    """A Lyapunov certificate produced by an optimiser and re-checked with numpy.

    Parameters
    ----------
    kind : str
        What is certified, e.g. ``"prop1.rate"``, ``"prop2.rate.corrected"``,
        ``"roa.hover.level"``.
    P : (n, n) array or None
        The quadratic form of V(z) = z^T P z (read-only copy), None when no candidate came.
    rate : float or None
        Certified exponential rate lambda [1/s] with Vdot <= -2 lambda V (so |z| decays
        like exp(-lambda t)); None when not applicable.
    level : float or None
        Certified sublevel {V <= level} inside the region of attraction; None when not
        applicable.
    solver : str
        Solver(s) used, e.g. ``"CLARABEL"`` or ``"CLARABEL->SCS"``.
    solver_status : str
        The solver's own last status, reported only: it is never trusted.
    recheck_margin : float
        Smallest eigenvalue margin found by the a-posteriori numpy re-check, relative to
        the matrix scale (> 0 means the LMIs hold at the returned numbers); NaN if not run.
    certified : bool
        True only when the re-check succeeded. A solver failure or a re-check failure gives
        False, and ``status`` is then ``"inconclusive"``.
    detail : str
        How the certificate was obtained and re-checked, in one paragraph.
    extra : mapping
        Further numbers (multipliers, cell counts, timings), JSON-friendly.
    """

    kind: str
    P: np.ndarray | None
    rate: float | None
    level: float | None
    solver: str
    solver_status: str
    recheck_margin: float
    certified: bool
    detail: str = ""
    extra: Mapping = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.P is not None:
            P = np.array(self.P, dtype=float)
            if P.ndim != 2 or P.shape[0] != P.shape[1]:
                raise ShapeError(f"`P` must be a square matrix, got shape {P.shape}.")
            P.setflags(write=False)
            object.__setattr__(self, "P", P)
        for name in ("rate", "level"):
            v = getattr(self, name)
            if v is not None:
                object.__setattr__(self, name, float(v))
        object.__setattr__(self, "recheck_margin", float(self.recheck_margin))
        object.__setattr__(self, "certified", bool(self.certified))
        object.__setattr__(self, "extra", _freeze_mapping(self.extra))

    @property
    def status(self) -> str:
        """``"pass"`` when certified, else ``"inconclusive"`` (never ``"fail"``: an LMI
        that is not feasible does not show that the property is false)."""
        return "pass" if self.certified else "inconclusive"

    def to_dict(self) -> dict:
        """Plain-Python dict (non-finite floats encoded as in the module docstring).

        Returns
        -------
        dict
            Keys ``kind``, ``P``, ``rate``, ``level``, ``solver``, ``solver_status``,
            ``recheck_margin``, ``certified``, ``status``, ``detail``, ``extra``.
        """
        return {
            "kind": self.kind, "P": jsonable(self.P), "rate": jsonable(self.rate),
            "level": jsonable(self.level), "solver": self.solver,
            "solver_status": self.solver_status, "recheck_margin": jsonable(self.recheck_margin),
            "certified": self.certified, "status": self.status, "detail": self.detail,
            "extra": jsonable(dict(self.extra)),
        }


# --------------------------------------------------------------------------- report sections
#
# The sections of a VerifyReport are frozen records with declared fields, so that a renamed key
# fails where the record is built (in every pipeline test), not in a report at run time. Their
# ``to_dict()`` is the JSON section exactly: the fields of ``_ALWAYS`` are always written (None
# becomes null), the others only when they are not None (e.g. the extents of a region exist only
# when it is certified). Values are kept as the pipeline computed them (no float() of an int), so
# the JSON bytes are those of the dicts these records replace. Nested per-name tables (per state,
# per tier, per operating point) stay read-only mappings: their keys are data, not a schema.

#: Statuses of a region certificate (``RegionResult.status``).
REGION_STATUSES = ("certified", "not_certified", "inconclusive")


def _freeze(v: Any) -> Any:
    """A read-only view of a mapping, a tuple of a list; other values as they are."""
    if isinstance(v, Mapping) and not isinstance(v, MappingProxyType):
        return MappingProxyType(dict(v))
    if isinstance(v, list):
        return tuple(v)
    return v


def _section_dict(rec, always: tuple) -> dict:
    out = {}
    for f in dataclasses.fields(rec):
        v = getattr(rec, f.name)
        if f.name in always or v is not None:
            out[f.name] = dict(v) if isinstance(v, Mapping) else (list(v) if isinstance(v, tuple) else v)
    return out


def _freeze_fields(rec) -> None:
    for f in dataclasses.fields(rec):
        object.__setattr__(rec, f.name, _freeze(getattr(rec, f.name)))


class _Section:
    """Shared behaviour of the report sections: :meth:`to_dict` and :meth:`from_mapping`."""

    __slots__ = ()
    _ALWAYS: tuple = ()

    def to_dict(self) -> dict:
        """The JSON section (plain dicts and lists; floats not yet encoded, see :func:`jsonable`)."""
        return _section_dict(self, self._ALWAYS)

    @classmethod
    def from_mapping(cls, m: Mapping):
        """The record of a section dict (as ``to_dict`` writes it); TypeError on an unknown or a
        missing key, which names it."""
        return cls(**dict(m))


@dataclass(frozen=True, slots=True, kw_only=True)
class RegionResult(_Section):
    """The certified region of attraction in physical units (``VerifyReport.region``).

    Parameters
    ----------
    status : {"certified", "not_certified", "inconclusive"}
        Of the region evidence that counts (the LDI certificate, or the shell certificate).
    certified : bool
        True when the certificate exists and passed its re-check.
    required : mapping of str to float
        ``requirements.region``: half-widths of the required box per region key [m, m/s, rad].
    box : mapping of str to float
        The largest box of initial deviations inside the certified set, ``region_factor`` times
        ``required`` (zeros when not certified).
    contains_required : bool
        Certified and ``region_factor >= 1``.
    region_factor : float
        Largest t with t x ``required`` (rates zero) inside the certified set; 0 when not certified.
    rate : float
        Certified exponential rate [1/s] (0 when none).
    detail : str
        How the region was obtained.
    axis_extent, projection_extent : mapping of str to float, optional
        Per error-state name: extent of the set along the axis, and of its projection (certified only).
    P : sequence of sequences, optional
        The (8, 8) quadratic form of the set {e^T P e <= level} (certified only).
    level : float, optional
        The set's level (1 for the LDI certificate, the shell's own for a shell certificate).
    box_halfwidths : sequence of float, optional
        Half-widths of the interval box of the LDI.
    assumptions, recheck : mapping, optional
        What the LDI assumed on its box, and its numpy re-check.
    solver, solver_status : str, optional
        The SDP solver and its status (reported only).
    method : {"ldi", "shell", "sampled_lkf"}, optional
        Which certificate the set comes from.
    inner_level : float, optional
        Inner level of the shell (1 for the LDI set).
    cells : mapping of str to int, optional
        Shell certificate: proved, split and undecided cells.
    proof_time : float, optional
        Shell certificate: time of its proof [s].
    nested : mapping, optional
        Shell certificate with a nested proof: the first proof (the LDI's P, grown by its own
        shell) whose set contains the inner set {e^T P e <= inner_level}: its ``P``, ``level``,
        ``inner_level``, ``region_factor`` and ``cells``.
    axis_sets : sequence of mappings, optional
        Shell certificate with axis segments (:mod:`.segment`): per segment its axis, extent,
        the set's own extent there, pieces, steps, entry time, boxes and proof time; the certified
        region is the union of the set and its segments.
    union_axis_extent : mapping of str to float, optional
        With axis segments: the certified region's largest extent on each axis alone (the set's
        ``axis_extent``, or a segment's where larger), from which the probes start.
    shell_attempt : mapping, optional
        Full mode: how far a shell proof got (also when it does not count).
    sampled_controller : str, optional
        Set when the controller is sampled: what the certificate covers (the sampled loop, or the
        continuous loop only, when its rows are inconclusive).
    over_range : mapping, optional
        Under a vehicle range: what the certificate over the box of plants proved and its vertex
        re-check (or, when it did not hold, its ``status`` and ``detail``).
    centre : sequence of float, optional
        Over a box of plants: the centre c of the set {(e - c)^T P (e - c) <= level}.
    timing : mapping, optional
        The sampled loop's certificate (method ``"sampled_lkf"``, :mod:`.sampled_roa`): rate,
        latency, the input-delay bound [h_min_s, h_max_s] it used, the functional and LMI sizes.
    lyapunov_P : sequence of sequences, optional
        Sampled loop: the P of e(t)^T P e(t) <= exp(-2 rate (t - lag_s)) e(0)^T P0 e(0) (``P`` is P0).
    lag_s : float, optional
        Sampled loop: the latency [s] from which the decay is counted.
    """

    _ALWAYS = ("status", "certified", "required", "box", "contains_required", "region_factor", "rate", "detail")

    status: str
    certified: bool
    required: Mapping
    box: Mapping
    contains_required: bool
    region_factor: float
    rate: float
    detail: str
    axis_extent: Mapping | None = None
    projection_extent: Mapping | None = None
    P: Any = None
    level: float | None = None
    box_halfwidths: Any = None
    assumptions: Mapping | None = None
    recheck: Mapping | None = None
    solver: str | None = None
    solver_status: str | None = None
    method: str | None = None
    inner_level: float | None = None
    cells: Mapping | None = None
    proof_time: float | None = None
    nested: Mapping | None = None
    axis_sets: Any = None
    union_axis_extent: Mapping | None = None
    shell_attempt: Mapping | None = None
    sampled_controller: str | None = None
    over_range: Mapping | None = None
    centre: Any = None
    timing: Mapping | None = None
    lyapunov_P: Any = None
    lag_s: float | None = None

    def __post_init__(self) -> None:
        if self.status not in REGION_STATUSES:
            raise ConfigError(f"`status` must be one of {REGION_STATUSES}, got {self.status!r}.")
        _freeze_fields(self)


@dataclass(frozen=True, slots=True, kw_only=True)
class MonteCarloResult(_Section):
    """The Monte-Carlo confirmation (``VerifyReport.monte_carlo``).

    Parameters
    ----------
    inside : mapping
        Runs from the certified set (:func:`.montecarlo.inside_check`): ``samples``,
        ``failures``, ``failure_kinds``, ``worst_log_ratio``, ...; only ``samples`` and
        ``failures`` (both 0) when there is no certified set.
    range : mapping, optional
        Runs under plants drawn from ``vehicle`` ranges (:func:`.montecarlo.inside_range_check`).
    shells : sequence of mapping, optional
        Full mode: runs from shells beyond the certified set (``scale``, ``samples``,
        ``converged_fraction``).
    empirical_axis_extent, empirical_extent_capped, certified_axis_extent, conservatism : mapping, optional
        Full mode, per error-state name: the empirical extent, whether it hit the probe's cap,
        the certified extent and their ratio.
    samples : int, optional
        Full mode: runs of the probe beyond the certified set.
    """

    _ALWAYS = ("inside",)

    inside: Mapping
    range: Mapping | None = None
    shells: Any = None
    empirical_axis_extent: Mapping | None = None
    empirical_extent_capped: Mapping | None = None
    certified_axis_extent: Mapping | None = None
    conservatism: Mapping | None = None
    samples: int | None = None

    def __post_init__(self) -> None:
        _freeze_fields(self)


@dataclass(frozen=True, slots=True, kw_only=True)
class LinearResult(_Section):
    """The linear analysis of each cascade tier (``VerifyReport.linear``).

    Parameters
    ----------
    points : mapping
        Operating point label (``"hover"``, ``"kappa_min"``, ``"kappa_max"``) ->
        ``{"kappa", "tiers": tier -> TierAnalysis.to_dict() with "loop_shape"}``.
    separation : mapping
        Operating point label -> bandwidth-ratio pair -> ratio.
    timing : mapping or None
        The sampled controller (rate, latency, model) or None for a continuous one (always written).
    closed_loop_eigenvalues : sequence of (re, im)
        Eigenvalues of the 8-state closed-loop Jacobian at the reference's start [1/s].
    jacobian_vs_analytic : float, optional
        Hover reference: largest difference of that Jacobian from the analytic hover matrix.
    range : mapping, optional
        Plant ranges: the box, the plants analysed and the worst value of each ranged check.
    """

    _ALWAYS = ("points", "separation", "timing", "closed_loop_eigenvalues")

    points: Mapping
    separation: Mapping
    timing: Mapping | None
    closed_loop_eigenvalues: Any
    jacobian_vs_analytic: float | None = None
    range: Mapping | None = None

    def __post_init__(self) -> None:
        _freeze_fields(self)


@dataclass(frozen=True, slots=True, kw_only=True)
class RunSettings(_Section):
    """What the numbers of a report depend on (``VerifyReport.settings``).

    Parameters
    ----------
    seed : int
        Monte-Carlo seed.
    quick : bool
        ``--quick`` mode.
    mc_samples : int
        Monte-Carlo runs inside the certified set (0 when not run).
    kernel : str or None
        The simulation kernel of those runs (None when not run).
    roa_budget : float or None
        Full mode: the shell search's budget [s]; None in quick mode.
    requirements : mapping
        The requirements section as numbers (``phase_margin_deg``, ``decay_rate``, ``region``, ...).
    reference : mapping
        ``kind`` and the reference's parameters.
    controller : mapping
        ``split``, ``timing`` and ``timing_model``.
    constants : mapping
        The proof constants of Props. 2-3 (``sources`` names where each comes from).
    """

    _ALWAYS = ("seed", "quick", "mc_samples", "kernel", "roa_budget", "requirements", "reference", "controller",
               "constants")

    seed: int
    quick: bool
    mc_samples: int
    kernel: str | None
    roa_budget: float | None
    requirements: Mapping
    reference: Mapping
    controller: Mapping
    constants: Mapping

    def __post_init__(self) -> None:
        _freeze_fields(self)


SCHEMA_VERSION = "1.0"
EXIT_CODES = {"pass": 0, "fail": 1, "inconclusive": 3}


def verdict_of(checks) -> str:
    """The gate's verdict from the required checks: any "fail" -> "fail"; else any
    "inconclusive" -> "inconclusive"; else "pass". Info and non-required checks never gate.

    Parameters
    ----------
    checks : iterable of CheckResult
        All checks of a report.

    Returns
    -------
    str
        ``"pass"``, ``"fail"`` or ``"inconclusive"`` (also when no check is required).
    """
    req = [c for c in checks if c.required]
    if any(c.status == "fail" for c in req):
        return "fail"
    if not req or any(c.status != "pass" for c in req):
        return "inconclusive"
    return "pass"


def _section(rec: _Section | None) -> dict:
    return {} if rec is None else rec.to_dict()


@dataclass(frozen=True, slots=True, kw_only=True)
class VerifyReport:
    """Everything ``slung-verify`` concludes about one gain file; reports and the CLI read this.

    Attributes
    ----------
    name, source, sha256 : str
        The gain set's name, the file it came from and the SHA-256 of its bytes.
    verdict : {"pass", "fail", "inconclusive"}
        From :func:`verdict_of` over ``checks``.
    checks : tuple of CheckResult
        Every check, required or not, in a stable order.
    region : RegionResult or None
        The certified region in physical units (None: not computed; JSON ``{}``).
    monte_carlo : MonteCarloResult or None
        Runs inside the certified set and, in full mode, beyond it (None: not run; JSON ``{}``).
    linear : LinearResult or None
        Per operating point and tier: margins, crossover, bandwidth, poles, damping; separation
        (None: not computed; JSON ``{}``).
    certificates : mapping
        kind -> Certificate.to_dict() (Prop. 1, Prop. 2 corrected, ROA).
    settings : RunSettings or None
        Seed, sample counts, quick mode, requirements: what the numbers depend on (None: JSON ``{}``).
    timings : mapping
        Stage -> seconds (excluded from the deterministic content).
    versions : mapping
        Package -> version string.
    """

    name: str
    source: str
    sha256: str
    verdict: str
    checks: tuple
    region: RegionResult | None = None
    monte_carlo: MonteCarloResult | None = None
    linear: LinearResult | None = None
    certificates: Mapping = field(default_factory=dict)
    settings: RunSettings | None = None
    timings: Mapping = field(default_factory=dict)
    versions: Mapping = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name, kind in (("region", RegionResult), ("monte_carlo", MonteCarloResult), ("linear", LinearResult),
                           ("settings", RunSettings)):
            v = getattr(self, name)
            if v is not None and not isinstance(v, kind):
                raise TypeError(f"`{name}` must be a {kind.__name__} or None, got {type(v).__name__} "
                                f"(a dict becomes one with {kind.__name__}.from_mapping).")

    @property
    def exit_code(self) -> int:
        """0 pass, 1 fail, 3 inconclusive (2 is the CLI's bad-input code)."""
        return EXIT_CODES[self.verdict]

    def failing(self) -> list:
        """Required checks that did not pass, failures first.

        Returns
        -------
        list of CheckResult
            Status ``"fail"`` before ``"inconclusive"``, then by id.
        """
        bad = [c for c in self.checks if c.required and c.status != "pass"]
        return sorted(bad, key=lambda c: (c.status != "fail", c.id))

    def to_dict(self, *, timings: bool = True) -> dict:
        """The JSON document (schema ``SCHEMA_VERSION``, documented in the README).

        Parameters
        ----------
        timings : bool
            Include the ``timings`` section (default True; False for byte-stable output).

        Returns
        -------
        dict
            The JSON-ready document.
        """
        out = {
            "schema_version": SCHEMA_VERSION,
            "name": self.name, "source": self.source, "sha256": self.sha256,
            "verdict": self.verdict, "exit_code": self.exit_code,
            "checks": [c.to_dict() for c in self.checks],
            "region": jsonable(_section(self.region)),
            "monte_carlo": jsonable(_section(self.monte_carlo)),
            "linear": jsonable(_section(self.linear)),
            "certificates": jsonable(dict(self.certificates)),
            "settings": jsonable(_section(self.settings)),
            "versions": jsonable(dict(self.versions)),
        }
        if timings:
            out["timings"] = jsonable(dict(self.timings))
        return out
