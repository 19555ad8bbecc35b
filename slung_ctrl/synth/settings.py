"""The ``synthesis:`` section of a gains file, strictly, and the loader that separates it.

``slung_ctrl.config.loads`` rejects unknown top-level keys, so :func:`load` blanks the lines of
the ``synthesis:`` section (keeping every other line where it was, so that errors in the rest
still name the right line), validates the rest with :func:`slung_ctrl.config.loads` and then
the section itself. Errors are one sentence naming the file, the line and the key path.

Schema (every key optional; SI units, gains in the units of :class:`slung_ctrl.params.Gains`)::

    synthesis:
      objective: margins          # margins | tracking (see slung_ctrl.synth.search)
      seed: 0                     # default: simulation.seed
      budget: {linear: 600, roa: 40, shell: 2}   # evaluations of the cheap linear objective / of the LDI ROA
                                  # certificate / finalists scored with the shell certificate (full mode)
      bounds:                     # per gain [low, high] with 0 < low < high (searched in log space),
        quad_attitude: {kp: [90, 9000], kd: [6, 600]}     # or a number (held fixed);
        load_attitude: {kp: [0.55, 55], kd: [0.125, 12.5]}  # default: start / 10 .. start * 10
        load_position: {kp: [0.0036, 3.6], kd: [0.0033, 3.3]}  # (start / 100 .. start * 10 for tier 3)
      inner_bandwidth_max: 100.0  # [rad/s] cap on the quadrotor-attitude closed-loop bandwidth
      weights: {phase_margin: 1, gain_margin: 1, separation: 1, stability: 1, region: 1,
                bandwidth: 1, actuator: 1}
      tracking:                   # objective: tracking only (a Fig. 7 chirp, see the note)
        amplitude: [0.5, 0.4]     # [m]
        f0_hz: 0.2
        f1_hz: 0.7
        duration: 100.0           # [s]
        tolerance: 0.05           # [m] tracked while |x_L - x_L^d| < tolerance
        initial_error: 0.05       # [m] horizontal load error at t = 0
        dt: 0.002                 # [s] RK4 step
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Mapping

import numpy as np
import yaml

from .. import config as _config
from ..errors import ConfigError
from ..params import Gains
from .vector import GAIN_NAMES, gains_to_vector

__all__ = ["WEIGHT_KEYS", "OBJECTIVES", "TrackingSpec", "SynthesisSettings", "default_bounds",
           "load", "loads", "strip_section"]

#: Groups of normalised margins that a weight can scale (see slung_ctrl.synth.search).
WEIGHT_KEYS = ("phase_margin", "gain_margin", "separation", "stability", "region", "bandwidth", "actuator")
OBJECTIVES = ("margins", "tracking")
#: Default bound factors around the starting gains (low, high): tier 3 may need to get much
#: softer (its horizontal loop acts on m_L only, erratum P3-5), the others a decade either way.
DEFAULT_SPREAD = {"quad_attitude": (10.0, 10.0), "load_attitude": (10.0, 10.0), "load_position": (100.0, 10.0)}
DEFAULT_BUDGET = {"linear": 600, "roa": 40, "shell": 2}
DEFAULT_INNER_BANDWIDTH_MAX = 100.0  # [rad/s]


@dataclass(frozen=True, slots=True, kw_only=True)
class TrackingSpec:
    """The chirp of the tracking objective (paper Fig. 7, continued past resonance).

    Parameters
    ----------
    amplitude : (a_x, a_z)
        Load amplitudes [m].
    f0_hz, f1_hz : float
        Instantaneous frequency at t = 0 and t = duration [Hz] (linear sweep).
    duration : float
        Sweep time [s].
    tolerance : float
        Tracking-error bound [m]: a frequency counts as tracked while |x_L - x_L^d| < tolerance.
    initial_error : float
        Horizontal load-position error at t = 0 [m] (Fig. 7 run A: 5 cm).
    dt : float
        RK4 step [s].
    """

    amplitude: tuple = (0.5, 0.4)
    f0_hz: float = 0.2
    f1_hz: float = 0.7
    duration: float = 100.0
    tolerance: float = 0.05
    initial_error: float = 0.05
    dt: float = 2e-3

    def __post_init__(self) -> None:
        amp = tuple(float(a) for a in np.broadcast_to(np.asarray(self.amplitude, float), (2,)))
        if not all(math.isfinite(a) for a in amp):
            raise ConfigError(f"`tracking.amplitude` must be two finite numbers [m], got {self.amplitude!r}.")
        object.__setattr__(self, "amplitude", amp)
        for name in ("f0_hz", "f1_hz", "duration", "tolerance", "dt"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v > 0):
                raise ConfigError(f"`tracking.{name}` must be a finite number > 0, got {getattr(self, name)!r}.")
            object.__setattr__(self, name, v)
        v = float(self.initial_error)
        if not (math.isfinite(v) and v >= 0):
            raise ConfigError(f"`tracking.initial_error` must be a finite number >= 0 m, got {self.initial_error!r}.")
        object.__setattr__(self, "initial_error", v)
        if self.f1_hz <= self.f0_hz:
            raise ConfigError(f"`tracking.f1_hz` must be > f0_hz = {self.f0_hz}, got {self.f1_hz}.")


def _check_bound(name: str, lo: float, hi: float) -> tuple[float, float]:
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise ConfigError(f"`bounds.{name}` must be finite, got [{lo!r}, {hi!r}].")
    if lo <= 0.0:
        raise ConfigError(f"`bounds.{name}` must have a low end > 0 (gains are searched in log space), got {lo!r}.")
    if lo > hi:
        raise ConfigError(f"`bounds.{name}` is inverted: low {lo!r} > high {hi!r}.")
    return float(lo), float(hi)


def default_bounds(gains: Gains) -> tuple:
    """Bounds around ``gains`` (factors :data:`DEFAULT_SPREAD` of |gain|); ConfigError for a zero gain.

    Parameters
    ----------
    gains : Gains
        The starting gains (nonzero).

    Returns
    -------
    tuple of (lo, hi)
        One pair per name of :data:`GAIN_NAMES`, around |gain|.

    Raises
    ------
    ConfigError
        A starting gain is zero or not finite.
    """
    out = []
    for name in GAIN_NAMES:
        tier, k = name.split(".")
        v = float(np.asarray(getattr(gains, tier)[0 if k == "kp" else 1]))
        if not (math.isfinite(v) and v != 0):
            raise ConfigError(f"`synthesis.bounds.{name}` is required: the starting gain is {v!r}, and default "
                              "bounds are factors around a nonzero starting gain.")
        # a negative starting gain (a sign slip is the usual cause) centres the bounds on |v|
        down, up = DEFAULT_SPREAD[tier]
        out.append((abs(v) / down, abs(v) * up))
    return tuple(out)


@dataclass(frozen=True, slots=True, kw_only=True)
class SynthesisSettings:
    """What the synthesis searches, under which limits, and how hard.

    Parameters
    ----------
    bounds : 6 pairs (low, high)
        Search interval of each gain, order :data:`GAIN_NAMES`; 0 < low <= high, low == high
        holds the gain fixed. Units as :class:`slung_ctrl.params.Gains`.
    inner_bandwidth_max : float
        Cap on the closed-loop bandwidth of tier 1 (quadrotor attitude) [rad/s]: the rotors and
        the attitude estimator limit how fast the innermost loop may be.
    weights : mapping
        Weight of each group of normalised margins (keys :data:`WEIGHT_KEYS`, > 0, default 1):
        the score is min_k w_k m_k over the margins m_k.
    seed : int
        Seed of the quasi-random starting points; same seed, same result.
    budget_linear, budget_roa : int
        Evaluations of the cheap linear objective and of the region-of-attraction certificate.
    budget_shell : int
        Finalists scored with the gate's shell certificate (full mode only; 0: none).
    objective : "margins" or "tracking"
    tracking : TrackingSpec
        Chirp of the tracking objective.
    """

    bounds: tuple
    inner_bandwidth_max: float = DEFAULT_INNER_BANDWIDTH_MAX
    weights: Mapping = field(default_factory=dict)
    seed: int = 0
    budget_linear: int = DEFAULT_BUDGET["linear"]
    budget_roa: int = DEFAULT_BUDGET["roa"]
    budget_shell: int = DEFAULT_BUDGET["shell"]
    objective: str = "margins"
    tracking: TrackingSpec = field(default_factory=TrackingSpec)

    def __post_init__(self) -> None:
        try:
            pairs = [tuple(b) for b in self.bounds]
        except TypeError:
            raise ConfigError(f"`bounds` must be 6 pairs (low, high), got {self.bounds!r}.") from None
        if len(pairs) != len(GAIN_NAMES) or any(len(p) != 2 for p in pairs):
            raise ConfigError(f"`bounds` must be 6 pairs (low, high) in the order {GAIN_NAMES}, got {self.bounds!r}.")
        object.__setattr__(self, "bounds", tuple(_check_bound(n, float(lo), float(hi))
                                                 for n, (lo, hi) in zip(GAIN_NAMES, pairs)))
        if all(lo == hi for lo, hi in self.bounds):
            raise ConfigError("`bounds` leave nothing to search: every gain is fixed (low == high).")
        v = float(self.inner_bandwidth_max)
        if not (math.isfinite(v) and v > 0):
            raise ConfigError(f"`inner_bandwidth_max` must be a finite bandwidth > 0 rad/s, got {self.inner_bandwidth_max!r}.")
        object.__setattr__(self, "inner_bandwidth_max", v)
        w = dict(self.weights)
        for k, x in w.items():
            if k not in WEIGHT_KEYS:
                raise ConfigError(f"`weights` has unknown key {k!r}; expected keys from {WEIGHT_KEYS}.")
            if isinstance(x, bool) or not isinstance(x, (int, float)) or not (math.isfinite(x) and x > 0):
                raise ConfigError(f"`weights.{k}` must be a finite number > 0, got {x!r}.")
        object.__setattr__(self, "weights", MappingProxyType({k: float(w.get(k, 1.0)) for k in WEIGHT_KEYS}))
        for name, lo in (("seed", 0), ("budget_linear", 1), ("budget_roa", 0), ("budget_shell", 0)):
            x = getattr(self, name)
            if isinstance(x, bool) or not isinstance(x, (int, np.integer)) or x < lo:
                raise ConfigError(f"`{name}` must be an integer >= {lo}, got {x!r}.")
            object.__setattr__(self, name, int(x))
        if self.objective not in OBJECTIVES:
            raise ConfigError(f"`objective` must be one of {', '.join(OBJECTIVES)}, got {self.objective!r}.")
        if not isinstance(self.tracking, TrackingSpec):
            raise ConfigError(f"`tracking` must be a TrackingSpec, got {type(self.tracking).__name__}.")

    @property
    def free(self) -> np.ndarray:
        """(6,) bool: the gains that are searched (low < high)."""
        return np.array([lo < hi for lo, hi in self.bounds])

    @property
    def log_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(6,), (6,): natural logarithms of the low and high ends."""
        b = np.log(np.array(self.bounds))
        return b[:, 0], b[:, 1]

    def contains(self, gains: Gains) -> bool:
        """Whether every gain lies in its bounds (the start must, for 'never worse than the start').

        Parameters
        ----------
        gains : Gains
            Scalar gains.

        Returns
        -------
        bool
            True when each of the six gains lies in its ``bounds`` (to a relative 1e-12).
        """
        k = gains_to_vector(gains, log=False)
        lo, hi = np.array(self.bounds).T
        return bool(np.all(k >= lo * (1 - 1e-12)) and np.all(k <= hi * (1 + 1e-12)))

    def to_dict(self) -> dict:
        """Plain-Python form (the tuned file's header records it).

        Returns
        -------
        dict
            ``objective``, ``seed``, ``budget``, ``bounds`` (a fixed gain as one number),
            ``inner_bandwidth_max``, ``weights``.
        """
        b = {}
        for (lo, hi), name in zip(self.bounds, GAIN_NAMES):
            tier, k = name.split(".")
            b.setdefault(tier, {})[k] = lo if lo == hi else [lo, hi]
        return {"objective": self.objective, "seed": self.seed,
                "budget": {"linear": self.budget_linear, "roa": self.budget_roa, "shell": self.budget_shell},
                "bounds": b,
                "inner_bandwidth_max": self.inner_bandwidth_max, "weights": dict(self.weights)}


