"""The verification pipeline behind ``slung-verify``: one gain file in, a VerifyReport out.

Four independent lines of evidence, each a list of checks (``required`` ones gate):

1. linear analysis of each cascade tier (python-control, :mod:`.linear`): closed-loop
   stability, phase and gain margins, bandwidth ratios between tiers, and the eigenvalues of
   the full 8-state closed-loop Jacobian (finite differences of the nonlinear closed loop,
   checked against the analytic hover matrix);
2. the paper's Proposition 1-3 conditions as printed and corrected (:mod:`.conditions`,
   never gating) and LMI rate certificates of Props. 1-2 (:mod:`.lmi`, reported);
3. a certified region of attraction of the full closed loop (:mod:`.roa`), gating on the
   certified decay rate and on containing ``requirements.region``; in full mode, when the LDI's
   set misses the region, the shell certificate (:mod:`.shell`, branch and bound on the
   nonlinear V-dot, budget ``roa_budget``) grows it, and counts only once its proof contains
   the region and passes the independent re-check (region ``method`` "shell", else "ldi");
4. Monte Carlo (:mod:`.montecarlo`): zero failures inside the certified set, and probes
   beyond it for the conservatism ratio.

Verdict (:func:`.results.verdict_of`): any required check "fail" -> fail; else any
"inconclusive" -> inconclusive; else pass. A solver failure is inconclusive, never a pass.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Callable

import numpy as np

from .. import __version__
from ..config import VerifyConfig
from .results import CheckResult, VerifyReport, verdict_of

__all__ = ["run", "build_reference", "build_closed_loop", "certify", "roa_settings", "roa_checks_from", "QUICK",
           "ROA_BUDGET", "ShellRegion", "shell_region", "shell_applies"]

# --quick: what is cut (documented in the README)
# (and the Prop. 1-2 rate certificates, which are reported but never gate, are skipped)
QUICK = {"mc_samples": 200, "mc_horizon": 5.0, "probe": False, "roa_grid": 4, "roa_golden_steps": 2, "roa_rate_steps": 2}
#: Load-mass error whose offset is reported when requirements.mass_error is absent (10 %, the
#: chirp study's mismatched plant).
MASS_ERROR_FRACTION = 0.1
MC_DT = 2e-3  # [s] RK4 step of the Monte-Carlo runs (the sim accuracy test's step)
REFERENCE_DT = 0.01        # [s] sampling of the reference's nominal over the horizon
PROBE_HORIZON = 15.0       # [s] horizon of the runs beyond the certified set (convergence only)
PROBE_SHELL_SAMPLES = 100  # runs per shell beyond the certified set
#: Wall-clock budget [s] of the shell certificate's search in full mode when the LDI's set misses
#: ``requirements.region`` (CLI ``--roa-budget``); the independent re-check of a proof that
#: reaches the region comes on top of it.
ROA_BUDGET = 180.0
#: The shell search's largest target: this multiple of the required region (the gate needs t > 1).
SHELL_REGION_MARGIN = 1.01
#: Extra first targets (fractions of the required region) for an LDI set far inside the region:
#: the search stops at the first target it cannot prove, so it climbs in steps.
SHELL_SMALL_FACTORS = (0.01, 0.02, 0.03)
SHELL_WORKERS = 2          # processes evaluating the shell's cells (search and re-check)


def build_reference(spec):
    """The :mod:`slung_ctrl.references` object of a config's ``reference`` section."""
    from .. import references

    p = dict(spec.params)
    if spec.kind == "hover":
        return references.hover(position=p.get("position", (0.0, 0.0)))
    if spec.kind == "sinusoid":
        return references.sinusoid(amplitude=p["amplitude"], frequency_hz=p["frequency_hz"],
                                   center=p.get("center", (0.0, 0.0)), phase=p.get("phase", 0.0))
    return references.chirp(amplitude=p["amplitude"], f0_hz=p["f0_hz"], f1_hz=p["f1_hz"], duration=p["duration"],
                            center=p.get("center", (0.0, 0.0)), sweep=p.get("sweep", "linear"))


