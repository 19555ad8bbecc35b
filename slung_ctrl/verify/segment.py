"""Axis segments: the states on one error axis that reach a certified set, by validated integration.

A shell certificate (:mod:`.shell`) proves an ellipsoid {e^T P e <= c} =: M a region of
attraction: every state in it converges, so does every state that enters it, which is all a
segment needs. Along some axes the true region is far larger than M (hummingbird-certified.yaml's
load angle: M reaches 0.076 rad on e_L alone, the simulated loop recovers from 0.95 rad), and no
ellipsoid reaches much further: the sampled reach of any quadratic V along e_L stays below
0.15 rad, and a shell proof that extends M along e_L by 10 % costs millions of cells. The claim
"every state s e_k with |s| <= a converges" is one-dimensional, though, and the loop carries
such states into M within a fraction of a second. So:

1. Pieces. [start, a] (and its mirror [-a, -start]) is cut into ``pieces`` intervals of
   half-width Delta around centres s_i; [-start, start] lies inside M (checked).
2. A reference trajectory y_i(t) from s_i e_k, in floats (RK4 with cubic Hermite nodes in
   between; not trusted: any y would do), made continuous by linear interpolation between its
   nodes t_n = n h.
3. The error x(t) - y(t) of any true solution from the piece obeys
   d/dt |x - y|_G <= mu(t) |x - y|_G + |delta(t)|_G, with |v|_G = |G v|_2 (G^T G ~ P / c), mu
   an upper bound of the logarithmic norm of G J G^-1 over the Jacobians J of the closed loop on a
   tube around y, and delta = y' - f(y) the defect of the interpolant. Per step [t_n, t_n+1]:
   - the tube box B_n: the hull of y_n and y_n+1 widened by the G-ball of a guessed radius
     eps_bar_n (half-widths eps_bar_n |row_k(G^-1)|);
   - J over B_n by forward-mode interval derivatives (:mod:`.interval`, outward rounding) through
     :func:`.closed_loop.hover_closed_loop`, the one expression of the closed loop; mu_n from
     the midpoint-radius product G [J] G^-1 (rounding bounded as in the shell's products; the
     float inverse's residual enters as a margin) as lambda_max(sym(K_mid)) + rho(sym(K_rad))
     (the spectral radius of the nonnegative radius matrix, at most its largest row sum);
   - |delta| <= |(y_n+1 - y_n)/h - f(y_mid)| + (|J_mid| + J_rad) |y - y_mid| (mean-value form
     over the step's hull), in intervals;
   - eps_n+1 = exp(mu_n h) eps_n + h |delta_n|_G exp(max(mu_n, 0) h), eps_0 = Delta |G e_k|, and
     within the step the error stays below exp(max(mu_n, 0) h) (eps_n + h |delta_n|_G).
   While that in-step bound is below eps_bar_n the true solution cannot leave the tube (the first
   exit would contradict the bound), so the bounds hold; the guesses are raised and the pass
   repeated when they are not (a few times). The model's assumptions (tension, A_2, thrust and
   moment limits, |v| < 1 in (29)) are checked on every box B_n by interval evaluation.
4. Entry. At the first node where (|G y_n| + eps_n)^2 (1 + kappa) < 1 (kappa bounds
   P / c - G^T G), every solution from the piece lies inside M, whose own proof takes over.

The re-check repeats the computation from the stored parameters (axis, extent, start, pieces,
step) and the tube radii eps_bar_n of the proof, in one pass: no search, no solver; what it
trusts of the stored proof is nothing (wrong radii fail the in-step test, a wrong extent or
set the coverage, start or entry tests). Every bound is computed with outward rounding or with
explicit rounding margins (midpoint-radius products; norms inflated by 1e-12, far above the
rounding of sums of 64 terms).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..params import Gains, Vehicle
from . import interval as iv
from .closed_loop import HOVER, Nominal, hover_closed_loop, hover_closed_loop_array, hover_quantities
from .shell import assumptions_ok, blocked_matmul, process_pool


__all__ = ["AxisSegment", "prove_segment", "certify_segments", "SEGMENT_MAX", "SEGMENT_AXES"]

EPS = np.finfo(float).eps
#: RK4 step of the reference trajectories [s] (the defect, and so the tube, shrink with it)
SEGMENT_STEP = 5e-5
#: nodes per RK4 step of the reference trajectories (the others cubic Hermite)
REF_SUBSTEPS = 4
#: longest time a piece may take to enter the certified set [s]
SEGMENT_HORIZON = 1.5
#: the reference trajectories are integrated until every one has |G y| below this
SEGMENT_ENTER = 0.85
#: each piece's initial error eps_0 = Delta |G e_k| is about this (sets the number of pieces)
SEGMENT_EPS0 = 0.008
#: tube passes (the guessed radii raised by SEGMENT_GROW x the bound each time)
SEGMENT_PASSES = 6
SEGMENT_GROW = 1.3
SEGMENT_TUBE0 = 0.02    # the first pass's guess
#: entry into the set: (|G y| + eps)^2 (1 + kappa) below 1 - SEGMENT_MARGIN
SEGMENT_MARGIN = 1e-9
#: relative inflation of computed norms and eigenvalues (their rounding is ~1e-15 relative)
NORM_INFLATE = 1e-12
#: bounds against hostile certificate files: segments per certificate, pieces per segment,
#: steps per trajectory
SEGMENT_MAX = 8
MAX_PIECES = 400
MAX_STEPS = 40_000
MAX_RECHECK_BOXES = 2_000_000       # boxes of one segment's re-check (about a minute)
#: extents tried by :func:`certify_segments`: these multiples of the set's own axis extent
SEGMENT_LADDER = (1.2, 1.35, 1.5, 2.0, 3.0)
#: the axes tried by default: the load angle, along which the shell's ellipsoids are the most
#: conservative (conservatism 12 and 16 on the two hummingbird examples; no quadratic V's sampled
#: reach gets past 0.15 rad there, the loop recovers from 0.95 rad)
SEGMENT_AXES = (2,)
#: cells of the shell's work budget charged per box (a box's interval Jacobian costs about three
#: cells' enclosures: 35,000 boxes against 107,000 cells per CPU-second)
SEGMENT_BOX_COST = 3
#: box evaluations of one attempt at most (the search), and of a kept segment's re-check
SEGMENT_ATTEMPT_BOXES = 2_000_000
SEGMENT_RECHECK_BOXES = 100_000
#: chunk of boxes per interval evaluation (memory)
BOX_CHUNK = 16_384


@dataclass(frozen=True, slots=True)
class AxisSegment:
    """The claim that every state s e_axis with |s| <= extent converges (and why).

    Attributes
    ----------
    axis : int
        The error axis (state order of :data:`.roa.STATE_NAMES`).
    extent : float
        The certified half-length of the segment.
    start : float
        Where the integrated pieces start (|s| <= start lies inside the certified set).
    pieces : int
        Pieces per sign.
    step : float
        RK4 step of the reference trajectories [s].
    horizon : float
        Longest time to the entry into the set [s].
    status : str
        ``"certified"`` or ``"not_certified"``.
    proof_time : float
        Wall-clock time of the proof [s].
    detail : str
        Why it is (not) certified.
    margins : dict
        ``mu_max`` (largest log-norm bound), ``eps_max`` (largest tube radius), ``entry_time``
        (latest entry into the set [s]), ``entry_level`` (largest (|G y| + eps)^2 at entry),
        ``boxes`` (interval evaluations).
    tube : (n,) array
        The tube radii eps_bar per step that the proof's bounds stay below (the re-check's one
        pass: :func:`prove_segment`'s ``tube``).
    """

    axis: int
    extent: float
    start: float
    pieces: int
    step: float = SEGMENT_STEP
    horizon: float = SEGMENT_HORIZON
    status: str = "certified"
    proof_time: float = 0.0
    detail: str = ""
    margins: dict = field(default_factory=dict)
    tube: np.ndarray | None = None

    @property
    def certified(self) -> bool:
        """True when ``status == "certified"``.
        """
        return self.status == "certified"

    def to_dict(self) -> dict:
        """JSON-able record (``from_dict`` reads it back; the re-check repeats the proof).

        Returns
        -------
        dict
            The parameters, status, time, detail and margins.
        """
        return {"kind": "segment", "axis": int(self.axis), "extent": float(self.extent), "start": float(self.start),
                "pieces": int(self.pieces), "step": float(self.step), "horizon": float(self.horizon),
                "status": self.status, "proof_time": float(self.proof_time), "detail": self.detail,
                "margins": {k: float(v) for k, v in self.margins.items()},
                "tube": None if self.tube is None else np.asarray(self.tube, float).tolist()}

    @staticmethod
    def from_dict(d: dict) -> "AxisSegment":
        """Inverse of :meth:`to_dict`, bounded against hostile files.

        Parameters
        ----------
        d : dict
            A record of :meth:`to_dict`.

        Returns
        -------
        AxisSegment
            The claim (not yet re-checked).

        Raises
        ------
        ValueError
            A malformed record: not a segment, an axis outside 0..7, a non-finite or reversed
            extent, more than ``MAX_PIECES`` pieces or ``MAX_STEPS`` steps.
        """
        if not isinstance(d, dict) or d.get("kind") != "segment":
            raise ValueError("an axis set is not a segment record (kind 'segment')")
        axis, pieces = d["axis"], d["pieces"]
        if not (isinstance(axis, int) and 0 <= axis < 8):
            raise ValueError(f"an axis segment's axis must be an integer 0..7, got {axis!r}")
        if not (isinstance(pieces, int) and 1 <= pieces <= MAX_PIECES):
            raise ValueError(f"an axis segment's pieces must be an integer 1..{MAX_PIECES}, got {pieces!r}")
        extent, start, step, horizon = (float(d[k]) for k in ("extent", "start", "step", "horizon"))
        if not (np.isfinite(extent) and 0.0 <= start < extent and step > 0.0 and 0.0 < horizon
                and horizon / step <= MAX_STEPS):
            raise ValueError("an axis segment's extent, start, step or horizon is out of range "
                             f"(0 <= start < extent, step > 0, horizon / step <= {MAX_STEPS})")
        tube = np.asarray(d["tube"], float)
        if not (tube.ndim == 1 and 1 <= len(tube) <= MAX_STEPS and np.all(np.isfinite(tube))):
            raise ValueError(f"an axis segment's tube must be a list of 1..{MAX_STEPS} finite radii")
        if 2 * pieces * len(tube) > MAX_RECHECK_BOXES:
            raise ValueError(f"an axis segment's re-check would evaluate {2 * pieces * len(tube)} boxes "
                             f"(at most {MAX_RECHECK_BOXES})")
        return AxisSegment(axis, extent, start, pieces, step, horizon, status=str(d.get("status", "")),
                           proof_time=float(d.get("proof_time", 0.0)), detail=str(d.get("detail", "")),
                           margins={k: float(v) for k, v in dict(d.get("margins", {})).items()}, tube=tube)

    def recheck(self, P: np.ndarray, level: float, vehicle: Vehicle, gains: Gains, pool=None, **kw) -> dict:
        """Repeat the proof from the stored parameters and tube radii (one pass), for the set
        {e^T P e <= level} (certified by the caller).

        Parameters
        ----------
        P : (8, 8) array
            The set's matrix.
        level : float
            The set's level.
        vehicle : Vehicle
            The plant and controller model.
        gains : Gains
            The cascade's gains.
        pool : Executor, optional
            Processes evaluating the boxes.
        **kw
            ``split``, ``ref`` and the limits, as :func:`prove_segment`.

        Returns
        -------
        dict
            :func:`prove_segment`'s record.
        """
        if not self.certified or self.tube is None:
            return {"ok": False, "why": "the segment is not claimed certified", "boxes": 0}
        return prove_segment(P, level, self.axis, self.extent, self.start, self.pieces, vehicle, gains,
                             step=self.step, horizon=self.horizon, tube=self.tube, pool=pool, **kw)


def _up(x):
    return iv.round_up(np.asarray(x, float))


def _metric(P: np.ndarray, level: float) -> dict:
    """G (G^T G ~ P / level), its float inverse and the rounding bounds of both (module docstring)."""
    P = np.asarray(P, float)
    N = P / level
    G = np.linalg.cholesky(0.5 * (N + N.T)).T
    Gi = np.linalg.inv(G)
    aG, aGi = np.abs(G), np.abs(Gi)
    gam = 2.0 * 10 * EPS
    R = np.abs(np.eye(8) - G @ Gi) + gam * (aG @ aGi + np.eye(8))
    rho = float(_up(np.linalg.norm(R)) * (1 + NORM_INFLATE))
    # P / level - G^T G: the float difference, the rounding of G^T G and of N itself
    E = np.abs(N - G.T @ G) + gam * (aG.T @ aG + np.abs(N)) + 2 * EPS * np.abs(P) / level
    gi = float(_up(np.linalg.norm(Gi)) * (1 + NORM_INFLATE))
    kappa = float(_up(np.linalg.norm(E)) * (1 + NORM_INFLATE)) * (gi / (1.0 - rho)) ** 2 if rho < 0.5 else np.inf
    rows = _up(np.linalg.norm(Gi, axis=1) * (1 + NORM_INFLATE)) / (1.0 - rho) if rho < 0.5 else np.full(8, np.inf)
    return {"G": G, "Gi": Gi, "rho": rho, "kappa": kappa, "rows": rows, "aG": aG}


def _g_norm(m: dict, v: np.ndarray) -> np.ndarray:
    """Upper bound of |G v| for float vectors v (n, 8)."""
    Gv = blocked_matmul(v, m["G"].T)
    err = 2.0 * 10 * EPS * blocked_matmul(np.abs(v), m["aG"].T)
    return _up(np.linalg.norm(np.abs(Gv) + err, axis=-1) * (1 + NORM_INFLATE))


def _dual_box(lo, hi):
    n = lo.shape[0]
    xs = []
    for i in range(8):
        g = np.zeros((n, 8))
        g[:, i] = 1.0
        xs.append(iv.IDual(iv.Interval(lo[:, i], hi[:, i]), iv.Interval(g, g)))
    return xs


def _masked_ops():
    """Interval namespace whose asin(sat(v)) marks the boxes where |v| may reach 1 (``bad``) and
    evaluates them on a clipped argument: their values are meaningless, and they fail."""
    from .shell import DERIVATIVE_OPS

    class _Ops(DERIVATIVE_OPS):
        bad = []

        @staticmethod
        def asin_sat(v, v0=0.0):
            vr = v.v if isinstance(v, iv.IDual) else v
            out = (vr.lo <= -1.0 + 1e-9) | (vr.hi >= 1.0 - 1e-9)
            _Ops.bad.append(np.asarray(out))
            if np.any(out):
                lo, hi = np.where(out, 0.0, vr.lo), np.where(out, 0.0, vr.hi)
                if isinstance(v, iv.IDual):
                    v = iv.IDual(iv.Interval(lo, hi), v.g)
                else:
                    v = iv.Interval(lo, hi)
            return iv.asin(v)

    return _Ops


def _box_eval(lo, hi, vehicle, gains, split, ref, limits):
    """Over boxes [lo, hi] (n, 8): the interval Jacobian (mid, rad) and whether the model's
    assumptions hold, |v| < 1 in (29) among them (raises when an enclosure fails otherwise:
    A_2 or f straddling 0)."""
    ops = _masked_ops()
    xs = _dual_box(lo, hi)
    rows = hover_closed_loop(xs, vehicle, gains, ops, split, ref)
    n = lo.shape[0]
    Jlo, Jhi = np.zeros((n, 8, 8)), np.zeros((n, 8, 8))
    for i, r in enumerate(rows):
        if isinstance(r, iv.IDual):
            Jlo[:, i, :], Jhi[:, i, :] = np.broadcast_to(r.g.lo, (n, 8)), np.broadcast_to(r.g.hi, (n, 8))
    xi = [iv.Interval(lo[:, i], hi[:, i]) for i in range(8)]
    q = hover_quantities(xi, vehicle, gains, ops, split, ref)
    ok = assumptions_ok(q, xi, vehicle, gains, limits.get("thrust_max"), limits.get("thrust_min"),
                         limits.get("moment_max"), ref)
    for b in ops.bad:
        ok &= ~np.broadcast_to(b, ok.shape)
    return 0.5 * (Jlo + Jhi), _up(0.5 * (Jhi - Jlo)), ok


def _point_field(Y, vehicle, gains, split, ref):
    """Interval enclosure (lo, hi) of the closed loop at the float points Y (n, 8); ValueError
    when the asin argument of (29) may reach +-1 at one of them."""
    ops = _masked_ops()
    xi = [iv.Interval(Y[:, i]) for i in range(8)]
    rows = hover_closed_loop(xi, vehicle, gains, ops, split, ref)
    if any(np.any(b) for b in ops.bad):
        raise ValueError("the asin argument of (29) may reach +-1")
    lo, hi = np.zeros_like(Y), np.zeros_like(Y)
    for i, r in enumerate(rows):
        r = iv.Interval.of(r)
        lo[:, i], hi[:, i] = np.broadcast_to(r.lo, len(Y)), np.broadcast_to(r.hi, len(Y))
    return lo, hi


def _chunk(args):
    """One chunk of tube boxes: (mu, |delta|_G, assumptions ok) per box."""
    B_lo, B_hi, off, d0, m, vehicle, gains, split, ref, limits = args
    Jm, Jr, ok = _box_eval(B_lo, B_hi, vehicle, gains, split, ref, limits)
    mu = _log_norm(m, Jm, Jr)
    dj = _up(np.einsum("nij,nj->ni", np.abs(Jm) + Jr, off) * (1 + NORM_INFLATE))
    dG = _up(np.linalg.norm(blocked_matmul(_up(d0 + dj), m["aG"].T), axis=1) * (1 + NORM_INFLATE))
    return mu, dG, ok


def _log_norm(m: dict, Jm, Jr):
    """Upper bound of the logarithmic 2-norm of G J G^-1 for every J in [Jm +- Jr] (stacks)."""
    # midpoint-radius products as the shell's (rounding gamma_n (|A||B| + |C|)), in einsum loops: a
    # stacked matmul would go to OpenBLAS's threads, which cost 10-50x the product at this size
    gam = 2.0 * 10 * EPS
    G, Gi, aG = m["G"], m["Gi"], m["aG"]
    A = np.einsum("ij,njk->nik", G, Jm)
    Ar = (np.einsum("ij,njk->nik", aG, Jr) + gam * (np.einsum("ij,njk->nik", aG, np.abs(Jm)) + np.abs(A)) + 1e-300)
    Ar *= 1.0 + 64 * EPS
    K = np.einsum("nij,jk->nik", A, Gi)
    aGi = np.abs(Gi)
    Kr = (np.einsum("nij,jk->nik", Ar, aGi) + gam * (np.einsum("nij,jk->nik", np.abs(A), aGi) + np.abs(K)) + 1e-300)
    Kr *= 1.0 + 64 * EPS
    # lambda_max(sym K + S) <= lambda_max(sym K) + rho(Sr) for |S| <= Sr = sym(Kr) entrywise,
    # the spectral radius of the nonnegative Sr being its largest eigenvalue (Perron), at most its
    # largest row sum (the eigensolver's error is below 1e-15 of the norms: NORM_INFLATE covers it)
    lam = np.linalg.eigvalsh(0.5 * (K + np.swapaxes(K, 1, 2)))[:, -1]
    Sr = 0.5 * (Kr + np.swapaxes(Kr, 1, 2))
    lr = np.minimum(np.linalg.eigvalsh(Sr)[:, -1] + NORM_INFLATE * np.linalg.norm(Sr, axis=(1, 2)),
                    Sr.sum(axis=2).max(axis=1))
    nK, nR = np.linalg.norm(K, axis=(1, 2)), np.linalg.norm(Kr, axis=(1, 2))
    rho = m["rho"]
    return _up(lam + (lr + NORM_INFLATE * nK + (nK + nR) * rho / (1.0 - rho)) * (1 + NORM_INFLATE))


def _trajectories(y0, step, horizon, m, vehicle, gains, split, ref, steps=None):
    """Reference trajectories (floats, not trusted) from y0 (k, 8) at the nodes n ``step``: RK4
    with 4 x ``step`` and cubic Hermite nodes in between, until all have |G y| < SEGMENT_ENTER (and
    a little beyond) or the horizon (``steps`` nodes exactly when given): (n + 1, k, 8)."""
    f = lambda E: hover_closed_loop_array(E, vehicle, gains, split, ref)  # noqa: E731
    n_max = int(np.ceil(horizon / step)) if steps is None else int(steps)
    H = REF_SUBSTEPS * step
    Y = [y0]
    y, fy, inside_at = y0, f(y0), None
    while len(Y) - 1 < n_max:
        k2 = f(y + 0.5 * H * fy)
        k3 = f(y + 0.5 * H * k2)
        k4 = f(y + H * k3)
        y1 = y + (H / 6.0) * (fy + 2.0 * k2 + 2.0 * k3 + k4)
        if not np.all(np.isfinite(y1)):
            break
        f1 = f(y1)
        for j in range(1, REF_SUBSTEPS + 1):      # cubic Hermite on [y, y1] with slopes fy, f1
            t = j / REF_SUBSTEPS
            h00, h10, h01, h11 = 2 * t**3 - 3 * t**2 + 1, t**3 - 2 * t**2 + t, -2 * t**3 + 3 * t**2, t**3 - t**2
            Y.append(y1 if j == REF_SUBSTEPS else h00 * y + h10 * H * fy + h01 * y1 + h11 * H * f1)
        y, fy = y1, f1
        n = len(Y) - 1
        if inside_at is None and np.all(np.linalg.norm(y @ m["G"].T, axis=1) < SEGMENT_ENTER):
            inside_at = n
        if steps is None and inside_at is not None and n >= 1.25 * inside_at + 10:
            break
    return np.array(Y[:n_max + 1])


def prove_segment(P: np.ndarray, level: float, axis: int, extent: float, start: float, pieces: int,
                  vehicle: Vehicle, gains: Gains, *, split: str, ref: Nominal = HOVER, thrust_max=None,
                  thrust_min=None, moment_max=None, step: float = SEGMENT_STEP,
                  horizon: float = SEGMENT_HORIZON, tube=None, pool=None, max_boxes: int | None = None) -> dict:
    """Prove that every state s e_axis, |s| <= extent, enters {e^T P e <= level} (module docstring).

    The set must be a certified region of attraction (the caller's: a re-checked shell proof).

    Parameters
    ----------
    P : (8, 8) array
        The set's matrix.
    level : float
        The set's level.
    axis : int
        The error axis.
    extent : float
        The segment's half-length.
    start : float
        Pieces start here; |s| <= start must lie inside the set (checked).
    pieces : int
        Pieces per sign.
    vehicle : Vehicle
        The plant and controller model.
    gains : Gains
        The cascade's gains.
    split : str
        ``"paper"`` or ``"mass_weighted"`` tier-3 law.
    ref : Nominal
        The nominal (hover only).
    thrust_max, thrust_min : float, optional
        Thrust limits [N] the model's assumptions must respect.
    moment_max : float, optional
        Moment limit [N m].
    step : float
        RK4 step [s].
    horizon : float
        Longest time to the entry [s].
    tube : (n,) array, optional
        The tube radii eps_bar_n of a proof (its ``tube``): one pass with them over n steps (the
        re-check); None: searched (a few passes).
    pool : Executor, optional
        Processes evaluating the boxes (:func:`.shell.process_pool`).
    max_boxes : int, optional
        Stop the search (not proved) when a further pass would exceed this many box evaluations.

    Returns
    -------
    dict
        ``ok``, ``why`` (when not ok), ``mu_max``, ``eps_max``, ``entry_time``, ``entry_level``,
        ``boxes`` and ``tube`` (the radii that hold, when ok).
    """
    out = {"ok": False, "why": "", "boxes": 0}
    limits = dict(thrust_max=thrust_max, thrust_min=thrust_min, moment_max=moment_max)
    if not ref.is_hover:
        out["why"] = "axis segments are proved at hover only"
        return out
    if not (0 <= int(axis) < 8 and 1 <= int(pieces) <= MAX_PIECES and 0.0 <= start < extent and step > 0
            and 0 < horizon and horizon / step <= MAX_STEPS and np.isfinite(extent)):
        out["why"] = "the segment's parameters are out of range"
        return out
    P = 0.5 * (np.asarray(P, float) + np.asarray(P, float).T)
    try:
        m = _metric(P, level)
    except np.linalg.LinAlgError:
        out["why"] = "the set's P is not positive definite"
        return out
    if not m["rho"] < 0.5:
        out["why"] = "the metric's float inverse is too inaccurate"
        return out
    k = int(axis)
    # [-start, start] e_k inside the set
    if not float(_up(start * start * P[k, k] / level) * (1 + 8 * EPS)) < 1.0:
        out["why"] = "the segment's start is not inside the set"
        return out
    delta = (extent - start) / (2.0 * pieces)
    dc = delta * (1.0 + 1e-9) + 4.0 * EPS * extent
    s = start + (2.0 * np.arange(pieces) + 1.0) * delta
    if not (s[0] - dc <= start and np.all(s[1:] - dc <= s[:-1] + dc) and s[-1] + dc >= extent):
        out["why"] = "the pieces do not cover the segment"
        return out
    centres = np.concatenate([s, -s])
    y0 = np.zeros((2 * pieces, 8))
    y0[:, k] = centres
    eps0 = float(_up(dc * np.linalg.norm(m["G"][:, k]) * (1 + NORM_INFLATE)))
    given = tube is not None
    if given:
        tube = np.asarray(tube, float)
        if not (tube.ndim == 1 and 1 <= len(tube) <= MAX_STEPS and np.all(np.isfinite(tube)) and np.all(tube > 0)):
            out["why"] = "the segment's tube radii are malformed"
            return out
        Y = _trajectories(y0, step, len(tube) * step, m, vehicle, gains, split, ref, steps=len(tube))
        if Y.shape[0] - 1 < len(tube):
            out["why"] = "the reference trajectories diverge"
            return out
    else:
        Y = _trajectories(y0, step, horizon, m, vehicle, gains, split, ref)     # (n + 1, p, 8)
    n_steps, p = Y.shape[0] - 1, Y.shape[1]
    if n_steps < 1:
        out["why"] = "the reference trajectories diverge at once"
        return out
    gy = _g_norm(m, Y.reshape(-1, 8)).reshape(n_steps + 1, p)
    H_lo, H_hi = np.minimum(Y[:-1], Y[1:]), np.maximum(Y[:-1], Y[1:])
    mid = 0.5 * (H_lo + H_hi)
    off = np.maximum(_up(H_hi - mid), _up(mid - H_lo))
    dlo = iv.round_down(iv.round_down(Y[1:] - Y[:-1]) / step)
    dhi = iv.round_up(iv.round_up(Y[1:] - Y[:-1]) / step)
    try:
        flo, fhi = _point_field(mid.reshape(-1, 8), vehicle, gains, split, ref)
    except (ArithmeticError, ValueError) as exc:
        out["why"] = f"the closed loop has no enclosure on the reference trajectories ({exc})"
        return out
    flo, fhi = flo.reshape(mid.shape), fhi.reshape(mid.shape)
    d0 = np.maximum(np.abs(iv.round_down(dlo - fhi)), np.abs(_up(dhi - flo)))     # |y' - f(y_mid)|
    ebar = tube.copy() if given else np.full(n_steps, SEGMENT_TUBE0)
    n_eval = n_steps
    why = "no tube pass"
    for _ in range(1 if given else SEGMENT_PASSES):
        if max_boxes is not None and out["boxes"] + n_eval * p > max_boxes:
            why = f"{why}; the attempt's box budget ({max_boxes}) is spent"
            break
        w = ebar[:n_eval, None, None] * m["rows"]
        B_lo = iv.round_down(H_lo[:n_eval] - w).reshape(-1, 8)
        B_hi = iv.round_up(H_hi[:n_eval] + w).reshape(-1, 8)
        mu, dG, ok = np.empty(len(B_lo)), np.empty(len(B_lo)), np.empty(len(B_lo), bool)
        offs, d0s = off[:n_eval].reshape(-1, 8), d0[:n_eval].reshape(-1, 8)
        jobs = [(slice(i, i + BOX_CHUNK), (B_lo[i:i + BOX_CHUNK], B_hi[i:i + BOX_CHUNK], offs[i:i + BOX_CHUNK],
                                          d0s[i:i + BOX_CHUNK], m, vehicle, gains, split, ref, limits))
                for i in range(0, len(B_lo), BOX_CHUNK)]
        try:
            res = [pool.submit(_chunk, a) for _, a in jobs] if pool is not None else None
            for q, (sl, a) in enumerate(jobs):
                mu[sl], dG[sl], ok[sl] = res[q].result() if res is not None else _chunk(a)
        except (ArithmeticError, ValueError) as exc:      # A_2 or f straddling 0
            out["boxes"] += len(B_lo)
            out["why"] = f"the closed loop has no enclosure on the tube ({exc})"
            return out
        out["boxes"] += len(B_lo)
        mu, dG, ok = mu.reshape(n_eval, p), dG.reshape(n_eval, p), ok.reshape(n_eval, p)
        eps = np.empty((n_eval + 1, p))
        est = np.empty((n_eval, p))
        eps[0] = eps0
        for n in range(n_eval):
            gpos = _up(np.exp(np.maximum(mu[n], 0.0) * step) * (1 + 4 * EPS))
            est[n] = _up(gpos * _up(eps[n] + _up(step * dG[n])))
            eps[n + 1] = _up(_up(np.exp(mu[n] * step) * (1 + 4 * EPS)) * eps[n] + _up(step * dG[n]) * gpos)
        entry = _up(_up(gy[:n_eval + 1] + eps) ** 2 * (1.0 + m["kappa"]))
        inside = entry < 1.0 - SEGMENT_MARGIN
        grow = SEGMENT_GROW * est.max(axis=1)
        if not inside.any(axis=0).all():
            why = (f"a piece does not enter the set within {n_eval * step:.3g} s (largest tube radius "
                   f"{float(eps.max()):.3g})")
            ebar[:n_eval] = grow
            continue
        stop = np.argmax(inside, axis=0)                              # first node inside, per piece
        before = np.arange(n_eval)[:, None] < stop[None, :]
        if not ok[before].all():
            out["why"] = "the model's assumptions (tension, A_2, |v| < 1, thrust, moment) fail on the tube"
            return out
        bad = before & ~(est < ebar[:n_eval, None])
        if bad.any():
            why = f"the tube radius bound exceeds its guess at {int(bad.any(axis=1).sum())} steps"
            ebar[:n_eval] = grow
            n_eval = min(n_steps, int(1.5 * stop.max()) + 10)
            continue
        cols = np.arange(p)
        out.update(ok=True, why="", mu_max=float(mu[before].max()) if before.any() else 0.0,
                   eps_max=float(eps[stop, cols].max()), entry_time=float(stop.max() * step),
                   entry_level=float(entry[stop, cols].max()), tube=ebar[:max(int(stop.max()), 1)].copy())
        return out
    out["why"] = why
    return out


def certify_segments(cert, axes, vehicle: Vehicle, gains: Gains, *, split: str, ref: Nominal = HOVER,
                     thrust_max=None, thrust_min=None, moment_max=None, work=None, workers: int = 1,
                     ladder=SEGMENT_LADDER) -> tuple:
    """Axis segments around a certified shell proof's set: per axis in ``axes``, the extents
    ``ladder`` x the set's own axis extent in increasing order, keeping the largest proved. An
    axis ends at its first failure, or when the next extent's re-check would exceed
    ``SEGMENT_RECHECK_BOXES`` (predicted from the last one: pieces x steps). ``work`` (a
    :class:`.shell.Work`) is charged ``SEGMENT_BOX_COST`` cells per box evaluated and bounds
    each attempt; when it is out no further segment is tried (never a claim beyond a proof).

    Parameters
    ----------
    cert : ShellCertificate
        The certified set (its P and level).
    axes : iterable of int
        The axes to try.
    vehicle : Vehicle
        The plant and controller model.
    gains : Gains
        The cascade's gains.
    split : str
        ``"paper"`` or ``"mass_weighted"`` tier-3 law.
    ref : Nominal
        The nominal (hover only).
    thrust_max, thrust_min : float, optional
        Thrust limits [N].
    moment_max : float, optional
        Moment limit [N m].
    work : Work, optional
        The budget shared with the shell search.
    workers : int
        Processes evaluating the boxes (default 1).
    ladder : sequence of float
        Multiples of the set's axis extent to try (default ``SEGMENT_LADDER``).

    Returns
    -------
    tuple of AxisSegment
        The certified segments (at most one per axis).
    """
    if not (cert.certified and ref.is_hover):
        return ()
    lim = dict(split=split, ref=ref, thrust_max=thrust_max, thrust_min=thrust_min, moment_max=moment_max)
    ext = cert.axis_extent()
    gcol = np.linalg.norm(_metric(cert.P, cert.level)["G"], axis=0)
    out = []
    pool = process_pool(workers)
    try:
        for k in axes:
            best = None
            start = float(ext[k]) * (1.0 - 1e-6)
            for mult in ladder:
                if work is not None and work.out():
                    break
                a = float(mult * ext[k])
                pieces = int(np.ceil((a - start) * gcol[k] / (2.0 * SEGMENT_EPS0)))
                if pieces > MAX_PIECES:
                    break
                if best is not None and 2 * pieces * len(best.tube) * a / best.extent > SEGMENT_RECHECK_BOXES:
                    break
                cap = SEGMENT_ATTEMPT_BOXES
                if work is not None:
                    cap = min(cap, max(0, (work.cells - work.used) // SEGMENT_BOX_COST))
                t0 = time.perf_counter()
                rec = prove_segment(cert.P, cert.level, k, a, start, pieces, vehicle, gains, pool=pool,
                                    max_boxes=cap, **lim)
                if work is not None:
                    work.used += SEGMENT_BOX_COST * rec["boxes"]
                if not rec["ok"] or 2 * pieces * len(rec["tube"]) > SEGMENT_RECHECK_BOXES:
                    break
                margins = {key: rec[key] for key in ("mu_max", "eps_max", "entry_time", "entry_level", "boxes")}
                best = AxisSegment(int(k), a, start, pieces, status="certified",
                                   proof_time=time.perf_counter() - t0, margins=margins, tube=rec["tube"],
                                   detail=(f"every state on axis {k} with |e| <= {a:.4g} enters the certified set "
                                           f"within {rec['entry_time']:.3g} s (validated integration of "
                                           f"{2 * pieces} pieces)"))
            if best is not None:
                out.append(best)
    finally:
        if pool is not None:
            pool.shutdown()
    return tuple(out)
