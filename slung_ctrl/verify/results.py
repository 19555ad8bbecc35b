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

import math
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Mapping

import numpy as np

from ..errors import ConfigError, ShapeError

__all__ = ["STATUSES", "CheckResult", "Certificate", "VerifyReport", "verdict_of", "jsonable", "headroom_of",
           "SCHEMA_VERSION", "EXIT_CODES"]

STATUSES = ("pass", "fail", "inconclusive", "info")


def jsonable(x: Any, digits: int | None = None, *, strict: bool = False) -> Any:
    """Convert numbers, arrays, mappings and sequences to JSON-friendly Python objects.

    Floats that are not finite become ``"inf"``, ``"-inf"`` or ``None`` (NaN); numpy
    arrays become nested lists; mappings become dicts with string keys. With ``digits``,
    finite floats are rounded to that many significant digits and ``-0.0`` becomes ``0.0``
    (stable bytes for the CLI's JSON). Other objects become ``str(x)``, or are left as they
    are with ``strict`` (the JSON encoder then rejects them).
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
        """Plain-Python dict (non-finite floats encoded as in the module docstring)."""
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
        """Plain-Python dict (non-finite floats encoded as in the module docstring)."""
        return {
            "kind": self.kind, "P": jsonable(self.P), "rate": jsonable(self.rate),
            "level": jsonable(self.level), "solver": self.solver,
            "solver_status": self.solver_status, "recheck_margin": jsonable(self.recheck_margin),
            "certified": self.certified, "status": self.status, "detail": self.detail,
            "extra": jsonable(dict(self.extra)),
        }


SCHEMA_VERSION = "1.0"
EXIT_CODES = {"pass": 0, "fail": 1, "inconclusive": 3}


def verdict_of(checks) -> str:
    """The gate's verdict from the required checks: any "fail" -> "fail"; else any
    "inconclusive" -> "inconclusive"; else "pass". Info and non-required checks never gate."""
    req = [c for c in checks if c.required]
    if any(c.status == "fail" for c in req):
        return "fail"
    if not req or any(c.status != "pass" for c in req):
        return "inconclusive"
    return "pass"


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
    region : mapping
        The certified region in physical units: ``status``, ``certified``, ``box`` (the largest
        box of initial deviations, keys of ``requirements.region``), ``required``,
        ``contains_required``, ``region_factor``, ``axis_extent`` and ``projection_extent`` (per
        error-state name), ``rate``, ``P`` and ``box_halfwidths`` of the interval box.
    monte_carlo : mapping
        ``inside`` (``samples``, ``failures``, ``worst``...), ``shells``, ``empirical_axis_extent``,
        ``conservatism`` (empirical / certified extent per axis).
    linear : mapping
        Per operating point and tier: margins, crossover, bandwidth, poles, damping; separation.
    certificates : mapping
        kind -> Certificate.to_dict() (Prop. 1, Prop. 2 corrected, ROA).
    settings : mapping
        Seed, sample counts, quick mode, requirements: what the numbers depend on.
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
    region: Mapping = field(default_factory=dict)
    monte_carlo: Mapping = field(default_factory=dict)
    linear: Mapping = field(default_factory=dict)
    certificates: Mapping = field(default_factory=dict)
    settings: Mapping = field(default_factory=dict)
    timings: Mapping = field(default_factory=dict)
    versions: Mapping = field(default_factory=dict)

    @property
    def exit_code(self) -> int:
        """0 pass, 1 fail, 3 inconclusive (2 is the CLI's bad-input code)."""
        return EXIT_CODES[self.verdict]

    def failing(self) -> list:
        """Required checks that did not pass, failures first."""
        bad = [c for c in self.checks if c.required and c.status != "pass"]
        return sorted(bad, key=lambda c: (c.status != "fail", c.id))

    def to_dict(self, *, timings: bool = True) -> dict:
        """The JSON document (schema ``SCHEMA_VERSION``, documented in the README)."""
        out = {
            "schema_version": SCHEMA_VERSION,
            "name": self.name, "source": self.source, "sha256": self.sha256,
            "verdict": self.verdict, "exit_code": self.exit_code,
            "checks": [c.to_dict() for c in self.checks],
            "region": jsonable(dict(self.region)),
            "monte_carlo": jsonable(dict(self.monte_carlo)),
            "linear": jsonable(dict(self.linear)),
            "certificates": jsonable(dict(self.certificates)),
            "settings": jsonable(dict(self.settings)),
            "versions": jsonable(dict(self.versions)),
        }
        if timings:
            out["timings"] = jsonable(dict(self.timings))
        return out