def build_closed_loop(cfg: VerifyConfig):
    """The closed-loop spec of a verified configuration: a :class:`slung_ctrl.control.Cascade`
    with its vehicle, gains, tier-3 split, actuator limits and reference.

    Built once per run; every stage of :func:`run` (and the report's figures, and the
    synthesis) evaluates this record, so they all describe the same controller.
    """
    from ..control import Cascade

    return Cascade(gains=cfg.gains, vehicle=cfg.vehicle, reference=build_reference(cfg.reference), split=cfg.split,
                   thrust_max=cfg.thrust_max, thrust_min=cfg.thrust_min, moment_max=cfg.moment_max)


def certify(loop, region, rate: float, *, ref=None, **settings):
    """:func:`.roa.certify_hover` of the spec ``loop``: its vehicle, gains, split and limits.

    ``ref`` is the :class:`.closed_loop.Nominal` to cover (hover by default); ``settings`` are
    the search's keywords (:func:`roa_settings`).
    """
    from . import roa
    from .closed_loop import HOVER

    return roa.certify_hover(loop.vehicle, loop.gains, region, rate, thrust_max=loop.thrust_max,
                             thrust_min=loop.thrust_min, moment_max=loop.moment_max, split=loop.split,
                             ref=HOVER if ref is None else ref, **settings)


def _check(id, status, value, threshold, margin, unit="", detail="", required=True) -> CheckResult:
    return CheckResult(id=id, status=status, value=value, threshold=threshold, margin=margin, unit=unit,
                       detail=detail, required=required)


def _ge(id, value, threshold, unit, detail, required=True) -> CheckResult:
    """value >= threshold, relative margin; NaN (not computable) fails."""
    if not np.isfinite(value) and not (np.isinf(value) and value > 0):
        return _check(id, "fail", value, threshold, float("nan"), unit, detail + " (not computable)", required)
    margin = np.inf if np.isinf(value) else (value - threshold) / max(abs(threshold), 1e-300)
    return _check(id, "pass" if value > threshold else "fail", value, threshold, margin, unit,
                  detail + "; margin: relative", required)


def _linear_checks(cfg: VerifyConfig, loop, flag, quick: bool = False) -> tuple[list, dict]:
    from . import linear

    veh, gains, req = loop.vehicle, loop.gains, cfg.requirements
    kappas = {}
    if cfg.reference.kind != "hover":
        f = flag.thrust[:, 0]
        kappas = {"kappa_min": float(f.min() / (veh.quad_mass * veh.cable_length)),
                  "kappa_max": float(f.max() / (veh.quad_mass * veh.cable_length))}
    rep = linear.analyse(veh, gains, kappas, split=loop.split, backend="numpy" if quick else "control")
    checks, out = [], {"points": {}, "separation": rep.separation}
    for label, (kap, loops) in rep.points.items():
        out["points"][label] = {"kappa": kap, "tiers": {k: t.analysis.to_dict() for k, t in loops.items()}}
        for tier, tier_loop in loops.items():
            a = tier_loop.analysis
            pre = f"linear.{label}.{tier}"
            checks.append(_check(f"{pre}.stable", "pass" if a.stable else "fail", float(a.stable), 1.0,
                                 1.0 if a.stable else -1.0, "",
                                 "closed-loop poles of the tier with its inner tiers closed in the open left half plane"))
            checks.append(_ge(f"{pre}.phase_margin", a.pm_deg, req.phase_margin_deg, "deg",
                              f"phase margin at crossover {a.wgc:.4g} rad/s"))
            checks.append(_ge(f"{pre}.gain_margin", a.gm_db, req.gain_margin_db, "dB",
                              "exact root-locus gain margin, the smaller of raising and lowering the loop gain"))
        sep = rep.separation[label]
        for pair, r in sep.items():
            checks.append(_ge(f"linear.{label}.separation.{pair.replace('/', '_over_')}", r, req.tier_separation, "",
                              f"closed-loop bandwidth ratio {pair}"))
    # full 8-state closed loop at the reference's start: FD Jacobian of the nonlinear model
    J = linear.closed_loop_jacobian(loop)
    eig = np.linalg.eigvals(J)
    out["closed_loop_eigenvalues"] = [[float(e.real), float(e.imag)] for e in np.sort_complex(eig)]
    max_re = float(eig.real.max())
    detail = "largest real part of the 8-state closed-loop Jacobian (finite differences, O(h^4))"
    if cfg.reference.kind == "hover":
        err = float(np.abs(J - linear.hover_state_matrix(veh, gains, loop.split)).max())
        out["jacobian_vs_analytic"] = err
        detail += f"; agrees with the analytic hover matrix to {err:.1e}"
    checks.append(_check("linear.closed_loop.max_real_eig", "pass" if max_re < 0 else "fail", max_re, 0.0, -max_re,
                         "1/s", detail))
    checks.append(_mass_error_check(cfg, loop))
    return checks, out


