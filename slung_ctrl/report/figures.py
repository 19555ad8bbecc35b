"""Figures of the verification report (matplotlib, Agg backend, no pyplot state).

Every figure function takes plain data (python-control loops, simulation results, the
report's mappings) and returns a :class:`matplotlib.figure.Figure`; nothing here writes a
file. Data the report does not hold is computed from the closed-loop spec that was verified
(a :class:`slung_ctrl.control.Cascade` from :func:`slung_ctrl.verify.checks.build_closed_loop`:
its vehicle, gains, split, actuator limits and reference), never from a controller of its own:

* :func:`closed_loop_jacobian` - :func:`slung_ctrl.verify.linear.closed_loop_jacobian`, the very
  function of the verification's eigenvalue check;

* :func:`slice_study` - a grid of initial errors on 2D slices of the error space (e_x-edot_x,
  e_L-e_Q, e_z-edot_z), simulated in one batch with :func:`slung_ctrl.sim.simulate_loop` and
  classified by outcome (the empirical boundary is the contour between the classes);
* :func:`tracking_run` - one closed-loop run from a corner of ``requirements.region``, with the
  quadrotor path (:func:`slung_ctrl.models.planar.quad_position`) and the cable tension
  (:func:`slung_ctrl.models.planar.tension` under :meth:`slung_ctrl.control.Cascade.control`).

Determinism: the slice grid and the tracking run involve no random draw; :func:`to_svg` sets
``svg.hashsalt`` per figure and drops the SVG date, so the same input gives the same bytes.
"""

from __future__ import annotations

import io
import re
from dataclasses import dataclass

import matplotlib

matplotlib.use("Agg")  # the report never opens a window (and must run headless)

import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

from ..models import planar  # noqa: E402
from ..verify.montecarlo import AXIS_CAPS  # noqa: E402
from ..verify.roa import STATE_NAMES  # noqa: E402

__all__ = [
    "RC", "TIER_LABELS", "SLICES", "OUTCOMES", "SliceStudy", "TrackingRun", "symlog_grid", "decay_test_form",
    "closed_loop_jacobian", "slice_initial_errors", "tracking_initial_error",
    "slice_study", "tracking_run", "bode_figure", "nyquist_figure", "step_figure", "pole_figure",
    "region_slices_figure", "tracking_figure", "to_svg", "frequency_response", "relayout",
]

#: matplotlib settings of every report figure (applied with ``matplotlib.rc_context``).
RC = {
    "font.size": 8.0,
    "axes.titlesize": 8.5,
    "axes.labelsize": 8.0,
    "legend.fontsize": 7.0,
    "xtick.labelsize": 7.0,
    "ytick.labelsize": 7.0,
    "axes.grid": True,
    "grid.alpha": 0.35,
    "lines.linewidth": 1.2,
    "svg.fonttype": "none",     # text stays text: searchable, small, no glyph ids shared between SVGs
    "svg.hashsalt": "slung-ctrl",
    "pdf.fonttype": 42,         # mathtext glyphs in the PDF as TrueType subsets (other text: pdf.PDF_RC)
    "path.simplify": True,
    "axes.titley": 1.0,         # a fixed title position: no tight-bbox search per axes at draw time
}
PAGE_WIDTH = 8.27  # [in] A4 width: every figure is a PDF page of this width

TIER_LABELS = {
    "quad_attitude": "tier 1: quadrotor attitude (25)",
    "load_attitude": "tier 2: load attitude (29)",
    "load_position": "tier 3: load position across the cable (35)-(37)",
    "load_position_vertical": "tier 3: load position along the cable (37)",
}
TIER_COLORS = {"quad_attitude": "C0", "load_attitude": "C1", "load_position": "C2", "load_position_vertical": "C3"}

#: the 2D slices of the error space: (horizontal axis, vertical axis) indices of STATE_NAMES,
#: and the keys of requirements.region that bound them.
SLICES = ((0, 4, "load_position", "load_velocity"),
          (2, 3, "load_angle", "quad_angle"),
          (1, 5, "load_position", "load_velocity"))
AXIS_UNITS = ("m", "m", "rad", "rad", "m/s", "m/s", "rad/s", "rad/s")
AXIS_TEX = (r"$e_x$", r"$e_z$", r"$e_L$", r"$e_Q$", r"$\dot e_x$", r"$\dot e_z$", r"$\dot e_L$", r"$\dot e_Q$")

#: outcome codes of a slice run -> (label, marker, colour)
OUTCOMES = {
    0: ("decays at the test rate, taut", "o", "#1a9850"),
    1: ("decays, cable went slack", "D", "#fdae61"),
    2: ("does not decay at the test rate", "x", "#d73027"),
    3: ("diverged", "X", "#000000"),
}
SLICE_GRID = 14         # grid points per axis of a slice (14 x 14 = 196 runs per slice)
SLICE_HORIZON = 10.0    # [s]
SLICE_DT = 5e-3         # [s] RK4 step: every outcome class as with dt = 2e-3 on both examples (fastest pole ~ -45 1/s)
TRACK_RECORD_DT = 0.02  # [s]
TRACK_DT = 1e-2         # [s] RK4 step of the tracking run unless the config asks for a coarser one


# ----------------------------------------------------------------------------- data

