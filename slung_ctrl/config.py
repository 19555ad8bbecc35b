"""``gains.yaml`` <-> frozen dataclasses, strictly.

Every error is one sentence that names the file, the line and the key path, e.g.
``gains.yaml:9: gains.load_attitude.kd must be a finite number, got 'fast'``. Physically
meaningless values (masses, lengths, inertia <= 0, NaN, inf) are input errors; gains that are
finite numbers of any sign load fine and are judged by the verification checks.

Schema (SI units, radians); keys marked * are required::

    name: str                              # default: the file's stem
    vehicle*:
      quad_mass*, load_mass*, cable_length*, quad_inertia*   # m_Q, m_L, l, J_Q (> 0)
      gravity: 9.81
      thrust_max: none                     # f_max [N] (> 0); alpha = f_max / (m_Q l)
      thrust_min: none                     # f_min [N] (>= 0)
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
      mass_error: {load_fraction*, max_offset*}  # optional: the steady load offset [m] caused by a
                                           # relative load-mass error must stay below max_offset
    simulation: {samples: 2000, horizon: 20.0, seed: 0, dt: 0.002}
    controller: {split: paper}             # tier-3 law of (37)-(38): "paper" (printed: all feedback
                                           # in A) or "mass_weighted" (erratum P3-5)
    synthesis: {...}                       # read by slung_ctrl.synth (bounds, budget, weights);
                                           # verification ignores it
"""

from __future__ import annotations

import difflib
import hashlib
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from .errors import ConfigError
from .params import Gains, MassError, Region, Requirements, Vehicle

__all__ = ["VerifyConfig", "ReferenceSpec", "SimulationSettings", "load", "loads", "CERTIFICATE_KEYS"]

CERTIFICATE_KEYS = ("alpha", "alpha_min", "beta", "C", "d1", "d2", "d3", "c1", "c2", "c_Q")
_REFERENCE_KEYS = {
    "hover": {"kind": False, "position": False},
    "sinusoid": {"kind": False, "amplitude": True, "frequency_hz": True, "center": False, "phase": False},
    "chirp": {"kind": False, "amplitude": True, "f0_hz": True, "f1_hz": True, "duration": True,
              "center": False, "sweep": False},
}


@dataclass(frozen=True, slots=True, kw_only=True)
class ReferenceSpec:
    """The reference motion the certificate must cover: ``kind`` and its parameters."""

    kind: str = "hover"
    params: dict = field(default_factory=dict)


@dataclass(frozen=True, slots=True, kw_only=True)
class SimulationSettings:
    """Monte-Carlo settings: sample count, horizon [s], seed and RK4 step [s]."""

    samples: int = 2000
    horizon: float = 20.0
    seed: int = 0
    dt: float = 0.002


@dataclass(frozen=True, slots=True, kw_only=True)
class VerifyConfig:
    """A validated gains file."""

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


class _Doc:
    """Parsed YAML with the line of every key path, for error messages."""

    def __init__(self, text: str, source: str):
        self.source = source
        self.lines: dict[str, int] = {}
        try:
            node = yaml.compose(text, Loader=yaml.SafeLoader)
            self.data = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            mark = getattr(exc, "problem_mark", None)
            line = f":{mark.line + 1}" if mark is not None else ""
            problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
            raise ConfigError(f"{source}{line}: not valid YAML: {problem}.") from None
        if node is not None:
            self._walk(node, "")

    def _walk(self, node, path: str) -> None:
        if isinstance(node, yaml.MappingNode):
            for k, v in node.value:
                p = f"{path}.{k.value}" if path else str(k.value)
                self.lines[p] = k.start_mark.line + 1
                self._walk(v, p)

    def error(self, path: str, message: str) -> ConfigError:
        line = self.lines.get(path)
        while line is None and "." in path:
            path = path.rsplit(".", 1)[0]
            line = self.lines.get(path)
        where = f"{self.source}:{line}" if line is not None else self.source
        return ConfigError(f"{where}: {message}")


def _fmt(v: object) -> str:
    return repr(v) if isinstance(v, str) else str(v)