def mass_error_offset(vehicle, gains, load_fraction: float) -> float:
    """Steady load offset [m] at hover when the load is m_L (1 + load_fraction) and the cascade
    assumes m_L: dm_L g / k_p^x, for both tier-3 splits (see :class:`slung_ctrl.params.MassError`);
    inf when k_p^x <= 0 (no restoring force)."""
    kp = float(gains.load_position[0])
    return load_fraction * float(vehicle.load_mass) * float(vehicle.gravity) / kp if kp > 0 else np.inf


def _mass_error_check(cfg: VerifyConfig, loop) -> CheckResult:
    me = cfg.requirements.mass_error
    frac = MASS_ERROR_FRACTION if me is None else me.load_fraction
    offset = mass_error_offset(loop.vehicle, loop.gains, frac)
    detail = (f"steady load offset at hover with the load {100 * frac:.3g} % heavier than the controller assumes: "
              "dm_L g / k_p^x (no integral action)")
    if me is None:
        return _check("linear.hover.mass_error_offset", "info", offset, float("nan"), float("nan"), "m",
                      detail + "; not required (requirements.mass_error absent)", required=False)
    margin = (me.max_offset - offset) / me.max_offset
    return _check("linear.hover.mass_error_offset", "pass" if offset < me.max_offset else "fail", offset,
                  me.max_offset, margin, "m", detail + "; margin: relative")


def _condition_checks(cfg: VerifyConfig, loop, flag, quick: bool = False) -> tuple[list, dict]:
    from . import conditions, lmi

    veh, gains = loop.vehicle, loop.gains
    kw = dict(thrust_max=loop.thrust_max, thrust_min=loop.thrust_min,
              reference_flag=None if cfg.reference.kind == "hover" else flag,
              region=cfg.requirements.region, given=dict(cfg.certificate))
    consts = conditions.derive_constants(veh, gains, **kw)
    # Reported, never gating: the printed conditions are wrong in places, and the corrected
    # Prop. 3 chain is necessary but not sufficient (P3-5, P3-8). Only the ROA certificate,
    # re-checked, and the linear and Monte-Carlo evidence gate.
    checks = [dataclasses.replace(c, required=False)
              for c in conditions.check_conditions(veh, gains, consts, **kw)]
    certs = {}
    if quick:  # the Prop. 1-2 rate certificates are reported, never gating: --quick skips them
        return checks, {"constants": consts.to_dict() if hasattr(consts, "to_dict") else {}, "certificates": certs}
    c1 = lmi.prop1_rate_certificate(gains)
    certs["prop1.rate"] = c1.to_dict()
    checks.append(_check("cert.prop1.rate", c1.status, c1.rate or 0.0, 0.0, c1.recheck_margin, "1/s",
                         "common quadratic Lyapunov function of (26), best decay rate, re-checked with numpy "
                         "and exact rationals", required=False))
    alpha, alpha_min = consts.alpha, consts.alpha_min
    if np.isfinite(alpha) and np.isfinite(alpha_min) and 0 < alpha_min <= alpha:
        c2 = lmi.prop2_rate_certificate(gains, alpha_min=alpha_min, alpha=alpha)
        certs["prop2.rate.corrected"] = c2.to_dict()
        checks.append(_check("cert.prop2.rate.corrected", c2.status, c2.rate or 0.0, 0.0, c2.recheck_margin, "1/s",
                             f"load + quadrotor attitude error system with f/(m_Q l) in [{alpha_min:.4g}, {alpha:.4g}] "
                             "(errata P2-2, P2-3): common quadratic V over the polytope", required=False))
    return checks, {"constants": consts.to_dict() if hasattr(consts, "to_dict") else {}, "certificates": certs}