@dataclass(frozen=True, slots=True)
class SliceStudy:
    """Simulated initial errors on the 2D slices (one entry per slice, ``SLICES`` order).

    Each slice is an ``n x n`` grid, evenly spaced in symlog coordinates: linear out to the
    certified set's extent ``lin`` and logarithmic from there to the physical cap
    ``AXIS_CAPS`` of :mod:`slung_ctrl.verify.montecarlo`, so it covers the certified set as
    well as the far region where the empirical boundary lies.

    Attributes
    ----------
    axes : tuple of (i, j)
        State indices (``STATE_NAMES``) of each slice.
    grid : tuple of ((n,), (n,)) arrays
        Grid values on the two axes [SI units]; the other six errors are zero.
    outcome : tuple of (n, n) int arrays
        ``outcome[s][a, b]`` is the code (``OUTCOMES``) of the run from
        (grid[s][0][b], grid[s][1][a]).
    final_error : tuple of (n, n, 8) arrays
        The error x(T) - x_ref(T) of each run at the horizon (load angle modulo 2 pi), the
        data the outcome is judged on.
    lin : tuple of (2,) arrays
        Linear range of each axis (the certified set's projection, at least the required box).
    ellipse, shadow : tuple of (2, 2) arrays or None
        The certified set {e^T P e <= 1} restricted to the slice (P[[i, j]][:, [i, j]]) and its
        projection onto the slice (inverse of the (i, j) block of P^-1); None without a certificate.
    box : tuple of (2,) arrays
        Half-widths of ``requirements.region`` on the two axes.
    certified : bool
        Whether a certified P exists.
    form : {"certificate", "linearisation", "region box"}
        Which quadratic form V the decay test uses (see :func:`decay_test_form`).
    rate : float
        Decay rate of the test V(e(T)) <= V(e(0)) exp(-2 rate T) [1/s].
    horizon, dt : float
        Simulated time and RK4 step [s].
    """

    axes: tuple
    grid: tuple
    outcome: tuple
    final_error: tuple
    lin: tuple
    ellipse: tuple
    shadow: tuple
    box: tuple
    certified: bool
    form: str
    rate: float
    horizon: float
    dt: float

    @property
    def runs_per_slice(self) -> int:
        """Number of runs on each slice, n^2.
        """
        return int(self.outcome[0].size)

    def counts(self) -> list[dict]:
        """Per slice: outcome label -> number of runs.

        Returns
        -------
        list of dict
            One ``{label: count}`` per slice.
        """
        return [{OUTCOMES[k][0]: int((o == k).sum()) for k in OUTCOMES} for o in self.outcome]


def closed_loop_jacobian(loop) -> np.ndarray:
    """8x8 Jacobian of the nonlinear closed loop ``loop`` at its reference's start (error
    coordinates): :func:`slung_ctrl.verify.linear.closed_loop_jacobian`, as the verification's
    eigenvalue check.

    Parameters
    ----------
    loop : Cascade
        The closed-loop spec.

    Returns
    -------
    (8, 8) array
        The Jacobian at t = 0.
    """
    from ..verify import linear

    return linear.closed_loop_jacobian(loop)


def decay_test_form(report, loop, required: dict) -> tuple[np.ndarray, float, str]:
    """The quadratic form V = e^T P e and rate of the slice test, and which one it is.

    1. the certified P and its certified rate, when the region is certified;
    2. else the Lyapunov function of the closed-loop Jacobian A at the start,
       A^T P + P A = -I, with the rate it guarantees the linearisation, 1 / (2 lambda_max(P))
       (Vdot = -|e|^2 <= -V / lambda_max(P));
    3. else (A not Hurwitz) a diagonal form scaled by the required region and the required rate.

    Parameters
    ----------
    report : VerifyReport
        Supplies the certified region (``report.region``).
    loop : Cascade
        The closed-loop spec.
    required : dict
        ``requirements.region`` as a dict.

    Returns
    -------
    P : (8, 8) array
        The certified P over its level, the Lyapunov P of the Jacobian, or a diagonal form
        1 / (required half-width)^2.
    rate : float
        The decay rate of the test [1/s].
    form : str
        ``"certificate"``, ``"linearisation"`` or ``"region box"``.
    """
    from scipy.linalg import solve_continuous_lyapunov

    reg = report.region
    if reg is not None and reg.certified and reg.P is not None:
        # the certified set is {e^T P e <= level} (level 1 for the LDI, the shell's own level)
        level = float(reg.level or 1.0)
        return np.asarray(reg.P, float) / level, float(reg.rate or 0.0), "certificate"
    A = closed_loop_jacobian(loop)
    if np.all(np.isfinite(A)) and np.linalg.eigvals(A).real.max() < 0.0:
        P = solve_continuous_lyapunov(A.T, -np.eye(8))
        P = 0.5 * (P + P.T)
        ev = np.linalg.eigvalsh(P)
        if ev.min() > 0.0:
            return P, 0.5 / float(ev.max()), "linearisation"
    pos, vel = required["load_position"], required["load_velocity"]
    aL, aQ = required["load_angle"], required["quad_angle"]
    # rates are scaled like the angles per second: a box, not a certificate
    s = np.maximum(np.array([pos, pos, aL, aQ, vel, vel, aL, aQ], float), 1e-6)
    req = report.settings.requirements if report.settings is not None else {}
    rate = float(req.get("decay_rate", 0.0))
    return np.diag(1.0 / s ** 2), rate, "region box"


def symlog_grid(lin: float, cap: float, n: int) -> np.ndarray:
    """n cell centres evenly spaced in the coordinate s(x) = x/lin (|x| <= lin),
    sign(x) (1 + log10(|x|/lin)) beyond, over [-cap, cap] (matplotlib symlog, linscale 0.9).

    Parameters
    ----------
    lin : float
        The linear range (> 0).
    cap : float
        Half-width of the grid.
    n : int
        Number of cells.

    Returns
    -------
    (n,) array
        The cell centres.
    """
    S = 1.0 + np.log10(cap / lin) if cap > lin else cap / lin
    s = S * (-1.0 + (2.0 * np.arange(n) + 1.0) / n)
    a = np.abs(s)
    return np.sign(s) * np.where(a <= 1.0, a * lin, lin * 10.0 ** (a - 1.0))


def slice_initial_errors(report, loop, required: dict, *, n: int = SLICE_GRID) -> tuple[np.ndarray, list, tuple]:
    """The slices' initial errors E0 (3 n^2, 8) in ``SLICES`` order, each slice's grid and
    bounds, and the decay test (P, rate, form) of :func:`decay_test_form`.

    Parameters
    ----------
    report : VerifyReport
        The report.
    loop : Cascade
        The closed-loop spec.
    required : dict
        ``requirements.region`` as a dict.
    n : int
        Grid points per axis (default ``SLICE_GRID``).

    Returns
    -------
    E0 : (3 n^2, 8) array
        Initial errors.
    meta : list
        Per slice: its grid and bounds, as :func:`slice_study` uses them.
    test : (P, rate, form)
        As :func:`decay_test_form`.
    """
    P, rate, form = decay_test_form(report, loop, required)
    certified = form == "certificate"
    Pinv = np.linalg.inv(P)
    blocks, meta = [], []
    for (i, j, ki, kj) in SLICES:
        box = np.array([required[ki], required[kj]], float)
        Pij = P[np.ix_([i, j], [i, j])]
        shadow = np.linalg.inv(Pinv[np.ix_([i, j], [i, j])])
        ext = np.sqrt(np.diag(Pinv)[[i, j]])                     # projection extent on each axis
        # linear range: the certified extent (at least the required box); without a certificate
        # the level V = 1 has no meaning, so the box alone
        lin = np.maximum(ext, box) if certified else np.where(box > 0, box, ext)
        lin = np.maximum(lin, 1e-9)
        gx = symlog_grid(lin[0], max(AXIS_CAPS[i], 2 * lin[0]), n)
        gy = symlog_grid(lin[1], max(AXIS_CAPS[j], 2 * lin[1]), n)
        X, Y = np.meshgrid(gx, gy)                                # (n, n): rows follow y
        E = np.zeros((n * n, 8))
        E[:, i], E[:, j] = X.ravel(), Y.ravel()
        blocks.append(E)
        meta.append(dict(axes=(i, j), grid=(gx, gy), lin=lin, box=box,
                         ellipse=Pij if certified else None, shadow=shadow if certified else None))
    return np.concatenate(blocks), meta, (P, rate, form)


