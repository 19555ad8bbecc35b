"""Gain conditions of Propositions 1-3 (paper Sec. IV, Appendices I-II): printed and corrected.

The paper states its stability results through constants (alpha, beta, C, d1, d2, c1, c2)
and matrix conditions (31)-(34), (41)-(43). Several printed conditions are wrong (see the
errata P2-*/P3-* of analysis/ERRATA.md); this module evaluates each condition **as printed**
(ids ``prop2.eq33``, ``prop2.W_L_pd``, ...; never ``required``) beside its **corrected** form
(ids ending in ``.corrected`` or ``.exact``), and says in each ``detail`` which erratum
separates the two.

Conventions
-----------
* kappa = f / (m_Q l) [1/s^2] with 0 < alpha_min <= kappa <= alpha (alpha_min is needed by
  erratum P2-2 and is not in the paper).
* V_Q = k_p^Q e_Q^2/2 + edot_Q^2/2 + c_Q e_Q edot_Q fixes the converse-Lyapunov function of
  Prop. 1, so that exactly  Vdot_Q = -z_Q^T W_Q z_Q,
  W_Q = [[c_Q k_p^Q, c_Q k_d^Q/2], [c_Q k_d^Q/2, k_d^Q - c_Q]], and (34) becomes a number
  (erratum P2-7: without this choice (34) is not a gain condition).
* V_L (48) = alpha k_p^L e_L^2/2 + edot_L^2/2 + c_1 e_L edot_L = z_L^T M_L z_L exactly.
  Along (47), Vdot_L = -z_L^T W(kappa) z_L + (edot_L + c_1 e_L) X with (P2-1)
  W(kappa) = [[c_1 kappa k_p^L, (c_1 kappa k_d^L - (alpha - kappa) k_p^L)/2],
              [., kappa k_d^L - c_1]];  W(alpha) is the printed W_L (31).
* Prop. 3, corrected (P3-1): V_x = k_p^x|e_x|^2/2 + m|e_v|^2/2 + c_2 m e_x.e_v with
  m = m_Q + m_L (the printed (58) is the case m = 1).

Margins: for positive-definiteness checks the margin is relative,
lambda_min(W) / ||W||_2; for scalar inequalities a < b it is (b - a)/|b|. Both are > 0 iff
the condition holds. A gain <= 0 makes every check that uses it fail (margin -inf), it never
raises.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Mapping

import numpy as np

from ..errors import ConfigError, ShapeError
from ..params import Gains, Region, Vehicle
from .results import CheckResult, jsonable

__all__ = [
    "ProofConstants", "derive_constants", "check_conditions", "reference_stats",
    "W_Q", "M_Q", "W_L_printed", "W_L_kappa", "W_LQ_printed", "W_LQ_corrected",
    "M_l_printed", "M_L_printed", "W_x_printed", "W_x_corrected", "M_x_corrected",
    "REGION_KEYS", "GIVEN_KEYS",
]

REGION_KEYS = ("e_L", "edot_L", "e_Q", "edot_Q", "e_x", "e_v")
GIVEN_KEYS = ("alpha", "alpha_min", "beta", "C", "d1", "d2", "d3", "c1", "c2", "c_Q")


# --------------------------------------------------------------------------- matrices
# All builders broadcast over a leading batch shape and return (..., 2, 2).

def _mat(a, b, c, d) -> np.ndarray:
    a, b, c, d = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (a, b, c, d)))
    return np.stack([np.stack([a, b], -1), np.stack([c, d], -1)], -2)


def W_Q(kp, kd, c_q) -> np.ndarray:
    """W_Q of (28) for the fixed V_Q: [[c_Q kp, c_Q kd/2], [c_Q kd/2, kd - c_Q]], (..., 2, 2).

    Parameters
    ----------
    kp : float or array
        k_p^Q of (25) [1/s^2].
    kd : float or array
        k_d^Q of (25) [1/s].
    c_q : float or array
        c_Q, cross-term weight of the fixed V_Q [1/s].

    Returns
    -------
    (..., 2, 2) array
        The matrix, batched over the broadcast shape of the arguments.
    """
    kp, kd, c_q = (np.asarray(v, dtype=float) for v in (kp, kd, c_q))
    return _mat(c_q * kp, c_q * kd / 2, c_q * kd / 2, kd - c_q)


def M_Q(kp, c_q) -> np.ndarray:
    """V_Q = z_Q^T M_Q z_Q with M_Q = [[kp/2, c_Q/2], [c_Q/2, 1/2]] (27), (..., 2, 2).

    Parameters
    ----------
    kp : float or array
        k_p^Q of (25) [1/s^2].
    c_q : float or array
        c_Q, cross-term weight of the fixed V_Q [1/s].

    Returns
    -------
    (..., 2, 2) array
        The matrix, batched over the broadcast shape of the arguments.
    """
    kp, c_q = np.asarray(kp, dtype=float), np.asarray(c_q, dtype=float)
    return _mat(kp / 2, c_q / 2, c_q / 2, 0.5 + 0 * kp)


def W_L_printed(alpha, kp, kd, c1) -> np.ndarray:
    """W_L as printed in (31): [[alpha kp c1, alpha kd c1/2], [., alpha kd - c1]].

    Parameters
    ----------
    alpha : float or array
        alpha, the upper bound on kappa = f/(m_Q l) [1/s^2].
    kp : float or array
        k_p^L of (29) [-].
    kd : float or array
        k_d^L of (29) [s].
    c1 : float or array
        c_1, cross-term weight of V_L (48) [1/s].

    Returns
    -------
    (..., 2, 2) array
        The matrix, batched over the broadcast shape of the arguments.
    """
    alpha, kp, kd, c1 = (np.asarray(v, dtype=float) for v in (alpha, kp, kd, c1))
    return _mat(alpha * kp * c1, alpha * kd * c1 / 2, alpha * kd * c1 / 2, alpha * kd - c1)


def W_L_kappa(kappa, alpha, kp, kd, c1) -> np.ndarray:
    """Exact W(kappa) of Vdot_L along (47) (erratum P2-1), (..., 2, 2).

    W(kappa) = [[c1 kappa kp, (c1 kappa kd - (alpha - kappa) kp)/2], [., kappa kd - c1]];
    W(alpha) equals the printed (31). W is affine in kappa.

    Parameters
    ----------
    kappa : float or array
        kappa = f/(m_Q l) [1/s^2].
    alpha : float or array
        alpha, the upper bound on kappa = f/(m_Q l) [1/s^2].
    kp : float or array
        k_p^L of (29) [-].
    kd : float or array
        k_d^L of (29) [s].
    c1 : float or array
        c_1, cross-term weight of V_L (48) [1/s].

    Returns
    -------
    (..., 2, 2) array
        The matrix, batched over the broadcast shape of the arguments.
    """
    kappa, alpha, kp, kd, c1 = (np.asarray(v, dtype=float) for v in (kappa, alpha, kp, kd, c1))
    off = (c1 * kappa * kd - (alpha - kappa) * kp) / 2
    return _mat(c1 * kappa * kp, off, off, kappa * kd - c1)


def W_LQ_printed(alpha, c1) -> np.ndarray:
    """W_LQ as printed in (32): alpha^2 [[c1, 1], [0, 0]].

    Parameters
    ----------
    alpha : float or array
        alpha, the upper bound on kappa = f/(m_Q l) [1/s^2].
    c1 : float or array
        c_1, cross-term weight of V_L (48) [1/s].

    Returns
    -------
    (..., 2, 2) array
        The matrix, batched over the broadcast shape of the arguments.
    """
    alpha, c1 = np.asarray(alpha, dtype=float), np.asarray(c1, dtype=float)
    z = 0 * c1
    return _mat(c1 * alpha**2, alpha**2 + z, z, z)


def W_LQ_corrected(alpha, c1) -> np.ndarray:
    """Corrected W_LQ (errata P2-3, P2-4): alpha [[c1, 0], [1, 0]], rows (e_L, edot_L),
    columns (e_Q, edot_Q); the cross term of Vdot_LQ is <= |z_L|^T W_LQ |z_Q|.

    Parameters
    ----------
    alpha : float or array
        alpha, the upper bound on kappa = f/(m_Q l) [1/s^2].
    c1 : float or array
        c_1, cross-term weight of V_L (48) [1/s].

    Returns
    -------
    (..., 2, 2) array
        The matrix, batched over the broadcast shape of the arguments.
    """
    alpha, c1 = np.asarray(alpha, dtype=float), np.asarray(c1, dtype=float)
    z = 0 * c1
    return _mat(alpha * c1, z, alpha + z, z)


def M_l_printed(alpha, kp, c1) -> np.ndarray:
    """M_l of (51): [[alpha kp, -c1], [-c1, 1]] / 2.

    Parameters
    ----------
    alpha : float or array
        alpha, the upper bound on kappa = f/(m_Q l) [1/s^2].
    kp : float or array
        k_p^L of (29) [-].
    c1 : float or array
        c_1, cross-term weight of V_L (48) [1/s].

    Returns
    -------
    (..., 2, 2) array
        The matrix, batched over the broadcast shape of the arguments.
    """
    alpha, kp, c1 = (np.asarray(v, dtype=float) for v in (alpha, kp, c1))
    return _mat(alpha * kp / 2, -c1 / 2, -c1 / 2, 0.5 + 0 * c1)


def M_L_printed(alpha, kp, c1) -> np.ndarray:
    """M_L of (51): [[alpha kp, c1], [c1, 1]] / 2; V_L = z_L^T M_L z_L exactly (P2-6).

    Parameters
    ----------
    alpha : float or array
        alpha, the upper bound on kappa = f/(m_Q l) [1/s^2].
    kp : float or array
        k_p^L of (29) [-].
    c1 : float or array
        c_1, cross-term weight of V_L (48) [1/s].

    Returns
    -------
    (..., 2, 2) array
        The matrix, batched over the broadcast shape of the arguments.
    """
    alpha, kp, c1 = (np.asarray(v, dtype=float) for v in (alpha, kp, c1))
    return _mat(alpha * kp / 2, c1 / 2, c1 / 2, 0.5 + 0 * c1)


def W_x_printed(kp, kd, c2, beta) -> np.ndarray:
    """W_x as printed in (41).

    Parameters
    ----------
    kp : float or array
        k_p^x of (37) [N/m].
    kd : float or array
        k_d^x of (37) [N s/m].
    c2 : float or array
        c_2, cross-term weight of V_x (58) [1/s].
    beta : float or array
        beta, the bound |e_L + e_Q| <= beta of Prop. 3 [-].

    Returns
    -------
    (..., 2, 2) array
        The matrix, batched over the broadcast shape of the arguments.
    """
    kp, kd, c2, beta = (np.asarray(v, dtype=float) for v in (kp, kd, c2, beta))
    a = 1 + beta
    off = (c2 * kd * a + kp * beta) / 2
    return _mat(c2 * kp * a, off, off, kd * a - c2)


def W_x_corrected(kp, kd, c2, beta, mass) -> np.ndarray:
    """Corrected W_x (errata P3-1, P3-2, P3-3), (..., 2, 2).

    With V_x = kp|e_x|^2/2 + m|e_v|^2/2 + c2 m e_x.e_v and the paper's own bound on Y,
    Vdot_x <= -[|e_x|, |e_v|] W_x [|e_x|, |e_v|]^T + (terms in z_L, z_Q), where
    W_x = [[c2 kp (1 - beta), -(c2 kd (1 + beta) + beta kp)/2], [., kd (1 - beta) - c2 m]].

    Parameters
    ----------
    kp : float or array
        k_p^x of (37) [N/m].
    kd : float or array
        k_d^x of (37) [N s/m].
    c2 : float or array
        c_2, cross-term weight of V_x (58) [1/s].
    beta : float or array
        beta, the bound |e_L + e_Q| <= beta of Prop. 3 [-].
    mass : float or array
        m = m_Q + m_L [kg].

    Returns
    -------
    (..., 2, 2) array
        The matrix, batched over the broadcast shape of the arguments.
    """
    kp, kd, c2, beta, mass = (np.asarray(v, dtype=float) for v in (kp, kd, c2, beta, mass))
    off = -(c2 * kd * (1 + beta) + beta * kp) / 2
    return _mat(c2 * kp * (1 - beta), off, off, kd * (1 - beta) - c2 * mass)


def M_x_corrected(kp, c2, mass) -> np.ndarray:
    """V_x = z_x^T M_x z_x with M_x = [[kp/2, c2 m/2], [c2 m/2, m/2]] (P3-1).

    Parameters
    ----------
    kp : float or array
        k_p^x of (37) [N/m].
    c2 : float or array
        c_2, cross-term weight of V_x (58) [1/s].
    mass : float or array
        m = m_Q + m_L [kg].

    Returns
    -------
    (..., 2, 2) array
        The matrix, batched over the broadcast shape of the arguments.
    """
    kp, c2, mass = (np.asarray(v, dtype=float) for v in (kp, c2, mass))
    return _mat(kp / 2, c2 * mass / 2, c2 * mass / 2, mass / 2 + 0 * kp)


def _lam_min(W: np.ndarray) -> float:
    W = np.asarray(W, dtype=float)
    if not np.all(np.isfinite(W)):
        return float("nan")
    return float(np.linalg.eigvalsh(W)[..., 0])


def _norm2(W: np.ndarray) -> float:
    W = np.asarray(W, dtype=float)
    if not np.all(np.isfinite(W)):
        return float("nan")
    return float(np.linalg.norm(W, 2))


# --------------------------------------------------------------------------- constants

@dataclass(frozen=True, slots=True, kw_only=True)
class ProofConstants:
    """Constants of the proofs of Props. 1-3, each with the way it was obtained.

    Parameters
    ----------
    alpha : float
        Upper bound on kappa = f/(m_Q l) [1/s^2] (Prop. 2).
    alpha_min : float
        Lower bound on kappa [1/s^2] (not in the paper; erratum P2-2 needs it).
    beta : float
        Bound of the chain after (57) [-]; the chain is contradictory as printed (P3-6):
        read here as |e_L + e_Q| <= beta.
    C : float
        Bound (39) on |m_L(xddot_L^d + g e3) + m_Q(xddot_Q^d + g e3)| [N] = max nominal thrust.
    d1, d2 : float
        Constants of (40) [N/rad, N s/rad]; (40) is false without a d3|e_Q| term (P3-7).
    d3 : float
        The missing coefficient of |e_Q| in (40) [N/rad] (P3-7).
    c1, c2, c_Q : float
        Cross-term weights of V_L (48) [1/s], V_x (58) [1/s] and the fixed V_Q [1/s].
    sources : mapping str -> str
        For each constant: ``"given"``, ``"derived: <how>"`` or ``"searched: <how>"``.
    """

    alpha: float
    alpha_min: float
    beta: float
    C: float
    d1: float
    d2: float
    d3: float
    c1: float
    c2: float
    c_Q: float
    sources: Mapping = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name in GIVEN_KEYS:
            object.__setattr__(self, name, float(getattr(self, name)))
        object.__setattr__(self, "sources", MappingProxyType(dict(self.sources)))

    def to_dict(self) -> dict:
        """Plain-Python dict: every constant and ``sources``.

        Returns
        -------
        dict
            ``GIVEN_KEYS`` -> JSON-ready value, and ``sources`` -> {constant: how it was obtained}.
        """
        out = {k: jsonable(getattr(self, k)) for k in GIVEN_KEYS}
        out["sources"] = dict(self.sources)
        return out


def _scalar_vehicle(vehicle: Vehicle) -> tuple[float, float, float, float]:
    vals = []
    for name in ("quad_mass", "load_mass", "cable_length", "gravity"):
        v = getattr(vehicle, name)
        if np.ndim(v) != 0:
            raise ShapeError(f"`vehicle.{name}` must be a scalar for the proof constants, got shape {np.shape(v)}.")
        vals.append(float(v))
    return tuple(vals)  # type: ignore[return-value]


def _region_mapping(region: Any) -> Mapping | None:
    """A ``params.Region`` (initial deviations, angle rates zero) as a REGION_KEYS mapping."""
    if isinstance(region, Region):
        return {"e_L": region.load_angle, "edot_L": 0.0, "e_Q": region.quad_angle, "edot_Q": 0.0,
                "e_x": region.load_position, "e_v": region.load_velocity}
    return region


def _check_mapping(name: str, m: Mapping | None, keys: tuple) -> dict:
    if m is None:
        return {}
    if not isinstance(m, Mapping):
        raise ConfigError(f"`{name}` must be a mapping with keys from {keys}, got {type(m).__name__}.")
    out = {}
    for k, v in m.items():
        if k not in keys:
            raise ConfigError(f"`{name}` has unknown key {k!r}; expected keys from {keys}.")
        if v is None:
            continue
        try:
            fv = float(v)
        except (TypeError, ValueError):
            raise ConfigError(f"`{name}.{k}` must be a number, got {v!r}.") from None
        if not math.isfinite(fv) or fv < 0:
            raise ConfigError(f"`{name}.{k}` must be a finite number >= 0, got {v!r}.")
        out[k] = fv
    return out


def reference_stats(vehicle: Vehicle, reference_flag: Any = None) -> dict:
    """Extremes over a sampled reference that the proofs need (hover when None).

    Parameters
    ----------
    vehicle : Vehicle
    reference_flag : PlanarFlag or None
        Sampled nominal (``slung_ctrl.flatness.planar.PlanarFlag``): ``thrust`` (..., 3)
        [f, fdot, fddot], ``phi_L`` (..., 5) derivatives of phi_L, ``x_L`` (..., 7, 2) and
        ``x_Q`` (..., 5, 2) derivatives of the positions. None means hover.

    Returns
    -------
    dict
        ``f_max``, ``f_min`` [N]; ``C`` [N], the left side of (39) maximised over the samples;
        ``phidot_max`` [rad/s], ``phiddot_max`` [rad/s^2] (max |phidot_L^d|, |phiddot_L^d|);
        ``ff_max`` [-], max |phiddot_L^d m_Q l / f| (the feedforward inside the asin of (29));
        ``n`` samples and ``kind`` ("hover" or "flag").
    """
    mq, ml, l, g = _scalar_vehicle(vehicle)
    if reference_flag is None:
        f = (mq + ml) * g
        return dict(f_max=f, f_min=f, C=f, phidot_max=0.0, phiddot_max=0.0, ff_max=0.0, n=1, kind="hover")
    try:
        thrust = np.asarray(reference_flag.thrust, dtype=float)
        phi = np.asarray(reference_flag.phi_L, dtype=float)
        xl = np.asarray(reference_flag.x_L, dtype=float)
        xq = np.asarray(reference_flag.x_Q, dtype=float)
    except AttributeError as exc:
        raise ConfigError(
            f"`reference_flag` must have fields thrust, phi_L, x_L, x_Q (a PlanarFlag), got {type(reference_flag).__name__}."
        ) from exc
    if thrust.ndim < 1 or thrust.shape[-1] < 1:
        raise ShapeError(f"`reference_flag.thrust` must have shape (..., 3), got {thrust.shape}.")
    if phi.ndim < 1 or phi.shape[-1] < 3:
        raise ShapeError(f"`reference_flag.phi_L` must have shape (..., 5), got {phi.shape}.")
    for name, a in (("x_L", xl), ("x_Q", xq)):
        if a.ndim < 2 or a.shape[-1] != 2 or a.shape[-2] < 3:
            raise ShapeError(f"`reference_flag.{name}` must have shape (..., k>=3, 2), got {a.shape}.")
    f = thrust[..., 0]
    if not np.all(np.isfinite(f)) or np.min(f) <= 0:
        raise ConfigError(f"`reference_flag.thrust` must stay finite and > 0 N, got min {np.min(f)!r}.")
    e3 = np.array([0.0, g])
    lhs39 = ml * (xl[..., 2, :] + e3) + mq * (xq[..., 2, :] + e3)
    return dict(
        f_max=float(np.max(f)), f_min=float(np.min(f)),
        C=float(np.max(np.linalg.norm(lhs39, axis=-1))),
        phidot_max=float(np.max(np.abs(phi[..., 1]))), phiddot_max=float(np.max(np.abs(phi[..., 2]))),
        ff_max=float(np.max(np.abs(phi[..., 2] * mq * l / f))), n=int(f.size), kind="flag",
    )


def _maximize_concave(fun, lo: float, hi: float) -> float:
    """Maximiser of a concave scalar function on (lo, hi) (bounded Brent, then ends)."""
    from scipy.optimize import minimize_scalar  # scipy is a runtime dependency

    a, b = lo + 1e-9 * (hi - lo), hi - 1e-9 * (hi - lo)
    res = minimize_scalar(lambda c: -fun(c), bounds=(a, b), method="bounded",
                          options={"xatol": 1e-12 * max(hi, 1.0)})
    cands = [float(res.x), a, b]
    vals = [fun(c) for c in cands]
    vals = [v if math.isfinite(v) else -math.inf for v in vals]
    return cands[int(np.argmax(vals))]


def _pos(*vals: float) -> bool:
    return all(math.isfinite(v) and v > 0 for v in vals)


def derive_constants(
    vehicle: Vehicle,
    gains: Gains,
    *,
    thrust_max: float | None = None,
    thrust_min: float | None = None,
    reference_flag: Any = None,
    region: Mapping | None = None,
    given: Mapping | None = None,
) -> ProofConstants:
    """Fill the proof constants of Props. 1-3, recording how each was obtained.

    Precedence for each constant: ``given`` (the YAML ``certificate:`` section) first, then
    the paper's definition where it is usable, then a 1-D search (c1, c2, c_Q):

    * alpha: thrust_max/(m_Q l), else the reference's max nominal thrust/(m_Q l) (hover:
      (m_Q + m_L) g/(m_Q l)).
    * alpha_min: thrust_min/(m_Q l), else the reference's min nominal thrust/(m_Q l).
    * C (39): max over the reference of |m_L(xddot_L^d + g e3) + m_Q(xddot_Q^d + g e3)|,
      which is the max nominal thrust; hover gives (m_Q + m_L) g.
    * beta (P3-6: the printed chain 1/|p_d.Re3| <= |e_L+e_Q| <= beta <= 1 is contradictory):
      read as |e_L + e_Q| <= beta, so region e_L + e_Q when a region is given, else 0
      (the local limit).
    * d1, d2, d3 (P3-7: (40) is false without d3|e_Q|): first-order (local) bound
      m_Q l|pddot - pddot^d| <= d1|e_L| + d2|edot_L| + d3|e_Q| from
      pddot = phiddot p_perp - phidot^2 p and (47) with |X| <= alpha|e_Q|:
      d1 = m_Q l(alpha k_p^L + max phidot^2 + max|phiddot|), d2 = m_Q l(alpha k_d^L + 2 max|phidot|),
      d3 = m_Q l alpha.
    * c_Q: maximises lambda_min(W_Q) (concave in c_Q) on 0 < c_Q < min(sqrt(k_p^Q), k_d^Q).
    * c1: maximises 4 lambda_L lambda_min(W_Q) - |W_LQ|^2 (concave in c1) with
      lambda_L = min over kappa in {alpha_min, alpha} of lambda_min(W(kappa)) (P2-2) and the
      corrected W_LQ (P2-4), on 0 < c1 < min(sqrt(alpha k_p^L), alpha_min k_d^L).
    * c2: maximises lambda_min of the corrected W_x (P3-3, mass P3-1) on
      0 < c2 < min(sqrt(k_p^x/m), k_d^x(1 - beta)/m).

    Parameters
    ----------
    vehicle : Vehicle
        Scalar fields only.
    gains : Gains
    thrust_max, thrust_min : float, optional
        Actuator thrust limits [N].
    reference_flag : PlanarFlag, optional
        Sampled nominal trajectory (see :func:`reference_stats`); None means hover.
    region : mapping or params.Region, optional
        Max absolute errors of the region to verify, keys from ``REGION_KEYS``
        (e_L [rad], edot_L [rad/s], e_Q [rad], edot_Q [rad/s], e_x [m], e_v [m/s]); a
        ``Region`` (initial deviations, angle rates zero) is mapped onto these keys.
    given : mapping, optional
        Constants fixed by the user, keys from ``GIVEN_KEYS``.

    Returns
    -------
    ProofConstants
        A constant that cannot be obtained (a gain <= 0 leaves no admissible c1) is NaN, with
        the reason in ``sources``.
    """
    mq, ml, l, g = _scalar_vehicle(vehicle)
    m = mq + ml
    gv = _check_mapping("given", given, GIVEN_KEYS)
    reg = _check_mapping("region", _region_mapping(region), REGION_KEYS)
    if "beta" in gv and gv["beta"] > 1:
        raise ConfigError(f"`given.beta` must lie in [0, 1] (chain after (57)), got {gv['beta']!r}.")
    ref = reference_stats(vehicle, reference_flag)
    src: dict[str, str] = {}
    val: dict[str, float] = {}
    refname = "hover" if ref["kind"] == "hover" else f"the reference ({ref['n']} samples)"

    def take(name: str, derived: tuple[float, str] | None) -> None:
        if name in gv:
            val[name], src[name] = gv[name], "given"
        elif derived is not None:
            val[name], src[name] = derived[0], derived[1]

    for name, lim in (("thrust_max", thrust_max), ("thrust_min", thrust_min)):
        if lim is not None and not (math.isfinite(float(lim)) and float(lim) > 0):
            raise ConfigError(f"`{name}` must be a finite thrust > 0 N, got {lim!r}.")
    if thrust_max is not None:
        take("alpha", (float(thrust_max) / (mq * l), "derived: thrust_max/(m_Q l)"))
    else:
        take("alpha", (ref["f_max"] / (mq * l), f"derived: max nominal thrust of {refname}/(m_Q l)"))
    if thrust_min is not None:
        take("alpha_min", (float(thrust_min) / (mq * l), "derived: thrust_min/(m_Q l)"))
    else:
        take("alpha_min", (ref["f_min"] / (mq * l), f"derived: min nominal thrust of {refname}/(m_Q l)"))
    if not val["alpha_min"] > 0:
        raise ConfigError(f"`alpha_min` must be > 0 1/s^2 (a lower bound on f/(m_Q l)), got {val['alpha_min']!r}.")
    if val["alpha_min"] > val["alpha"]:
        raise ConfigError(
            f"`alpha_min` must be <= `alpha`, got alpha_min={val['alpha_min']!r} > alpha={val['alpha']!r}."
        )
    take("C", (ref["C"], f"derived: (39) maximised over {refname}"))
    if "e_L" in reg and "e_Q" in reg:
        take("beta", (reg["e_L"] + reg["e_Q"], "derived: region e_L + e_Q (reading of the chain after (57), P3-6)"))
    else:
        take("beta", (0.0, "derived: local limit |e_L + e_Q| -> 0 (no region; P3-6 chain unusable)"))
    alpha, amin, beta = val["alpha"], val["alpha_min"], val["beta"]

    kpQ, kdQ = (float(np.asarray(k)) for k in gains.quad_attitude)
    kpL, kdL = (float(np.asarray(k)) for k in gains.load_attitude)
    kpx, kdx = (float(np.asarray(k)) for k in gains.load_position)

    how = "derived: first-order (local) bound from pddot = phiddot p_perp - phidot^2 p and (47) (P3-7)"
    take("d1", (mq * l * (alpha * kpL + ref["phidot_max"] ** 2 + ref["phiddot_max"]), how))
    take("d2", (mq * l * (alpha * kdL + 2 * ref["phidot_max"]), how))
    take("d3", (mq * l * alpha, how + "; absent from the printed (40)"))

    # c_Q: maximise lambda_min(W_Q), concave in c_Q.
    if "c_Q" not in gv:
        if _pos(kpQ, kdQ):
            c = _maximize_concave(lambda c: _lam_min(W_Q(kpQ, kdQ, c)), 0.0, min(math.sqrt(kpQ), kdQ))
            take("c_Q", (c, "searched: maximises lambda_min(W_Q) on 0 < c_Q < min(sqrt(k_p^Q), k_d^Q)"))
        else:
            take("c_Q", (math.nan, "searched: no admissible value (k_p^Q or k_d^Q <= 0)"))
    else:
        take("c_Q", None)
    lam_q = _lam_min(W_Q(kpQ, kdQ, val["c_Q"]))

    if "c1" not in gv:
        if _pos(kpL, kdL, alpha, amin):
            def lam_l(c: float) -> float:
                return min(_lam_min(W_L_kappa(amin, alpha, kpL, kdL, c)), _lam_min(W_L_kappa(alpha, alpha, kpL, kdL, c)))

            def j34(c: float) -> float:
                return 4 * lam_l(c) * lam_q - alpha**2 * (1 + c * c)

            hi = min(math.sqrt(alpha * kpL), amin * kdL)
            c = _maximize_concave(j34, 0.0, hi) if (math.isfinite(lam_q) and lam_q > 0) else math.nan
            if math.isfinite(c) and j34(c) > 0 and lam_l(c) > 0:
                how = "searched: maximises 4 lambda_L lambda_min(W_Q) - |W_LQ|^2 (concave in c1)"
            else:
                # The corrected (34) cannot hold at this V_Q scale; by P2-7 only W(kappa) > 0 matters.
                c = _maximize_concave(lam_l, 0.0, hi)
                how = "searched: maximises lambda_L (concave in c1)"
            take("c1", (c, how + ", lambda_L = min over kappa in {alpha_min, alpha} of lambda_min(W(kappa))"))
        else:
            take("c1", (math.nan, "searched: no admissible value (k_p^L or k_d^L <= 0)"))
    else:
        take("c1", None)

    if "c2" not in gv:
        if _pos(kpx, kdx):
            hi = math.sqrt(kpx / m)
            if beta < 1:
                hi = min(hi, kdx * (1 - beta) / m)
            c = _maximize_concave(lambda c: _lam_min(W_x_corrected(kpx, kdx, c, beta, m)), 0.0, hi)
            take("c2", (c, "searched: maximises lambda_min of the corrected W_x (P3-1, P3-3)"))
        else:
            take("c2", (math.nan, "searched: no admissible value (k_p^x or k_d^x <= 0)"))
    else:
        take("c2", None)
    return ProofConstants(**{k: val[k] for k in GIVEN_KEYS}, sources=src)


# --------------------------------------------------------------------------- checks

def _fail_guard(cid: str, needs: Mapping[str, float], *, threshold: float, unit: str, detail: str,
                required: bool) -> CheckResult | None:
    bad = [f"{k} = {v!r}" for k, v in needs.items() if not (math.isfinite(v) and v > 0)]
    if not bad:
        return None
    return CheckResult(id=cid, status="fail", value=math.nan, threshold=threshold, margin=-math.inf, unit=unit,
                       detail=f"{detail} Fails: {', '.join(bad)} must be finite and > 0.", required=required)


def _less(cid: str, value: float, threshold: float, *, unit: str, detail: str, required: bool,
          needs: Mapping[str, float] | None = None) -> CheckResult:
    """Check value < threshold; margin relative (threshold - value)/|threshold|."""
    g = _fail_guard(cid, needs or {}, threshold=threshold, unit=unit, detail=detail, required=required)
    if g is not None:
        return g
    if not (math.isfinite(value) and not math.isnan(threshold)):
        return CheckResult(id=cid, status="fail", value=value, threshold=threshold, margin=-math.inf, unit=unit,
                           detail=detail + " Not computable.", required=required)
    if math.isinf(threshold):
        margin = math.inf if threshold > 0 else -math.inf
    else:
        margin = (threshold - value) / abs(threshold) if threshold != 0 else (threshold - value)
    status = "pass" if margin > 0 else "fail"
    return CheckResult(id=cid, status=status, value=value, threshold=threshold, margin=margin, unit=unit,
                       detail=detail + " Margin: relative (threshold - value)/|threshold|.", required=required)


def _pd(cid: str, W, *, detail: str, required: bool, needs: Mapping[str, float] | None = None,
        unit: str = "") -> CheckResult:
    """Check W > 0 (PD); value lambda_min, margin relative lambda_min/|W|_2."""
    g = _fail_guard(cid, needs or {}, threshold=0.0, unit=unit, detail=detail, required=required)
    if g is not None:
        return g
    mats = W if isinstance(W, list) else [W]
    lams = [_lam_min(w) for w in mats]
    norms = [_norm2(w) for w in mats]
    if not all(math.isfinite(v) for v in lams + norms):
        return CheckResult(id=cid, status="fail", value=math.nan, threshold=0.0, margin=-math.inf, unit=unit,
                           detail=detail + " Not computable.", required=required)
    i = int(np.argmin([lam / nrm if nrm > 0 else -math.inf for lam, nrm in zip(lams, norms)]))
    margin = lams[i] / norms[i] if norms[i] > 0 else -math.inf
    status = "pass" if margin > 0 else "fail"
    return CheckResult(id=cid, status=status, value=lams[i], threshold=0.0, margin=margin, unit=unit,
                       detail=detail + " Value: lambda_min; margin: relative lambda_min/|W|_2.", required=required)


def check_conditions(
    vehicle: Vehicle,
    gains: Gains,
    constants: ProofConstants | None = None,
    *,
    thrust_max: float | None = None,
    thrust_min: float | None = None,
    reference_flag: Any = None,
    region: Mapping | None = None,
    given: Mapping | None = None,
) -> list[CheckResult]:
    """Evaluate the printed gain conditions of Props. 1-3 beside their corrected forms.

    Parameters
    ----------
    vehicle, gains
        The plant and the cascade gains.
    constants : ProofConstants, optional
        From :func:`derive_constants`; derived from the keyword arguments when None.
    thrust_max, thrust_min, reference_flag, region, given
        As in :func:`derive_constants`; ``region`` and ``reference_flag`` also feed (30) and (39).

    Returns
    -------
    list of CheckResult
        Printed (``required=False``): ``prop1.gains_positive``, ``prop2.eq30``, ``prop2.eq33``,
        ``prop2.W_L_pd``, ``prop2.M_l_pd``, ``prop2.M_L_pd``, ``prop2.eq34``, ``prop3.eq39``,
        ``prop3.eq40``, ``prop3.beta_chain``, ``prop3.eq43``, ``prop3.W_x_pd``, ``prop3.M_x_pd``,
        ``prop3.proof``. Corrected: ``prop1.W_Q_pd``, ``prop1.M_Q_pd``, ``prop2.eq33.exact``,
        ``prop2.W_L_pd.corrected``, ``prop2.V_L_pd.corrected``, ``prop2.eq34.corrected``,
        ``prop3.W_x_pd.corrected``, ``prop3.eq43.corrected``, ``prop3.V_x_pd.corrected``.
    """
    if constants is None:
        constants = derive_constants(vehicle, gains, thrust_max=thrust_max, thrust_min=thrust_min,
                                     reference_flag=reference_flag, region=region, given=given)
    mq, ml, l, g = _scalar_vehicle(vehicle)
    m = mq + ml
    reg = _check_mapping("region", _region_mapping(region), REGION_KEYS)
    ref = reference_stats(vehicle, reference_flag)
    k = constants
    a, amin, beta, c1, c2, cq = k.alpha, k.alpha_min, k.beta, k.c1, k.c2, k.c_Q
    kpQ, kdQ = (float(np.asarray(v)) for v in gains.quad_attitude)
    kpL, kdL = (float(np.asarray(v)) for v in gains.load_attitude)
    kpx, kdx = (float(np.asarray(v)) for v in gains.load_position)
    out: list[CheckResult] = []
    nQ = {"k_p^Q": kpQ, "k_d^Q": kdQ}
    nL = {"k_p^L": kpL, "k_d^L": kdL, "alpha": a, "c_1": c1}
    nx = {"k_p^x": kpx, "k_d^x": kdx, "c_2": c2}

    # ---------------- Prop. 1
    out.append(_greater("prop1.gains_positive", min(kpQ, kdQ), 0.0, unit="", required=False,
                        detail="Prop. 1 as printed: (26) is exponentially stable for k_p^Q, k_d^Q > 0 "
                               "(value: min(k_p^Q, k_d^Q)); correct as printed."))
    out.append(_pd("prop1.W_Q_pd", W_Q(kpQ, kdQ, cq), needs={**nQ, "c_Q": cq}, required=True,
                   detail=f"W_Q of the fixed V_Q (c_Q = {cq:.6g}, {k.sources.get('c_Q', '')}) is PD, "
                          "so Vdot_Q = -z_Q^T W_Q z_Q < 0 exactly along (26)."))
    out.append(_pd("prop1.M_Q_pd", M_Q(kpQ, cq), needs={**nQ, "c_Q": cq}, required=True,
                   detail="V_Q = z_Q^T M_Q z_Q is positive definite (c_Q^2 < k_p^Q) (27), typo M7 corrected."))

    # ---------------- Prop. 2, printed
    if reg.get("e_L") is not None and reg.get("edot_L") is not None:
        v30 = abs(kpL) * reg["e_L"] + abs(kdL) * reg["edot_L"] + ref["ff_max"]
        out.append(_less("prop2.eq30", v30, 1.0, unit="", required=False, needs={"k_p^L": kpL, "k_d^L": kdL},
                         detail="(30): |-k_p^L e_L - k_d^L edot_L + phiddot_L^d m_Q l/f| < 1 over the region "
                                "(worst case k_p^L e_L,max + k_d^L edot_L,max + max feedforward); the paper assumes "
                                "it only at t = 0, invariance is not shown (P2-8)."))
    else:
        out.append(CheckResult(id="prop2.eq30", status="info", value=ref["ff_max"], threshold=1.0,
                               margin=1.0 - ref["ff_max"], unit="", required=False,
                               detail="(30): no region given; the feedforward alone is max|phiddot_L^d m_Q l/f| = "
                                      f"{ref['ff_max']:.4g}, so (30) holds where |k_p^L e_L + k_d^L edot_L| < "
                                      f"{1 - ref['ff_max']:.4g}. Margin: absolute."))
    b33 = min(math.sqrt(a * kpL), kpL * kdL / (kpL + kdL / 2)) if _pos(kpL, kdL, a) else math.nan
    out.append(_less("prop2.eq33", c1, b33, unit="1/s", needs=nL, required=False,
                     detail="(33) as printed: c1 < min{sqrt(alpha k_p^L), k_p^L k_d^L/(k_p^L + k_d^L/2)}; neither "
                            "necessary nor sufficient for W_L > 0 (P2-5)."))
    out.append(_pd("prop2.W_L_pd", W_L_printed(a, kpL, kdL, c1), needs=nL, required=False,
                   detail="W_L (31) is PD; (31) is W(kappa) at kappa = alpha only (P2-1)."))
    out.append(_pd("prop2.M_l_pd", M_l_printed(a, kpL, c1), needs=nL, required=False,
                   detail="M_l (51) is PD; the lower bound z^T M_l z <= V_L is false for signed z (P2-6)."))
    out.append(_pd("prop2.M_L_pd", M_L_printed(a, kpL, c1), needs=nL, required=False,
                   detail="M_L (51) is PD (same spectrum as M_l)."))
    lam_wl = _lam_min(W_L_printed(a, kpL, kdL, c1))
    lam_wq = _lam_min(W_Q(kpQ, kdQ, cq))
    nq_p = _norm2(W_LQ_printed(a, c1))
    thr34 = nq_p**2 / (4 * lam_wq) if (math.isfinite(lam_wq) and lam_wq > 0) else math.inf
    out.append(_greater("prop2.eq34", lam_wl, thr34, needs={**nL, **nQ, "c_Q": cq}, required=False,
                        detail="(34) as printed: lambda_m(W_L) > |W_LQ|^2/(4 lambda_m(W_Q)) with W_LQ (32) = "
                               "alpha^2 [[c1, 1], [0, 0]] (spurious alpha, P2-3/P2-4) and V_Q fixed by c_Q (P2-7)."))

    # ---------------- Prop. 2, corrected
    b33x = a * kpL * kdL / (kpL + a * kdL**2 / 4) if _pos(kpL, kdL, a) else math.nan
    out.append(_less("prop2.eq33.exact", c1, b33x, unit="1/s", needs=nL, required=True,
                     detail="Exact PD condition of W_L (31) = W(alpha): c1 < alpha k_p^L k_d^L/(k_p^L + alpha k_d^L^2/4) "
                            "(P2-5; it implies c1 < sqrt(alpha k_p^L) by AM-GM). Necessary, not sufficient: see "
                            "prop2.W_L_pd.corrected (P2-2)."))
    Wk = [W_L_kappa(amin, a, kpL, kdL, c1), W_L_kappa(a, a, kpL, kdL, c1)]
    out.append(_pd("prop2.W_L_pd.corrected", Wk, needs={**nL, "alpha_min": amin}, required=True,
                   detail=f"W(kappa) of P2-1 is PD at kappa = alpha_min = {amin:.6g} and alpha = {a:.6g}; W is affine "
                          "in kappa, so this covers every f/(m_Q l) in [alpha_min, alpha]. The printed W_L checks only "
                          "kappa = alpha, which is not an upper bound of Vdot_L (P2-2)."))
    out.append(_pd("prop2.V_L_pd.corrected", M_L_printed(a, kpL, c1), needs=nL, required=True,
                   detail="V_L = z_L^T M_L z_L exactly (P2-6), PD iff c1^2 < alpha k_p^L."))
    lam_l = min(_lam_min(w) for w in Wk) if _pos(kpL, kdL, a, c1, amin) else math.nan
    nq_c = _norm2(W_LQ_corrected(a, c1))
    val34 = 4 * lam_l * lam_wq if (math.isfinite(lam_l) and math.isfinite(lam_wq) and lam_l > 0 and lam_wq > 0) else math.nan
    s_star = nq_c**2 / val34 if (math.isfinite(val34) and val34 > 0) else math.inf
    r34 = _greater("prop2.eq34.corrected", val34, nq_c**2 if math.isfinite(nq_c) else math.nan,
                   needs={**nL, **nQ, "c_Q": cq, "alpha_min": amin}, required=False,
                   detail="4 lambda_L lambda_m(W_Q) > |W_LQ|^2 with lambda_L = min over kappa in {alpha_min, alpha} "
                          "of lambda_m(W(kappa)) and W_LQ = alpha [[c1, 0], [1, 0]] (P2-3, P2-4), the negativity test "
                          "of (54). Not required: scaling V_Q by s > "
                          f"{s_star:.4g} makes it hold whenever W(kappa) > 0 and W_Q > 0 (P2-7).")
    out.append(r34)

    # ---------------- Prop. 3, printed
    if k.sources.get("C") == "given":
        v39 = ref["C"]
        margin = (k.C - v39) / k.C if k.C > 0 else -math.inf
        out.append(CheckResult(id="prop3.eq39", status="pass" if margin >= 0 else "fail", value=v39, threshold=k.C,
                               margin=margin, unit="N", required=False,
                               detail="(39): the given C bounds |m_L(xddot_L^d + g e3) + m_Q(xddot_Q^d + g e3)| over the "
                                      "reference (non-strict: margin >= 0 passes; margin relative (C - value)/C)."))
    else:
        out.append(CheckResult(id="prop3.eq39", status="info", value=ref["C"], threshold=k.C, margin=0.0, unit="N",
                               required=False, detail=f"(39): C = {k.C:.6g} N {k.sources.get('C', '')} "
                                                      "(= max nominal thrust)."))
    out.append(CheckResult(id="prop3.eq40", status="info", value=k.d3, threshold=math.nan, margin=math.nan,
                           unit="N/rad", required=False,
                           detail="(40) is false as printed: at e_L = edot_L = 0 and e_Q != 0, m_Q l|pddot - pddot^d| = "
                                  "m_Q l|X| > 0 (P3-7). Value: the missing coefficient d3 of |e_Q| "
                                  f"({k.sources.get('d3', '')}); d1 = {k.d1:.4g}, d2 = {k.d2:.4g} ({k.sources.get('d1', '')})."))
    out.append(CheckResult(id="prop3.beta_chain", status="info", value=beta, threshold=1.0, margin=math.nan, unit="",
                           required=False,
                           detail="The chain 0 < 1/|p_d.Re3| <= |e_L + e_Q| <= beta <= 1 forces beta = 1 since "
                                  f"|p_d.Re3| <= 1 (P3-6); beta = {beta:.4g} is used ({k.sources.get('beta', '')})."))
    b43 = min(math.sqrt(kpx), kpx * kdx * (1 + beta) ** 2 / (kpx + kdx / 4)) if _pos(kpx, kdx) else math.nan
    out.append(_less("prop3.eq43", c2, b43, unit="1/s", needs=nx, required=False,
                     detail="(43) as printed: c2 < min{sqrt(k_p^x), k_p^x k_d^x (1+beta)^2/(k_p^x + k_d^x/4)}; it is "
                            "not the PD condition of (41): no lower bound for beta > 0, k_d^x/4 for k_d^x^2/4 (P3-4)."))
    out.append(_pd("prop3.W_x_pd", W_x_printed(kpx, kdx, c2, beta), needs=nx, required=False,
                   detail="W_x (41) as printed is PD; its diagonal carries (1+beta) instead of (1-beta) (P3-3) and "
                          "the total mass is missing (P3-1)."))
    out.append(_pd("prop3.M_x_pd", M_l_printed(1.0, kpx, c2), needs=nx, required=False,
                   detail="M_x 'similar to (51)' for the printed (58): [[k_p^x, -c2], [-c2, 1]]/2 is PD (c2^2 < k_p^x)."))
    out.append(CheckResult(id="prop3.proof", status="info", value=math.nan, threshold=math.nan, margin=math.nan,
                           unit="", required=False,
                           detail="The proof of Prop. 3 is incomplete: the bound (57) on Y is false (P3-5), (40) lacks "
                                  "d3 (P3-7) and no condition makes W - W1 - W_LQ > 0 (P3-8); the W_x checks are "
                                  "necessary for the argument, not sufficient."))

    # ---------------- Prop. 3, corrected
    Wxc = W_x_corrected(kpx, kdx, c2, beta, m)
    out.append(_pd("prop3.W_x_pd.corrected", Wxc, needs=nx, required=True,
                   detail=f"Corrected W_x = [[c2 k_p^x (1-beta), -(c2 k_d^x (1+beta) + beta k_p^x)/2], "
                          f"[., k_d^x (1-beta) - c2 m]] with m = {m:.4g} kg: (1-beta) on the diagonal (P3-3), the mass "
                          "of the error dynamics in V_x (P3-1), the sign of the cross term (P3-2)."))
    lo43, hi43 = _c2_interval(kpx, kdx, beta, m) if _pos(kpx, kdx) else (math.nan, math.nan)
    if math.isfinite(lo43) and math.isfinite(hi43) and math.isfinite(c2):
        mar = min(c2 - lo43, hi43 - c2) / hi43
        st = "pass" if mar > 0 else "fail"
        out.append(CheckResult(id="prop3.eq43.corrected", status=st, value=c2, threshold=hi43, margin=mar,
                               unit="1/s", required=True, headroom=min(c2 - lo43, hi43 - c2),
                               detail=f"Exact PD interval of the corrected W_x: {lo43:.6g} < c2 < {hi43:.6g} (a lower bound "
                                      "is needed for beta > 0, P3-4). Margin: relative min(c2 - lo, hi - c2)/hi."))
    else:
        g0 = _fail_guard("prop3.eq43.corrected", nx, threshold=math.nan, unit="1/s", required=True,
                         detail="Exact PD interval of the corrected W_x (P3-4).")
        out.append(g0 or CheckResult(id="prop3.eq43.corrected", status="fail", value=c2, threshold=math.nan,
                                     margin=-math.inf, unit="1/s", required=True,
                                     detail="The corrected W_x is PD for no c2 > 0 at this beta (P3-3, P3-4)."))
    out.append(_pd("prop3.V_x_pd.corrected", M_x_corrected(kpx, c2, m), needs=nx, required=True,
                   detail="V_x = z_x^T M_x z_x with the mass (P3-1) is PD iff c2^2 m < k_p^x."))
    return out


def _greater(cid: str, value: float, threshold: float, *, detail: str, required: bool,
             needs: Mapping[str, float] | None = None, unit: str = "") -> CheckResult:
    """Check value > threshold; margin relative (value - threshold)/|threshold|."""
    g = _fail_guard(cid, needs or {}, threshold=threshold, unit=unit, detail=detail, required=required)
    if g is not None:
        return g
    if math.isnan(value) or math.isnan(threshold):
        return CheckResult(id=cid, status="fail", value=value, threshold=threshold, margin=-math.inf, unit=unit,
                           detail=detail + " Not computable (a matrix is not PD).", required=required)
    if math.isinf(threshold):
        margin = -math.inf if threshold > 0 else math.inf
    else:
        margin = (value - threshold) / abs(threshold) if threshold != 0 else value - threshold
    how = " Margin: relative (value - threshold)/|threshold|." if threshold != 0 else " Margin: absolute."
    return CheckResult(id=cid, status="pass" if margin > 0 else "fail", value=value, threshold=threshold,
                       margin=margin, unit=unit, required=required, detail=detail + how)


def _c2_interval(kp: float, kd: float, beta: float, m: float) -> tuple[float, float]:
    """(lo, hi) with the corrected W_x PD iff lo < c2 < hi; (nan, nan) if empty.

    det W_x = A c2^2 + B c2 + C0 with A = -(kp (1-beta) m + kd^2 (1+beta)^2/4),
    B = kp kd (1-beta)^2 - beta kp kd (1+beta)/2, C0 = -beta^2 kp^2/4 (sympy-checked in the
    tests); W_11 > 0 needs beta < 1.
    """
    if not beta < 1:
        return math.nan, math.nan
    A = -(kp * (1 - beta) * m + kd**2 * (1 + beta) ** 2 / 4)
    B = kp * kd * (1 - beta) ** 2 - beta * kp * kd * (1 + beta) / 2
    C0 = -(beta**2) * kp**2 / 4
    disc = B * B - 4 * A * C0
    if disc <= 0:
        return math.nan, math.nan
    r = math.sqrt(disc)
    # Stable roots of A c^2 + B c + C0 (A < 0).
    q = -(B + math.copysign(r, B)) / 2
    roots = sorted([q / A, C0 / q if q != 0 else 0.0])
    lo, hi = max(roots[0], 0.0), roots[1]
    return (lo, hi) if hi > lo else (math.nan, math.nan)
