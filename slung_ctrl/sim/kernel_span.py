"""Compiled spans of the batched simulator's time loop (internal, optional: needs numba).

:func:`span` advances every run of a chunk over up to ``nsteps`` RK4 steps of the fused
load-position kernel (shared stage constants) in one call, with the work that the Python loop
of ``batch._Chunk.run`` does at every step start in between compiled too, in the same
operations and order:

1. the per-step statistics (asin- and actuator-saturated steps, min tp, max |phi_L|);
2. at every divergence-check step (``check_every``) and recorded step: the divergence test of
   ``_Chunk._check`` (non-finite state, rate, position and velocity bounds, Zeno runs); a new
   diverged run is frozen at its state (or the last checked one when non-finite), its
   counters snapshotted, and parked on the nominal; ``last_good`` takes the state;
3. at every recorded step: the state (a frozen run's frozen state) into the history.

The RK4 steps are :func:`kernel_numba.step_pass` / :func:`kernel_numba.step_pass_full` (the same
passes, so the same bits, as the compiled loop before it). A block stops at the first step
start where one of its runs has tp <= 0 (a taut -> slack candidate: Python's event path),
and every run stops at the first such step of the chunk (blocks that went further are redone
from the entry state, every per-run array restored), so the bits of a run depend neither on
the thread count, nor on the block, nor on where the Python loop took over. A parked
(diverged) run's own motion after its freeze reaches no output (its history, final state
and counters are the frozen ones); its first stage is evaluated here by the compiled
functions.

:func:`taut_step` is the classical RK4 step of taut runs of the event path (the arrangement
of ``_Chunk._step_mode``, as :func:`kernel_numba.slack_step` for slack runs) with the guard
-T at both ends, from the fused accelerations (the readable functions' operations, to
rounding).

Kept out of :mod:`.kernel_numba` so that its machine code cache (keyed by source file)
stays valid when this loop changes; the stage passes are called, not inlined.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from .kernel_numba import BLOCK, FULL_STEPS, accel_call, block_params, put_first, step_pass, step_pass_full

__all__ = ["span", "taut_step"]

_NB = dict(cache=True, error_model="numpy", nogil=True)   # nogil: a second Python thread runs beside it


@njit(**_NB)
def _span_block(lo, hi, Wa, Wb, C, j0, nsteps, P, h, lim, k0, t0, XLR, XST, bnd, check_every, rec_steps, rec_pos,
                XR, CNT, FL, frozen, x_frozen, last_good, dtime, zeno, NS, nfrz):
    """:func:`span` for the runs [lo, hi) (at most BLOCK) of the chunk. Returns the steps taken."""
    m = hi - lo
    B = BLOCK
    La, Lb, PL = np.empty(15 * B), np.empty(15 * B), np.empty(15 * B)
    K, OK, IDX = np.empty(15 * B), np.empty(B), np.empty(B, dtype=np.int64)
    for r in range(15):
        for k in range(m):
            La[r * B + k] = Wa[r, lo + k]
            PL[r * B + k] = P[r, lo + k]
    pos, vel, rate = bnd[0], bnd[1], bnd[2]
    nrec = rec_steps.size
    rp = rec_pos
    g = nsteps
    wait = 0                                     # steps left without the small-argument pass
    for s in range(nsteps):
        jm = j0 + 2 * s + 1
        je = jm + 1
        src, dst = (La, Lb) if s % 2 == 0 else (Lb, La)
        cm = (C[jm, 0, 0], C[jm, 1, 0], C[jm, 2, 0], C[jm, 3, 0], C[jm, 4, 0], C[jm, 5, 0], C[jm, 6, 0])
        ce = (C[je, 0, 0], C[je, 1, 0], C[je, 2, 0], C[je, 3, 0], C[je, 4, 0], C[je, 5, 0], C[je, 6, 0])
        if wait > 0:
            step_pass_full(m, src, dst, PL, h, lim, *cm, *ce)
            wait -= 1
        elif step_pass(m, src, dst, PL, K, OK, IDX, h, lim, *cm, *ce):
            wait = FULL_STEPS
        if s + 1 == nsteps:                      # the last step start is the caller's
            break
        ev = False                               # a taut -> slack candidate: Python's event path
        for k in range(m):
            ev = ev | (dst[12 * B + k] <= 0.0)
        if ev:
            g = s + 1
            break
        ks = k0 + s + 1                          # the new step start, stage row je = 2 ks
        for k in range(m):                       # 1. statistics (_Chunk.run: np.add, np.fmin, np.fmax)
            i = lo + k
            CNT[0, i] += np.int64(1 if dst[13 * B + k] != 0.0 else 0)
            if lim:
                CNT[1, i] += np.int64(1 if dst[14 * B + k] != 0.0 else 0)
            tp = dst[12 * B + k]
            FL[0, i] = tp if tp < FL[0, i] else FL[0, i]          # np.fmin (NaN never taken)
            a = abs(dst[2 * B + k])
            FL[1, i] = a if a > FL[1, i] else FL[1, i]            # np.fmax
        is_rec = rp < nrec and rec_steps[rp] == ks
        if is_rec or ks % check_every == 0:      # 2. the divergence check (_Chunk._check)
            xr0, xr1 = XLR[je, 0], XLR[je, 1]
            for k in range(m):
                i = lo + k
                if not frozen[i]:
                    fin = True
                    for r in range(8):
                        fin = fin & np.isfinite(dst[r * B + k])
                    bad = (not fin) | (abs(dst[6 * B + k]) > rate) | (abs(dst[7 * B + k]) > rate)
                    bad = bad | (abs(dst[k] - xr0) > pos) | (abs(dst[B + k] - xr1) > pos)
                    bad = bad | (abs(dst[4 * B + k]) > vel) | (abs(dst[5 * B + k]) > vel) | zeno[i]
                    if bad:
                        good_now = fin and not zeno[i]
                        for r in range(8):
                            x_frozen[i, r] = dst[r * B + k] if good_now else last_good[r, i]
                        frozen[i] = True
                        dtime[i] = t0 + ks * h
                        NS[0, i], NS[1, i], NS[2, i], NS[3, i] = CNT[0, i], CNT[1, i], FL[0, i], FL[1, i]
                        nfrz[i] = True
                        for r in range(8):               # parked on the nominal, first stage again
                            dst[r * B + k] = XST[je, r]
                        n0, n1, n2, n3, tp, sv, sf = accel_call(
                            dst[k], dst[B + k], dst[2 * B + k], dst[3 * B + k], dst[4 * B + k], dst[5 * B + k],
                            dst[6 * B + k], dst[7 * B + k], ce[0], ce[1], ce[2], ce[3], ce[4], ce[5], ce[6],
                            block_params(PL, k), lim)
                        put_first(dst, k, n0, n1, n2, n3, tp, sv, sf)
                for r in range(8):
                    last_good[r, i] = dst[r * B + k]
        if is_rec:                               # 3. the record (_Chunk._record's state)
            for k in range(m):
                i = lo + k
                for r in range(8):
                    XR[i, rp, r] = x_frozen[i, r] if frozen[i] else dst[r * B + k]
            rp += 1
    last, prev = (La, Lb) if g % 2 == 0 else (Lb, La)
    Wl, Wo = (Wa, Wb) if g % 2 == 0 else (Wb, Wa)
    for r in range(15):
        for k in range(m):
            Wl[r, lo + k] = last[r * B + k]
            Wo[r, lo + k] = prev[r * B + k]
    return g


@njit(parallel=True, **_NB)
def span(Wa, Wb, W0, C, j0, nsteps, P, h, lim, k0, t0, XLR, XST, bnd, check_every, rec_steps, rec_pos, XR, CNT, FL,
         frozen, x_frozen, last_good, dtime, zeno, NS, nfrz):
    """Up to ``nsteps`` RK4 steps of every run from step k0 (module docstring).

    Parameters
    ----------
    Wa, Wb, W0 : (15, n) arrays
        The state at step k0 with its first stage (layout of :func:`kernel_numba._block`) in Wa;
        after g steps the state is in Wa for even g, in Wb for odd g, the one before in the other
        (a ping-pong of single steps). W0 is scratch (the entry state).
    C : (stages, 7, 1) array
        The shared stage constants; j0 = 2 k0 the stage row of step k0.
    nsteps : int
        Steps at most (>= 1); the step starts k0 + 1 .. k0 + g - 1 are handled here.
    P, h, lim
        Parameter table (:func:`kernel_numba.pack_params`), step [s], actuator limits on.
    k0 : int
        Step index at entry; t0 [s] the start time.
    XLR, XST : (stages, 2), (stages, 8) arrays
        The nominal load position and the nominal state (NaN as 0) per stage.
    bnd : (3,) array
        Divergence bounds: position [m], velocity [m/s], rate [rad/s].
    check_every : int
        Steps between divergence checks.
    rec_steps : (T,) int array
        Recorded steps; rec_pos the index of the first one after k0.
    XR : (n, T, 8) array
        The history (written at the recorded steps).
    CNT, FL : (2, n) int, (2, n) float arrays
        Asin- and actuator-saturated steps; min tp and max |phi_L| (updated in place).
    frozen, x_frozen, last_good, dtime, zeno : arrays
        (n,) bool, (n, 8), (8, n), (n,) diverged time [s], (n,) bool: ``_Chunk._check``'s.
    NS, nfrz : (4, n), (n,) bool arrays
        The counters (CNT rows, FL rows) of the runs frozen here, at their freeze, and which.

    Returns
    -------
    int
        g >= 1, the steps taken (the first step start, before the last, where some run has
        tp <= 0, else nsteps). Bits do not depend on the thread count or on BLOCK.
    """
    n = Wa.shape[1]
    nblk = (n + BLOCK - 1) // BLOCK
    W0[...] = Wa
    redo = nsteps > 1             # (one step: no step start inside, nothing to redo)
    s_cnt = CNT.copy() if redo else CNT
    s_fl = FL.copy() if redo else FL
    s_fr = frozen.copy() if redo else frozen
    s_xf = x_frozen.copy() if redo else x_frozen
    s_lg = last_good.copy() if redo else last_good
    s_dt = dtime.copy() if redo else dtime
    s_ns = NS.copy() if redo else NS
    s_nf = nfrz.copy() if redo else nfrz
    got = np.empty(nblk, dtype=np.int64)
    for b in prange(nblk):
        got[b] = _span_block(b * BLOCK, min(n, (b + 1) * BLOCK), Wa, Wb, C, j0, nsteps, P, h, lim, k0, t0, XLR,
                             XST, bnd, check_every, rec_steps, rec_pos, XR, CNT, FL, frozen, x_frozen, last_good,
                             dtime, zeno, NS, nfrz)
    g = got.min()
    if g < nsteps:
        for b in prange(nblk):
            if got[b] != g:                      # went further: redo from the entry state
                lo, hi = b * BLOCK, min(n, (b + 1) * BLOCK)
                Wa[:, lo:hi] = W0[:, lo:hi]
                CNT[:, lo:hi] = s_cnt[:, lo:hi]
                FL[:, lo:hi] = s_fl[:, lo:hi]
                frozen[lo:hi] = s_fr[lo:hi]
                x_frozen[lo:hi] = s_xf[lo:hi]
                last_good[:, lo:hi] = s_lg[:, lo:hi]
                dtime[lo:hi] = s_dt[lo:hi]
                NS[:, lo:hi] = s_ns[:, lo:hi]
                nfrz[lo:hi] = s_nf[lo:hi]
                _span_block(lo, hi, Wa, Wb, C, j0, g, P, h, lim, k0, t0, XLR, XST, bnd, check_every, rec_steps,
                            rec_pos, XR, CNT, FL, frozen, x_frozen, last_good, dtime, zeno, NS, nfrz)
    return g


@njit(cache=True, error_model="numpy", inline="always")
def _acc(y, c, prm, lim):
    """The fused accelerations, tp and flags at the taut state y (8-tuple), stage constants c."""
    return accel_call(y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7], c[0], c[1], c[2], c[3], c[4], c[5], c[6],
                       prm, lim)


@njit(cache=True, error_model="numpy", inline="always")
def _stage(y, a, k):
    """The RK4 stage state y + a k of 8-tuples (each entry as y[j] + a * k[j], no contraction)."""
    return (y[0] + a * k[0], y[1] + a * k[1], y[2] + a * k[2], y[3] + a * k[3], y[4] + a * k[4],
            y[5] + a * k[5], y[6] + a * k[6], y[7] + a * k[7])


@njit(**_NB)
def taut_step(X, hv, C3, cols, P, TS, lim, OUT, G):
    """One classical RK4 step (the arrangement of ``_Chunk._step_mode``) of taut runs.

    X (m, 8) taut states of the chunk columns ``cols`` (m,), hv (m,) step lengths, C3 (3, 7, m)
    the stage constants at t, t + h/2 and t + h; P the (15, n) parameter table, TS (n,) the
    plant's m_L / (m_Q + m_L). Writes the new states into OUT (m, 8) and the guard -T (the
    cable tension T of ``planar.tension`` under the cascade) at the start and the end into
    G (m, 2).
    """
    for k in range(X.shape[0]):
        i = np.int64(cols[k])
        prm = (P[0, i], P[1, i], P[2, i], P[3, i], P[4, i], P[5, i], P[6, i], P[7, i], P[8, i], P[9, i],
               P[10, i], P[11, i], P[12, i], P[13, i], P[14, i])
        h = hv[k]
        hh = 0.5 * h
        c1 = (C3[0, 0, k], C3[0, 1, k], C3[0, 2, k], C3[0, 3, k], C3[0, 4, k], C3[0, 5, k], C3[0, 6, k])
        c2 = (C3[1, 0, k], C3[1, 1, k], C3[1, 2, k], C3[1, 3, k], C3[1, 4, k], C3[1, 5, k], C3[1, 6, k])
        c3 = (C3[2, 0, k], C3[2, 1, k], C3[2, 2, k], C3[2, 3, k], C3[2, 4, k], C3[2, 5, k], C3[2, 6, k])
        y = (X[k, 0], X[k, 1], X[k, 2], X[k, 3], X[k, 4], X[k, 5], X[k, 6], X[k, 7])
        a0, a1, a2, a3, tp0, _, _ = _acc(y, c1, prm, lim)
        k1 = (y[4], y[5], y[6], y[7], a0, a1, a2, a3)
        y2 = _stage(y, hh, k1)
        a0, a1, a2, a3, _, _, _ = _acc(y2, c2, prm, lim)
        k2 = (y2[4], y2[5], y2[6], y2[7], a0, a1, a2, a3)
        y3 = _stage(y, hh, k2)
        a0, a1, a2, a3, _, _, _ = _acc(y3, c2, prm, lim)
        k3 = (y3[4], y3[5], y3[6], y3[7], a0, a1, a2, a3)
        y4 = _stage(y, h, k3)
        a0, a1, a2, a3, _, _, _ = _acc(y4, c3, prm, lim)
        k4 = (y4[4], y4[5], y4[6], y4[7], a0, a1, a2, a3)
        h6 = h / 6.0
        for j in range(8):
            OUT[k, j] = y[j] + h6 * (((k1[j] + 2.0 * k2[j]) + 2.0 * k3[j]) + k4[j])
        _, _, _, _, tp1, _, _ = _acc((OUT[k, 0], OUT[k, 1], OUT[k, 2], OUT[k, 3], OUT[k, 4], OUT[k, 5],
                                      OUT[k, 6], OUT[k, 7]), c3, prm, lim)
        G[k, 0] = -(tp0 * TS[i])
        G[k, 1] = -(tp1 * TS[i])
