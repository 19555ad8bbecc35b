"""``gains.yaml`` <-> frozen dataclasses, strictly.

Every error is one sentence that names the file, the line and the key path, e.g.
``gains.yaml:9: gains.load_attitude.kd must be a finite number, got 'fast'``. Physically
meaningless values (masses, lengths, inertia <= 0, NaN, inf) are input errors; gains that are
finite numbers of any sign load fine and are judged by the verification checks.

Hostile or odd input is refused before it can cost time or memory:

* the size (``MAX_BYTES``, 1 MiB; ``max_bytes=``, ``$SLUNG_MAX_BYTES``, ``--max-bytes``) is
  checked with ``stat`` before reading and the read itself is bounded;
* the text must be UTF-8 without control characters, and hold exactly one YAML document
  whose top level is a mapping;
* the YAML is composed into a node graph first (a private ``SafeLoader`` subclass). Nesting
  deeper than ``MAX_DEPTH`` is refused while scanning and composing. On the graph, before any
  Python object is constructed: more than ``MAX_NODES`` nodes with every alias expanded
  (counted with memoisation per node, so an alias bomb costs what its text costs), recursive
  aliases, duplicate keys at every level (both lines named) and integers of more than
  ``MAX_INT_DIGITS`` digits;
* YAML 1.2 floats with an exponent (``1e9``, ``-2E+3``, ``1.0e-12``) are numbers (YAML 1.1,
  PyYAML's default, reads ``1e9`` as a string);
* the vehicle must hover within its limits: thrust_min < (m_Q + m_L) g < thrust_max, the
  reference's nominal thrust within them, and the certificate's bounds on kappa = f/(m_Q l)
  consistent (0 < alpha_min <= every nominal kappa <= alpha), each message with the numbers;
* ``simulation.samples`` <= ``MAX_SAMPLES``, horizon / dt <= ``MAX_STEPS`` steps.

Schema (SI units, radians); keys marked * are required::

    name: str                              # default: the file's stem
    vehicle*:
      quad_mass*, load_mass*, cable_length*, quad_inertia*   # m_Q, m_L, l, J_Q (> 0)
      gravity: 9.81
      thrust_max: none                     # f_max [N] (> 0); alpha = f_max / (m_Q l)
      thrust_min: none                     # f_min [N] (> 0); alpha_min = f_min / (m_Q l)
      moment_max: none                     # |M| <= M_max [N m]
    gains*:
      quad_attitude*: {kp*, kd*}           # k_p^Q, k_d^Q, eq. (25)
      load_attitude*: {kp*, kd*}           # k_p^L, k_d^L, eq. (29)
      load_position*: {kp*, kd*}           # k_p^x, k_d^x, eq. (37)
    reference: {kind: hover}               # hover {position: [x, z]}
                                           # sinusoid {amplitude: [ax, az], frequency_hz, center, phase}
                                           # chirp {amplitude, f0_hz, f1_hz, duration, center, sweep}
    certificate: {}                        # alpha, alpha_min, beta, C, d1, d2, d3, c1, c2, c_Q
    requirements:                          # see slung_ctrl.params.Requirements
      phase_margin_deg: 45, gain_margin_db: 6, tier_separation: 3, decay_rate: 0.05
      region: {load_position: 0.1, load_velocity: 0.1, load_angle: 0.1, quad_angle: 0.1}
      mass_error: {load_fraction: 0.1, max_offset: 0.1}  # gates by default: the steady load
                                           # offset [m] of a relative load-mass error < max_offset
      disk_margin: {gain_db, phase_deg}    # optional (at least one): balanced disk margin of every tier
      sensitivity_peak: 2.0                # optional: largest Ms = ||1/(1+L)||_inf of every tier (> 1)
      delay_margin: 0.01                   # optional: smallest delay margin [s] of every tier (> 0)
    simulation: {samples: 2000, horizon: 20.0, seed: 0, dt: 0.002}
    controller: {split: paper}             # tier-3 law of (37)-(38): "paper" (printed: all feedback
                                           # in A) or "mass_weighted" (erratum P3-5)
                                           # rate_hz, delay_s: 0, pade_order: 4 (optional): the whole
                                           # cascade sampled at rate_hz, commands applied delay_s late
                                           # and held (slung_ctrl.params.ControllerTiming)
    synthesis: {...}                       # read by slung_ctrl.synth (bounds, budget, weights);
                                           # verification ignores it
"""

from __future__ import annotations

import difflib
import hashlib
import math
import os
import re
import stat
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from .errors import ConfigError
from .params import ControllerTiming, DiskMarginRequirement, Gains, MassError, PlantRange, Region, Requirements, Vehicle

__all__ = ["VerifyConfig", "ReferenceSpec", "SimulationSettings", "load", "loads", "read_text", "max_bytes_default",
           "CERTIFICATE_KEYS", "MAX_BYTES", "MAX_BYTES_ENV", "MAX_NODES", "MAX_DEPTH", "MAX_INT_DIGITS",
           "MAX_SAMPLES", "MAX_STEPS", "SourceDoc", "format_value", "parse_mapping", "parse_number", "parse_vector",
           "parse_int"]

CERTIFICATE_KEYS = ("alpha", "alpha_min", "beta", "C", "d1", "d2", "d3", "c1", "c2", "c_Q")
_REFERENCE_KEYS = {
    "hover": {"kind": False, "position": False},
    "sinusoid": {"kind": False, "amplitude": True, "frequency_hz": True, "center": False, "phase": False},
    "chirp": {"kind": False, "amplitude": True, "f0_hz": True, "f1_hz": True, "duration": True,
              "center": False, "sweep": False},
}


@dataclass(frozen=True, slots=True, kw_only=True)
class ReferenceSpec:
    """The reference motion the certificate must cover: ``kind`` and its parameters.

    Attributes
    ----------
    kind : str
        ``"hover"``, ``"sinusoid"`` or ``"chirp"`` (the ``reference.kind`` key).
    params : dict
        The section's other keys, as loaded: hover ``position`` [m]; sinusoid ``amplitude`` [m],
        ``frequency_hz`` [Hz], ``center`` [m], ``phase`` [rad]; chirp ``amplitude`` [m],
        ``f0_hz``, ``f1_hz`` [Hz], ``duration`` [s], ``center`` [m], ``sweep``.
    """

    kind: str = "hover"
    params: dict = field(default_factory=dict)

    def build(self):
        """The :mod:`slung_ctrl.references` object of this section (``verify.checks.build_reference`` calls it).

        Returns
        -------
        Reference
            :func:`slung_ctrl.references.hover`, :func:`~slung_ctrl.references.sinusoid` or
            :func:`~slung_ctrl.references.chirp` built from ``params`` (defaults: centre (0, 0) m,
            phase 0 rad, linear sweep).
        """
        from . import references

        p = dict(self.params)
        if self.kind == "hover":
            return references.hover(position=p.get("position", (0.0, 0.0)))
        if self.kind == "sinusoid":
            return references.sinusoid(amplitude=p["amplitude"], frequency_hz=p["frequency_hz"],
                                       center=p.get("center", (0.0, 0.0)), phase=p.get("phase", 0.0))
        return references.chirp(amplitude=p["amplitude"], f0_hz=p["f0_hz"], f1_hz=p["f1_hz"], duration=p["duration"],
                                center=p.get("center", (0.0, 0.0)), sweep=p.get("sweep", "linear"))