def _mapping(doc: _Doc, value: object, path: str, allowed: dict[str, bool]) -> dict:
    """Check a mapping: only ``allowed`` keys (name -> required)."""
    if value is None:
        value = {}
    if not isinstance(value, dict):
        raise doc.error(path, f"{path} must be a mapping, got {_fmt(value)}.")
    for k in value:
        if k not in allowed:
            close = difflib.get_close_matches(str(k), list(allowed), n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else f" (expected one of {', '.join(allowed)})"
            where = f"{path}.{k}" if path else str(k)
            raise doc.error(where, f"{where}: unknown key{hint}.")
    for k, req in allowed.items():
        if req and k not in value:
            where = f"{path}.{k}" if path else k
            raise doc.error(path, f"{where} is required.")
    return value


def _number(doc: _Doc, value: object, path: str, *, positive: bool = False, nonneg: bool = False) -> float:
    bad = isinstance(value, bool) or not isinstance(value, (int, float))
    if not bad:
        value = float(value)
        bad = not math.isfinite(value)
    if bad:
        raise doc.error(path, f"{path} must be a finite number, got {_fmt(value)}.")
    if positive and value <= 0.0:
        raise doc.error(path, f"{path} must be > 0, got {_fmt(value)}.")
    if nonneg and value < 0.0:
        raise doc.error(path, f"{path} must be >= 0, got {_fmt(value)}.")
    return value


def _vector(doc: _Doc, value: object, path: str, n: int) -> tuple:
    if not isinstance(value, (list, tuple)) or len(value) != n:
        raise doc.error(path, f"{path} must be a list of {n} numbers, got {_fmt(value)}.")
    return tuple(_number(doc, v, path) for v in value)


def _inertia(doc: _Doc, value: object, path: str):
    if isinstance(value, (list, tuple)):
        if len(value) != 3 or not all(isinstance(r, (list, tuple)) and len(r) == 3 for r in value):
            raise doc.error(path, f"{path} must be a number or a 3x3 matrix, got {_fmt(value)}.")
        J = np.array([[_number(doc, v, path) for v in r] for r in value])
        if not np.allclose(J, J.T) or np.linalg.eigvalsh(J).min() <= 0.0:
            raise doc.error(path, f"{path} must be symmetric positive definite, got {_fmt(value)}.")
        return J
    return _number(doc, value, path, positive=True)


def _int(doc: _Doc, value: object, path: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise doc.error(path, f"{path} must be an integer >= {minimum}, got {_fmt(value)}.")
    return value


def loads(text: str, source: str = "<string>") -> VerifyConfig:
    """Parse and validate a gains document (see the module docstring for the schema)."""
    doc = _Doc(text, source)
    top = _mapping(doc, doc.data, "", {"name": False, "vehicle": True, "gains": True, "reference": False,
                                       "certificate": False, "requirements": False, "simulation": False,
                                       "controller": False, "synthesis": False})
    veh = _mapping(doc, top["vehicle"], "vehicle", {
        "quad_mass": True, "load_mass": True, "cable_length": True, "quad_inertia": True,
        "gravity": False, "thrust_max": False, "thrust_min": False, "moment_max": False})
    vals = {k: _number(doc, veh[k], f"vehicle.{k}", positive=True)
            for k in ("quad_mass", "load_mass", "cable_length", "gravity") if k in veh}
    vals["quad_inertia"] = _inertia(doc, veh["quad_inertia"], "vehicle.quad_inertia")
    vehicle = Vehicle(**vals)
    limits = {k: (None if veh.get(k) is None else
                  _number(doc, veh[k], f"vehicle.{k}", positive=(k != "thrust_min"), nonneg=(k == "thrust_min")))
              for k in ("thrust_max", "thrust_min", "moment_max")}
    if limits["thrust_max"] is not None and limits["thrust_min"] is not None \
            and limits["thrust_min"] >= limits["thrust_max"]:
        raise doc.error("vehicle.thrust_min", f"vehicle.thrust_min must be < vehicle.thrust_max, "
                                              f"got {limits['thrust_min']} >= {limits['thrust_max']}.")

    g = _mapping(doc, top["gains"], "gains", {"quad_attitude": True, "load_attitude": True, "load_position": True})
    pairs = {}
    for tier in ("quad_attitude", "load_attitude", "load_position"):
        m = _mapping(doc, g[tier], f"gains.{tier}", {"kp": True, "kd": True})
        pairs[tier] = (_number(doc, m["kp"], f"gains.{tier}.kp"), _number(doc, m["kd"], f"gains.{tier}.kd"))
    gains = Gains(**pairs)

    ref = top.get("reference") or {"kind": "hover"}
    if not isinstance(ref, dict):
        raise doc.error("reference", f"reference must be a mapping, got {_fmt(ref)}.")
    kind = ref.get("kind", "hover")
    if kind not in _REFERENCE_KEYS:
        raise doc.error("reference.kind", f"reference.kind must be one of {', '.join(_REFERENCE_KEYS)}, got {_fmt(kind)}.")
    _mapping(doc, ref, "reference", _REFERENCE_KEYS[kind])
    params: dict = {}
    for k, v in ref.items():
        p = f"reference.{k}"
        if k == "kind":
            continue
        if k in ("position", "center", "amplitude"):
            params[k] = _vector(doc, v, p, 2)
        elif k == "sweep":
            if v not in ("linear", "exponential"):
                raise doc.error(p, f"{p} must be 'linear' or 'exponential', got {_fmt(v)}.")
            params[k] = v
        elif k == "phase":
            params[k] = _number(doc, v, p)
        else:
            params[k] = _number(doc, v, p, positive=True)
    reference = ReferenceSpec(kind=kind, params=params)

    cert = _mapping(doc, top.get("certificate"), "certificate", {k: False for k in CERTIFICATE_KEYS})
    certificate = {k: _number(doc, v, f"certificate.{k}") for k, v in cert.items()}

    req = _mapping(doc, top.get("requirements"), "requirements", {
        "phase_margin_deg": False, "gain_margin_db": False, "tier_separation": False, "decay_rate": False,
        "region": False, "mass_error": False})
    rkw = {}
    for k in ("phase_margin_deg", "gain_margin_db"):
        if k in req:
            rkw[k] = _number(doc, req[k], f"requirements.{k}")
    if "tier_separation" in req:
        rkw["tier_separation"] = _number(doc, req["tier_separation"], "requirements.tier_separation", positive=True)
        if rkw["tier_separation"] < 1.0:
            raise doc.error("requirements.tier_separation",
                            f"requirements.tier_separation must be >= 1, got {rkw['tier_separation']}.")
    if "decay_rate" in req:
        rkw["decay_rate"] = _number(doc, req["decay_rate"], "requirements.decay_rate", nonneg=True)
    reg = _mapping(doc, req.get("region"), "requirements.region",
                   {"load_position": False, "load_velocity": False, "load_angle": False, "quad_angle": False})
    rkw["region"] = Region(**{k: _number(doc, v, f"requirements.region.{k}", nonneg=True) for k, v in reg.items()})
    if "mass_error" in req:
        me = _mapping(doc, req["mass_error"], "requirements.mass_error", {"load_fraction": True, "max_offset": True})
        rkw["mass_error"] = MassError(**{k: _number(doc, v, f"requirements.mass_error.{k}", positive=True)
                                         for k, v in me.items()})
    requirements = Requirements(**rkw)

    sim = _mapping(doc, top.get("simulation"), "simulation",
                   {"samples": False, "horizon": False, "seed": False, "dt": False})
    skw = {}
    if "samples" in sim:
        skw["samples"] = _int(doc, sim["samples"], "simulation.samples", 1)
    if "seed" in sim:
        skw["seed"] = _int(doc, sim["seed"], "simulation.seed", 0)
    for k in ("horizon", "dt"):
        if k in sim:
            skw[k] = _number(doc, sim[k], f"simulation.{k}", positive=True)
    simulation = SimulationSettings(**skw)

    ctl = _mapping(doc, top.get("controller"), "controller", {"split": False})
    split = ctl.get("split", "paper")
    if split not in ("paper", "mass_weighted"):
        raise doc.error("controller.split", f"controller.split must be 'paper' or 'mass_weighted', got {_fmt(split)}.")

    name = top.get("name", Path(source).stem)
    if not isinstance(name, str) or not name:
        raise doc.error("name", f"name must be a non-empty string, got {_fmt(name)}.")
    return VerifyConfig(name=name, source=source, sha256=hashlib.sha256(text.encode()).hexdigest(),
                        vehicle=vehicle, gains=gains, reference=reference, certificate=certificate,
                        requirements=requirements, simulation=simulation, split=split, **limits)


def load(path: str | Path) -> VerifyConfig:
    """Read and validate a gains file; errors name the file, line and key path."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{p}: cannot read the file ({exc.__class__.__name__}: {getattr(exc, 'strerror', None) or exc}).") from None
    return loads(text, source=str(path))
