"""Linear analysis of each cascade tier (python-control).

Loops, linearised about an operating point of the reference (hover, or the points of the
reference where kappa = f/(m_Q l) is smallest and largest), all broken at the tier's own
command (small-angle linearisation of the controller of :mod:`slung_ctrl.control`):

* tier 1, quadrotor attitude (25): plant 1/s^2 (J_Q phiddot_Q = M, M = J_Q u), PD k_p^Q + k_d^Q s:
  ``L1 = (k_d^Q s + k_p^Q) / s^2`` at the plant input; the rate term acts on phidot_Q (the commanded
  rate is the nominal one, zero at hover), so the command response is
  ``T1 = k_p^Q / (s^2 + k_d^Q s + k_p^Q)`` (phi_Q^c -> phi_Q), not L1 / (1 + L1).
* tier 2, load attitude (29) with tier 1 closed: phiddot_L = kappa (phi_Q - phi_L) and
  phi_Q = T1 (phi_L + v) give phi_L = G2 v with ``G2 = kappa k_p^Q / (s^2 D1 + kappa (D1 - k_p^Q))``
  (D1 = s^2 + k_d^Q s + k_p^Q); the loop through v = -(k_p^L + k_d^L s) phi_L is
  ``L2 = (k_p^L + k_d^L s) G2`` and the command response ``T2 = k_p^L G2 / (1 + L2)`` (phi_L^d -> phi_L;
  the rate term acts on phidot_L).
* tier 3, load position (35)-(37) with tiers 1-2 closed: across the cable, xddot_L = -(T/m_L)
  delta phi_L and phi_L^d = (k_p^x e + k_d^x edot) / T, so ``L3 = (k_p^x + k_d^x s) T2 / (m_L s^2)``
  (the printed law puts all feedback in A, so the loop mass is m_L: erratum P3-5); along the cable
  the thrust acts on the whole system: ``L3z = (k_p^x + k_d^x s) / ((m_Q + m_L) s^2)``.

Gain margins are computed exactly from the root locus of D + k N (the loop gains k at which a
closed-loop pole crosses the imaginary axis), so a conditionally stable loop reports its lower
margin (GM < 1) and a loop with no phase crossover reports inf; an unstable closed loop reports
``stable=False`` and its margins as NaN, never as numbers that look safe.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..params import Gains, Vehicle

__all__ = ["LoopAnalysis", "TierLoop", "tier_loops", "abs_sq_coeffs", "closed_loop_jacobian", "analyse_loop", "gain_margin_interval",
           "hover_state_matrix", "numeric_jacobian", "LinearReport", "analyse"]

_STABLE_TOL = 1e-9  # closed-loop poles with Re >= -tol count as not asymptotically stable


@dataclass(frozen=True, slots=True)
class LoopAnalysis:
    """Margins and closed-loop figures of one SISO loop.

    gm_up / gm_down: factors by which the loop gain may be raised / lowered before instability
    (inf / 0 when never); gm_db: the smaller of the two in dB (20 log10 of gm_up or of 1/gm_down).
    pm_deg: phase margin at the gain crossover wgc [rad/s]; delay_margin [s] = pm / wgc.
    bandwidth: -3 dB frequency of the command response [rad/s]; poles and damping of the closed loop.

    Attributes
    ----------
    stable : bool
        The closed loop is stable at gain 1.
    gm_up, gm_down : float
        Factors by which the loop gain may be raised / lowered before instability (inf / 0 when
        never).
    gm_db : float
        The smaller of the two in dB.
    pm_deg : float
        Phase margin [deg].
    wgc, wpc : float
        Gain-crossover and phase-crossover frequencies [rad/s].
    delay_margin : float
        pm / wgc [s].
    bandwidth : float
        -3 dB frequency of the command response [rad/s].
    poles : (n,) complex array
        Closed-loop poles, sorted.
    damping : (n,) array
        Their damping ratios.
    """

    stable: bool
    gm_up: float
    gm_down: float
    gm_db: float
    pm_deg: float
    wgc: float
    wpc: float
    delay_margin: float
    bandwidth: float
    poles: np.ndarray
    damping: np.ndarray

    def to_dict(self) -> dict:
        """The analysis as JSON-ready values (NaN -> None, inf -> ``"inf"``).

        Returns
        -------
        dict
            One key per field; poles as ``[re, im]`` pairs.
        """
        f = lambda v: None if v is None or np.isnan(v) else (str(v) if np.isinf(v) else float(v))  # noqa: E731
        return {"stable": bool(self.stable), "gm_up": f(self.gm_up), "gm_down": f(self.gm_down),
                "gm_db": f(self.gm_db), "pm_deg": f(self.pm_deg), "wgc": f(self.wgc), "wpc": f(self.wpc),
                "delay_margin": f(self.delay_margin), "bandwidth": f(self.bandwidth),
                "poles": [[float(p.real), float(p.imag)] for p in self.poles],
                "damping": [float(z) for z in self.damping]}


@dataclass(frozen=True, slots=True)
class TierLoop:
    """A tier's loop transfer function L (broken at its command) and command response T.

    Held as numerator/denominator coefficient arrays (highest power first); ``L`` and ``T`` give
    python-control TransferFunction objects, built on first use (importing python-control costs
    about 1 s, which ``--quick`` avoids).

    Attributes
    ----------
    name : str
        ``quad_attitude``, ``load_attitude``, ``load_position`` or ``load_position_vertical``.
    L_num, L_den : 1-D arrays
        Loop transfer function L(s).
    T_num, T_den : 1-D arrays
        Command response T(s).
    analysis : LoopAnalysis
        Margins and closed-loop figures.
    """

    name: str
    L_num: np.ndarray
    L_den: np.ndarray
    T_num: np.ndarray
    T_den: np.ndarray
    analysis: LoopAnalysis

    @property
    def L(self):
        """L(s) as a python-control TransferFunction.
        """
        return _tf(self.L_num, self.L_den)

    @property
    def T(self):
        """T(s) as a python-control TransferFunction.
        """
        return _tf(self.T_num, self.T_den)


def _tf(num, den):
    import control as ct

    return ct.tf(np.atleast_1d(np.asarray(num, float)), np.atleast_1d(np.asarray(den, float)))


def _at_jw(p: np.ndarray) -> np.ndarray:
    """Coefficients, in w, of the complex polynomial p(jw)."""
    deg = len(p) - 1
    return np.array([c * (1j) ** (deg - i) for i, c in enumerate(p)])


def abs_sq_coeffs(p: np.ndarray) -> np.ndarray:
    """Coefficients, in w, of |p(jw)|^2 (real for real w).

    Parameters
    ----------
    p : 1-D array
        Polynomial coefficients in s, highest power first.

    Returns
    -------
    1-D array
        Real coefficients of |p(jw)|^2 in w, highest power first.
    """
    q = _at_jw(np.asarray(p, float))
    return np.real(np.polymul(q, np.conj(q)))


def _positive_real_roots(c: np.ndarray) -> np.ndarray:
    c = np.trim_zeros(np.asarray(c, float), "f")
    if c.size < 2:
        return np.array([])
    r = np.roots(c)
    r = r[(np.abs(r.imag) <= 1e-9 * np.maximum(1.0, np.abs(r))) & (r.real > 1e-9)].real
    return np.unique(r)


def phase_margin(num: np.ndarray, den: np.ndarray) -> tuple[float, float]:
    """Smallest phase margin [deg] over the gain crossovers |L(jw)| = 1, and its frequency.

    (inf, nan) when |L| never crosses 1. Crossovers are the positive real roots of
    |N(jw)|^2 - |D(jw)|^2, refined by one Newton-free re-evaluation of the phase.

    Parameters
    ----------
    num, den : 1-D arrays
        L(s) = num / den, highest power first.

    Returns
    -------
    pm_deg : float
        The phase margin [deg] (inf when no crossover).
    wgc : float
        Its crossover frequency [rad/s] (NaN when none).
    """
    c = np.polysub(abs_sq_coeffs(num), abs_sq_coeffs(den))
    ws = _positive_real_roots(c)
    if ws.size == 0:
        return np.inf, np.nan
    L = np.polyval(num, 1j * ws) / np.polyval(den, 1j * ws)
    pm = (np.degrees(np.angle(L)) + 180.0 + 180.0) % 360.0 - 180.0
    i = int(np.argmin(pm))
    return float(pm[i]), float(ws[i])


def bandwidth(num: np.ndarray, den: np.ndarray) -> float:
    """First frequency where |T(jw)| falls 3 dB below |T(0)| [rad/s].

    python-control's definition: exactly -3 dB (a factor 10^(-3/20) = 0.7079, not 1/sqrt(2)).

    Parameters
    ----------
    num, den : 1-D arrays
        T(s) = num / den, highest power first.

    Returns
    -------
    float
        The bandwidth [rad/s] (inf when |T| never falls 3 dB).
    """
    t0 = abs(np.polyval(num, 0.0) / np.polyval(den, 0.0))
    level = t0 * 10.0 ** (-3.0 / 20.0)
    c = np.polysub(abs_sq_coeffs(num), level * level * abs_sq_coeffs(den))  # |N|^2 - level^2 |D|^2
    for w in _positive_real_roots(c):
        # a downward crossing: |T| just above w is below the level
        if abs(np.polyval(num, 1j * w * (1 + 1e-7)) / np.polyval(den, 1j * w * (1 + 1e-7))) < level:
            return float(w)
    return np.inf


def gain_margin_interval(num: np.ndarray, den: np.ndarray) -> tuple[bool, float, float, float]:
    """Exact gain margins of the loop N/D from the root locus of D + k N.

    Returns ``(stable_at_1, k_low, k_high, w_crossing)``: the closed loop D + k N is stable for
    k in (k_low, k_high) containing 1; k_low = 0 and k_high = inf when no boundary exists;
    w_crossing is the imaginary-axis crossing frequency at the binding boundary.

    Parameters
    ----------
    num, den : 1-D arrays
        L(s) = num / den, highest power first.

    Returns
    -------
    stable_at_1 : bool
        D + N is stable.
    k_low, k_high : float
        The stability interval of the loop gain k.
    w_crossing : float
        Crossing frequency [rad/s] at the binding boundary.
    """
    num = np.trim_zeros(np.asarray(num, float), "f")
    den = np.trim_zeros(np.asarray(den, float), "f")
    n = max(len(num), len(den))
    N = np.concatenate([np.zeros(n - len(num)), num])
    D = np.concatenate([np.zeros(n - len(den)), den])

    def stable(k: float) -> bool:
        r = np.roots(D + k * N)
        return bool(np.all(r.real < -_STABLE_TOL))

    # D(jw) + k N(jw) = 0 with k real: Im(D(jw) conj(N(jw))) = 0. Build that polynomial in w.
    Dj, Nj = _at_jw(D), _at_jw(N)
    # for real w, conj(N(jw)) is the polynomial with conjugated coefficients
    prod = np.polymul(Dj, np.conj(Nj))
    ws = np.roots(np.imag(prod)) if np.any(np.abs(np.imag(prod)) > 0) else np.array([])
    ws = np.unique(np.concatenate([[0.0], ws[np.abs(ws.imag) < 1e-9].real]))
    ws = ws[ws >= 0.0]
    ks, kw = [], []
    for w in ws:
        nv = np.polyval(N, 1j * w)
        if abs(nv) < 1e-300:
            continue
        k = -np.polyval(D, 1j * w) / nv
        if abs(k.imag) <= 1e-7 * max(1.0, abs(k.real)) and k.real > 0:
            ks.append(k.real)
            kw.append(w)
    st1 = stable(1.0)
    if not st1:
        return False, np.nan, np.nan, np.nan
    lo, hi, w_lo, w_hi = 0.0, np.inf, np.nan, np.nan
    for k, w in zip(ks, kw):
        if k < 1.0 and k > lo:
            lo, w_lo = k, w
        if k > 1.0 and k < hi:
            hi, w_hi = k, w
    # a boundary is real only if stability changes across it
    if lo > 0.0 and stable(0.5 * lo):
        lo = 0.0
    if np.isfinite(hi) and stable(hi * 1.5) and stable(hi * 0.999):
        hi = np.inf
    w = w_hi if np.isfinite(hi) else w_lo
    return True, lo, hi, w


def analyse_loop(L_num, L_den, T_num, T_den, *, backend: str = "control") -> LoopAnalysis:
    """Margins of the loop L = L_num / L_den and closed-loop figures of the command response T.

    ``backend="control"`` takes the phase margin and bandwidth from python-control
    (``stability_margins``, ``bandwidth``); ``"numpy"`` from the polynomial roots above (the
    two agree to 1e-9, ``tests/verify/test_verify.py``). Gain margins are always the exact root-locus
    interval of :func:`gain_margin_interval` (python-control's GM is the factor to the first
    phase crossover, which misses the lower margin of a conditionally stable loop).

    Parameters
    ----------
    L_num, L_den : 1-D arrays
        Loop transfer function L(s), highest power first.
    T_num, T_den : 1-D arrays
        Command response T(s).
    backend : str
        ``"control"`` (default) or ``"numpy"``.

    Returns
    -------
    LoopAnalysis
        All NaN except ``stable = False``, poles and damping when the loop is unstable.
    """
    num, den = np.asarray(L_num, float), np.asarray(L_den, float)
    stable, lo, hi, wpc = gain_margin_interval(num, den)
    poles = np.sort_complex(np.roots(np.asarray(T_den, float)).astype(complex))
    mag = np.abs(poles)
    damping = np.where(mag > 0, -poles.real / np.where(mag > 0, mag, 1.0), 1.0)
    if not stable:
        return LoopAnalysis(False, np.nan, np.nan, np.nan, np.nan, np.nan, np.nan, np.nan, np.nan, poles, damping)
    gm_db = min(20 * np.log10(hi) if np.isfinite(hi) else np.inf, -20 * np.log10(lo) if lo > 0 else np.inf)
    if backend == "control":
        import control as ct

        _, pms, _, _, wgcs, _ = ct.stability_margins(_tf(num, den), returnall=True)
        pms, wgcs = np.atleast_1d(pms), np.atleast_1d(wgcs)
        keep = wgcs > 1e-9
        if np.any(keep):
            i = int(np.argmin(pms[keep]))
            pm, wgc = float(pms[keep][i]), float(wgcs[keep][i])
            pm = (pm + 180.0) % 360.0 - 180.0  # python-control may return +-360 wrapped values
        else:
            pm, wgc = np.inf, np.nan
        bw = float(ct.bandwidth(_tf(T_num, T_den)))
    elif backend == "numpy":
        pm, wgc = phase_margin(num, den)
        bw = bandwidth(np.asarray(T_num, float), np.asarray(T_den, float))
    else:
        raise ValueError(f"`backend` must be 'control' or 'numpy', got {backend!r}.")
    delay = np.deg2rad(pm) / wgc if np.isfinite(pm) and wgc > 0 else np.inf
    return LoopAnalysis(True, hi, lo, gm_db, pm, wgc, wpc, delay, bw, poles, damping)


def position_loop_mass(vehicle: Vehicle, split: str) -> float:
    """Mass the horizontal position loop acts on: m_L with the printed split of (37)-(38)
    (erratum P3-5), m_Q + m_L with the mass-weighted split.

    Parameters
    ----------
    vehicle : Vehicle
        Parameters (m_Q, m_L).
    split : {"paper", "mass_weighted"}
        Which split of the thrust between load and quadrotor position loops.

    Returns
    -------
    float or np.ndarray
        m_L [kg] for ``"paper"``, m_Q + m_L [kg] for ``"mass_weighted"``.

    Raises
    ------
    ValueError
        ``split`` is neither.
    """
    if split not in ("paper", "mass_weighted"):
        raise ValueError(f"`split` must be 'paper' or 'mass_weighted', got {split!r}.")
    return vehicle.load_mass if split == "paper" else vehicle.total_mass


def tier_loops(vehicle: Vehicle, gains: Gains, *, kappa: float | None = None, split: str,
               backend: str = "control", actuator: tuple | None = None, inertia_ratio: float = 1.0,
               loop_mass: float | None = None, vertical_mass: float | None = None) -> dict[str, TierLoop]:
    """The four loops of the cascade at an operating point with kappa = f/(m_Q l) [1/s^2].

    kappa defaults to hover, (m_Q + m_L) g / (m_Q l); ``split`` selects the tier-3 law.
    ``actuator`` = (H_num, H_den) is a transfer function H(s) between the controller's commands
    (f, M) and the plant (a sampled controller's hold and latency, :mod:`.sampled`); None is H = 1.
    The tiers' inner commands (phi_Q^c, phi_L^d) stay inside the controller, so H enters only
    where M and f reach the plant.

    A mismatched plant (:func:`slung_ctrl.verify.robust.mismatched_loops`) enters through
    ``kappa`` (the plant's f/(m_Q l)), ``inertia_ratio`` (J_Q of the controller over the plant's:
    M = J_Q u is applied to the plant's J_Q), ``loop_mass`` (A_z / (c g) of the horizontal loop at
    the equilibrium, c the feedback share of A; default the split's mass) and ``vertical_mass``
    (the plant's m_Q + m_L over its thrust gain; default m_Q + m_L).

    Parameters
    ----------
    vehicle : Vehicle
        The controller's model (m_Q, m_L [kg], l [m], J_Q, g).
    gains : Gains
        The cascade's gains.
    kappa : float, optional
        f / (m_Q l) [1/s^2] at the operating point (default hover).
    split : str
        ``"paper"`` or ``"mass_weighted"`` tier-3 law.
    backend : str
        ``"control"`` (default) or ``"numpy"``, as :func:`analyse_loop`.
    actuator : (H_num, H_den), optional
        H(s) between the commands and the plant (None: H = 1).
    inertia_ratio : float
        J_Q of the controller over the plant's (default 1).
    loop_mass : float, optional
        A_z / (c g) of the horizontal loop [kg] (default the split's mass).
    vertical_mass : float, optional
        The plant's m_Q + m_L over its thrust gain [kg] (default m_Q + m_L).

    Returns
    -------
    dict of str to TierLoop
        ``quad_attitude``, ``load_attitude``, ``load_position``, ``load_position_vertical``.
    """
    mq, ml, l = vehicle.quad_mass, vehicle.load_mass, vehicle.cable_length
    m = mq + ml if vertical_mass is None else float(vertical_mass)
    kap = vehicle.hover_thrust / (mq * l) if kappa is None else float(kappa)
    kpQ, kdQ = gains.quad_attitude
    kpL, kdL = gains.load_attitude
    kpx, kdx = gains.load_position
    hn, hd = (np.array([1.0]), np.array([1.0])) if actuator is None else (np.atleast_1d(np.asarray(a, float))
                                                                          for a in actuator)
    # tier 1: s^2 phi_Q = H (k_p^Q (phi_Q^c - phi_Q) - k_d^Q phidot_Q), so
    # T1 = k_p^Q H_n / D1 with D1 = s^2 H_d + H_n (k_d^Q s + k_p^Q) (H = 1: s^2 + k_d^Q s + k_p^Q)
    rJ = float(inertia_ratio)
    l1n, l1d = np.polymul([rJ * kdQ, rJ * kpQ], hn), np.polymul([1.0, 0.0, 0.0], hd)
    t1n = rJ * kpQ * hn
    D1 = np.polyadd(l1d, l1n)
    # tier 2: s^2 phi_L = kappa (T1 (phi_L + v) - phi_L), so G2 = kappa t1n / (D1 (s^2 + kappa) - kappa t1n)
    g2_num = kap * t1n
    g2_den = np.polysub(np.polymul(D1, [1.0, 0.0, kap]), kap * np.pad(t1n, (D1.size + 2 - t1n.size, 0)))
    # T2 = kpL G2 / (1 + L2) = kpL g2_num / (g2_den + (kdL s + kpL) g2_num)
    cl2_den = np.polyadd(g2_den, np.polymul([kdL, kpL], g2_num))
    t2n, t2d = kpL * g2_num, cl2_den
    mx = position_loop_mass(vehicle, split) if loop_mass is None else float(loop_mass)
    l3n = np.polymul([kdx, kpx], t2n)
    l3d = np.polymul([mx, 0.0, 0.0], t2d)
    l3zn, l3zd = np.polymul([kdx, kpx], hn), np.polymul([m, 0.0, 0.0], hd)
    loops = (
        ("quad_attitude", l1n, l1d, t1n, D1),
        ("load_attitude", np.polymul([kdL, kpL], g2_num), g2_den, t2n, t2d),
        ("load_position", l3n, l3d, l3n, np.polyadd(l3d, l3n)),
        ("load_position_vertical", l3zn, l3zd, l3zn, np.polyadd(l3zd, l3zn)),
    )
    out = {}
    for name, ln, ld, tn, td in loops:
        ln, ld, tn, td = (np.atleast_1d(np.asarray(v, float)) for v in (ln, ld, tn, td))
        out[name] = TierLoop(name, ln, ld, tn, td, analyse_loop(ln, ld, tn, td, backend=backend))
    return out


def hover_state_matrix(vehicle: Vehicle, gains: Gains, split: str) -> np.ndarray:
    """Analytic 8x8 closed-loop state matrix at hover (state order of models.planar).

    Small-angle linearisation of models.planar.rhs under the cascade at a hover reference
    (nominal derivatives zero): xddot_L = -g phi_L, zddot_L = -(k_p^x z_L + k_d^x zdot_L)/m,
    phiddot_L = kappa (phi_Q - phi_L), phiddot_Q = -k_p^Q (phi_Q - phi_L - v) - k_d^Q phidot_Q with
    v = -k_p^L (phi_L - phi_L^d) - k_d^L phidot_L and phi_L^d = (k_p^x x_L + k_d^x xdot_L)/(m_L g).
    Used as an independent check of the numeric Jacobian of the nonlinear closed loop.

    Parameters
    ----------
    vehicle : Vehicle
        The plant and controller model.
    gains : Gains
        The cascade's gains.
    split : str
        ``"paper"`` or ``"mass_weighted"`` tier-3 law.

    Returns
    -------
    (8, 8) array
        A with edot = A e.
    """
    mq, ml, l, g = vehicle.quad_mass, vehicle.load_mass, vehicle.cable_length, vehicle.gravity
    m = mq + ml
    kap = m * g / (mq * l)
    kpQ, kdQ = gains.quad_attitude
    kpL, kdL = gains.load_attitude
    kpx, kdx = gains.load_position
    A = np.zeros((8, 8))
    A[0:4, 4:8] = np.eye(4)
    A[4, 2] = -g
    A[5, 1], A[5, 5] = -kpx / m, -kdx / m
    A[6, 2], A[6, 3] = -kap, kap
    # v as a row over the state: -kpL (phi_L - (kpx x + kdx xdot)/(mL g)) - kdL phidot_L
    v = np.zeros(8)
    v[2] = -kpL
    mx = position_loop_mass(vehicle, split)
    v[0] = kpL * kpx / (mx * g)
    v[4] = kpL * kdx / (mx * g)
    v[6] = -kdL
    A[7] = kpQ * v
    A[7, 2] += kpQ
    A[7, 3] += -kpQ
    A[7, 7] += -kdQ
    return A


def closed_loop_jacobian(loop, t: float = 0.0) -> np.ndarray:
    """8x8 Jacobian of the nonlinear closed loop of the spec ``loop`` (a
    :class:`slung_ctrl.control.Cascade`) at its reference's state at time t [s], in error
    coordinates: :func:`numeric_jacobian` of :func:`slung_ctrl.models.planar.rhs` under
    :meth:`Cascade.control` (its split and actuator limits). The verification's eigenvalue
    check and the report's figures both use this one function.

    Parameters
    ----------
    loop : Cascade
        The closed-loop spec.
    t : float
        Time of the operating point [s] (default 0).

    Returns
    -------
    (8, 8) array
        d(edot)/de at e = 0.
    """
    from ..models import planar

    tt = np.array([float(t)])
    ff0 = loop.nominal(tt).take(0)
    x_ref = loop.reference.feedforward(tt, loop.vehicle).state[0]

    def closed(E):
        X = x_ref[None, :] + E
        u, _ = loop.control(X, ff0)
        return planar.rhs(X, u, loop.vehicle)

    return numeric_jacobian(closed, np.zeros(8))


def numeric_jacobian(f, x0: np.ndarray, step: float = 1e-4) -> np.ndarray:
    """Jacobian of f at x0 by central differences with one Richardson extrapolation (O(h^4)).

    ``f`` maps a batch (B, n) to (B, n); all 4n perturbed states go in one call.

    Parameters
    ----------
    f : callable
        Batched map (B, n) -> (B, n).
    x0 : (n,) array
        The point.
    step : float
        Difference step h (default 1e-4).

    Returns
    -------
    (n, n) array
        df/dx at x0.
    """
    x0 = np.asarray(x0, float)
    n = x0.size
    E = np.eye(n)
    pts = np.concatenate([x0 + step * E, x0 - step * E, x0 + 0.5 * step * E, x0 - 0.5 * step * E])
    y = np.asarray(f(pts))
    d1 = (y[:n] - y[n:2 * n]) / (2 * step)
    d2 = (y[2 * n:3 * n] - y[3 * n:]) / step
    return ((4.0 * d2 - d1) / 3.0).T


@dataclass(frozen=True, slots=True)
class LinearReport:
    """Tier analyses at each operating point plus the bandwidth ratios between tiers.

    Attributes
    ----------
    points : dict
        Label -> (kappa [1/s^2], {tier name: TierLoop}).
    separation : dict
        Label -> {"quad_attitude/load_attitude": r, "load_attitude/load_position": r}, bandwidth
        ratios.
    """

    points: dict = field(default_factory=dict)          # label -> (kappa, {tier: TierLoop})
    separation: dict = field(default_factory=dict)      # label -> {"attitude/load": r, "load/position": r}


def analyse(vehicle: Vehicle, gains: Gains, kappas: dict[str, float] | None = None, *,
            split: str, backend: str = "control", actuator: tuple | None = None) -> LinearReport:
    """Tier loops at hover (and at extra operating points ``kappas``: label -> kappa);
    ``actuator`` as in :func:`tier_loops` (every point, every tier).

    Parameters
    ----------
    vehicle : Vehicle
        The controller's model.
    gains : Gains
        The cascade's gains.
    kappas : dict of str to float, optional
        Extra operating points, label -> kappa [1/s^2].
    split : str
        ``"paper"`` or ``"mass_weighted"``.
    backend : str
        ``"control"`` (default) or ``"numpy"``.
    actuator : (H_num, H_den), optional
        As in :func:`tier_loops`.

    Returns
    -------
    LinearReport
        Loops at ``"hover"`` and each extra point, and the separation ratios.
    """
    pts = {"hover": vehicle.hover_thrust / (vehicle.quad_mass * vehicle.cable_length)}
    pts.update(kappas or {})
    points, sep = {}, {}
    for label, kap in pts.items():
        loops = tier_loops(vehicle, gains, kappa=kap, split=split, backend=backend, actuator=actuator)
        points[label] = (kap, loops)
        bw = {k: loops[k].analysis.bandwidth for k in loops}
        sep[label] = {"quad_attitude/load_attitude": bw["quad_attitude"] / bw["load_attitude"],
                      "load_attitude/load_position": bw["load_attitude"] / bw["load_position"]}
    return LinearReport(points, sep)