@dataclass(frozen=True, slots=True, kw_only=True)
class SimulationSettings:
    """Monte-Carlo settings: sample count, horizon [s], seed and RK4 step [s].

    Attributes
    ----------
    samples : int
        Number of Monte-Carlo initial conditions (<= ``MAX_SAMPLES``).
    horizon : float
        Simulated time per sample [s].
    seed : int
        Seed of ``numpy.random.default_rng`` for the samples.
    dt : float
        Fixed RK4 step [s]; ``horizon / dt`` <= ``MAX_STEPS``.
    """

    samples: int = 2000
    horizon: float = 20.0
    seed: int = 0
    dt: float = 0.002


@dataclass(frozen=True, slots=True, kw_only=True)
class VerifyConfig:
    """A validated gains file.

    Attributes
    ----------
    name : str
        The gain set's name (``name`` key; default the file's stem).
    source : str
        Where it was read from (the path, or ``"<string>"``), used in messages.
    sha256 : str
        Hex SHA-256 of the document's text, recorded in reports.
    vehicle : Vehicle
        The nominal plant (m_Q, m_L, l, J_Q, g).
    gains : Gains
        The three tiers' (k_p, k_d) of eqs. (25), (29), (37).
    thrust_max, thrust_min : float or None
        f_max, f_min [N]; they set alpha = f_max / (m_Q l) and alpha_min = f_min / (m_Q l).
        None: unbounded.
    moment_max : float or None
        Bound M_max on |M| [N m]; None: unbounded.
    reference : ReferenceSpec
        The reference motion to certify.
    certificate : dict
        The optional ``certificate`` constants (alpha, alpha_min, beta, C, d1, d2, d3, c1, c2, c_Q).
    requirements : Requirements
        The thresholds the gate applies.
    simulation : SimulationSettings
        Monte-Carlo settings.
    split : str
        Tier-3 law of eqs. (37)-(38): ``"paper"`` or ``"mass_weighted"`` (erratum P3-5).
    timing : ControllerTiming or None
        The sampled controller's rate and delay; None for a continuous controller.
    plant : PlantRange or None
        The true plant's parameter box; None: exactly ``vehicle``.
    """

    name: str
    source: str
    sha256: str
    vehicle: Vehicle
    gains: Gains
    thrust_max: float | None = None
    thrust_min: float | None = None
    moment_max: float | None = None
    reference: ReferenceSpec = field(default_factory=ReferenceSpec)
    certificate: dict = field(default_factory=dict)
    requirements: Requirements = field(default_factory=Requirements)
    simulation: SimulationSettings = field(default_factory=SimulationSettings)
    split: str                            # tier-3 law, "paper" or "mass_weighted": no default (the loader sets it)
    timing: ControllerTiming | None       # sampled controller (None: continuous): no default (the loader sets it)
    plant: PlantRange | None = None       # the true plant's parameter box (None: exactly ``vehicle``)


#: Input size limit [bytes] of a gains file (a real one is ~2 kB); the environment variable
#: ``SLUNG_MAX_BYTES`` or ``max_bytes=`` (CLI ``--max-bytes``) overrides it.
MAX_BYTES = 1 << 20
MAX_BYTES_ENV = "SLUNG_MAX_BYTES"
#: Largest number of YAML nodes the document may have once every alias is expanded
#: (a gains file has ~100; an alias bomb has 10^9 and more). Counted on the composed node
#: graph, before anything is constructed.
MAX_NODES = 10_000
#: Deepest nesting of collections (a gains file nests 4 deep); deeper input is refused while it
#: is composed, before Python's recursion limit is reached.
MAX_DEPTH = 32
#: Most digits an integer may have (float range ends at 309 digits; nothing here needs more than 20).
MAX_INT_DIGITS = 30
#: Largest ``simulation.samples`` (one Monte-Carlo batch holds every run's state; 2000 is the default).
MAX_SAMPLES = 100_000
#: Largest number of RK4 steps ``simulation.horizon / simulation.dt`` of one Monte-Carlo run.
MAX_STEPS = 10_000_000
#: Longest ``name`` [characters] (it becomes a report folder and a JUnit suite name).
MAX_NAME = 200
#: Longest error message after the file name [characters].
MAX_MESSAGE = 400
#: Longest error message excerpt of an offending value [characters].
_SHOW = 60

# YAML 1.2 floats with an exponent and no dot (1e9, -2E+3, .5e1 has a dot but 1.1 needs a sign on
# the exponent): PyYAML's YAML 1.1 resolver reads them as strings.
_FLOAT12 = re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$")


class _Refused(Exception):
    """Input the composer refuses (too deep): carries the mark and the problem."""

    def __init__(self, problem: str, mark):
        super().__init__(problem)
        self.problem, self.problem_mark = problem, mark


class _Resolver(yaml.resolver.Resolver):
    """PyYAML's (YAML 1.1) implicit types plus YAML 1.2 floats with an exponent and no dot."""


_Resolver.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT12, list("-+0123456789."))


class _Limited:
    """Composer limits: nesting depth and node count, checked per node while composing (so a
    1 MiB flow list stops after MAX_NODES nodes, not after building half a million)."""

    def _limits_init(self) -> None:
        self._depth = 0
        self._nodes = 0

    def compose_node(self, parent, index):
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                raise _Refused(f"YAML nested deeper than {MAX_DEPTH} levels (a gains file nests 4)", self.peek_event().start_mark)
            self._nodes += 1
            if self._nodes > MAX_NODES:
                raise _Refused(f"more than {MAX_NODES} YAML nodes (a gains file has about 100)",
                               self.peek_event().start_mark)
            return yaml.composer.Composer.compose_node(self, parent, index)
        finally:
            self._depth -= 1


try:  # libyaml scans and parses in C (1 MiB in milliseconds); composing stays in Python, with the limits
    from yaml._yaml import CParser as _CParser
except ImportError:  # pragma: no cover - PyYAML built without libyaml
    _CParser = None

if _CParser is not None:
    class _Loader(_Limited, yaml.composer.Composer, _CParser, yaml.constructor.SafeConstructor, _Resolver):
        """libyaml events, the Python composer with limits, the safe constructor, YAML 1.2 floats."""

        def __init__(self, stream):
            _CParser.__init__(self, stream)
            yaml.composer.Composer.__init__(self)
            yaml.constructor.SafeConstructor.__init__(self)
            _Resolver.__init__(self)
            self._limits_init()
