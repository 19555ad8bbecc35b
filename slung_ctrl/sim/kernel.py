"""Closed-loop acceleration kernels for the batched fixed-step integrator (internal).

The state of a chunk of ``n`` runs is held as two ``(4, n)`` arrays (structure of arrays, so
every component is contiguous): ``Q = [x_L, z_L, phi_L, phi_Q]`` and
``V = [xdot_L, zdot_L, phidot_L, phidot_Q]``. A kernel maps (Q, V) at one stage time to the
accelerations ``(4, n)`` of the taut closed loop.

* :class:`FusedLoadPosition` is the hot path: the cascade of
  :func:`slung_ctrl.control.cascade.control` (load-position mode) followed by the corrected
  taut dynamics :func:`slung_ctrl.models.planar.rhs`, fused into in-place ufuncs on
  preallocated buffers. It repeats that physics for speed only;
  ``tests/sim/test_sim.py::test_fused_kernel_matches_readable_path`` holds it equal to the
  readable functions to ~1e-13 on random states, and the readable functions are the ones
  integrated by solve_ivp in the accuracy test. Two algebraic shortcuts, both exact:
  sin and cos of phi_L and phi_Q come from one tan of the half angles (tan is SIMD in numpy,
  sin/cos are not), and e_L = atan2(sin(phi_L - phi_L^d), cos(phi_L - phi_L^d)) is formed
  from A directly, without computing phi_L^d = atan2(-A_1, A_2) (36) first.
* :class:`Generic` calls the readable functions (any flight mode, actuator limits); it
  allocates temporaries and is for the attitude modes and small batches.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..control import cascade as _cascade
from ..models import planar as _model

__all__ = ["FusedLoadPosition", "Generic", "stage_constants", "pack_constants"]

# The clip ufunc itself (np.clip adds a Python-level wrapper on every call).
_clip = getattr(np, "_core", np).umath.clip if hasattr(getattr(np, "_core", np), "umath") else np.clip


def _f(a: Any) -> Any:
    """A per-run parameter as a float (shared) or a contiguous (n,) array."""
    a = np.asarray(a, dtype=float)
    return float(a) if a.ndim == 0 else np.ascontiguousarray(a)


def stage_constants(ff: "_cascade.Feedforward", gains: Any, ctrl: Any, split: str) -> dict:
    """Per-stage constants of the fused kernel from the feedforward (vectorised over ff).

    With S := A + B = cS - k_p^x x_L - k_d^x v_L (both splits), A' := A / alpha = S + cA
    (alpha = 1 for the printed split, m_L/m for the mass-weighted one; phi_L^d of (36) is
    invariant to this positive scale), v = cv / f + cvd - k_p^L e_L - k_d^L phidot_L and
    phiddot_Q^cmd = cM - k_p^Q e_Q - k_d^Q phidot_Q.

    Parameters
    ----------
    ff : Feedforward
        Load-position feedforward at the stage times.
    gains : Gains
        The cascade's gains (floats or per-run arrays).
    ctrl : Vehicle
        The controller's model (m_Q, m_L [kg], l [m], g [m/s^2]).
    split : str
        ``"paper"`` or ``"mass_weighted"``.

    Returns
    -------
    dict of arrays with the leading shape of ``ff`` (broadcast with per-run parameters):
    cS0, cS1, cA0, cA1, cv, cvd, cM.
    """
    kp, kd = (np.asarray(k, dtype=float) for k in gains.load_position)
    kdl = np.asarray(gains.load_attitude[1], dtype=float)
    kdq = np.asarray(gains.quad_attitude[1], dtype=float)
    mq, ml, l, g = (np.asarray(getattr(ctrl, n), dtype=float) for n in
                    ("quad_mass", "load_mass", "cable_length", "gravity"))
    m = mq + ml
    out = {}
    for i in (0, 1):
        ge = g if i == 1 else 0.0
        aL = ff.a_l[..., i] + ge
        aQ = ff.a_q[..., i] + ge
        N = ml * aL + mq * aQ
        out[f"cS{i}"] = kp * ff.x_l[..., i] + kd * ff.v_l[..., i] + N
        if split == "paper":
            out[f"cA{i}"] = -mq * aQ                    # A = S - B, B = m_Q (xddot_Q^d + g e3)
        else:
            out[f"cA{i}"] = m * aL - N                  # A / (m_L/m), erratum P3-5
    out["cv"] = ff.phi_l[..., 2] * mq * l
    out["cvd"] = kdl * ff.phi_l[..., 1]
    out["cM"] = kdq * ff.phi_q[..., 1] + ff.phi_q[..., 2]
    return out


def pack_constants(cd: dict, index: Any = None) -> tuple:
    """Kernel argument tuple (cS, cA, cv, cvd, cM) from :func:`stage_constants` output.

    With ``index`` the per-stage entry ``index`` of a leading stage axis is taken.

    Parameters
    ----------
    cd : dict
        Output of :func:`stage_constants`.
    index : int, optional
        Stage index into a leading stage axis (None: take the arrays as they are).

    Returns
    -------
    tuple
        (cS, cA, cv, cvd, cM): cS, cA (2, 1) or (2, n) contiguous arrays, the others floats or
        (n,) arrays.
    """
    def pick(k):
        v = np.asarray(cd[k])
        return v if index is None else v[index]

    cS = np.stack([pick("cS0"), pick("cS1")])
    cA = np.stack([pick("cA0"), pick("cA1")])
    if cS.ndim == 1:
        cS, cA = cS[:, None], cA[:, None]
    scal = lambda v: float(v) if np.ndim(v) == 0 else np.ascontiguousarray(v)  # noqa: E731
    return (np.ascontiguousarray(cS), np.ascontiguousarray(cA), scal(pick("cv")), scal(pick("cvd")),
            scal(pick("cM")))


class FusedLoadPosition:
    """In-place cascade + taut dynamics for ``n`` runs (load-position mode).

    Parameters
    ----------
    n : int
        Number of runs in the chunk.
    plant, ctrl : Vehicle-like
        Plant and controller parameters, already sliced to the chunk (floats or (n,) arrays).
    gains : Gains
        Sliced to the chunk.
    limits : ActuatorLimits or None
    """

    __slots__ = ("n", "kp", "kd", "kpl", "kdl", "kpq", "kdq", "inv_mql", "mql", "neg_mql_m", "neg_g",
                 "jc", "jp", "j_ratio", "fmax", "mmax", "limits",
                 "H", "D", "SIN", "COS", "SS", "AA", "F", "T1", "T2", "EL", "VV", "VC", "B1", "B2",
                 "fixed_rows", "_row_cache")

    def __init__(self, n: int, plant: Any, ctrl: Any, gains: Any, limits: Any) -> None:
        self.n = n
        self.kp, self.kd = (_f(k) for k in gains.load_position)
        self.kpl, self.kdl = (_f(k) for k in gains.load_attitude)
        self.kpq, self.kdq = (_f(k) for k in gains.quad_attitude)
        mq, ml, l, g = (_f(getattr(plant, a)) for a in ("quad_mass", "load_mass", "cable_length", "gravity"))
        self.mql = _f(np.asarray(mq) * l)
        self.inv_mql = _f(1.0 / (np.asarray(mq) * l))
        self.neg_mql_m = _f(-np.asarray(mq) * l / (np.asarray(mq) + ml))
        self.neg_g = _f(-np.asarray(g))
        self.jc, self.jp = _f(ctrl.planar_inertia), _f(plant.planar_inertia)
        same_j = np.array_equal(np.asarray(self.jc), np.asarray(self.jp))
        self.j_ratio = None if same_j else _f(np.asarray(self.jc) / np.asarray(self.jp))
        self.limits = limits
        self.fmax = np.inf if limits is None else limits.thrust_max
        self.mmax = np.inf if limits is None else limits.moment_max
        e = np.empty
        self.H, self.D, self.SIN, self.COS, self.SS, self.AA = (e((2, n)) for _ in range(6))
        self.F, self.T1, self.T2, self.EL, self.VV, self.VC = (e(n) for _ in range(6))
        self.B1, self.B2 = e(n, dtype=bool), e(n, dtype=bool)
        # Row views are made once: building a view costs ~0.2 us, a ufunc pass ~1-2 us.
        self.fixed_rows = (self.SIN[0], self.SIN[1], self.COS[0], self.COS[1],
                           self.SS[0], self.SS[1], self.AA[0], self.AA[1])
        self._row_cache: dict = {}

    def _rows(self, a: np.ndarray) -> tuple:
        """(a[0], a[1], a[2], a[3], a[0:2], a[2:4]) of a (4, n) buffer, cached per buffer."""
        r = self._row_cache.get(id(a))
        if r is None or r[6] is not a:
            r = (a[0], a[1], a[2], a[3], a[0:2], a[2:4], a)
            if len(self._row_cache) > 16:
                self._row_cache.clear()
            self._row_cache[id(a)] = r
        return r

    def accel(self, Q: np.ndarray, V: np.ndarray, c: tuple, out: np.ndarray, diag: Any = None) -> None:
        """Accelerations (4, n) into ``out``; with ``diag`` also tension and saturation counts.

        Parameters
        ----------
        Q, V : (4, n) arrays
            [x_L, z_L, phi_L, phi_Q] and their rates.
        c : tuple
            (cS, cA, cv, cvd, cM) at the stage time: cS, cA (2, 1) or (2, n) arrays, the others
            floats or (n,) arrays (see :func:`pack_constants`).
        out : (4, n) array
            [xddot_L, zddot_L, phiddot_L, phiddot_Q].
        diag : object with arrays ``tp`` (n,) float and ``sat_v``, ``sat_f`` (n,) bool, optional
            Filled at the first stage of each step: tp = f cos(phi_Q - phi_L) + m_Q l phidot_L^2
            (the tension times m/m_L), sat_v = |v| > 1 in (29), sat_f = a thrust or moment
            limit active (only with limits).
        """
        mul, add, sub = np.multiply, np.add, np.subtract
        cS, cA, cv, cvd, cM = c
        H, D, SIN, COS, SS, AA = self.H, self.D, self.SIN, self.COS, self.SS, self.AA
        F, T1, T2, EL, VV, VC = self.F, self.T1, self.T2, self.EL, self.VV, self.VC
        sL, sQ, cL, cQ, S0, S1, A0, A1 = self.fixed_rows
        q, v, o = self._rows(Q), self._rows(V), self._rows(out)
        # (Buffers are reused as soon as a value is dead: the working set of a chunk has to
        # stay in cache.)
        # sin, cos of [phi_L, phi_Q] from t = tan(phi/2): sin = 2t/(1+t^2), cos = 2/(1+t^2) - 1.
        mul(q[5], 0.5, out=H)
        np.tan(H, out=H)
        mul(H, H, out=D)
        add(D, 1.0, out=D)
        np.divide(2.0, D, out=D)
        mul(H, D, out=SIN)
        sub(D, 1.0, out=COS)
        # Tier 3 on the (2, n) slabs [x, z]: S = A + B = cS - kp x - kd v; A' = S + cA;
        # f = S . R e3 (35).
        mul(q[4], self.kp, out=SS)
        mul(v[4], self.kd, out=AA)
        add(SS, AA, out=SS)
        sub(cS, SS, out=SS)
        add(SS, cA, out=AA)
        mul(S1, cQ, out=F)
        mul(S0, sQ, out=T1)
        sub(F, T1, out=F)
        if self.limits is not None:
            if diag is not None:
                np.less(F, 0.0, out=self.B1)
                np.greater(F, self.fmax, out=self.B2)
                np.logical_or(self.B1, self.B2, out=diag.sat_f)
            _clip(F, 0.0, self.fmax, out=F)
        # Tier 2: e_L = atan2(sin(phi_L - phi_L^d), cos(phi_L - phi_L^d)) with
        # sin phi_L^d ~ -A_0, cos phi_L^d ~ A_1 (36); then v of (29), saturated.
        mul(sL, A1, out=T1)
        mul(cL, A0, out=T2)
        add(T1, T2, out=EL)                              # ~ sin(e_L)
        mul(cL, A1, out=T1)
        mul(sL, A0, out=T2)
        sub(T1, T2, out=VV)                              # ~ cos(e_L)
        np.arctan2(EL, VV, out=EL)
        np.maximum(F, _cascade.F_FLOOR, out=T1)
        np.divide(cv, T1, out=VV)
        mul(EL, self.kpl, out=T1)
        sub(VV, T1, out=VV)
        mul(v[2], self.kdl, out=T1)
        sub(VV, T1, out=VV)
        add(VV, cvd, out=VV)
        _clip(VV, -1.0, 1.0, out=VC)
        if diag is not None:
            np.not_equal(VV, VC, out=diag.sat_v)
        np.arcsin(VC, out=VC)
        # Tier 1: e_Q = (phi_Q - phi_L) - asin(v); phiddot_Q = cM - kpQ e_Q - kdQ phidot_Q (25).
        sub(q[3], q[2], out=T2)
        sub(T2, VC, out=VC)                              # e_Q
        aq = o[3]
        mul(VC, self.kpq, out=T1)
        mul(v[3], self.kdq, out=T2)
        add(T1, T2, out=T1)
        sub(cM, T1, out=aq)
        if self.limits is not None:
            mul(aq, self.jc, out=aq)                     # M
            if diag is not None:
                np.abs(aq, out=T1)
                np.greater(T1, self.mmax, out=self.B1)
                np.logical_or(diag.sat_f, self.B1, out=diag.sat_f)
            _clip(aq, -self.mmax, self.mmax, out=aq)
            np.divide(aq, self.jp, out=aq)               # (20): phiddot_Q = M / J_Q
        elif self.j_ratio is not None:
            mul(aq, self.j_ratio, out=aq)
        # Taut dynamics (18)-(19) corrected (errata M1, M2), d = phi_Q - phi_L.
        SD, CD = VV, EL
        mul(sQ, cL, out=T1)
        mul(cQ, sL, out=T2)
        sub(T1, T2, out=SD)
        mul(cQ, cL, out=T1)
        mul(sQ, sL, out=T2)
        add(T1, T2, out=CD)
        mul(F, self.inv_mql, out=F)                      # f / (m_Q l)
        mul(F, SD, out=o[2])                           # m_Q l phiddot_L = f sin d
        TP = T2
        mul(F, CD, out=TP)
        mul(v[2], v[2], out=T1)
        add(TP, T1, out=TP)                              # (f cos d + m_Q l phidot_L^2) / (m_Q l)
        mul(TP, self.neg_mql_m, out=T1)                  # a_p: acceleration along p
        mul(T1, sL, out=o[0])
        mul(T1, cL, out=o[1])
        sub(self.neg_g, o[1], out=o[1])              # zddot = -a_p cos phi_L - g
        if diag is not None:
            mul(TP, self.mql, out=diag.tp)               # f cos d + m_Q l phidot_L^2


class Generic:
    """Readable-path kernel: :func:`cascade.control` then :func:`planar.rhs` (any mode).

    Parameters as :class:`FusedLoadPosition`, plus ``split``.

    Parameters
    ----------
    n : int
        Number of runs in the chunk.
    plant, ctrl : Vehicle-like
        Plant and controller parameters, sliced to the chunk.
    gains : Gains
        Sliced to the chunk.
    limits : ActuatorLimits or None
        Actuator limits of the controller.
    split : str
        ``"paper"`` or ``"mass_weighted"``.
    """

    def __init__(self, n: int, plant: Any, ctrl: Any, gains: Any, limits: Any, split: str) -> None:
        self.n, self.plant, self.ctrl, self.gains, self.limits, self.split = n, plant, ctrl, gains, limits, split
        self.X = np.empty((n, _model.N_X))

    def accel(self, Q: np.ndarray, V: np.ndarray, ff: Any, out: np.ndarray, diag: Any = None) -> None:
        """As :meth:`FusedLoadPosition.accel`, with ``ff`` a Feedforward at the stage time.

        Parameters
        ----------
        Q, V : (4, n) arrays
            [x_L, z_L, phi_L, phi_Q] and their rates.
        ff : Feedforward
            The nominal at the stage time.
        out : (4, n) array
            Filled with [xddot_L, zddot_L, phiddot_L, phiddot_Q].
        diag : object with arrays ``tp``, ``sat_v``, ``sat_f``, optional
            Filled as in :meth:`FusedLoadPosition.accel`.
        """
        X = self.X
        X[:, :4] = Q.T
        X[:, 4:] = V.T
        u, d = _cascade.control(X, ff, self.gains, self.ctrl, limits=self.limits, split=self.split)
        xdot = _model.rhs(X, u, self.plant)
        out[...] = xdot[:, 4:].T
        if diag is not None:
            diag.sat_v[...] = d.asin_saturated
            diag.sat_f[...] = d.thrust_saturated | d.moment_saturated
            diag.tp[...] = _model.tension(X, u, self.plant) / np.asarray(self.plant.load_mass / self.plant.total_mass)