def slice_study(report, loop, required: dict | None = None, *, n: int = SLICE_GRID,
                horizon: float = SLICE_HORIZON, dt: float = SLICE_DT) -> SliceStudy:
    """Simulate an ``n x n`` grid of initial errors on each slice of ``SLICES``, all in one batch,
    under the closed-loop spec ``loop`` (:func:`slung_ctrl.sim.simulate_loop`).

    ``required``: the required region (``requirements.region`` as a dict); default: the one the
    report records.

    A run "decays" when it did not diverge and V(e(T)) <= V(e(0)) exp(-2 rate T) at the horizon
    T, with V and the rate from :func:`decay_test_form` (angle error modulo 2 pi, as in
    :mod:`slung_ctrl.verify.montecarlo`). The grid is deterministic: no random draw.

    Parameters
    ----------
    report : VerifyReport
        The report.
    loop : Cascade
        The closed-loop spec.
    required : dict, optional
        The required region (``requirements.region`` as a dict); default: the one the report
        records.
    n : int
        Grid points per axis (default ``SLICE_GRID``).
    horizon : float
        Simulated time [s] (default ``SLICE_HORIZON``).
    dt : float
        RK4 step [s] (default ``SLICE_DT``).

    Returns
    -------
    SliceStudy
        Grids and outcomes.
    """
    from ..sim import simulate_loop

    if required is None:
        required = dict(report.region.required) if report.region is not None else {}
    E0, meta, (P, rate, form) = slice_initial_errors(report, loop, required, n=n)
    certified = form == "certificate"
    x_ref0 = loop.reference.feedforward(np.array([0.0]), loop.vehicle).state[0]
    res = simulate_loop(loop, x_ref0[None, :] + E0, horizon, dt, record_dt=horizon / 4.0)
    xr = res.x_ref if res.x_ref.ndim == 3 else res.x_ref[None]
    Ef = res.x[:, -1] - xr[:, -1]
    Ef[:, 2] = np.angle(np.exp(1j * Ef[:, 2]))  # load angle error modulo 2 pi (as verify.montecarlo)
    V0 = np.einsum("bi,ij,bj->b", E0, P, E0)
    V1 = np.einsum("bi,ij,bj->b", Ef, P, Ef)
    finite = np.all(np.isfinite(res.x[:, -1]), axis=1)
    bad = ~finite | res.diverged
    decays = ~bad & (V1 <= V0 * np.exp(-2.0 * rate * horizon))
    code = np.where(bad, 3, np.where(decays, np.where(res.slack, 1, 0), 2))
    outcome = tuple(code[s * n * n:(s + 1) * n * n].reshape(n, n) for s in range(len(SLICES)))
    final = tuple(Ef[s * n * n:(s + 1) * n * n].reshape(n, n, 8) for s in range(len(SLICES)))
    return SliceStudy(axes=tuple(m["axes"] for m in meta), grid=tuple(m["grid"] for m in meta), outcome=outcome,
                      final_error=final,
                      lin=tuple(m["lin"] for m in meta), ellipse=tuple(m["ellipse"] for m in meta),
                      shadow=tuple(m["shadow"] for m in meta), box=tuple(m["box"] for m in meta),
                      certified=certified, form=form, rate=rate, horizon=float(horizon), dt=float(res.dt))


@dataclass(frozen=True, slots=True)
class TrackingRun:
    """One closed-loop run of the report's reference from a corner of ``requirements.region``.

    Attributes
    ----------
    t : (T,) array
        Recorded times [s].
    e0 : (8,) array
        Initial error (order of STATE_NAMES).
    x, x_ref : (T, 8) arrays
        State and nominal state.
    x_q, x_q_ref : (T, 2) arrays
        Quadrotor position and its nominal [m] (paper (1)).
    tension, tension_ref : (T,) arrays
        Cable tension [N] (0 while slack) and its nominal.
    slack : (T,) bool array
    status : int
        :class:`slung_ctrl.sim.batch.Status` flags of the run.
    dt : float
        RK4 step [s].
    """

    t: np.ndarray
    e0: np.ndarray
    x: np.ndarray
    x_ref: np.ndarray
    x_q: np.ndarray
    x_q_ref: np.ndarray
    tension: np.ndarray
    tension_ref: np.ndarray
    slack: np.ndarray
    status: int
    dt: float


def tracking_initial_error(region) -> np.ndarray:
    """e0 (8,) of the tracking run: the all-positive corner of ``region`` (a Region), rates zero.

    Parameters
    ----------
    region : Region
        The required region.

    Returns
    -------
    (8,) array
        e0.
    """
    return np.array([region.load_position, region.load_position, region.load_angle, region.quad_angle,
                     region.load_velocity, region.load_velocity, 0.0, 0.0], float)