def _roa_checks(cfg: VerifyConfig, loop, flag, quick: bool, roa_budget: float = ROA_BUDGET, given=None,
                given_only: bool = False):
    from .closed_loop import HOVER, Nominal

    req = cfg.requirements
    # a moving reference: one certificate for every time, with the nominal quantities as
    # intervals enclosing the whole reference over the horizon
    ref = HOVER if cfg.reference.kind == "hover" else Nominal.enclosing(flag, REFERENCE_DT)
    cert = certify(loop, req.region, req.decay_rate, ref=ref, **roa_settings(quick))
    attempt = None
    if not quick and shell_applies(cfg, loop, cert):
        cert, attempt = shell_region(loop, cert, req, ref, roa_budget, given=given, given_only=given_only,
                                     sha256=cfg.sha256)
    checks, region = roa_checks_from(cert, req, shell_attempt=attempt)
    if given is not None:
        checks.append(_given_check(cert, attempt, quick, given_only))
    return cert, checks, region


def _given_check(cert, attempt, quick: bool, given_only: bool) -> CheckResult:
    """``roa.given_proof``: what became of a proof given with ``--certificate`` (required only
    with ``--certificate-only``)."""
    why = (attempt or {}).get("given")
    if why is None:
        why = ("not used: --quick runs the LDI certificate only" if quick else
               "not used: the LDI certificate already contains the required region" if cert.certified else
               "not used: there is no LDI certificate for the shell to grow from")
        ok = cert.certified and not quick
    else:
        ok = why == "ok"
        why = ("the given proof matches the gains file, passes its re-check and contains the required region"
               if ok else why)
    status = "pass" if ok else ("fail" if given_only else "info")
    return _check("roa.given_proof", status, float(ok), 1.0, 1.0 if ok else -1.0, "", why, required=given_only)


def shell_applies(cfg: VerifyConfig, loop, ldi) -> bool:
    """Whether full mode runs the shell certificate (:mod:`.shell`) after the LDI one: only when
    the LDI certificate holds but its set misses ``requirements.region``. The shell proof is for
    the nominal vehicle and the continuous-time cascade, so cases it does not cover (parameter
    ranges, a sampled controller) must return False here and keep the LDI's verdict."""
    return bool(ldi.certified and ldi.region_factor <= 1.0)


@dataclasses.dataclass(frozen=True)
class ShellRegion:
    """A re-checked shell certificate (:class:`.shell.ShellCertificate`) presented with the
    interface of :class:`.roa.RoaCertificate`: ``P`` is the shell's P divided by its level, so the
    certified set is {e^T P e <= 1} as for the LDI (the Monte-Carlo inside check and probes and
    the report's figures sample exactly the proved set); ``shell`` keeps the proof itself
    (P, level, cell tree) and ``ldi`` the inner LDI certificate it grew from."""

    shell: object
    ldi: object
    region_factor: float
    recheck: dict
    detail: str
    status: str = "certified"
    method: str = "shell"

    @property
    def certified(self) -> bool:
        return self.status == "certified"

    @property
    def P(self) -> np.ndarray:
        return np.asarray(self.shell.P, float) / float(self.shell.level)

    @property
    def rate(self) -> float:
        return float(self.shell.rate)

    @property
    def box_halfwidths(self) -> np.ndarray:
        return self.ldi.box_halfwidths

    @property
    def assumptions(self) -> dict:
        return dict(self.shell.assumptions)

    solver = "branch and bound (no solver)"
    solver_status = "re-checked"

    def axis_extent(self) -> np.ndarray:
        return 1.0 / np.sqrt(np.diag(self.P))

    def projection_extent(self) -> np.ndarray:
        return np.sqrt(np.diag(np.linalg.inv(self.P)))

    def contains(self, E: np.ndarray) -> np.ndarray:
        E = np.asarray(E, float)
        return np.einsum("...i,ij,...j->...", E, self.P, E) <= 1.0