# ------------------------------------------------------------------------------ loading

def strip_section(text: str, key: str = "synthesis") -> tuple[str, tuple[int, int] | None]:
    """``text`` with the top-level block ``key:`` replaced by blank lines, and its line range.

    Returns ``(text, (first, last))`` with 0-based inclusive line numbers, or ``(text, None)``
    when there is no such top-level key (or the document is not a block mapping, in which case
    the strict loader reports the problem). Blanking keeps the line of every other key.

    Parameters
    ----------
    text : str
        A YAML document.
    key : str
        The top-level key to blank (default ``"synthesis"``).

    Returns
    -------
    text : str
        The document with the block blanked.
    lines : (int, int) or None
        Its 0-based inclusive line range, or None.
    """
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError:
        return text, None
    if not isinstance(node, yaml.MappingNode) or node.flow_style:
        return text, None
    for k, v in node.value:
        if isinstance(k, yaml.ScalarNode) and k.value == key:
            lines = text.splitlines(keepends=True)
            first = k.start_mark.line
            # a block value ends where the next token starts (column 0 of a later line)
            last = v.end_mark.line - (1 if v.end_mark.column == 0 and v.end_mark.line > first else 0)
            last = min(max(last, first), len(lines) - 1)
            blank = ["\n" if ln.endswith("\n") else "" for ln in lines[first:last + 1]]
            return "".join(lines[:first] + blank + lines[last + 1:]), (first, last)
    return text, None