def tracking_run(loop, region, horizon: float, *, dt: float = TRACK_DT) -> TrackingRun:
    """Simulate ``loop`` (the closed-loop spec) from x_ref(0) + e0, e0 the all-positive corner of
    ``region`` (:func:`tracking_initial_error`), for ``horizon`` [s] with RK4 step ``dt`` [s].

    The tension is recomputed at the recorded states with the same controller and model
    (:meth:`Cascade.control`, :func:`planar.tension`); the nominal from the flat flag.

    Parameters
    ----------
    loop : Cascade
        The closed-loop spec.
    region : Region
        The required region (its corner is the initial error).
    horizon : float
        Simulated time [s].
    dt : float
        RK4 step [s] (default ``TRACK_DT``).

    Returns
    -------
    TrackingRun
        The recorded run.
    """
    from ..sim import simulate_loop

    veh = loop.vehicle
    horizon, dt = float(horizon), float(dt)
    e0 = tracking_initial_error(region)
    x_ref0 = loop.reference.feedforward(np.array([0.0]), veh).state[0]
    res = simulate_loop(loop, (x_ref0 + e0)[None, :], horizon, dt, record_dt=max(TRACK_RECORD_DT, dt))
    run = res.run(0)
    flag = loop.reference.feedforward(run.t, veh)
    u, _ = loop.control(run.x, loop.nominal(run.t))
    ten = np.where(run.slack_history, 0.0, planar.tension(run.x, u, veh))
    return TrackingRun(t=run.t, e0=e0, x=run.x, x_ref=flag.state, x_q=planar.quad_position(run.x, veh),
                       x_q_ref=flag.x_Q[..., 0, :], tension=ten, tension_ref=flag.tension[..., 0],
                       slack=run.slack_history, status=run.status, dt=run.dt)



# ----------------------------------------------------------------------------- layout

def new_figure(height: float, nrows: int, ncols: int, title: str, *, left: float = 0.72, right: float = 0.22,
            top: float = 0.55, bottom: float = 0.48, hgap: float = 0.6, wgap: float = 0.78):
    """A page-wide Figure with an ``nrows x ncols`` grid laid out by fixed margins [in].

    Fixed margins instead of a layout engine: the layout costs nothing at draw time and
    :func:`relayout` can reserve a caption strip for the PDF page without moving anything
    else.

    Parameters
    ----------
    height : float
        Figure height [in]; the width is ``PAGE_WIDTH``.
    nrows, ncols : int
        Grid of axes.
    title : str
        Figure suptitle.
    left, right, top, bottom : float, optional
        Margins from the figure edges to the grid [in].
    hgap, wgap : float, optional
        Vertical gap between rows and horizontal gap between columns [in].

    Returns
    -------
    fig : matplotlib.figure.Figure
        The figure (not attached to pyplot), its grid stored for :func:`relayout`.
    axes : np.ndarray of matplotlib.axes.Axes
        Shape ``(nrows, ncols)``, always two-dimensional.
    """
    fig = Figure(figsize=(PAGE_WIDTH, height))
    fig._slung_grid = dict(nrows=nrows, ncols=ncols, left=left, right=right, top=top, bottom=bottom,
                           hgap=hgap, wgap=wgap)
    axs = fig.subplots(nrows, ncols, squeeze=False)
    fig.suptitle(title, fontsize=9.5)
    relayout(fig, 0.0)
    return fig, axs


def _g(v: float, pos=None) -> str:
    return "0" if v == 0 else f"{v:g}"


def _plain_ticks(ax, which: str = "x") -> None:
    """Log/symlog axis without minor ticks and with plain "%g" labels: mathtext tick labels
    and dozens of minor ticks per decade are most of a log axis' drawing time."""
    from matplotlib.ticker import FuncFormatter, NullLocator

    for axis in ((ax.xaxis,) if which == "x" else (ax.yaxis,) if which == "y" else (ax.xaxis, ax.yaxis)):
        axis.set_minor_locator(NullLocator())
        axis.set_major_formatter(FuncFormatter(_g))


def relayout(fig: Figure, strip: float) -> None:
    """Re-apply the fixed margins of :func:`new_figure` with ``strip`` inches added at the bottom
    (the figure grows by ``strip``; axes keep their size in inches).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        A figure made by this module.
    strip : float
        Height added at the bottom [in].
    """
    g = getattr(fig, "_slung_grid", None)
    W, H0 = fig.get_size_inches()
    if g is None:
        return
    H = g.setdefault("height", H0) + strip
    fig.set_size_inches(W, H)
    bottom = g["bottom"] + strip
    aw = (W - g["left"] - g["right"] - (g["ncols"] - 1) * g["wgap"]) / g["ncols"]
    ah = (H - g["top"] - bottom - (g["nrows"] - 1) * g["hgap"]) / g["nrows"]
    fig.subplots_adjust(left=g["left"] / W, right=1 - g["right"] / W, top=1 - g["top"] / H, bottom=bottom / H,
                        wspace=g["wgap"] / aw, hspace=g["hgap"] / ah)
    if fig._suptitle is not None:
        fig._suptitle.set_y(1 - 0.12 / H)
        fig._suptitle.set_va("top")
    for leg in fig.legends:
        leg.set_bbox_to_anchor((0.5 * W, strip + 0.05), transform=fig.dpi_scale_trans)


# ----------------------------------------------------------------------------- linear

def _numden(sys) -> tuple[np.ndarray, np.ndarray]:
    return np.asarray(sys.num[0][0], float), np.asarray(sys.den[0][0], float)


def frequency_response(sys, w: np.ndarray) -> np.ndarray:
    """G(jw) of a SISO python-control TransferFunction, shape (len(w),) complex.

    Parameters
    ----------
    sys : control.TransferFunction
        A SISO transfer function.
    w : array_like
        Frequencies [rad/s].

    Returns
    -------
    (len(w),) complex array
        G(jw).
    """
    num, den = _numden(sys)
    s = 1j * np.asarray(w, float)
    return np.polyval(num, s) / np.polyval(den, s)


def _phase_deg(G: np.ndarray) -> np.ndarray:
    """Unwrapped phase [deg], on the branch whose low-frequency end lies in (-360, 0]."""
    ph = np.degrees(np.unwrap(np.angle(G)))
    return ph - 360.0 * np.ceil(ph[0] / 360.0 - 1e-9)


def _freq_range(loop, a: dict) -> np.ndarray:
    """A log grid covering the loop's poles, zeros, crossovers and bandwidth."""
    num, den = _numden(loop.L)
    mags = [abs(p) for p in np.concatenate([np.roots(num), np.roots(den), np.asarray(loop.analysis.poles)]) if abs(p) > 1e-9]
    for k in ("wgc", "wpc", "bandwidth"):
        v = a.get(k)
        if isinstance(v, (int, float)) and np.isfinite(v) and v > 0:
            mags.append(float(v))
    lo, hi = (min(mags), max(mags)) if mags else (0.1, 10.0)
    return np.logspace(np.log10(lo) - 1.5, np.log10(hi) + 1.0, 600)