def shell_region(loop, ldi, req, ref, budget: float, *, given: dict | None = None, given_only: bool = False,
                 sha256: str = "") -> tuple:
    """Grow the LDI certificate ``ldi`` (certified, missing ``req.region``) by the shell
    certificate within ``budget`` seconds (:func:`.shell.certify_region`, targets up to
    ``SHELL_REGION_MARGIN`` x the required region). Returns (certificate, attempt): a
    :class:`ShellRegion` when the shell's set contains the region and its proof passes the
    independent re-check (:func:`.shell.recheck`), else ``ldi`` unchanged; ``attempt`` is a
    record of how far the shell got (None when it did not run).

    ``given``: a proof written by ``--certificate-out`` ({"gains_sha256", "proof"}); it is
    re-checked instead of searching when it is for this gains file (``sha256``), and counts
    when it passes and contains the region. Otherwise ``attempt["given"]`` says why not, and
    the search runs (not with ``given_only``)."""
    from . import roa, shell

    kw = dict(split=loop.split, thrust_max=loop.thrust_max, thrust_min=loop.thrust_min,
              moment_max=loop.moment_max, ref=ref)
    if given is not None:
        out, attempt = _given_proof(loop, ldi, req, given, sha256, kw)
        if out is not ldi or given_only:
            return out, attempt
        why = attempt["given"]
        out, attempt = shell_region(loop, ldi, req, ref, budget)
        attempt["given"] = f"{why}; searched again"
        return out, attempt
    factors = SHELL_SMALL_FACTORS + tuple(f for f in shell.REGION_FACTORS if f < 1.0) + (SHELL_REGION_MARGIN,)
    t0 = time.perf_counter()
    cert = shell.certify_region(ldi, req.region, ldi.rate, loop.vehicle, loop.gains, budget=budget,
                                workers=SHELL_WORKERS, factors=factors, **kw)
    t = cert.region_factor(roa.region_vertices(req.region)) if cert.certified else 0.0
    attempt = {"status": cert.status, "region_factor": float(t), "level": float(cert.level),
               "budget": float(budget), "search_time": float(time.perf_counter() - t0),
               "cells": {k: int(cert.cells.get(k, 0)) for k in ("proved", "split", "undecided")},
               "detail": cert.detail}
    if not (cert.certified and t > 1.0):
        return ldi, attempt
    chk = shell.recheck(cert, loop.vehicle, loop.gains, workers=SHELL_WORKERS, **kw)
    attempt["recheck"] = {k: v for k, v in chk.items() if isinstance(v, (bool, int, float, str))}
    if not chk["ok"]:
        attempt["detail"] = f"{cert.detail}; its independent re-check FAILED ({chk['why']}): not counted"
        return ldi, attempt
    detail = (f"shell certificate (V-dot bounded by branch and bound on the shell {cert.inner_level:.4g} <= V <= "
              f"{cert.level:.4g} around the LDI's set V <= 1; {cert.cells.get('proved', 0)} cells proved, "
              f"search {attempt['search_time']:.1f} s of a {budget:g} s budget, independent re-check of "
              f"{chk['cells']} cells ok in {chk['time']:.1f} s)")
    out = ShellRegion(shell=cert, ldi=ldi, region_factor=float(t), recheck=attempt["recheck"], detail=detail)
    return out, attempt


def roa_settings(quick: bool) -> dict:
    """Keyword arguments of :func:`.roa.certify_hover` for the full or the --quick search."""
    if not quick:
        return {}
    return {"n_grid": QUICK["roa_grid"], "golden_steps": QUICK["roa_golden_steps"],
            "rate_steps": QUICK["roa_rate_steps"]}