else:  # pragma: no cover
    class _Loader(_Limited, yaml.reader.Reader, yaml.scanner.Scanner, yaml.parser.Parser, yaml.composer.Composer,
                  yaml.constructor.SafeConstructor, _Resolver):
        """The pure-Python SafeLoader with the limits and YAML 1.2 floats."""

        def __init__(self, stream):
            yaml.reader.Reader.__init__(self, stream)
            yaml.scanner.Scanner.__init__(self)
            yaml.parser.Parser.__init__(self)
            yaml.composer.Composer.__init__(self)
            yaml.constructor.SafeConstructor.__init__(self)
            _Resolver.__init__(self)
            self._limits_init()

        def fetch_flow_collection_start(self, TokenClass):
            # refused while scanning: the scanner keeps state per flow level, so 10^4 nested '['
            # would cost seconds before the composer's limit is reached
            if self.flow_level >= MAX_DEPTH:
                raise _Refused(f"YAML nested deeper than {MAX_DEPTH} levels (a gains file nests 4)", self.get_mark())
            super().fetch_flow_collection_start(TokenClass)


_INT_TAG = "tag:yaml.org,2002:int"
_STR_TAG = "tag:yaml.org,2002:str"
_MERGE_TAG = "tag:yaml.org,2002:merge"


def _line_of_offset(text: str, offset: int) -> int:
    return text.count("\n", 0, max(0, offset)) + 1


class SourceDoc:
    """Parsed YAML with the line of every key path, for error messages.

    The text is composed into a node graph first (cheap: an alias is a reference to its anchor's
    node). On that graph, before anything is constructed: the size with every alias expanded
    (memoised per node, so an alias bomb costs as much as its text) against ``MAX_NODES``,
    recursive aliases, duplicate keys at every level (both lines named), integers of more than
    ``MAX_INT_DIGITS`` digits. Only then are Python objects constructed.

    Parameters
    ----------
    text : str
        The YAML text of one document.
    source : str
        Name of the file (or other origin) the text came from; every error message starts with it.

    Attributes
    ----------
    source : str
        As given.
    data : object
        The constructed document (``None`` for an empty one).
    lines : dict of str to int
        1-based line of every mapping key, by dotted key path (``"gains.k_x"``; the first
        occurrence wins).

    Raises
    ------
    ConfigError
        The text is not valid YAML, or is refused (too large, recursive aliases, duplicate keys,
        oversized integers, nested too deeply); the message names ``source`` and the line.
    """

    def __init__(self, text: str, source: str):
        self.source = source
        self.lines: dict[str, int] = {}
        loader = None
        try:
            loader = _Loader(text)
            node = loader.get_single_node()
            if node is not None:
                self._inspect(node, loader)
                self.data = loader.construct_document(node)
            else:
                self.data = None
        except (yaml.YAMLError, _Refused) as exc:
            raise self._yaml_error(exc, text) from None
        except RecursionError:
            raise ConfigError(f"{source}: not valid YAML: nested too deeply.") from None
        finally:
            if loader is not None:
                loader.dispose()
        if node is not None:
            self._walk(node, "")

    def _yaml_error(self, exc, text: str) -> ConfigError:
        mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
        if isinstance(exc, yaml.reader.ReaderError):
            line = f":{_line_of_offset(text, exc.position)}"
            ch = exc.character if isinstance(exc.character, int) else ord(exc.character)
            problem = f"control character U+{ch:04X} at offset {exc.position} is not allowed (a gains file is YAML text)"
        else:
            # libyaml puts an error at the end of the stream on a line after the last one
            line = f":{min(mark.line + 1, text.count(chr(10)) + 1)}" if mark is not None else ""
            problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
            if problem == "but found another document":
                problem = "one document expected, found a second one ('---')"
            if "maximum nesting depth" in problem:  # libyaml >= 0.2.6 (PyYAML 6.0.5) has a limit of its own
                return ConfigError(f"{self.source}{line}: refused: YAML nested deeper than {MAX_DEPTH} levels "
                                   "(a gains file nests 4).")
            if mark is not None and "\t" in (text.splitlines()[mark.line:mark.line + 1] or [""])[0]:
                problem += " (a tab on this line: indent with spaces)"
        if isinstance(exc, _Refused):
            return ConfigError(f"{self.source}{line}: refused: {problem}.")
        return ConfigError(f"{self.source}{line}: not valid YAML: {problem}.")

    def _at(self, node) -> str:
        return f"{self.source}:{node.start_mark.line + 1}"

    def _inspect(self, root, loader) -> None:
        """Budget, recursion, duplicate keys and integer length on the node graph."""
        size: dict[int, int] = {}
        depth: dict[int, int] = {}
        active: set[int] = set()

        def visit(node, path: str) -> int:
            k = id(node)
            if k in size:
                return size[k]
            if k in active:
                raise ConfigError(f"{self._at(node)}: {path or 'the document'}: a recursive alias (an anchor used "
                                  "inside itself) is not allowed.")
            active.add(k)
            n, d = 1, 0
            if node.tag not in loader.yaml_constructors and node.tag != _MERGE_TAG:
                raise ConfigError(f"{self._at(node)}: {path or 'the document'}: unknown YAML tag {node.tag!r} (a gains "
                                  "file needs none).")
            if isinstance(node, yaml.ScalarNode):
                if node.tag == _INT_TAG and len(node.value) > MAX_INT_DIGITS:
                    raise ConfigError(f"{self._at(node)}: {path or 'the document'} must be a number of at most "
                                      f"{MAX_INT_DIGITS} digits, got an integer of {len(node.value)} characters.")
                if node.tag not in (_STR_TAG, _MERGE_TAG):   # e.g. `!!int fast`: the constructor's error, located
                    try:
                        loader.construct_object(node)
                    # PyYAML's own constructors fail on empty or odd scalars with IndexError (`!!int`),
                    # KeyError (`!!bool`) or AttributeError (`!!timestamp x`): those are bad input too.
                    except (yaml.YAMLError, ValueError, TypeError, OverflowError, IndexError, KeyError,
                            AttributeError) as exc:
                        what = (f"no constructor for the tag {node.tag}" if isinstance(exc, yaml.constructor.ConstructorError)
                                else getattr(exc, "problem", None) or str(exc))
                        raise ConfigError(f"{self._at(node)}: {path or 'the document'}: cannot read "
                                          f"{format_value(node.value)} as {node.tag.rsplit(':', 1)[-1]} "
                                          f"({' '.join(str(what).split())[:2 * _SHOW]}).") from None
            elif isinstance(node, yaml.SequenceNode):
                for i, child in enumerate(node.value):
                    n += visit(child, f"{path}[{i}]")
                    d = max(d, depth[id(child)])
                    if n > MAX_NODES:
                        break
            elif isinstance(node, yaml.MappingNode):
                seen: dict = {}
                for kn, vn in node.value:
                    key = kn.value if isinstance(kn, yaml.ScalarNode) else None
                    p = f"{path}.{_short(str(key))}" if path else _short(str(key))
                    if key is not None and kn.tag != _MERGE_TAG:
                        sig = (kn.tag, key)
                        if sig in seen:
                            m0, m1 = seen[sig].start_mark, kn.start_mark
                            where = (f"line {m0.line + 1}, again on line {m1.line + 1}" if m0.line != m1.line else
                                     f"line {m0.line + 1} column {m0.column + 1}, again at column {m1.column + 1}")
                            raise ConfigError(f"{self._at(kn)}: {p}: duplicate key (first given on {where}).")
                        seen[sig] = kn
                    n += visit(kn, p) + visit(vn, p)
                    d = max(d, depth[id(kn)], depth[id(vn)])
                    if n > MAX_NODES:
                        break
            active.discard(k)
            size[k], depth[k] = n, d + 1
            if d + 1 > MAX_DEPTH:
                raise ConfigError(f"{self._at(node)}: {path or 'the document'}: nested deeper than {MAX_DEPTH} levels "
                                  "once aliases are expanded.")
            if n > MAX_NODES:
                raise ConfigError(f"{self._at(node)}: {path or 'the document'}: more than {MAX_NODES} YAML nodes once "
                                  "aliases are expanded (an alias bomb?); a gains file needs about 100.")
            return n

        visit(root, "")

    def _walk(self, node, path: str) -> None:
        if isinstance(node, yaml.MappingNode):
            for k, v in node.value:
                p = f"{path}.{k.value}" if path else str(k.value)
                self.lines.setdefault(p, k.start_mark.line + 1)
                self._walk(v, p)

    def error(self, path: str, message: str) -> ConfigError:
        """A :class:`ConfigError` whose message starts with ``source:line`` of ``path``.

        Parameters
        ----------
        path : str
            Dotted key path the message is about; when it has no recorded line, its closest
            recorded parent's line is used (or no line at all).
        message : str
            The sentence to append after ``source:line: ``.

        Returns
        -------
        ConfigError
            The error, to be raised by the caller.
        """
        line = self.lines.get(path)
        while line is None and "." in path:
            path = path.rsplit(".", 1)[0]
            line = self.lines.get(path)
        where = f"{self.source}:{line}" if line is not None else self.source
        return ConfigError(f"{where}: {message}")