def _pair_or_fixed(doc, value, path: str) -> tuple[float, float]:
    if isinstance(value, (list, tuple)):
        if len(value) != 2:
            raise doc.error(path, f"{path} must be [low, high] with 0 < low < high (or a number to hold the gain "
                                  f"fixed), got {_config.format_value(value)}.")
        lo = _config.parse_number(doc, value[0], path)
        hi = _config.parse_number(doc, value[1], path)
        if lo <= 0:
            raise doc.error(path, f"{path} must have a low end > 0 (gains are searched in log space), got {lo}.")
        if lo > hi:
            raise doc.error(path, f"{path} is inverted: low {lo} > high {hi}.")
        if lo == hi:
            raise doc.error(path, f"{path} is empty: low == high == {lo} (write a number to hold a gain fixed).")
        return lo, hi
    v = _config.parse_number(doc, value, path, positive=True)
    return v, v


def loads(text: str, source: str = "<string>") -> tuple:
    """Parse a gains document with an optional ``synthesis:`` section.

    Parameters
    ----------
    text : str
        The gains document.
    source : str
        Its name in error messages (the file path).

    Returns
    -------
    (VerifyConfig, SynthesisSettings)
        The config of everything but the section (validated by :func:`slung_ctrl.config.loads`)
        and the validated settings (defaults where the section is silent).

    Raises
    ------
    ConfigError
        One sentence naming the file, line and key path.
    """
    stripped, _ = strip_section(text)
    cfg = _config.loads(stripped, source=source)
    doc = _config.SourceDoc(text, source)
    raw = doc.data.get("synthesis") if isinstance(doc.data, dict) else None
    syn = _config.parse_mapping(doc, raw, "synthesis", {"objective": False, "seed": False, "budget": False, "bounds": False,
                                                   "inner_bandwidth_max": False, "weights": False, "tracking": False})
    kw: dict = {}
    if "objective" in syn:
        if syn["objective"] not in OBJECTIVES:
            raise doc.error("synthesis.objective", f"synthesis.objective must be one of {', '.join(OBJECTIVES)}, "
                                                   f"got {_config.format_value(syn['objective'])}.")
        kw["objective"] = syn["objective"]
    kw["seed"] = _config.parse_int(doc, syn["seed"], "synthesis.seed", 0) if "seed" in syn else cfg.simulation.seed
    bud = _config.parse_mapping(doc, syn.get("budget"), "synthesis.budget", {"linear": False, "roa": False,
                                                                             "shell": False})
    if "linear" in bud:
        kw["budget_linear"] = _config.parse_int(doc, bud["linear"], "synthesis.budget.linear", 1)
    if "roa" in bud:
        kw["budget_roa"] = _config.parse_int(doc, bud["roa"], "synthesis.budget.roa", 0)
    if "shell" in bud:
        kw["budget_shell"] = _config.parse_int(doc, bud["shell"], "synthesis.budget.shell", 0)
    # bounds: defaults around the start, overridden per gain
    try:
        bounds = list(default_bounds(cfg.gains))
    except ConfigError:
        bounds = [None] * len(GAIN_NAMES)
    braw = _config.parse_mapping(doc, syn.get("bounds"), "synthesis.bounds",
                            {"quad_attitude": False, "load_attitude": False, "load_position": False})
    for tier in ("quad_attitude", "load_attitude", "load_position"):
        t = _config.parse_mapping(doc, braw.get(tier), f"synthesis.bounds.{tier}", {"kp": False, "kd": False})
        for k, v in t.items():
            bounds[GAIN_NAMES.index(f"{tier}.{k}")] = _pair_or_fixed(doc, v, f"synthesis.bounds.{tier}.{k}")
    for name, b in zip(GAIN_NAMES, bounds):
        if b is None:
            raise doc.error("synthesis.bounds", f"synthesis.bounds.{name} is required: the starting gain is <= 0, "
                                                "and default bounds are factors around a positive gain.")
    if all(lo == hi for lo, hi in bounds):
        raise doc.error("synthesis.bounds", "synthesis.bounds leave nothing to search: every gain is held fixed.")
    kw["bounds"] = tuple(bounds)
    if "inner_bandwidth_max" in syn:
        kw["inner_bandwidth_max"] = _config.parse_number(doc, syn["inner_bandwidth_max"], "synthesis.inner_bandwidth_max",
                                                    positive=True)
    w = _config.parse_mapping(doc, syn.get("weights"), "synthesis.weights", {k: False for k in WEIGHT_KEYS})
    kw["weights"] = {k: _config.parse_number(doc, v, f"synthesis.weights.{k}", positive=True) for k, v in w.items()}
    tr = _config.parse_mapping(doc, syn.get("tracking"), "synthesis.tracking",
                          {"amplitude": False, "f0_hz": False, "f1_hz": False, "duration": False, "tolerance": False,
                           "initial_error": False, "dt": False})
    tkw: dict = {}
    for k, v in tr.items():
        p = f"synthesis.tracking.{k}"
        if k == "amplitude":
            tkw[k] = _config.parse_vector(doc, v, p, 2)
        else:
            tkw[k] = _config.parse_number(doc, v, p, positive=(k != "initial_error"), nonneg=(k == "initial_error"))
    try:
        kw["tracking"] = TrackingSpec(**tkw)
    except ConfigError as exc:
        raise doc.error("synthesis.tracking", f"synthesis.{str(exc).strip('`').replace('`', '')}") from None
    return cfg, SynthesisSettings(**kw)


def load(path: str | Path) -> tuple:
    """Read a gains file with an optional ``synthesis:`` section; see :func:`loads`.

    Parameters
    ----------
    path : str or Path
        The gains file.

    Returns
    -------
    (VerifyConfig, SynthesisSettings)
        As :func:`loads`.

    Raises
    ------
    ConfigError
        The file cannot be read, or as :func:`loads`.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{p}: cannot read the file ({exc.__class__.__name__}: "
                          f"{getattr(exc, 'strerror', None) or exc}).") from None
    return loads(text, source=str(path))