def _given_proof(loop, ldi, req, given: dict, sha256: str, kw: dict) -> tuple:
    """Re-check a given shell proof (see :func:`shell_region`)."""
    from . import roa, shell

    attempt = {"status": "not_certified", "region_factor": 0.0, "level": 0.0, "budget": 0.0, "search_time": 0.0,
               "cells": {}, "detail": "given proof (--certificate)"}
    if not isinstance(given, dict) or given.get("gains_sha256") != sha256:
        attempt["given"] = ("the given proof is for another gains file (its gains_sha256 does not match this "
                            "file's sha256)")
        return ldi, attempt
    try:
        d = given["proof"]
        if isinstance(d, str):      # as written by --certificate-out / the report (exact JSON text)
            import json

            d = json.loads(d)
        cert = shell.ShellCertificate.from_dict(d)
        if np.asarray(cert.P).shape != (8, 8):
            raise ValueError("P is not 8x8")
    except (KeyError, TypeError, ValueError) as exc:
        attempt["given"] = f"the given proof is malformed ({exc.__class__.__name__}: {exc})"
        return ldi, attempt
    t = cert.region_factor(roa.region_vertices(req.region)) if cert.status == "certified" else 0.0
    attempt.update(status=cert.status, region_factor=float(t), level=float(cert.level),
                   cells={k: int(cert.cells.get(k, 0)) for k in ("proved", "split", "undecided")})
    if not t > 1.0:
        attempt["given"] = f"the given proof's set covers only {t:.3g}x of the required region"
        return ldi, attempt
    try:
        chk = shell.recheck(cert, loop.vehicle, loop.gains, workers=SHELL_WORKERS, **kw)
    except (KeyError, TypeError, ValueError, IndexError, np.linalg.LinAlgError) as exc:
        chk = {"ok": False, "why": f"malformed ({exc.__class__.__name__}: {exc})"}
    attempt["recheck"] = {k: v for k, v in chk.items() if isinstance(v, (bool, int, float, str))}
    if not chk["ok"]:
        attempt["given"] = f"the given proof FAILED its re-check ({chk['why']})"
        return ldi, attempt
    attempt["given"] = "ok"
    detail = (f"shell certificate given with --certificate (shell {cert.inner_level:.4g} <= V <= {cert.level:.4g}; "
              f"independent re-check of {chk['cells']} cells ok in {chk['time']:.1f} s; no search)")
    return ShellRegion(shell=cert, ldi=ldi, region_factor=float(t), recheck=attempt["recheck"], detail=detail), attempt


def roa_checks_from(cert, req, shell_attempt: dict | None = None) -> tuple[list, dict]:
    """The gate's region checks from a certificate: it exists, its rate meets
    ``req.decay_rate`` and it contains ``req.region`` (factor t > 1); plus the region record.

    ``cert`` is a :class:`.roa.RoaCertificate` (region ``method`` "ldi", level 1) or a
    :class:`ShellRegion` (method "shell": the record's P and level are the shell's own, the set
    {e^T P e <= level}, plus :func:`.shell.region_fields`). ``shell_attempt`` (from
    :func:`shell_region`) says how far a shell proof that does not count got."""
    from . import roa

    status = {"certified": "pass", "not_certified": "fail", "inconclusive": "inconclusive"}[cert.status]
    checks = [_check("roa.certificate", status, float(cert.certified), 1.0, 1.0 if cert.certified else -1.0, "",
                     cert.detail or "quadratic V on an interval LDI of the 8-state closed loop")]
    t = cert.region_factor if cert.certified else 0.0
    if cert.certified:
        checks.append(_ge("roa.decay_rate", cert.rate, req.decay_rate, "1/s",
                          "certified exponential rate of V on the certified set (|e| decays like exp(-rate t))")
                      if cert.rate != req.decay_rate else
                      _check("roa.decay_rate", "pass", cert.rate, req.decay_rate, 0.0, "1/s",
                             "certified exponential rate, exactly the required one (certified at that rate)"))
        why = "largest t such that t x requirements.region (rates zero) lies in the certified set"
        if getattr(cert, "method", "ldi") == "shell":
            why += " (the shell certificate's set)"
        elif shell_attempt is not None:
            why += f" (the LDI's set); {_shell_progress(shell_attempt, req)}"
        checks.append(_ge("roa.contains_region", t, 1.0, "", why))
    else:
        for cid, unit in (("roa.decay_rate", "1/s"), ("roa.contains_region", "")):
            checks.append(_check(cid, status, 0.0, req.decay_rate if unit else 1.0, float("nan"), unit,
                                 f"no certificate ({cert.status})"))
    reg = req.region.as_dict()
    region = {"status": cert.status, "certified": cert.certified, "required": reg,
              "box": {k: float(t * v) for k, v in reg.items()}, "contains_required": bool(cert.certified and t >= 1.0),
              "region_factor": float(t), "rate": float(cert.rate), "detail": cert.detail}
    if cert.certified:
        region.update({"axis_extent": dict(zip(roa.STATE_NAMES, cert.axis_extent().tolist())),
                       "projection_extent": dict(zip(roa.STATE_NAMES, cert.projection_extent().tolist())),
                       "P": cert.P.tolist(), "level": 1.0, "box_halfwidths": cert.box_halfwidths.tolist(),
                       "assumptions": dict(cert.assumptions), "recheck": dict(cert.recheck),
                       "solver": cert.solver, "solver_status": cert.solver_status,
                       "method": "ldi", "inner_level": 1.0})
        if getattr(cert, "method", "ldi") == "shell":
            from . import shell

            fields = shell.region_fields(cert.shell, req.region)
            fields.pop("detail", None)
            region.update(fields)           # P and level: the shell's own, set {e^T P e <= level}
    if shell_attempt is not None:
        region["shell_attempt"] = dict(shell_attempt)
    return checks, region