def format_value(v: object) -> str:
    """A value for an error message: strings quoted, long ones cut (one short line).

    Parameters
    ----------
    v : object
        The value as parsed from YAML.

    Returns
    -------
    str
        ``repr`` of a string, ``str`` of anything else, cut to at most ``_SHOW`` characters
        (ending in ``...``); a long list or mapping as ``"a list of N items"``.
    """
    if isinstance(v, (list, tuple, dict)) and len(repr(v)) > _SHOW:
        return f"a {'mapping' if isinstance(v, dict) else 'list'} of {len(v)} items"
    s = repr(v) if isinstance(v, str) else str(v)
    return s if len(s) <= _SHOW else s[: _SHOW - 3] + "..."


def _short(key: str) -> str:
    """A key for a message: cut when it is longer than ``_SHOW`` characters."""
    return key if len(key) <= _SHOW else key[: _SHOW - 3] + "..."


def parse_mapping(doc: SourceDoc, value: object, path: str, allowed: dict[str, bool]) -> dict:
    """Check a mapping: only ``allowed`` keys (name -> required).

    Parameters
    ----------
    doc : SourceDoc
        The parsed document, for the lines in error messages.
    value : object
        The parsed value at ``path``; ``None`` (an empty section) counts as ``{}``.
    path : str
        Dotted key path of ``value`` (``""`` for the top level).
    allowed : dict of str to bool
        Every key the mapping may hold, mapped to whether it is required.

    Returns
    -------
    dict
        ``value`` itself (``{}`` for ``None``).

    Raises
    ------
    ConfigError
        ``value`` is not a mapping, has a non-string or unknown key (with a "did you mean"
        hint), or lacks a required key; the message names the file, line and key path.
    """
    if value is None:
        value = {}
    if not isinstance(value, dict):
        if not path:
            kind = "a list" if isinstance(value, list) else f"the scalar {format_value(value)}"
            raise doc.error(path, f"the top level must be a mapping of sections (vehicle, gains, ...), got {kind}.")
        raise doc.error(path, f"{path} must be a mapping, got {format_value(value)}.")
    for k in value:
        if not isinstance(k, str):
            where = f"{path}.{format_value(k)}" if path else format_value(k)
            raise doc.error(where, f"{where}: keys must be names, got {format_value(k)} ({type(k).__name__}).")
        if k not in allowed:
            close = difflib.get_close_matches(str(k), list(allowed), n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else f" (expected one of {', '.join(allowed)})"
            where = f"{path}.{_short(k)}" if path else _short(k)
            raise doc.error(f"{path}.{k}" if path else k, f"{where}: unknown key{hint}.")
    for k, req in allowed.items():
        if req and k not in value:
            where = f"{path}.{k}" if path else k
            raise doc.error(path, f"{where} is required.")
    return value


def parse_number(doc: SourceDoc, value: object, path: str, *, positive: bool = False, nonneg: bool = False) -> float:
    """A finite number at ``path`` (> 0 with ``positive``, >= 0 with ``nonneg``); else an error naming the line.

    Parameters
    ----------
    doc : SourceDoc
        The parsed document, for the lines in error messages.
    value : object
        The parsed value; an int or float (booleans are rejected).
    path : str
        Dotted key path of ``value``.
    positive : bool, optional
        Require ``value > 0``.
    nonneg : bool, optional
        Require ``value >= 0``.

    Returns
    -------
    float
        ``value`` as a float.

    Raises
    ------
    ConfigError
        ``value`` is not a finite number (including integers beyond float range) or breaks the
        requested sign; the message names the file, line and key path.
    """
    bad = isinstance(value, bool) or not isinstance(value, (int, float))
    if not bad:
        try:
            value = float(value)
        except OverflowError:               # an integer beyond float range
            raise doc.error(path, f"{path} must be a finite number, got an integer beyond float range "
                                  f"({len(str(abs(value)))} digits).") from None
        bad = not math.isfinite(value)
    if bad:
        raise doc.error(path, f"{path} must be a finite number, got {format_value(value)}.")
    if positive and value <= 0.0:
        raise doc.error(path, f"{path} must be > 0, got {format_value(value)}.")
    if nonneg and value < 0.0:
        raise doc.error(path, f"{path} must be >= 0, got {format_value(value)}.")
    return value


def parse_vector(doc: SourceDoc, value: object, path: str, n: int) -> tuple:
    """A list of ``n`` finite numbers at ``path``, as a tuple of floats.

    Parameters
    ----------
    doc : SourceDoc
        The parsed document, for the lines in error messages.
    value : object
        The parsed value; a list (or tuple) of numbers.
    path : str
        Dotted key path of ``value``.
    n : int
        Required length.

    Returns
    -------
    tuple of float
        The ``n`` entries, each checked by :func:`parse_number`.

    Raises
    ------
    ConfigError
        ``value`` is not a list of length ``n``, or an entry is not a finite number.
    """
    if not isinstance(value, (list, tuple)) or len(value) != n:
        raise doc.error(path, f"{path} must be a list of {n} numbers, got {format_value(value)}.")
    return tuple(parse_number(doc, v, path) for v in value)


def _inertia(doc: SourceDoc, value: object, path: str):
    if isinstance(value, (list, tuple)):
        if len(value) != 3 or not all(isinstance(r, (list, tuple)) and len(r) == 3 for r in value):
            raise doc.error(path, f"{path} must be a number or a 3x3 matrix, got {format_value(value)}.")
        J = np.array([[parse_number(doc, v, path) for v in r] for r in value])
        if not np.allclose(J, J.T) or np.linalg.eigvalsh(J).min() <= 0.0:
            raise doc.error(path, f"{path} must be symmetric positive definite, got {format_value(value)}.")
        return J
    return parse_number(doc, value, path, positive=True)


def _uncertain(doc: SourceDoc, value: object, path: str):
    """A vehicle number, or ``{nominal: x, range: [lo, hi]}``: (nominal, (lo, hi) or None).
    0 < lo <= hi, finite; the range need not contain the nominal. ``quad_inertia`` may also be
    a 3x3 matrix (no range)."""
    if not isinstance(value, dict):
        if path.endswith("quad_inertia"):
            return _inertia(doc, value, path), None
        return parse_number(doc, value, path, positive=True), None
    m = parse_mapping(doc, value, path, {"nominal": True, "range": True})
    nominal = parse_number(doc, m["nominal"], f"{path}.nominal", positive=True)
    r = m["range"]
    rp = f"{path}.range"
    if not isinstance(r, (list, tuple)) or len(r) != 2:
        raise doc.error(rp, f"{rp} must be a list [lo, hi] of two numbers, got {format_value(r)}.")
    lo, hi = (parse_number(doc, v, rp, positive=True) for v in r)
    if lo > hi:
        raise doc.error(rp, f"{rp} must have lo <= hi, got [{format_value(lo)}, {format_value(hi)}].")
    return nominal, (lo, hi)


def parse_int(doc: SourceDoc, value: object, path: str, minimum: int) -> int:
    """An integer >= ``minimum`` at ``path`` (booleans rejected).

    Parameters
    ----------
    doc : SourceDoc
        The parsed document, for the lines in error messages.
    value : object
        The parsed value.
    path : str
        Dotted key path of ``value``.
    minimum : int
        Smallest allowed value.

    Returns
    -------
    int
        ``value`` unchanged.

    Raises
    ------
    ConfigError
        ``value`` is not an int (a bool is refused) or is below ``minimum``.
    """
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise doc.error(path, f"{path} must be an integer >= {minimum}, got {format_value(value)}.")
    return value


def max_bytes_default() -> int:
    """The input size limit [bytes]: ``$SLUNG_MAX_BYTES`` when set (an integer > 0), else ``MAX_BYTES``.

    Returns
    -------
    int
        The limit [bytes].

    Raises
    ------
    ConfigError
        ``$SLUNG_MAX_BYTES`` is set but is not an integer > 0.
    """
    env = os.environ.get(MAX_BYTES_ENV, "").strip()
    if not env:
        return MAX_BYTES
    try:
        v = int(env)
    except ValueError:
        v = 0
    if v <= 0:
        raise ConfigError(f"${MAX_BYTES_ENV} must be an integer number of bytes > 0, got {env[:_SHOW]!r}.")
    return v


def _too_big(source: str, size: int, limit: int) -> ConfigError:
    return ConfigError(f"{source}: the file is larger than the input limit of {limit} bytes (got {size}"
                       f"{'' if size > limit + 1 else ' or more'} bytes); raise it with --max-bytes or "
                       f"${MAX_BYTES_ENV} if this is really a gains file.")


def loads(text: str, source: str = "<string>", *, max_bytes: int | None = None) -> VerifyConfig:
    """Parse and validate a gains document (see the module docstring for the schema).

    Parameters
    ----------
    text : str
        The document.
    source : str
        Its name in error messages (the file path).
    max_bytes : int, optional
        Size limit of ``text`` in UTF-8 bytes (default :func:`max_bytes_default`).

    Returns
    -------
    VerifyConfig
        The validated configuration.

    Raises
    ------
    ConfigError
        One line: the file, the line, the key path and what is wrong.
    """
    limit = max_bytes_default() if max_bytes is None else int(max_bytes)
    if len(text) > limit or len(text.encode("utf-8", "surrogatepass")) > limit:
        raise _too_big(source, len(text.encode("utf-8", "surrogatepass")), limit)
    try:
        doc = SourceDoc(text, source)
        if doc.data is None:
            raise ConfigError(f"{source}: the file holds no YAML document (expected a mapping with vehicle and "
                              "gains sections).")
        cfg = _build(doc, text, source)
        _check_feasible(doc, cfg)
    except ConfigError as exc:
        msg = " ".join(str(exc).split())
        if not msg.startswith(source):
            msg = f"{source}: {msg}"
        if len(msg) > len(source) + MAX_MESSAGE:     # a last guard: one readable line
            msg = msg[: len(source) + MAX_MESSAGE - 3] + "..."
        raise ConfigError(msg) from None
    except RecursionError:
        raise ConfigError(f"{source}: not valid YAML: nested too deeply.") from None
    return cfg


def _build(doc: SourceDoc, text: str, source: str) -> VerifyConfig:
    """The config of a parsed document (every field checked)."""
    top = parse_mapping(doc, doc.data, "", {"name": False, "vehicle": True, "gains": True, "reference": False,
                                       "certificate": False, "requirements": False, "simulation": False,
                                       "controller": False, "synthesis": False})
    veh = parse_mapping(doc, top["vehicle"], "vehicle", {
        "quad_mass": True, "load_mass": True, "cable_length": True, "quad_inertia": True,
        "gravity": False, "thrust_max": False, "thrust_min": False, "moment_max": False, "thrust_gain": False})
    ranges = {}
    vals = {}
    for k in ("quad_mass", "load_mass", "cable_length", "quad_inertia"):
        vals[k], r = _uncertain(doc, veh[k], f"vehicle.{k}")
        if r is not None:
            ranges[k] = r
    if "gravity" in veh:
        vals["gravity"] = parse_number(doc, veh["gravity"], "vehicle.gravity", positive=True)
    if "thrust_gain" in veh:
        kf, r = _uncertain(doc, veh["thrust_gain"], "vehicle.thrust_gain")
        if r is None:
            r = (kf, kf)
        elif kf != 1.0:
            raise doc.error("vehicle.thrust_gain.nominal", "vehicle.thrust_gain.nominal must be 1 (the controller "
                                                           f"does not rescale its thrust), got {format_value(kf)}.")
        ranges["thrust_gain"] = r
    vehicle = Vehicle(**vals)
    plant = None
    if ranges:
        plant = PlantRange(**{**PlantRange.exact(vehicle).as_dict(), **ranges})
    # thrust_min > 0: it is the lower bound alpha_min = thrust_min/(m_Q l) of the Prop. 2 certificate
    limits = {k: (None if veh.get(k) is None else parse_number(doc, veh[k], f"vehicle.{k}", positive=True))
              for k in ("thrust_max", "moment_max")}
    if veh.get("thrust_min") is not None:
        limits["thrust_min"] = parse_number(doc, veh["thrust_min"], "vehicle.thrust_min")
        if not limits["thrust_min"] > 0:
            raise doc.error("vehicle.thrust_min", f"vehicle.thrust_min must be > 0 (alpha_min = thrust_min/(m_Q l) "
                                                  "bounds f/(m_Q l) from below; omit it to use the reference's lowest "
                                                  f"nominal thrust), got {limits['thrust_min']}.")
    else:
        limits["thrust_min"] = None
    if limits["thrust_max"] is not None and limits["thrust_min"] is not None \
            and limits["thrust_min"] >= limits["thrust_max"]:
        raise doc.error("vehicle.thrust_min", f"vehicle.thrust_min must be < vehicle.thrust_max, "
                                              f"got {limits['thrust_min']} >= {limits['thrust_max']}.")

    g = parse_mapping(doc, top["gains"], "gains", {"quad_attitude": True, "load_attitude": True, "load_position": True})
    pairs = {}
    for tier in ("quad_attitude", "load_attitude", "load_position"):
        m = parse_mapping(doc, g[tier], f"gains.{tier}", {"kp": True, "kd": True})
        pairs[tier] = (parse_number(doc, m["kp"], f"gains.{tier}.kp"), parse_number(doc, m["kd"], f"gains.{tier}.kd"))
    gains = Gains(**pairs)

    ref = top.get("reference") or {"kind": "hover"}
    if not isinstance(ref, dict):
        raise doc.error("reference", f"reference must be a mapping, got {format_value(ref)}.")
    kind = ref.get("kind", "hover")
    if not isinstance(kind, str) or kind not in _REFERENCE_KEYS:
        raise doc.error("reference.kind", f"reference.kind must be one of {', '.join(_REFERENCE_KEYS)}, got {format_value(kind)}.")
    parse_mapping(doc, ref, "reference", _REFERENCE_KEYS[kind])
    params: dict = {}
    for k, v in ref.items():
        p = f"reference.{k}"
        if k == "kind":
            continue
        if k in ("position", "center", "amplitude"):
            params[k] = parse_vector(doc, v, p, 2)
        elif k == "sweep":
            if v not in ("linear", "exponential"):
                raise doc.error(p, f"{p} must be 'linear' or 'exponential', got {format_value(v)}.")
            params[k] = v
        elif k == "phase":
            params[k] = parse_number(doc, v, p)
        else:
            params[k] = parse_number(doc, v, p, positive=True)
    reference = ReferenceSpec(kind=kind, params=params)

    cert = parse_mapping(doc, top.get("certificate"), "certificate", {k: False for k in CERTIFICATE_KEYS})
    certificate = {k: parse_number(doc, v, f"certificate.{k}", nonneg=True) for k, v in cert.items()}

    req = parse_mapping(doc, top.get("requirements"), "requirements", {
        "phase_margin_deg": False, "gain_margin_db": False, "tier_separation": False, "decay_rate": False,
        "region": False, "mass_error": False, "disk_margin": False, "sensitivity_peak": False,
        "delay_margin": False})
    rkw = {}
    for k in ("phase_margin_deg", "gain_margin_db"):
        if k in req:
            rkw[k] = parse_number(doc, req[k], f"requirements.{k}")
    if "tier_separation" in req:
        rkw["tier_separation"] = parse_number(doc, req["tier_separation"], "requirements.tier_separation", positive=True)
        if rkw["tier_separation"] < 1.0:
            raise doc.error("requirements.tier_separation",
                            f"requirements.tier_separation must be >= 1, got {rkw['tier_separation']}.")
    if "decay_rate" in req:
        rkw["decay_rate"] = parse_number(doc, req["decay_rate"], "requirements.decay_rate", nonneg=True)
    reg = parse_mapping(doc, req.get("region"), "requirements.region",
                   {"load_position": False, "load_velocity": False, "load_angle": False, "quad_angle": False})
    rkw["region"] = Region(**{k: parse_number(doc, v, f"requirements.region.{k}", nonneg=True) for k, v in reg.items()})
    if "mass_error" in req:
        me = parse_mapping(doc, req["mass_error"], "requirements.mass_error", {"load_fraction": False, "max_offset": False})
        rkw["mass_error"] = MassError(**{k: parse_number(doc, v, f"requirements.mass_error.{k}", positive=True)
                                         for k, v in me.items()})
    if "disk_margin" in req:
        dm = parse_mapping(doc, req["disk_margin"], "requirements.disk_margin", {"gain_db": False, "phase_deg": False})
        if not dm:
            raise doc.error("requirements.disk_margin", "requirements.disk_margin needs gain_db or phase_deg (or both).")
        dkw = {k: parse_number(doc, v, f"requirements.disk_margin.{k}", positive=True) for k, v in dm.items()}
        if dkw.get("phase_deg", 0.0) > 90.0:
            raise doc.error("requirements.disk_margin.phase_deg",
                            f"requirements.disk_margin.phase_deg must be <= 90 (a disk's phase figure is below 90 deg), "
                            f"got {format_value(dkw['phase_deg'])}.")
        rkw["disk_margin"] = DiskMarginRequirement(**dkw)
    if "sensitivity_peak" in req:
        rkw["sensitivity_peak"] = parse_number(doc, req["sensitivity_peak"], "requirements.sensitivity_peak")
        if not rkw["sensitivity_peak"] > 1.0:
            raise doc.error("requirements.sensitivity_peak", "requirements.sensitivity_peak must be > 1 (Ms >= 1 for "
                                                             f"every loop with L -> 0), got {format_value(rkw['sensitivity_peak'])}.")
    if "delay_margin" in req:
        rkw["delay_margin"] = parse_number(doc, req["delay_margin"], "requirements.delay_margin", positive=True)
    requirements = Requirements(**rkw)

    sim = parse_mapping(doc, top.get("simulation"), "simulation",
                   {"samples": False, "horizon": False, "seed": False, "dt": False})
    skw = {}
    if "samples" in sim:
        skw["samples"] = parse_int(doc, sim["samples"], "simulation.samples", 1)
        if skw["samples"] > MAX_SAMPLES:
            raise doc.error("simulation.samples", f"simulation.samples must be at most {MAX_SAMPLES} (one "
                                                  f"Monte-Carlo batch holds every run), got {skw['samples']}.")
    if "seed" in sim:
        skw["seed"] = parse_int(doc, sim["seed"], "simulation.seed", 0)
    for k in ("horizon", "dt"):
        if k in sim:
            skw[k] = parse_number(doc, sim[k], f"simulation.{k}", positive=True)
    simulation = SimulationSettings(**skw)
    steps = simulation.horizon / simulation.dt
    if steps < 1.0:
        raise doc.error("simulation.dt" if "dt" in sim else "simulation.horizon",
                        f"simulation.dt must not exceed simulation.horizon, got dt {simulation.dt} > horizon "
                        f"{simulation.horizon}.")
    if steps > MAX_STEPS:
        raise doc.error("simulation.horizon" if "horizon" in sim else "simulation.dt",
                        f"simulation.horizon / simulation.dt must be at most {MAX_STEPS} RK4 steps, got "
                        f"{simulation.horizon:g} / {simulation.dt:g} = {steps:.4g}.")

    ctl = parse_mapping(doc, top.get("controller"), "controller",
                   {"split": False, "rate_hz": False, "delay_s": False, "pade_order": False})
    split = ctl.get("split", "paper")
    if split not in ("paper", "mass_weighted"):
        raise doc.error("controller.split", f"controller.split must be 'paper' or 'mass_weighted', got {format_value(split)}.")
    timing = None
    if "rate_hz" in ctl:
        tkw = {"rate_hz": parse_number(doc, ctl["rate_hz"], "controller.rate_hz", positive=True)}
        if "delay_s" in ctl:
            tkw["delay_s"] = parse_number(doc, ctl["delay_s"], "controller.delay_s", nonneg=True)
        if "pade_order" in ctl:
            tkw["pade_order"] = parse_int(doc, ctl["pade_order"], "controller.pade_order", 1)
            if tkw["pade_order"] > 8:
                raise doc.error("controller.pade_order", f"controller.pade_order must be an integer in 1..8, "
                                                         f"got {tkw['pade_order']}.")
        timing = ControllerTiming(**tkw)
    else:
        for k in ("delay_s", "pade_order"):
            if k in ctl:
                raise doc.error(f"controller.{k}", f"controller.{k} needs controller.rate_hz (the sample rate).")

    name = top.get("name", Path(source).stem)
    if not isinstance(name, str) or not name.strip():
        raise doc.error("name", f"name must be a non-empty string, got {format_value(name)}.")
    if len(name) > MAX_NAME or not name.isprintable():
        raise doc.error("name", f"name must be one printable line of at most {MAX_NAME} characters (it names "
                                f"report folders and JUnit suites), got {format_value(name)}.")
    return VerifyConfig(name=name, source=source, sha256=hashlib.sha256(text.encode()).hexdigest(),
                        vehicle=vehicle, gains=gains, reference=reference, certificate=certificate,
                        requirements=requirements, simulation=simulation, split=split, timing=timing, plant=plant,
                        **limits)


#: Sampling step [s] of the reference's nominal thrust range (the verifier's ``REFERENCE_DT``).
_REFERENCE_DT = 0.01


def _reference_thrust(doc: SourceDoc, cfg: VerifyConfig) -> tuple[float, float]:
    """(min, max) nominal thrust [N] of the reference over the horizon (hover: (m_Q + m_L) g)."""
    v = cfg.vehicle
    hover = float(v.quad_mass + v.load_mass) * float(v.gravity)
    if cfg.reference.kind == "hover":
        return hover, hover
    from .errors import FlatnessError
    from .flatness import planar as flat

    T = cfg.simulation.horizon
    t = np.linspace(0.0, T, max(2, min(int(round(T / _REFERENCE_DT)) + 1, 200_001)))
    try:
        with warnings.catch_warnings(), np.errstate(all="ignore"):   # overflow is reported below, once
            warnings.simplefilter("ignore")
            f = flat.flag(cfg.reference.build().flat(t), v, t=t).thrust[:, 0]
    except (FlatnessError, ConfigError) as exc:
        raise doc.error("reference", f"reference ({cfg.reference.kind}) cannot be flown by this vehicle: "
                                     f"{' '.join(str(exc).split())}") from None
    if not np.all(np.isfinite(f)):
        raise doc.error("reference", f"reference ({cfg.reference.kind}): its nominal thrust is not finite.")
    return float(f.min()), float(f.max())


def _check_feasible(doc: SourceDoc, cfg: VerifyConfig) -> None:
    """The vehicle can hover and fly the reference within its limits, and the certificate's
    bounds on kappa = f/(m_Q l) are consistent: 0 < alpha_min <= (every nominal kappa) <= alpha,
    with alpha and alpha_min as :func:`slung_ctrl.verify.conditions.derive_constants` takes them
    (certificate.alpha, else thrust_max/(m_Q l), else the reference's max; alike for alpha_min)."""
    v = cfg.vehicle
    mq, ml, l, g = (float(x) for x in (v.quad_mass, v.load_mass, v.cable_length, v.gravity))
    H = (mq + ml) * g
    hover = f"the hover thrust (m_Q + m_L) g = ({mq:g} + {ml:g}) x {g:g} = {H:.6g} N"
    if not math.isfinite(H) or not math.isfinite(H / (mq * l)):
        raise doc.error("vehicle", f"vehicle: {hover} and kappa = (m_Q + m_L) g/(m_Q l) = {H / (mq * l):.6g} 1/s^2 "
                                   f"(l = {l:g} m) must be finite.")
    tmax, tmin = cfg.thrust_max, cfg.thrust_min
    if tmax is not None and not H < tmax:
        raise doc.error("vehicle.thrust_max", f"vehicle.thrust_max = {tmax:g} N is not above {hover} "
                                              "(vehicle.quad_mass, vehicle.load_mass): the vehicle cannot hover.")
    if tmin is not None and not tmin < H:
        raise doc.error("vehicle.thrust_min", f"vehicle.thrust_min = {tmin:g} N is not below {hover} "
                                              "(vehicle.quad_mass, vehicle.load_mass): the vehicle cannot hover.")
    if cfg.plant is not None:
        _check_box_hover(doc, cfg, tmin, tmax)
    f_lo, f_hi = _reference_thrust(doc, cfg)
    kind = cfg.reference.kind
    if kind != "hover":
        if not f_lo > 0:
            raise doc.error("reference", f"reference ({kind}) needs a nominal thrust of {f_lo:.6g} N <= 0 (the "
                                         "load would fall faster than gravity).")
        if tmax is not None and f_hi > tmax:
            raise doc.error("vehicle.thrust_max", f"vehicle.thrust_max = {tmax:g} N is below the peak nominal thrust "
                                                  f"{f_hi:.6g} N of the reference ({kind}).")
        if tmin is not None and f_lo < tmin:
            raise doc.error("vehicle.thrust_min", f"vehicle.thrust_min = {tmin:g} N is above the lowest nominal thrust "
                                                  f"{f_lo:.6g} N of the reference ({kind}).")
    ml_ = mq * l
    cert = cfg.certificate
    if "alpha" in cert:
        alpha, a_key = cert["alpha"], "certificate.alpha"
    elif tmax is not None:
        alpha, a_key = tmax / ml_, "vehicle.thrust_max"
    else:
        alpha, a_key = f_hi / ml_, "the reference"
    if "alpha_min" in cert:
        amin, m_key = cert["alpha_min"], "certificate.alpha_min"
    elif tmin is not None:
        amin, m_key = tmin / ml_, "vehicle.thrust_min"
    else:
        amin, m_key = f_lo / ml_, "the reference"
    k_lo, k_hi = f_lo / ml_, f_hi / ml_
    nominal = (f"kappa = f/(m_Q l) = {k_lo:.6g} 1/s^2 at hover" if kind == "hover" else
               f"kappa = f/(m_Q l) in [{k_lo:.6g}, {k_hi:.6g}] 1/s^2 over the reference")
    if not amin > 0:
        raise doc.error("certificate.alpha_min", f"certificate.alpha_min must be > 0 (a lower bound on f/(m_Q l)), "
                                                 f"got {amin:g}.")
    if "alpha" in cert and alpha < k_hi:
        raise doc.error("certificate.alpha", f"certificate.alpha = {alpha:g} 1/s^2 is below the nominal {nominal}: "
                                             "it must bound f/(m_Q l) from above.")
    if "alpha_min" in cert and amin > k_lo:
        raise doc.error("certificate.alpha_min", f"certificate.alpha_min = {amin:g} 1/s^2 is above the nominal "
                                                 f"{nominal}: it must bound f/(m_Q l) from below.")
    if amin > alpha:
        key = "certificate.alpha_min" if "alpha_min" in cert else "certificate.alpha" if "alpha" in cert else "vehicle"
        raise doc.error(key, f"{m_key} gives alpha_min = {amin:.6g} 1/s^2 above alpha = {alpha:.6g} 1/s^2 from "
                             f"{a_key}: the bounds on f/(m_Q l) contradict each other.")
    if "beta" in cert and cert["beta"] > 1:
        raise doc.error("certificate.beta", f"certificate.beta must lie in [0, 1] (the chain after (57)), got "
                                            f"{cert['beta']:g}.")


def _check_box_hover(doc: SourceDoc, cfg: VerifyConfig, tmin, tmax) -> None:
    """Every plant of the box ``cfg.plant`` can hover within the thrust limits: at its hover
    equilibrium the plant receives k_f f = (m_Q' + m_L') g, so the commanded f is
    (m_Q' + m_L') g / k_f; it is largest at the corner (m_Q hi, m_L hi, k_f lo) and smallest at
    (m_Q lo, m_L lo, k_f hi), the two vertex vehicles named in the message."""
    pr, g = cfg.plant, float(cfg.vehicle.gravity)
    (mq_lo, mq_hi), (ml_lo, ml_hi), (kf_lo, kf_hi) = pr.quad_mass, pr.load_mass, pr.thrust_gain

    def key():
        for k in ("load_mass", "quad_mass", "thrust_gain"):
            if k in pr.uncertain or getattr(pr, k)[0] != (1.0 if k == "thrust_gain" else getattr(cfg.vehicle, k)):
                return f"vehicle.{k}.range"
        return "vehicle"

    def corner(mq, ml, kf):
        return (f"the vertex vehicle m_Q = {mq:g} kg, m_L = {ml:g} kg, k_f = {kf:g} of the vehicle ranges commands "
                f"f = (m_Q + m_L) g / k_f = ({mq:g} + {ml:g}) x {g:g} / {kf:g} = {(mq + ml) * g / kf:.6g} N to hover")

    f_max = (mq_hi + ml_hi) * g / kf_lo
    f_min = (mq_lo + ml_lo) * g / kf_hi
    if tmax is not None and not f_max < tmax:
        raise doc.error(key(), f"{corner(mq_hi, ml_hi, kf_lo)}, not below vehicle.thrust_max = {tmax:g} N: that plant "
                               "cannot hover (narrow the ranges or raise thrust_max).")
    if tmin is not None and not tmin < f_min:
        raise doc.error(key(), f"{corner(mq_lo, ml_lo, kf_hi)}, not above vehicle.thrust_min = {tmin:g} N: that plant "
                               "cannot hover (narrow the ranges or lower thrust_min).")


def load(path: str | Path, *, max_bytes: int | None = None) -> VerifyConfig:
    """Read and validate a gains file; errors name the file, line and key path.

    The size is checked before the file is read (``stat``) and again while reading (at most
    ``max_bytes + 1`` bytes are read, for files whose size ``stat`` does not tell: pipes, devices).

    Parameters
    ----------
    path : str or Path
        The gains file (YAML, UTF-8).
    max_bytes : int, optional
        Size limit [bytes] (default :func:`max_bytes_default`: 1 MiB or ``$SLUNG_MAX_BYTES``).

    Returns
    -------
    VerifyConfig
        The validated configuration.

    Raises
    ------
    ConfigError
        The file cannot be read, is too big, is not UTF-8, or fails validation (see :func:`loads`).
    """
    limit = max_bytes_default() if max_bytes is None else int(max_bytes)
    return loads(read_text(path, max_bytes=limit), source=str(path), max_bytes=limit)


def read_text(path: str | Path, *, max_bytes: int | None = None) -> str:
    """The UTF-8 text of a gains file, size-checked before it is read (see :func:`load`).

    Parameters
    ----------
    path : str or Path
        The gains file.
    max_bytes : int, optional
        Size limit [bytes] (default :func:`max_bytes_default`).

    Returns
    -------
    str
        The file's text.

    Raises
    ------
    ConfigError
        The path is a pipe or socket, cannot be read, exceeds ``max_bytes``, or is not UTF-8.
    """
    p = Path(path)
    source = str(path)
    limit = max_bytes_default() if max_bytes is None else int(max_bytes)
    try:
        if stat.S_ISFIFO(os.stat(p).st_mode) or stat.S_ISSOCK(os.stat(p).st_mode):
            # opening a pipe without a writer would wait for ever
            raise ConfigError(f"{source}: not a regular file (a named pipe or socket); give the gains file itself.")
        with open(p, "rb") as f:
            st = os.fstat(f.fileno())
            if st.st_size > limit:
                raise _too_big(source, st.st_size, limit)
            data = f.read(limit + 1)
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read the file ({exc.__class__.__name__}: "
                          f"{getattr(exc, 'strerror', None) or exc}).") from None
    if len(data) > limit:
        raise _too_big(source, len(data), limit)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise ConfigError(f"{source}:{line}: not UTF-8 text: byte 0x{data[exc.start]:02x} at offset {exc.start} "
                          "(a gains file is YAML text in UTF-8).") from None
    return text