def _num(a: dict, key: str) -> float:
    v = a.get(key)
    if v is None:
        return float("nan")
    if isinstance(v, str):
        return float(v)  # "inf" / "-inf" of the JSON-friendly mapping
    return float(v)


def bode_figure(loops: dict, tiers: dict, *, title: str) -> Figure:
    """Bode plots of each tier's loop L (and |T| dashed) with the report's margins marked.

    ``loops``: tier -> TierLoop (recomputed with :func:`slung_ctrl.verify.linear.tier_loops`);
    ``tiers``: tier -> the report's analysis mapping (``linear.points[...].tiers``), whose
    margins are the ones drawn and printed.

    Parameters
    ----------
    loops : dict of str to TierLoop
        Tier -> loop.
    tiers : dict
        Tier -> the report's analysis mapping.
    title : str
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    names = [k for k in TIER_LABELS if k in loops]
    fig, axs = new_figure(2.3 * len(names) + 0.7, len(names), 2, title, hgap=0.62)
    for r, name in enumerate(names):
        loop, a = loops[name], dict(tiers.get(name) or {})
        w = _freq_range(loop, a)
        L, T = frequency_response(loop.L, w), frequency_response(loop.T, w)
        mag, ph = 20 * np.log10(np.abs(L)), _phase_deg(L)
        am, ap = axs[r, 0], axs[r, 1]
        am.semilogx(w, mag, color=TIER_COLORS[name], label="|L|")
        am.semilogx(w, 20 * np.log10(np.abs(T)), color="0.45", ls="--", lw=0.9, label="|T|")
        am.axhline(0.0, color="k", lw=0.7)
        ap.semilogx(w, ph, color=TIER_COLORS[name])
        ap.axhline(-180.0, color="k", lw=0.7)
        wgc, pm = _num(a, "wgc"), _num(a, "pm_deg")
        wpc, gm = _num(a, "wpc"), _num(a, "gm_db")
        bw = _num(a, "bandwidth")
        if np.isfinite(wgc) and np.isfinite(pm):
            ph_c = float(_phase_deg(frequency_response(loop.L, np.array([w[0], wgc])))[-1]) \
                if wgc > w[0] else -180.0 + pm
            for ax in (am, ap):
                ax.axvline(wgc, color="C4", lw=0.8, ls=":")
            am.plot([wgc], [0.0], "o", color="C4", ms=4)
            ap.annotate("", xy=(wgc, ph_c), xytext=(wgc, -180.0),
                        arrowprops=dict(arrowstyle="<->", color="C4", lw=1.0))
            ap.text(wgc * 1.15, 0.5 * (ph_c - 180.0), f"PM {pm:.1f} deg\n@ {wgc:.3g} rad/s", color="C4",
                    fontsize=7, va="center")
        if np.isfinite(wpc) and np.isfinite(gm):
            m_c = 20 * np.log10(abs(frequency_response(loop.L, np.array([wpc]))[0]))
            for ax in (am, ap):
                ax.axvline(wpc, color="C5", lw=0.8, ls=":")
            am.annotate("", xy=(wpc, m_c), xytext=(wpc, 0.0), arrowprops=dict(arrowstyle="<->", color="C5", lw=1.0))
            am.text(wpc * 1.15, 0.5 * m_c, f"GM {gm:.1f} dB\n@ {wpc:.3g} rad/s", color="C5", fontsize=7, va="center")
            ap.plot([wpc], [-180.0], "s", color="C5", ms=4)
        elif a.get("stable"):
            am.text(0.02, 0.05, "GM inf (no phase crossover)", transform=am.transAxes, fontsize=7, color="C5")
        if np.isfinite(bw):
            am.plot([bw], [-3.0], "v", color="0.3", ms=4, label=f"bandwidth {bw:.3g} rad/s")
        if not a.get("stable", True):
            am.text(0.5, 0.5, "closed loop UNSTABLE", transform=am.transAxes, color="red", ha="center")
        _plain_ticks(am)
        _plain_ticks(ap)
        am.set_ylabel("magnitude [dB]")
        ap.set_ylabel("phase [deg]")
        am.set_title(TIER_LABELS[name])
        ap.set_title(f"{TIER_LABELS[name].split(':')[0]}: phase of L")
        am.legend(loc="lower left")
        lo = max(np.nanmin(mag), -120.0)
        am.set_ylim(lo - 5, max(np.nanmax(mag), 10.0) + 5)
    for ax in axs[-1]:
        ax.set_xlabel("frequency [rad/s]")
    return fig


def disk_exclusion(gamma_min: float, gamma_max: float) -> tuple[float, float]:
    """Centre (on the real axis) and radius of the region of the Nyquist plane that L(jw) must
    avoid for a disk margin with gain interval [gamma_min, gamma_max]: the image of that gain disk
    under f -> -1/f, whose real-axis intercepts are -1/gamma_min and -1/gamma_max (gamma_max = inf:
    a half plane, returned as radius inf).

    Parameters
    ----------
    gamma_min, gamma_max : float
        The disk margin's gain interval.

    Returns
    -------
    centre : float
        Real-axis centre.
    radius : float
        Radius (inf for a half plane).
    """
    if not np.isfinite(gamma_max) or gamma_min <= 0.0:
        return -0.5 / gamma_min if gamma_min > 0 else -np.inf, np.inf
    a, b = -1.0 / gamma_min, -1.0 / gamma_max
    return 0.5 * (a + b), 0.5 * abs(a - b)


def nyquist_figure(loops: dict, tiers: dict, *, title: str) -> Figure:
    """Nyquist plot of each tier's loop L(jw) (w > 0 solid, w < 0 dashed) with the -1 point and
    the balanced disk margin's exclusion disk (:func:`disk_exclusion`) from the report's values
    (``tiers[name]["loop_shape"]``); the worst frequency is where the curve touches the disk.

    Parameters
    ----------
    loops : dict of str to TierLoop
        Tier -> loop.
    tiers : dict
        Tier -> the report's analysis mapping (with ``loop_shape``).
    title : str
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    names = [k for k in TIER_LABELS if k in loops]
    ncols = 2
    nrows = -(-len(names) // ncols)
    fig, axs = new_figure(3.0 * nrows + 0.7, nrows, ncols, title, hgap=0.5)
    axs = np.atleast_2d(axs)
    for i, name in enumerate(names):
        ax = axs[i // ncols, i % ncols]
        loop, a = loops[name], dict(tiers.get(name) or {})
        shape = a.get("loop_shape") or {}
        disk = dict(shape.get("disk") or {})
        w = _freq_range(loop, a)
        L = frequency_response(loop.L, w)
        col = TIER_COLORS[name]
        ax.plot(L.real, L.imag, color=col, lw=1.1, label="L(jw), w > 0")
        ax.plot(L.real, -L.imag, color=col, lw=0.8, ls="--")
        ax.plot([-1.0], [0.0], "+", color="k", ms=8)
        txt = "closed loop UNSTABLE" if not a.get("stable", True) else "no loop shape"
        if disk:
            gmin, gmax = _num(disk, "gamma_min"), _num(disk, "gamma_max")
            c, r = disk_exclusion(gmin, gmax)
            if np.isfinite(r):
                th = np.linspace(0, 2 * np.pi, 241)
                ax.fill(c + r * np.cos(th), r * np.sin(th), color="C3", alpha=0.18, lw=0)
                ax.plot(c + r * np.cos(th), r * np.sin(th), color="C3", lw=0.8, label="disk-margin exclusion")
            wd = _num(disk, "w")
            if np.isfinite(wd) and wd > 0:
                Lw = frequency_response(loop.L, np.array([wd]))[0]
                ax.plot([Lw.real], [Lw.imag], "o", color="C3", ms=4)
            txt = (f"alpha {_num(disk, 'alpha'):.3g}: DGM {_num(disk, 'gain_db'):.3g} dB, "
                   f"DPM {_num(disk, 'phase_deg'):.3g} deg\nMs {_num(shape, 'ms'):.3g}, Mt {_num(shape, 'mt'):.3g}")
        ax.text(0.02, 0.03, txt, transform=ax.transAxes, fontsize=7, va="bottom")
        ax.set_xlim(-3.0, 1.5)
        ax.set_ylim(-2.5, 2.5)
        ax.set_aspect("equal", adjustable="box")
        ax.axhline(0.0, color="0.6", lw=0.5)
        ax.axvline(0.0, color="0.6", lw=0.5)
        ax.set_title(TIER_LABELS[name], fontsize=8)
        ax.set_xlabel("Re L")
        ax.set_ylabel("Im L")
        if i == 0:
            ax.legend(loc="upper left", fontsize=6)
    for j in range(len(names), nrows * ncols):
        axs[j // ncols, j % ncols].set_visible(False)
    return fig


def _step_horizon(T) -> float:
    import control as ct

    p = np.asarray(ct.poles(T), complex)
    slow = np.min(np.abs(p.real[p.real < 0])) if np.any(p.real < 0) else 1.0
    return float(np.clip(8.0 / slow, 0.05, 400.0))


def step_figure(loops: dict, *, title: str) -> Figure:
    """Unit-step responses of each tier's command response T with the 2 % settling band.

    Parameters
    ----------
    loops : dict of str to TierLoop
        Tier -> loop.
    title : str
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    import control as ct

    names = [k for k in TIER_LABELS if k in loops]
    fig, axs = new_figure(5.6, 2, 2, title, hgap=0.72)
    axs = axs.ravel()
    for ax, name in zip(axs, names):
        T = loops[name].T
        t = np.linspace(0.0, _step_horizon(T), 800)
        y = np.asarray(ct.step_response(T, T=t).outputs, float).reshape(-1)
        yf = float(np.real(ct.dcgain(T)))
        ax.plot(t, y, color=TIER_COLORS[name])
        ax.axhline(yf, color="k", lw=0.7)
        ax.axhspan(yf * 0.98, yf * 1.02, color="0.85", zorder=0)
        outside = np.flatnonzero(np.abs(y - yf) > 0.02 * abs(yf))
        ts = t[outside[-1] + 1] if outside.size and outside[-1] + 1 < t.size else (np.nan if outside.size else 0.0)
        over = 100.0 * (y.max() - yf) / abs(yf) if yf else np.nan
        ax.set_title(TIER_LABELS[name])
        ax.text(0.98, 0.05, f"overshoot {max(over, 0.0):.1f} %\n2 % settling {ts:.3g} s", transform=ax.transAxes,
                ha="right", va="bottom", fontsize=7)
        ax.set_xlabel("time [s]")
        ax.set_ylabel("output / command")
    for ax in axs[len(names):]:
        ax.set_visible(False)
    return fig


def pole_figure(loops: dict, closed_loop_eigenvalues, *, title: str) -> Figure:
    """Closed-loop poles of every tier and of the full 8-state closed loop (with a zoom).

    Parameters
    ----------
    loops : dict of str to TierLoop
        Tier -> loop.
    closed_loop_eigenvalues : sequence of (re, im) or None
        Eigenvalues of the 8-state closed loop [1/s].
    title : str
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    import control as ct

    fig, axs = new_figure(4.3, 1, 2, title, bottom=0.95)
    axs = axs.ravel()
    eig = np.array([complex(r, i) for r, i in (closed_loop_eigenvalues or [])], complex)
    allp = [eig]
    for ax in axs:
        for name in (k for k in TIER_LABELS if k in loops):
            p = np.asarray(ct.poles(loops[name].T), complex)
            allp.append(p)
            ax.plot(p.real, p.imag, "o", mfc="none", color=TIER_COLORS[name], ms=6, label=TIER_LABELS[name])
        if eig.size:
            ax.plot(eig.real, eig.imag, "x", color="k", ms=6, label="8-state closed loop (Jacobian)")
        ax.axvline(0.0, color="k", lw=0.7)
        ax.axhline(0.0, color="k", lw=0.7)
        ax.set_xlabel("Re s [1/s]")
        ax.set_ylabel("Im s [rad/s]")
    axs[0].set_title("all poles")
    flat = np.concatenate(allp) if allp else np.zeros(0)
    big = np.max(np.abs(flat)) if flat.size else 1.0
    small = flat[np.abs(flat) < 0.1 * big]
    r = 1.3 * np.max(np.abs(small)) if small.size else 0.1 * big
    r = max(r, 1e-6)
    axs[1].set_xlim(-r, 0.25 * r)
    axs[1].set_ylim(-r, r)
    axs[1].set_title(f"zoom |s| < {r:.3g}")
    # damping-ratio rays zeta = 0.3, 0.7 in the zoom
    for z in (0.3, 0.7):
        a = np.arccos(z)
        axs[1].plot([0, -r * np.cos(a)], [0, r * np.sin(a)], color="0.6", lw=0.6, ls="--")
        axs[1].plot([0, -r * np.cos(a)], [0, -r * np.sin(a)], color="0.6", lw=0.6, ls="--")
        axs[1].text(-r * np.cos(a) * 0.95, r * np.sin(a) * 0.95, f"zeta {z}", fontsize=6, color="0.4")
    h, lab = axs[0].get_legend_handles_labels()
    fig.legend(h, lab, loc="lower center", ncol=3, fontsize=6.5)
    relayout(fig, 0.0)  # anchors the legend
    return fig


def range_margins_figure(rng: dict, required: dict, *, title: str) -> Figure:
    """Phase margin, gain margin and steady load offset of every analysed plant of a vehicle
    range (``report.linear.range``, from the verification), plants ordered by their smallest
    normalised margin (worst first), with the required values dashed.

    Parameters
    ----------
    rng : dict
        ``report.linear.range``: ``points`` (per plant ``min_margin``, ``values``, ``parameters``)
        and ``uncertain`` (the parameters named in the worst plant's title).
    required : dict
        The requirements (``phase_margin_deg``, ``gain_margin_db``, ``mass_error.max_offset`` [m]).
    title : str
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
        Three panels: PM [deg], GM [dB] per tier, steady load offset [m].
    """
    pts = sorted(rng["points"], key=lambda r: r["min_margin"])
    x = np.arange(len(pts))
    fig, axs = new_figure(4.6, 1, 3, title, bottom=1.1, wgap=0.7)
    axs = axs.ravel()
    for ax, (suffix, req, unit) in zip(axs[:2], ((".phase_margin", required.get("phase_margin_deg"), "PM [deg]"),
                                                  (".gain_margin", required.get("gain_margin_db"), "GM [dB]"))):
        for name in TIER_LABELS:
            v = np.array([r["values"].get(f"hover.{name}{suffix}", np.nan) for r in pts], float)
            v = np.where(np.isfinite(v), v, np.nan)
            ax.plot(x, v, "o-", ms=3, lw=0.8, color=TIER_COLORS[name], label=TIER_LABELS[name])
        if req is not None:
            ax.axhline(float(req), color="k", ls="--", lw=0.8)
        ax.set_ylabel(unit)
    off = np.array([r["values"].get("hover.offset", np.nan) for r in pts], float)
    axs[2].plot(x, np.where(np.isfinite(off), off, np.nan), "o-", ms=3, lw=0.8, color="k")
    me = required.get("mass_error") or {}
    if me.get("max_offset") is not None:
        axs[2].axhline(float(me["max_offset"]), color="k", ls="--", lw=0.8)
    axs[2].set_ylabel("steady load offset [m]")
    names = [k for k in rng.get("uncertain", [])]
    for ax in axs:
        ax.set_xlabel("plant (worst first)")
    if pts and names:
        axs[0].set_title("worst: " + ", ".join(f"{k}={pts[0]['parameters'][k]:.3g}" for k in names), fontsize=7)
    h, lab = axs[0].get_legend_handles_labels()
    fig.legend(h, lab, loc="lower center", ncol=2, fontsize=6.5)
    relayout(fig, 0.0)
    return fig


# ----------------------------------------------------------------------------- region

def _ellipse_points(M: np.ndarray, n: int = 181) -> np.ndarray:
    """Boundary {y : y^T M y = 1} of a 2x2 PD form, shape (n, 2)."""
    th = np.linspace(0.0, 2.0 * np.pi, n)
    d = np.stack([np.cos(th), np.sin(th)], axis=1)
    r = 1.0 / np.sqrt(np.einsum("ni,ij,nj->n", d, M, d))
    return d * r[:, None]


def _symlog_ticks(lin: float, cap: float) -> list[float]:
    t = [0.0, lin]
    k = int(np.ceil(np.log10(lin * 3.0)))
    while 10.0 ** k <= cap * 1.0001:
        t.append(10.0 ** k)
        k += 1
    return sorted(set(t) | {-v for v in t})


def region_slices_figure(study: SliceStudy) -> Figure:
    """The certified set on each slice with the simulated grid coloured by outcome.

    Axes are symlog with the linear range set to the certified set's extent, so the ellipse
    is drawn undistorted and the far grid (out to the physical caps) stays visible; the
    empirical boundary is the 0.5 contour of "decays" on the grid.

    Parameters
    ----------
    study : SliceStudy
        The simulated slices.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    from matplotlib.ticker import FixedLocator, FuncFormatter, NullLocator

    n = len(study.axes)
    fig, axs = new_figure(4.0, 1, n, f"2D slices of the error space: certified set and a {study.outcome[0].shape[0]} x "
                       f"{study.outcome[0].shape[1]} grid of simulated initial errors per slice "
                       f"({study.horizon:g} s)", bottom=1.15, wgap=0.72, left=0.68)
    axs = axs.ravel()
    handles = {}
    for s, ax in enumerate(axs):
        i, j = study.axes[s]
        box, lin = study.box[s], study.lin[s]
        if study.ellipse[s] is not None:
            E = _ellipse_points(study.ellipse[s])
            Sh = _ellipse_points(study.shadow[s])
            h, = ax.plot(E[:, 0], E[:, 1], color="C0", lw=1.6, zorder=4)
            handles["certified set (slice)"] = h
            h, = ax.plot(Sh[:, 0], Sh[:, 1], color="C0", lw=0.8, ls="--", zorder=4)
            handles["certified set (projection)"] = h
        bx = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1], [-1, -1]], float) * box
        h, = ax.plot(bx[:, 0], bx[:, 1], color="C4", lw=1.0, zorder=4)
        handles["required region"] = h
        gx, gy = study.grid[s]
        X, Y = np.meshgrid(gx, gy)
        oc = study.outcome[s]
        for k, (label, marker, color) in OUTCOMES.items():
            m = oc == k
            if m.any():
                h = ax.scatter(X[m], Y[m], s=10, marker=marker, c=color, linewidths=0.8, zorder=3,
                               edgecolors="none" if marker in ("o", "D") else None)
                handles[label] = h
        ok = (oc <= 1).astype(float)
        if 0.0 < ok.mean() < 1.0:
            ax.contour(gx, gy, ok, levels=[0.5], colors="k", linewidths=0.9, linestyles="-.", zorder=5)
            handles["empirical boundary"] = Line2D([], [], color="k", lw=0.9, ls="-.")
        ax.set_xscale("symlog", linthresh=float(lin[0]), linscale=0.9)   # linscale 0.9: as symlog_grid
        ax.set_yscale("symlog", linthresh=float(lin[1]), linscale=0.9)
        for axis, l, g in ((ax.xaxis, lin[0], gx), (ax.yaxis, lin[1], gy)):
            cap = float(np.max(np.abs(g)))
            axis.set_major_locator(FixedLocator(_symlog_ticks(float(l), cap)))
            axis.set_minor_locator(NullLocator())
            axis.set_major_formatter(FuncFormatter(lambda v, pos=None: "0" if v == 0 else f"{v:.2g}"))
        ax.set_xlim(-1.08 * np.max(np.abs(gx)), 1.08 * np.max(np.abs(gx)))
        ax.set_ylim(-1.08 * np.max(np.abs(gy)), 1.08 * np.max(np.abs(gy)))
        ax.set_xlabel(f"{AXIS_TEX[i]} [{AXIS_UNITS[i]}]")
        ax.set_ylabel(f"{AXIS_TEX[j]} [{AXIS_UNITS[j]}]")
        ax.set_title(f"{STATE_NAMES[i]} - {STATE_NAMES[j]} (others 0)")
        ax.tick_params(axis="x", labelrotation=45)
    fig.legend(list(handles.values()), list(handles.keys()), loc="lower center", ncol=3, fontsize=6.5)
    relayout(fig, 0.0)  # anchors the legend
    return fig


# ----------------------------------------------------------------------------- tracking

def tracking_figure(run: TrackingRun, *, title: str) -> Figure:
    """Load path, quadrotor path, swing angle and cable tension of one closed-loop run.

    Parameters
    ----------
    run : TrackingRun
        The run.
    title : str
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    fig, axs = new_figure(6.4, 2, 2, title, hgap=0.7)
    (a, b), (c, d) = axs
    x, xr = run.x, run.x_ref
    a.plot(xr[:, 0], xr[:, 1], "k--", lw=0.9, label="reference")
    a.plot(x[:, 0], x[:, 1], color="C0", label="load")
    a.plot(x[:1, 0], x[:1, 1], "o", color="C0", ms=4, label="start")
    a.set_title("load path")
    a.set_xlabel(r"$x_L$ [m]")
    a.set_ylabel(r"$z_L$ [m]")
    b.plot(run.x_q_ref[:, 0], run.x_q_ref[:, 1], "k--", lw=0.9, label="nominal")
    b.plot(run.x_q[:, 0], run.x_q[:, 1], color="C1", label="quadrotor")
    b.plot(run.x_q[:1, 0], run.x_q[:1, 1], "o", color="C1", ms=4, label="start")
    b.set_title("quadrotor path")
    b.set_xlabel(r"$x_Q$ [m]")
    b.set_ylabel(r"$z_Q$ [m]")
    c.plot(run.t, np.degrees(x[:, 2]), color="C0", label=r"$\phi_L$ (swing)")
    c.plot(run.t, np.degrees(xr[:, 2]), "k--", lw=0.9, label=r"$\phi_L^d$")
    c.plot(run.t, np.degrees(x[:, 3]), color="C1", lw=0.9, label=r"$\phi_Q$")
    c.set_title("swing and roll angles")
    c.set_xlabel("time [s]")
    c.set_ylabel("angle [deg]")
    d.plot(run.t, run.tension, color="C2", label="tension")
    d.plot(run.t, run.tension_ref, "k--", lw=0.9, label="nominal")
    if run.slack.any() or np.min(run.tension) < 0.2 * np.max(np.abs(run.tension_ref)):
        d.axhline(0.0, color="r", lw=0.7)
    if run.slack.any():
        d.fill_between(run.t, 0, 1, where=run.slack, transform=d.get_xaxis_transform(), color="r", alpha=0.15,
                       label="slack")
    d.set_title("cable tension")
    d.set_xlabel("time [s]")
    d.set_ylabel("T [N]")
    for ax, loc in ((a, "upper right"), (b, "upper right"), (c, "upper right"), (d, "lower right")):
        ax.legend(loc=loc)
        ax.ticklabel_format(useOffset=False, axis="both", style="sci", scilimits=(-3, 4))
    return fig


# ----------------------------------------------------------------------------- output

_SVG_HEAD = re.compile(r"^.*?(?=<svg\b)", re.S)
_SVG_META = re.compile(r"<metadata>.*?</metadata>\s*", re.S)
_SVG_NS = re.compile(r'\s+xmlns(?::xlink)?="[^"]*"')


def to_svg(fig: Figure, salt: str) -> str:
    """The figure as an SVG fragment for inline HTML: no XML prolog, no metadata, no namespaces.

    ``salt`` seeds matplotlib's element ids (``svg.hashsalt``, so they repeat exactly between
    runs) and prefixes every id, so ids stay unique across the figures of one page. HTML5
    parsers put ``<svg>`` and ``xlink:href`` in their namespaces without the declarations,
    which name http URLs.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    salt : str
        Seed and prefix of the element ids.

    Returns
    -------
    str
        The ``<svg>`` element.
    """
    buf = io.StringIO()
    with matplotlib.rc_context({"svg.hashsalt": f"slung-ctrl-{salt}"}):
        fig.savefig(buf, format="svg", metadata={"Date": None, "Creator": None, "Format": None, "Type": None})
    s = _SVG_HEAD.sub("", buf.getvalue(), count=1)
    s = _SVG_META.sub("", s, count=1)
    head, rest = s.split(">", 1)
    s = _SVG_NS.sub("", head) + ">" + rest
    # matplotlib numbers its group ids per figure (figure_1, axes_1, ...): prefix every id and
    # every reference to one, so the ids stay unique across the figures of one HTML page
    pre = re.sub(r"[^A-Za-z0-9_-]", "-", salt) + "-"
    s = re.sub(r'\bid="', f'id="{pre}', s)
    s = s.replace("url(#", f"url(#{pre}").replace('xlink:href="#', f'xlink:href="#{pre}')
    return s