def _shell_progress(attempt: dict, req) -> str:
    """How far a shell proof that does not count got, for the contains-region detail."""
    budget, spent = attempt["budget"], attempt["search_time"]
    if attempt.get("recheck") is not None and not attempt["recheck"].get("ok", False):
        return f"the shell proof reached {attempt['region_factor']:.2f}x of the required region but FAILED its re-check"
    if attempt["status"] != "certified":
        return f"the shell proof reached no level beyond the LDI's set in {spent:.0f} s ({attempt['detail']})"
    out = f"shell proof reached {attempt['region_factor']:.2f}x of the required region in {spent:.0f} s"
    if spent >= 0.95 * budget:
        out += f" (out of its {budget:g} s budget, --roa-budget)"
    return out


def _monte_carlo(cfg: VerifyConfig, cert, loop, quick: bool, seed: int, progress) -> tuple[list, dict]:
    from . import montecarlo

    sim = cfg.simulation
    n = QUICK["mc_samples"] if quick else sim.samples
    horizon = min(sim.horizon, QUICK["mc_horizon"]) if quick else sim.horizon
    if not cert.certified:
        return [_check("mc.inside", "info", 0.0, 0.0, float("nan"), "",
                       "not run: there is no certified set to sample", required=False)], {"inside": {"samples": 0, "failures": 0}}
    inside = montecarlo.inside_check(cert, loop, samples=n, horizon=horizon, seed=seed, dt=MC_DT)
    if progress:
        progress("monte_carlo", 0.6)
    fails = inside["failures"]
    detail = (f"{n} runs from the certified set (half on its boundary), {horizon:g} s: each must keep "
              f"V(e(t)) <= V(e(0)) exp(-2 x {cert.rate:g} t), stay taut and not diverge")
    if fails:
        detail += f"; SOUNDNESS ALARM: first failing initial error {inside['failed_initial_errors'][0]}"
    checks = [_check("mc.inside", "pass" if fails == 0 else "fail", float(fails), 0.0, -float(fails), "runs", detail)]
    out = {"inside": inside}
    if not quick:
        out.update(montecarlo.probe_beyond(cert, loop, horizon=min(horizon, PROBE_HORIZON),
                                           seed=seed, dt=MC_DT, shell_samples=PROBE_SHELL_SAMPLES))
    return checks, out


def run(cfg: VerifyConfig, *, quick: bool = False, seed: int | None = None,
        progress: Callable[[str, float], None] | None = None, roa_budget: float = ROA_BUDGET,
        certificate: dict | None = None, certificate_only: bool = False) -> VerifyReport:
    """Verify one gain file; see the module docstring for what is checked.

    ``roa_budget``: wall-clock seconds of the shell certificate's search (full mode, only when
    the LDI's set misses ``requirements.region``; :data:`ROA_BUDGET` by default).
    ``certificate``: a shell proof as written by ``--certificate-out`` (the report's
    ``certificates.roa.proof``), re-checked instead of searching (:func:`shell_region`);
    ``certificate_only``: never search, and the check ``roa.given_proof`` is required."""
    # cvxpy takes ~1 s to import; start it now so it overlaps the reference and linear stages
    # (the import lock makes the certificate stage wait for it if it is not done)
    import threading

    threading.Thread(target=_import_solvers, daemon=True).start()
    timings: dict[str, float] = {}
    seed = cfg.simulation.seed if seed is None else int(seed)

    def stage(name, fn, *a):
        t0 = time.perf_counter()
        if progress:
            progress(name, 0.0)
        out = fn(*a)
        timings[name] = time.perf_counter() - t0
        if progress:
            progress(name, 1.0)
        return out

    def ref_stage():
        from ..flatness import planar as flat

        loop = build_closed_loop(cfg)
        T = cfg.simulation.horizon
        t = np.linspace(0.0, T, max(2, int(round(T / REFERENCE_DT)) + 1))
        return loop, flat.flag(loop.reference.flat(t), loop.vehicle, t=t)

    loop, flag = stage("reference", ref_stage)
    lin_checks, lin = stage("linear", _linear_checks, cfg, loop, flag, quick)
    cond_checks, cond = stage("conditions", _condition_checks, cfg, loop, flag, quick)
    cert, roa_checks, region = stage("roa", _roa_checks, cfg, loop, flag, quick, roa_budget, certificate,
                                     certificate_only)
    mc_checks, mc = stage("monte_carlo", _monte_carlo, cfg, cert, loop, quick, seed, progress)
    checks = tuple(lin_checks + cond_checks + roa_checks + mc_checks)
    certificates = dict(cond["certificates"])
    certificates["roa"] = {k: v for k, v in region.items() if k in ("status", "certified", "P", "rate", "level", "detail",
                                                                   "solver", "solver_status", "recheck", "method",
                                                                   "inner_level")}
    if getattr(cert, "method", "ldi") == "shell":   # the proof itself (what --certificate re-checks)
        # as JSON text: the report's numbers are written to 12 digits, which would break the proof
        # (its root box, levels and T must be exact); this object is a valid --certificate file
        import json

        certificates["roa"]["proof"] = {"gains_sha256": cfg.sha256, "proof": json.dumps(cert.shell.to_dict())}
    versions = _versions()
    settings = {"seed": seed, "quick": quick, "mc_samples": mc.get("inside", {}).get("samples", 0),
                "roa_budget": None if quick else float(roa_budget),
                "requirements": {"phase_margin_deg": cfg.requirements.phase_margin_deg,
                                 "gain_margin_db": cfg.requirements.gain_margin_db,
                                 "tier_separation": cfg.requirements.tier_separation,
                                 "decay_rate": cfg.requirements.decay_rate,
                                 "region": cfg.requirements.region.as_dict(),
                                 "mass_error": (None if cfg.requirements.mass_error is None
                                                else cfg.requirements.mass_error.as_dict())},
                "reference": {"kind": cfg.reference.kind, **dict(cfg.reference.params)},
                "controller": {"split": loop.split},
                "constants": cond["constants"]}
    return VerifyReport(name=cfg.name, source=cfg.source, sha256=cfg.sha256, verdict=verdict_of(checks), checks=checks,
                        region=region, monte_carlo=mc, linear=lin, certificates=certificates, settings=settings,
                        timings=timings, versions=versions)


def _import_solvers() -> None:
    try:
        import cvxpy  # noqa: F401
    except Exception:  # a failed import is reported where the solver is used
        pass


def _versions() -> dict:
    from importlib import metadata

    out = {"slung-ctrl": __version__}
    for pkg in ("numpy", "scipy", "control", "cvxpy", "clarabel", "scs", "pyyaml"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = "not installed"
    return out
