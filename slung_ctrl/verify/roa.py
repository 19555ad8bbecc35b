"""Certified region of attraction of the full 8-state closed loop about a hover or a moving
reference.

For a moving reference the error dynamics depend on the nominal quantities of the reference
(:class:`.closed_loop.Nominal`); they enter the enclosures below as intervals covering the
whole reference, so one certificate holds at every time (the error dynamics vanish at e = 0
at every time, which is all the mean-value argument needs).

Method (a quadratic V on a linear differential inclusion, every step rigorous):

1. Box. A box ``|e_k| <= b_k`` of error states around the reference. Over the box the
   Jacobian of the nonlinear closed loop (:mod:`.closed_loop`) is enclosed entrywise by
   interval arithmetic with outward rounding (:mod:`.interval`): J(e) in [Ac - R, Ac + R].
   By the integral mean-value theorem F(e) = (int_0^1 J(s e) ds) e = A(e) e with A(e) in the
   same interval matrix, because the box is convex and contains 0 and e.
   The saturated asin of (29), w = asin(sat(v)), is not Lipschitz at |v| = 1, so it enters as a
   sector: w = theta v with theta in
   [1, asin(v_max)/v_max] when v_max <= 1 and [pi/(2 v_max), pi/2] beyond, v_max = max |v| over
   the box. For each fixed theta the rest is smooth and vanishes at 0, so the mean-value
   argument holds with theta as one more interval parameter: the certificate covers what the
   controller really does when (30) is violated, instead of stopping at |v| < 1.
2. Assumptions of the model and controller, checked by intervals over the whole box:
   tension T > 0 (the taut model holds), A_2 > 0 (phi_L^d = atan(-A_1/A_2) is continuous),
   f_min <= f <= f_max and |M| <= M_max when the vehicle has actuator limits (so that no limit
   is active and the unsaturated closed loop is the one certified).
3. LMI. With V = e^T P e, row i of the uncertainty gives 2 (P e)_i (Delta_i e) <=
   (P e)_i^2 / tau_i + tau_i rho_i sum_j r_ij e_j^2 (Young and Cauchy-Schwarz, rho_i = sum_j r_ij),
   so Vdot + 2 lambda V <= 0 on the box follows from the LMI in (P, tau)

       [[Ac^T P + P Ac + 2 lambda P + sum_i tau_i rho_i diag(r_i),  P E],
        [E^T P,                                                 -diag(tau)]]  <=  0,

   with E the columns of the uncertain rows. The level set {e^T P e <= 1} must lie in the box
   ([[P, e_k], [e_k^T, b_k^2]] >= 0) and contain the required region scaled by t (its vertices
   v satisfy t^2 v^T P v <= 1); the SDP maximises t. An outer search over the box size
   trades tighter Jacobian bounds (small box) against room for the level set (large box).
4. Re-check. The returned P and tau are re-checked with numpy, independently of the solver:
   eigenvalues of the LMI matrix, of P and of the box-containment matrices with a margin far
   above rounding error; only then is the certificate ``certified``.

Over a box of plants (``plant``, a :class:`slung_ctrl.params.PlantRange`; the controller keeps
its nominal model). The plant parameters m_Q', m_L', l', J_Q', k_f are interval variables of
every enclosure above, exactly like the reference's nominal quantities (constants with zero
gradient, :class:`.closed_loop.PlantParams`), so one enclosure holds for every plant of the box.
A mismatched plant no longer has its equilibrium at e = 0 (:mod:`.robust`: the load settles
off the reference), so the certificate is not "V(e) decays" but a contraction argument that
holds for each plant about its own equilibrium, without knowing it:

a. Centre and box. The set is S = {(e - c)^T P (e - c) <= 1} with a centre c (the hover
   equilibrium of the box's middle plant, a guess; nothing below assumes it is exact) inside
   the box B = c + [-b, b]; all enclosures are over B x (parameter box).
b. Contraction. The LMI of step 3 on the interval hull of the Jacobian over B gives, for any
   two states e1, e2 of B and any one plant p: F_p(e1) - F_p(e2) = A (e1 - e2) with A in the
   hull (mean value theorem on the segment, which lies in the convex B), hence
   d/dt |e1 - e2|_P^2 <= -2 lambda |e1 - e2|_P^2 while both stay in B. The asin of (29) enters
   by the secant between two arbitrary points (not from 0), in [1, 1/sqrt(1 - v_max^2)]: the
   box must keep |v| < 1 (no saturation) under a range. J_Q / J_Q' scales row 7 only, so for
   one plant the pair's matrix is bilinear in (J_Q / J_Q', secant): a convex combination of its
   values at the four corners, each inside that corner's hull (the LMI is posed at all four).
c. Invariance. d = F_p(c) is enclosed by intervals over the parameter box (rows 0-3 are
   zero: c has zero rates). On the boundary of S, V-dot = 2 (e - c)^T P (d + A (e - c))
   <= -2 lambda + 2 sqrt(d^T P d) < 0 when d^T P d < lambda^2 for every vertex of the d box (a
   convex function of d is largest at a vertex): an LMI-linear constraint on P in the SDP.
   So S is forward invariant for every plant of the box.
d. Conclusion, for every plant p of the box: the time-h flow map is a contraction of S in the
   P-norm (factor exp(-lambda h)), so at a hover reference, by Banach's fixed point theorem,
   the plant has exactly one equilibrium e*(p) in S and every trajectory from S converges to
   it: |e(t) - e*(p)|_P <= exp(-lambda t) |e(0) - e*(p)|_P. The set S contains the equilibria
   of all plants of the box and t x requirements.region about the reference (t from the
   shifted vertices, exactly). For a moving reference (time-varying field, enclosed over the
   whole reference) there is no equilibrium; what is proved is that S is invariant and any two
   trajectories of one plant from S approach each other at that rate (for the nominal plant,
   e = 0 is one of them, so its error decays at that rate).
e. Vertex re-check (:func:`recheck_vertices`). Each vertex plant of the box is re-derived on its
   own (point parameters): its own Jacobian hull, re-centred on the certificate's midpoints
   (radius |A_c^v - A_c| + R^v, so a vertex hull that pokes out of the certificate's is
   re-checked with the larger radius), must pass the LMI re-check by eigenvalues with the
   certificate's P and tau; its own d must meet the invariance bound; its own box assumptions
   must hold. The certificate over the range is rejected (inconclusive) if any vertex fails.
"""

from __future__ import annotations

import dataclasses
import itertools
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..params import Gains, Region, Vehicle
from . import interval as iv
from .closed_loop import HOVER, Nominal, PlantParams, hover_closed_loop, hover_quantities, sector_w
from .linear import hover_state_matrix

__all__ = ["RoaCertificate", "interval_jacobian", "jacobian_hull", "box_assumptions", "certify_hover", "recheck",
           "region_vertices", "STATE_NAMES", "disturbance", "recheck_vertices", "shifted_region_factor", "plant_vertices",
           "pair_theta", "load_ldi", "SDP_STRICT"]

STATE_NAMES = ("e_x", "e_z", "e_L", "e_Q", "edot_x", "edot_z", "edot_L", "edot_Q")
UNCERTAIN_ROWS = (4, 5, 6, 7)       # rows 0-3 are the exact kinematics e' = edot
RECHECK_REL_MARGIN = 1e-8           # re-check margin relative to the matrix norm (rounding ~1e-15)
SDP_STRICT = 1e-6                   # strictness of the SDPs' LMIs, relative to the LDI's norm
#: Clarabel's settings for the certificates' SDPs, set explicitly: these are Clarabel 0.11's
#: defaults, pinned so that a release with other defaults cannot move a certificate. The LMIs are
#: posed strictly by 1e-6 of the LDI's norm (``eps``), 100 x above tol_feas, so an accepted point
#: normally clears the re-check's RECHECK_REL_MARGIN; the re-check, not the solver, decides.
CLARABEL_SETTINGS = dict(tol_gap_abs=1e-8, tol_gap_rel=1e-8, tol_feas=1e-8, tol_infeas_abs=1e-8,
                         tol_infeas_rel=1e-8, tol_ktratio=1e-6, max_iter=200)
#: Solves of a run that may try to capture the SDP's replay (:class:`_Sdp`, :mod:`.conic_replay`).
SDP_CAPTURE_TRIES = 3


class EllipsoidSet:
    """Geometry of a certified set {e^T P e <= 1} (``P`` supplied by the subclass): shared by the
    LDI certificate here and the shell certificate's view in :mod:`.checks`."""

    __slots__ = ()

    def axis_extent(self) -> np.ndarray:
        """Largest |e_k| on each axis alone inside the set (others zero): 1/sqrt(P_kk).

        Returns
        -------
        (8,) array
            Half-widths of the set along each error axis (state order of ``STATE_NAMES``).
        """
        return 1.0 / np.sqrt(np.diag(self.P))

    def projection_extent(self) -> np.ndarray:
        """Largest |e_k| anywhere in the set: sqrt((P^-1)_kk).

        Returns
        -------
        (8,) array
            Half-widths of the set's projection on each error axis.
        """
        return np.sqrt(np.diag(np.linalg.inv(self.P)))

    def contains(self, E: np.ndarray) -> np.ndarray:
        """Whether error states E (..., 8) lie in the certified set (about its centre, if any).

        Parameters
        ----------
        E : (..., 8) array
            Error states e = x - x^d.

        Returns
        -------
        (...) bool array
            (e - c)^T P (e - c) <= 1, with c = 0 when the set has no centre.
        """
        E = np.asarray(E, float)
        c = getattr(self, "centre", None)
        if c is not None:
            E = E - c
        return np.einsum("...i,ij,...j->...", E, self.P, E) <= 1.0


@dataclass(frozen=True, slots=True)
class RoaCertificate(EllipsoidSet):
    """A certified sublevel set {e^T P e <= 1} of the hover closed loop, or why there is none.

    status: "certified", "not_certified" (no certificate exists in the searched family, e.g.
    unstable gains or an infeasible LMI) or "inconclusive" (solver failure or re-check failure).
    rate: the certified exponential decay rate lambda of V (e decays like exp(-lambda t)).
    region_factor: t such that t x requirements.region lies inside the level set (>= 1 passes).
    box_halfwidths: the interval-arithmetic box b (state order of STATE_NAMES).
    centre: None (the set is about e = 0) or, over a box of plants, the centre c of the set
    {(e - c)^T P (e - c) <= 1} and of the box c + [-b, b] (module docstring, a-e).
    over_range: over a box of plants, what was proved and the vertex re-check; else empty.

    Attributes
    ----------
    status : str
        ``"certified"``, ``"not_certified"`` or ``"inconclusive"``.
    P : (8, 8) array or None
        The set {(e - c)^T P (e - c) <= 1}.
    tau : array or None
        S-procedure multipliers of the LMIs, one array per LDI vertex (sector vertex, and J_Q'
        vertex over a box of plants).
    rate : float
        Certified decay rate lambda [1/s].
    region_factor : float
        t with t x requirements.region inside the set (>= 1 passes).
    box_halfwidths : (8,) array or None
        The interval-arithmetic box b.
    assumptions : dict
        :func:`box_assumptions` over the box (tension, A_2, asin argument, thrust and moment).
    recheck : dict
        :func:`recheck` margins.
    solver, solver_status : str
        The LMI solver and its last status.
    solve_time : float
        Wall-clock time of the search [s].
    detail : str
        Why it is (not) certified.
    centre : (8,) array or None
        The centre c of the set and of the box (over a box of plants); None: c = 0.
    over_range : dict
        Over a box of plants, what was proved and :func:`recheck_vertices`; else empty.
    """

    status: str
    P: np.ndarray | None = None
    tau: np.ndarray | None = None
    rate: float = 0.0
    region_factor: float = 0.0
    box_halfwidths: np.ndarray | None = None
    assumptions: dict = field(default_factory=dict)
    recheck: dict = field(default_factory=dict)
    solver: str = ""
    solver_status: str = ""
    solve_time: float = 0.0
    detail: str = ""
    centre: np.ndarray | None = None
    over_range: dict = field(default_factory=dict)

    @property
    def certified(self) -> bool:
        """True when ``status == "certified"``.
        """
        return self.status == "certified"


def region_vertices(region: Region) -> np.ndarray:
    """Vertices (64, 8) of the required region: per-axis position and velocity errors and the
    two angles, angle rates zero.

    Parameters
    ----------
    region : Region
        Half-widths: load position [m], load velocity [m/s], load and quad angles [rad].

    Returns
    -------
    (64, 8) array
        The 2^6 corners, in the error-state order.
    """
    r = region
    vals = [(-r.load_position, r.load_position), (-r.load_position, r.load_position),
            (-r.load_angle, r.load_angle), (-r.quad_angle, r.quad_angle),
            (-r.load_velocity, r.load_velocity), (-r.load_velocity, r.load_velocity)]
    out = np.zeros((64, 8))
    for k, combo in enumerate(itertools.product(*vals)):
        out[k, [0, 1, 2, 3, 4, 5]] = combo
    return out


def pair_theta(v) -> iv.Interval:
    """Range of the secant slope of asin between any two points of v's range (not from 0):
    [1, 1/sqrt(1 - v_max^2)] by the mean value theorem (asin' = 1/sqrt(1 - x^2) >= 1); no bound
    once |v| may reach 1 (ZeroDivisionError), so under a parameter range the box keeps (29)
    unsaturated.

    Parameters
    ----------
    v : Interval, IDual or float
        Enclosure of the asin argument v of (29) over the box.

    Returns
    -------
    Interval
        [1, 1/sqrt(1 - v_max^2)], the upper end rounded up.

    Raises
    ------
    ZeroDivisionError
        When |v| may reach 1 on the box.
    """
    vr = v.v if isinstance(v, iv.IDual) else iv.Interval.of(v)
    vmax = float(max(abs(vr.lo), abs(vr.hi)))
    if not vmax < 1.0:
        raise ZeroDivisionError("the asin argument of (29) may reach 1 on the box: no secant bound between two "
                                "states (parameter range)")
    return iv.Interval(1.0, float(iv.round_up(1.0 / np.sqrt(iv.round_down(1.0 - vmax * vmax)), 4)))


def _box_variables(b, centre, dual: bool):
    b = np.asarray(b, float)
    c = np.zeros_like(b) if centre is None else np.asarray(centre, float)
    lo, hi = iv.round_down(c - b), iv.round_up(c + b)
    return iv.variables(lo, hi) if dual else [iv.Interval(lo[k], hi[k]) for k in range(b.size)]


def interval_jacobian(b: np.ndarray, vehicle: Vehicle, gains: Gains, split: str,
                      ref: Nominal = HOVER, plant: PlantParams | None = None, centre: np.ndarray | None = None,
                      theta: iv.Interval | None = None) -> list:
    """Interval LDI over the box |e - centre| <= b (and every nominal in ``ref``'s intervals,
    and every plant of ``plant``'s intervals): a list of (Ac, R) interval matrices, one per
    vertex of the asin sector theta (the Jacobian is affine in theta, so the two vertices span
    it); with an uncertain J_Q' also one per vertex of J_Q / J_Q' (``PlantParams.inertia_vertices``,
    the Jacobian is linear in it), r-major. With ``plant`` the sector is the secant between any two states (:func:`pair_theta`),
    which the contraction argument needs; ``theta`` overrides the sector (the vertex re-check
    uses the certificate's).

    Parameters
    ----------
    b : (8,) array
        Half-widths of the box of error states.
    vehicle : Vehicle
        The controller's model (and the plant when ``plant`` is None).
    gains : Gains
        The cascade's gains.
    split : str
        ``"paper"`` or ``"mass_weighted"``.
    ref : Nominal
        The nominal (default ``HOVER``).
    plant : PlantParams or None
        The box of true plants as intervals; None: the plant is ``vehicle``.
    centre : (8,) array or None
        Centre c of the box; None: 0.
    theta : Interval or None
        The asin sector to use; None: derived from the box as above.

    Returns
    -------
    list of (Ac, R)
        Per LDI vertex: the (8, 8) centre and (8, 8) radius (rounded up) of the interval Jacobian.

    Raises
    ------
    ZeroDivisionError, ValueError
        When the box has no enclosure (A_2 or f straddling 0, the asin argument reaching 1).
    """
    xs = _box_variables(b, centre, True)
    q = hover_quantities(xs, vehicle, gains, _IntervalOps, split, ref, plant)
    if theta is None:
        if plant is not None:
            theta = pair_theta(q.v)
        else:
            v0 = 0.0 if ref.is_hover else iv.sin(iv.Interval.of(ref.phq) - iv.Interval.of(ref.phl))
            theta = _IntervalOps.theta_range(q.v, v0)
    out = []
    plants = [plant] if plant is None or not plant.inertia_vertices else \
        [dataclasses.replace(plant, inertia_ratio=r) for r in plant.inertia_vertices]
    for pl, th in itertools.product(plants, (theta.lo, theta.hi)):
        ops = _IntervalOps.with_theta(iv.Interval(th, th))
        # of the controller internals only w = asin(sat(v)) depends on the sector (hover_quantities
        # computes it last from v, as here), and none on the inertia ratio: evaluated once, w per vertex
        qv = dataclasses.replace(q, w=sector_w(q.v, ops, ref))
        out.append(jacobian_hull(hover_closed_loop(xs, vehicle, gains, ops, split, ref, pl, quantities=qv), 8))
    return out


def jacobian_hull(rows: list, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Centre and radius of the interval Jacobian carried by the gradients of interval duals.

    Parameters
    ----------
    rows : list
        One component of the vector field per row: an :class:`.interval.IDual` whose gradient
        ``g`` encloses the row's partial derivatives, or a constant (a row of zeros).
    n : int
        Number of variables (columns).

    Returns
    -------
    centre : (len(rows), n) array
        Midpoints of the entries.
    radius : (len(rows), n) array
        Half-widths, rounded up, so that [centre - radius, centre + radius] holds each enclosure.
    """
    lo, hi = np.zeros((len(rows), n)), np.zeros((len(rows), n))
    for i, r in enumerate(rows):
        if isinstance(r, iv.IDual):
            lo[i], hi[i] = r.g.lo, r.g.hi
    return 0.5 * (lo + hi), iv.round_up(0.5 * (hi - lo))


def box_assumptions(b: np.ndarray, vehicle: Vehicle, gains: Gains, *, thrust_max: float | None = None,
                    thrust_min: float | None = None, moment_max: float | None = None,
                    split: str, ref: Nominal = HOVER, plant: PlantParams | None = None,
                    centre: np.ndarray | None = None) -> dict:
    """Interval bounds over the box |e - centre| <= b of what the model and controller assume;
    ``ok`` if all hold (with ``plant``, for every plant of its box; thrust is the commanded f,
    which the limits clip).

    Parameters
    ----------
    b : (8,) array
        Half-widths of the box of error states.
    vehicle : Vehicle
        The controller's model (and the plant when ``plant`` is None).
    gains : Gains
        The cascade's gains.
    thrust_max, thrust_min : float, optional
        Thrust limits f_max, f_min [N]; f must stay strictly inside them (f > 0 without f_min).
    moment_max : float, optional
        Bound on |M| [N m].
    split : str
        ``"paper"`` or ``"mass_weighted"``.
    ref : Nominal
        The nominal (default ``HOVER``).
    plant : PlantParams or None
        The box of true plants as intervals; None: the plant is ``vehicle``. With it the asin
        argument must also admit the secant bound of :func:`pair_theta`.
    centre : (8,) array or None
        Centre c of the box; None: 0.

    Returns
    -------
    dict
        ``tension_min`` [N], ``A2_min`` [N], ``v_max``, ``thrust_min``, ``thrust_max`` [N],
        ``moment_abs_max`` [N m], ``ok`` and ``why``; or only ``ok = False`` and ``why`` when
        the interval evaluation fails.
    """
    xs = _box_variables(b, centre, False)
    try:
        q = hover_quantities(xs, vehicle, gains, _IntervalOps, split, ref, plant)
        if plant is not None:
            pair_theta(q.v)
        elif not ref.is_hover:
            _IntervalOps.theta_range(q.v, iv.sin(iv.Interval.of(ref.phq) - iv.Interval.of(ref.phl)))
    except (ZeroDivisionError, ValueError) as exc:  # A_2 or f straddling 0, nominal asin argument at 1
        return {"ok": False, "why": str(exc)}
    kpQ, kdQ = gains.quad_attitude
    # (25) at hover: M = J_Q (-k_p^Q (phi_Q - phi_L - w) - k_d^Q phidot_Q)
    M = vehicle.planar_inertia * (-kpQ * (q.d - q.w) - kdQ * xs[7] + ref.ddphq)
    out = {"tension_min": float(q.tension.lo), "A2_min": float(q.A2.lo),
           "v_max": float(max(abs(q.v.lo), abs(q.v.hi))),
           "thrust_min": float(q.f.lo), "thrust_max": float(q.f.hi),
           "moment_abs_max": float(max(abs(M.lo), abs(M.hi)))}
    why = []
    if out["tension_min"] <= 0.0:
        why.append("tension may reach 0 (slack cable)")
    if out["A2_min"] <= 0.0:
        why.append("A_2 may reach 0 (phi_L^d undefined)")
    if out["thrust_min"] <= (thrust_min or 0.0):
        why.append("thrust may reach its lower limit")
    if thrust_max is not None and out["thrust_max"] >= thrust_max:
        why.append("thrust may reach thrust_max")
    if moment_max is not None and out["moment_abs_max"] >= moment_max:
        why.append("the moment may reach moment_max")
    out["ok"] = not why
    out["why"] = "; ".join(why)
    return out


def disturbance(centre: np.ndarray, vehicle: Vehicle, gains: Gains, plant: PlantParams, *, split: str,
                ref: Nominal = HOVER) -> tuple[np.ndarray, np.ndarray]:
    """Enclosure (lo, hi) (8,) of F_p(centre) over every plant of ``plant``'s box (and every
    nominal of ``ref``): the vector field at the set's centre (module docstring, c).

    Parameters
    ----------
    centre : (8,) array
        The set's centre c (an error state).
    vehicle : Vehicle
        The controller's model.
    gains : Gains
        The cascade's gains.
    plant : PlantParams
        The box of true plants as intervals.
    split : str
        ``"paper"`` or ``"mass_weighted"``.
    ref : Nominal
        The nominal (default ``HOVER``).

    Returns
    -------
    lo, hi : (8,) array
        Lower and upper bounds of de/dt at e = c, in the state order of STATE_NAMES.
    """
    xs = [iv.Interval(float(c)) for c in centre]
    rows = hover_closed_loop(xs, vehicle, gains, _IntervalOps, split, ref, plant)
    lo = np.array([float(iv.Interval.of(r).lo) for r in rows])
    hi = np.array([float(iv.Interval.of(r).hi) for r in rows])
    return lo, hi


def _dist_vertices(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Vertices (2^k, 8) of the box [lo, hi] over its k non-degenerate rows."""
    rows = [i for i in range(lo.size) if lo[i] < hi[i] or lo[i] != 0.0]
    out = np.zeros((2 ** len(rows), lo.size))
    for k, combo in enumerate(itertools.product(*[(lo[i], hi[i]) for i in rows])):
        out[k, rows] = combo
    return out


def shifted_region_factor(P: np.ndarray, vertices: np.ndarray, centre: np.ndarray) -> float:
    """Largest t with (t v - c)^T P (t v - c) <= 1 for every vertex v (0 if c^T P c >= 1).

    Parameters
    ----------
    P : (8, 8) array
        The set's matrix.
    vertices : (k, 8) array
        Region vertices.
    centre : (8,) array
        The set's centre c.

    Returns
    -------
    float
        The region factor t of a set centred on c (0 when the origin is not inside it).
    """
    gam = float(centre @ P @ centre)
    if not gam < 1.0:
        return 0.0
    a = np.einsum("ki,ij,kj->k", vertices, P, vertices)
    bb = vertices @ P @ centre
    a = np.maximum(a, 1e-300)
    return float(np.min((bb + np.sqrt(bb * bb + a * (1.0 - gam))) / a))


class _IntervalOps:
    """Interval namespace for the closed loop: asin(sat(v)) enters as a sector about v0."""

    sin, cos, atan = staticmethod(iv.sin), staticmethod(iv.cos), staticmethod(iv.atan)
    theta = None  # a fixed sector value; None: the full range from the box

    @staticmethod
    def theta_range(v, v0=0.0) -> iv.Interval:
        """Range of the secant slope (asin(sat(v)) - asin(sat(v0))) / (v - v0).

        v over its box range, v0 (the nominal argument) over its own. Hover (v0 = 0): asin is
        convex on [0, 1], so the secant from 0 lies in [1, asin(v_max)/v_max] for v_max <= 1 and
        in [pi/(2 v_max), pi/2] beyond. In general (|v0| <= u < 1): at least 1 while |v| <= 1,
        at most min(1/sqrt(1 - v_max^2), g(u)) with g(u) = (pi/2 - asin u)/(1 - u) (the secant
        to the saturation corner, increasing in u); beyond |v| = 1 at least
        (pi/2 - asin u)/(v_max + u).
        """
        vr = v.v if isinstance(v, iv.IDual) else iv.Interval.of(v)
        vmax = float(max(abs(vr.lo), abs(vr.hi)))
        v0r = iv.Interval.of(v0)
        u = float(max(abs(v0r.lo), abs(v0r.hi)))
        if u == 0.0:
            if vmax <= 1e-12:
                return iv.Interval(1.0, 1.0 + 1e-12)
            if vmax <= 1.0:
                return iv.Interval(1.0, float(iv.round_up(np.arcsin(vmax) / vmax, 4)))
            return iv.Interval(float(iv.round_down(np.pi / 2 / vmax, 4)), np.pi / 2)
        if u >= 1.0:
            raise ZeroDivisionError("the nominal asin argument of (29) reaches 1: no sector bound")
        g = (np.pi / 2 - np.arcsin(u)) / (1.0 - u)
        hi = min(g, 1.0 / np.sqrt(1.0 - vmax * vmax)) if vmax < 1.0 else g
        lo = 1.0 if vmax <= 1.0 else (np.pi / 2 - np.arcsin(u)) / (vmax + u)
        return iv.Interval(float(iv.round_down(lo, 4)), float(iv.round_up(hi, 4)))

    @classmethod
    def asin_sat(cls, v, v0=0.0):
        theta = cls.theta if cls.theta is not None else cls.theta_range(v, v0)
        if isinstance(v, iv.IDual):
            # value: the range of asin(sat(v)) itself; gradient: the sector slope times grad v
            value = iv.asin(iv.Interval(np.clip(v.v.lo, -1, 1), np.clip(v.v.hi, -1, 1)))
            return iv.IDual(value, v.g * iv.Interval(theta.lo, theta.hi))
        vr = iv.Interval.of(v)
        return iv.asin(iv.Interval(np.clip(vr.lo, -1, 1), np.clip(vr.hi, -1, 1)))

    @classmethod
    def with_theta(cls, theta: iv.Interval):
        return type("_IntervalOpsTheta", (cls,), {"theta": theta})


def _lmi_matrix(P, tau, Ac, R, lam):
    """The LMI matrix of the module docstring (numpy), for the re-check."""
    rows = list(UNCERTAIN_ROWS)
    rho = R.sum(axis=1)
    S = Ac.T @ P + P @ Ac + 2.0 * lam * P
    S = S + np.diag(sum(tau[k] * rho[i] * R[i] for k, i in enumerate(rows)))
    E = np.eye(P.shape[0])[:, rows]
    return np.block([[S, P @ E], [E.T @ P, -np.diag(tau)]])


def scale_ldi(ldi: list, b: np.ndarray) -> list:
    """The interval LDI in box-normalised coordinates z = e / b: (D^-1 Ac D, D^-1 R D).

    Parameters
    ----------
    ldi : list of (Ac, R)
        The interval LDI in error coordinates.
    b : (8,) array
        Box half-widths.

    Returns
    -------
    list of (Ac, R)
        The LDI in z coordinates.
    """
    return [((Ac * b[None, :]) / b[:, None], (R * b[None, :]) / b[:, None]) for Ac, R in ldi]


def recheck(P, taus, ldi, lam, b, vertices, t, dist=None, centre=None) -> dict:
    """Solver-independent re-check of a candidate certificate; ``ok`` only with margins.

    All arguments in the coordinates the LMI was posed in (box-normalised z = e / b, so b = 1):
    ``ldi`` a list of interval matrices (Ac, R) (one per sector vertex), ``taus`` their
    multipliers, ``vertices`` the region vertices, ``t`` the claimed region factor. Over a box
    of plants: ``dist`` the vertices (k, 8) of the enclosure of F_p(c) (invariance: each
    d^T P d < lam^2) and ``centre`` c, both in the same coordinates.

    Parameters
    ----------
    P : (8, 8) array
        Candidate Lyapunov matrix (symmetrised).
    taus : list of arrays
        S-procedure multipliers, one per LDI vertex.
    ldi : list of (Ac, R)
        Interval matrices, one per LDI vertex.
    lam : float
        The claimed decay rate lambda [1/s].
    b : (8,) array
        Box half-widths (ones in normalised coordinates).
    vertices : (k, 8) array
        Region vertices.
    t : float
        The claimed region factor.
    dist : (k, 8) array or None
        Vertices of the enclosure of F_p(c) over a box of plants; None: no invariance check.
    centre : (8,) array or None
        The set's centre c; None: 0.

    Returns
    -------
    dict
        ``lmi_margin``, ``P_min_eig``, ``P_cond``, ``tau_min``, ``box_margin``, ``region_level``,
        with ``dist`` also ``invariance_margin`` (1 - max d^T P d / lambda^2), and ``ok``.
    """
    P = 0.5 * (P + P.T)
    out = {"lmi_margin": np.inf}
    for (Ac, R), tau in zip(ldi, taus):
        M = _lmi_matrix(P, np.asarray(tau, float), Ac, R, lam)
        M = 0.5 * (M + M.T)
        # relative to the matrix norm: eigvalsh errors are ~1e-15 of it
        margin = -np.linalg.eigvalsh(M).max() / max(np.linalg.norm(M, 2), 1e-300)
        out["lmi_margin"] = min(out["lmi_margin"], float(margin))
    ev = np.linalg.eigvalsh(P)
    out["P_min_eig"] = float(ev.min())
    out["P_cond"] = float(ev.max() / ev.min()) if ev.min() > 0 else np.inf
    out["tau_min"] = float(min(np.min(tau) for tau in taus))
    Pinv = np.linalg.inv(P)
    out["box_margin"] = float(np.min(1.0 - np.diag(Pinv) / b**2))  # level set inside the box
    if centre is None:
        out["region_level"] = float(np.max(np.einsum("ki,ij,kj->k", vertices, P, vertices)) * t * t)
    else:
        W = t * vertices - centre[None, :]
        out["region_level"] = float(np.max(np.einsum("ki,ij,kj->k", W, P, W)))
    ok_dist = True
    if dist is not None:
        dd = float(np.max(np.einsum("ki,ij,kj->k", dist, P, dist))) if len(dist) else 0.0
        out["invariance_margin"] = float(1.0 - dd / (lam * lam)) if lam > 0 else -np.inf
        ok_dist = out["invariance_margin"] > RECHECK_REL_MARGIN
    out["ok"] = bool(out["lmi_margin"] > RECHECK_REL_MARGIN and out["P_min_eig"] > 0.0 and out["tau_min"] > 0.0
                     and out["box_margin"] > RECHECK_REL_MARGIN and out["region_level"] <= 1.0 and ok_dist)
    return out


class _Slot:
    """A parameter's value where the SDP is solved without cvxpy (:mod:`.conic_replay`)."""

    __slots__ = ("value",)

    def __init__(self):
        self.value = None


def _sdp_key(n_vertices: int, n_dist: int) -> str:
    """The :func:`.conic_replay.cache_key` of :class:`_Sdp` (this module's source builds it)."""
    from . import conic_replay

    return conic_replay.cache_key("roa-ldi", (Path(__file__),), (n_vertices, n_dist))


def sdp_replay_ready(n_vertices: int = 2, n_dist: int = 0) -> bool:
    """Whether :class:`_Sdp` (of the nominal plant by default) will be solved without
    importing cvxpy: its replay is stored (:mod:`.conic_replay`).

    Parameters
    ----------
    n_vertices, n_dist : int
        The SDP's sector vertices and disturbance vertices.

    Returns
    -------
    bool
    """
    from . import conic_replay

    return conic_replay.load(_sdp_key(n_vertices, n_dist)) is not None


class _Sdp:
    """The LMIs of the module docstring as one parametrised (DPP) cvxpy problem.

    Solved in box-normalised coordinates z = e / b (the box becomes the unit box), which keeps
    P well scaled whatever the box size; results are mapped back to e coordinates.

    Where cvxpy's compiled problem is stored (:mod:`.conic_replay`: the same data and the same
    Clarabel solves, checked bit for bit when it was captured), the solves skip cvxpy (its
    import and its Python around each solve); the cvxpy problem is then built only if a solve
    needs cvxpy (a status cvxpy raises on, which falls back to SCS). The first cvxpy solve of
    a run without one captures and stores it.
    """

    def __init__(self, n_vertices: int, n_dist: int = 0):
        from . import conic_replay

        self.n_vertices, self.n_dist = n_vertices, n_dist
        self.prob = None
        self._key = _sdp_key(n_vertices, n_dist)
        self.replay = conic_replay.load(self._key)
        self._captures = 0 if self.replay is None else None   # capture attempts left to make
        k = len(UNCERTAIN_ROWS)
        if self.replay is None:
            self._build()
        else:
            self.Ac = [_Slot() for _ in range(n_vertices)]
            self.D = [[_Slot() for _ in range(k)] for _ in range(n_vertices)]
            self.lam, self.VV, self.eps = _Slot(), _Slot(), _Slot()
            if n_dist:
                self.DD, self.lam2 = _Slot(), _Slot()

    def _params(self) -> dict:
        """name -> parameter (cvxpy's or a :class:`_Slot`), every parameter of the problem."""
        out = {"lam": self.lam, "VV": self.VV, "eps": self.eps}
        for i, (Ac, D) in enumerate(zip(self.Ac, self.D)):
            out[f"Ac{i}"] = Ac
            out.update({f"D{i}_{j}": d for j, d in enumerate(D)})
        if self.n_dist:
            out.update(DD=self.DD, lam2=self.lam2)
        return out

    def _build(self) -> None:
        import cvxpy as cp

        slots = self._params() if self.prob is None and hasattr(self, "lam") else None
        self.cp = cp
        n, k = 8, len(UNCERTAIN_ROWS)
        n_vertices, n_dist = self.n_vertices, self.n_dist
        self.P = cp.Variable((n, n), symmetric=True)
        self.taus = [cp.Variable(k, nonneg=True) for _ in range(n_vertices)]
        self.s = cp.Variable()  # s = 1 / t^2: region vertices satisfy v^T P v <= s
        self.Ac = [cp.Parameter((n, n)) for _ in range(n_vertices)]
        self.D = [[cp.Parameter(n, nonneg=True) for _ in range(k)] for _ in range(n_vertices)]  # rho_i r_i
        self.lam = cp.Parameter(nonneg=True)
        self.VV = cp.Parameter((64, n * n))  # flattened v v^T of the region vertices
        self.eps = cp.Parameter(nonneg=True)  # strictness of the LMI, relative to its scale
        P = self.P
        E = np.eye(n)[:, list(UNCERTAIN_ROWS)]
        eps = self.eps
        cons = [P >> 1e-6 * np.eye(n), self.VV @ cp.vec(P, order="C") <= self.s]
        for Ac, D, tau in zip(self.Ac, self.D, self.taus):
            S = Ac.T @ P + P @ Ac + 2 * self.lam * P + sum(tau[j] * cp.diag(D[j]) for j in range(k))
            M = cp.bmat([[S, P @ E], [E.T @ P, -cp.diag(tau)]])
            cons += [0.5 * (M + M.T) << -eps * np.eye(n + k), tau >= 1e-9]
        for j in range(n):
            ej = np.zeros((n, 1))
            ej[j] = 1.0
            # strict containment in the unit box (1 - 1e-6), so that solver tolerance cannot breach it
            cons.append(cp.bmat([[P, ej], [ej.T, (1.0 - 1e-6) * np.ones((1, 1))]]) >> 0)
        if n_dist:
            # invariance over a box of plants: d^T P d <= lam^2 (1 - 1e-6) at the disturbance vertices
            self.DD = cp.Parameter((n_dist, n * n))
            self.lam2 = cp.Parameter(nonneg=True)
            cons.append(self.DD @ cp.vec(P, order="C") <= self.lam2)
        self.prob = cp.Problem(cp.Minimize(self.s), cons)
        if slots is not None:     # the values set so far (on the slots of a replay)
            for name, p in self._params().items():
                if slots[name].value is not None:
                    p.value = slots[name].value

    def solve(self, ldi_z, lam, vertices_z, dist_z=None):
        """Solve in box-normalised coordinates; returns (Pz, taus, s, solver, status)."""
        if self.n_dist:
            dz = np.zeros((self.n_dist, 8))
            dz[:len(dist_z)] = dist_z
            self.DD.value = np.einsum("ki,kj->kij", dz, dz).reshape(self.n_dist, -1)
            self.lam2.value = lam * lam * (1.0 - 1e-6)
        self.lam.value = lam
        self.eps.value = load_ldi(ldi_z, self.Ac, self.D)
        vz = vertices_z
        self.VV.value = np.einsum("ki,kj->kij", vz, vz).reshape(len(vz), -1)
        solver = "CLARABEL"
        if self.prob is None:     # the stored replay: cvxpy's solve without cvxpy
            got = self.replay.solve({name: p.value for name, p in self._params().items()})
            if got is not None:
                status, vals = got
                if status not in ("optimal", "optimal_inaccurate") or vals is None:
                    return None, None, None, solver, status
                Pv = vals["P"]
                return (0.5 * (Pv + Pv.T), [vals[f"tau{i}"].copy() for i in range(self.n_vertices)],
                        float(vals["s"]), solver, status)
            self._build()         # cvxpy raises or falls back here: let it, as without a replay
        cp = self.cp
        with warnings.catch_warnings():  # "solution may be inaccurate": the re-check decides
            warnings.simplefilter("ignore")
            try:
                self.prob.solve(solver=cp.CLARABEL, **CLARABEL_SETTINGS)
            except cp.error.SolverError:
                solver = "SCS"
                try:
                    self.prob.solve(solver=cp.SCS, eps=1e-9, max_iters=20000)
                except cp.error.SolverError:
                    return None, None, None, solver, "solver_error"
        status = self.prob.status
        if status not in ("optimal", "optimal_inaccurate") or self.P.value is None:
            return None, None, None, solver, status
        if solver == "CLARABEL" and self._captures is not None and self._captures < SDP_CAPTURE_TRIES:
            self._capture()
        Pz = 0.5 * (self.P.value + self.P.value.T)
        return Pz, [tau.value.copy() for tau in self.taus], float(self.s.value), solver, status

    def _capture(self) -> None:
        """Store the replay of the problem just solved (:mod:`.conic_replay`), for later runs."""
        from . import conic_replay

        self._captures += 1
        variables = {"P": self.P, "s": self.s, **{f"tau{i}": t for i, t in enumerate(self.taus)}}
        rep = conic_replay.Replay.capture(self._key, self.prob, self._params(), variables, CLARABEL_SETTINGS)
        if rep is not None:
            conic_replay.save(rep)
            self._captures = None


def _box_shape(vehicle: Vehicle, gains: Gains, vertices: np.ndarray, split: str) -> np.ndarray | None:
    """Bounding box of the linear-Lyapunov ellipsoid through the region (the box's shape)."""
    from scipy.linalg import solve_continuous_lyapunov

    A0 = hover_state_matrix(vehicle, gains, split)
    if np.max(np.linalg.eigvals(A0).real) >= 0.0:
        return None
    P0 = solve_continuous_lyapunov(A0.T, -np.eye(8))
    c = np.max(np.einsum("ki,ij,kj->k", vertices, P0, vertices))
    return np.sqrt(c * np.diag(np.linalg.inv(P0)))


def certify_hover(vehicle: Vehicle, gains: Gains, region: Region, rate: float, *,
                  thrust_max: float | None = None, thrust_min: float | None = None,
                  moment_max: float | None = None, split: str, ref: Nominal = HOVER, n_grid: int = 6, rounds: int = 2, rate_steps: int = 4,
                  golden_steps: int = 4, plant=None) -> RoaCertificate:
    """Search for the certificate of the module docstring that covers the most of ``region``.

    The box shape starts as the bounding box of the linear-Lyapunov ellipsoid through the
    region; each round searches the box scale (log grid, then golden section) and then
    reshapes the box to the bounding box of the best level set found, so that no side of
    the box is wasted (typically 2x larger regions than the first round).

    Parameters
    ----------
    vehicle : Vehicle
        The plant and controller model.
    gains : Gains
        The cascade's gains.
    region : Region
        The required region.
    rate : float
        Exponential decay rate lambda [1/s] to certify (V decays like exp(-2 lambda t)).
    thrust_max, thrust_min : float, optional
        Thrust limits [N] the box must respect.
    moment_max : float, optional
        Moment limit [N m].
    split : str
        ``"paper"`` or ``"mass_weighted"``.
    ref : Nominal
        The nominal to cover (default ``HOVER``).
    n_grid : int
        Box scales tried (log-spaced) per round before a golden-section refinement.
    rounds : int
        Box-shape rounds.
    golden_steps : int
        Golden-section steps per round after the grid.
    rate_steps : int
        When the region fits at ``rate``, bisection steps that raise the certified rate as far
        as the region still fits (same box).
    plant : PlantRange or None
        A box of true plants (the controller keeps ``vehicle``): the certificate of steps a-e
        of the module docstring, re-checked at every vertex plant (:func:`recheck_vertices`);
        None: the plant is ``vehicle``.

    Returns
    -------
    RoaCertificate
        The best certificate found, or why there is none (a solver or re-check failure is
        ``"inconclusive"``); over a box of plants with its ``centre`` and ``over_range``.
    """
    t0 = time.perf_counter()
    vertices = region_vertices(region)
    if not np.any(vertices):
        vertices = vertices + np.eye(8)[:64 % 8]  # degenerate region: certify a nonempty set
    shape = _box_shape(vehicle, gains, vertices, split)
    if shape is None:
        return RoaCertificate("not_certified", detail="the hover linearisation is not asymptotically stable",
                              solve_time=time.perf_counter() - t0)
    pp = centre = dist = None
    if plant is not None:
        pp = PlantParams.of_box(plant.lo, plant.hi, vehicle)
        centre = _range_centre(plant, vehicle, gains, split)
        try:
            dist = _dist_vertices(*disturbance(centre, vehicle, gains, pp, split=split, ref=ref))
        except (ZeroDivisionError, ValueError) as exc:
            return RoaCertificate("not_certified", solve_time=time.perf_counter() - t0,
                                  detail=f"over the box of plants: the vector field at the centre has no enclosure ({exc})")
    sdp = _Sdp(2 if pp is None or not pp.inertia_vertices else 4, 0 if dist is None else len(dist))
    best = None
    statuses = []

    def factor(Pz, sv, vz, cz):
        if cz is None:
            return 1.0 / np.sqrt(sv) * (1.0 - 1e-6)
        return shifted_region_factor(Pz, vz, cz) * (1.0 - 1e-6)

    def scaled(b):
        """(ldi_z, region vertices, the SDP's vertices, centre, disturbance vertices), z = e / b."""
        ldi_z = scale_ldi(interval_jacobian(b, vehicle, gains, split, ref, pp, centre), b)
        vz = vertices / b
        if centre is None:
            return ldi_z, vz, vz, None, None
        cz = centre / b
        return ldi_z, vz, vz - cz[None, :], cz, dist / b[None, :]

    def evaluate(s, shape):
        """(t, the best-so-far candidate) of the box s * shape, or (-inf, None); no side effect on best."""
        b = s * shape
        ldi_z, vz, v_sdp, cz, dz = scaled(b)
        Pz, tau, sv, solver, status = sdp.solve(ldi_z, rate, v_sdp, dz)
        statuses.append((solver, status))
        if Pz is None or sv is None or sv <= 0:
            return -np.inf, None
        t = factor(Pz, sv, vz, cz)
        chk = recheck(Pz, tau, ldi_z, rate, np.ones(8), vz, t, dz, cz)
        if not chk["ok"]:
            statuses.append((solver, "recheck_failed"))
            return -np.inf, None
        return t, (t, (Pz / b[None, :]) / b[:, None], tau, b, solver, status, chk)

    def commit(t, cand):
        nonlocal best
        if cand is not None and (best is None or t > best[0]):
            best = cand

    def attempt(s, shape):
        t, cand = evaluate(s, shape)
        commit(t, cand)
        return t

    def bound(s, shape):
        """A region factor no re-checked certificate on the box s * shape reaches (:func:`_pruned_grid`)."""
        if centre is not None:
            return np.inf
        return 1.0 / float(np.max(np.abs(vertices / (s * shape))))

    for _ in range(rounds):
        s_max = _largest_valid_scale(shape, vehicle, gains, thrust_max, thrust_min, moment_max, split, ref, pp, centre)
        if s_max is None:
            break
        _search_scale(lambda s: attempt(s, shape), s_max, n_grid, golden_steps,
                      grid=(lambda s: evaluate(s, shape), commit, lambda s: bound(s, shape)))
        if best is None:
            break
        # reshape: the bounding box of the best level set, in units of its own scale
        shape = np.sqrt(np.diag(np.linalg.inv(best[1])))
    elapsed = time.perf_counter() - t0
    over = "" if plant is None else " over the box of plants (contraction about each plant's own equilibrium)"
    if best is None:
        numerical = [st for _, st in statuses if st in ("solver_error", "recheck_failed")]
        if numerical:
            return RoaCertificate("inconclusive", solve_time=elapsed,
                                  detail=f"no certificate{over}: {len(numerical)} of {len(statuses)} SDP attempts failed "
                                         "numerically or failed the re-check, the others were infeasible")
        return RoaCertificate("not_certified", solve_time=elapsed,
                              detail=f"no box admits a common quadratic V with decay rate {rate} 1/s{over} "
                                     f"(LMI infeasible on all {len(statuses)} boxes tried)")
    t, P, tau, b, solver, status, chk = best
    cert_rate = rate
    if t >= 1.0:
        # the region fits: push the rate as far as it still fits (bisection, same box)
        ldi_z, vz, v_sdp, cz, dz = scaled(b)
        lo, hi = rate, max(rate, -float(np.max(np.linalg.eigvals(hover_state_matrix(vehicle, gains, split)).real)))
        for _ in range(rate_steps):
            mid = 0.5 * (lo + hi)
            Pz, tau_m, sv, solver_m, status_m = sdp.solve(ldi_z, mid, v_sdp, dz)
            statuses.append((solver_m, status_m))
            # the region must still fit with the (1 - 1e-6) safety factor applied to t below
            if cz is None:
                ok = Pz is not None and sv is not None and 0 < sv <= (1.0 - 1e-6) ** 2
            else:
                ok = Pz is not None and sv is not None and sv > 0 and factor(Pz, sv, vz, cz) >= 1.0
            if ok:
                chk_m = recheck(Pz, tau_m, ldi_z, mid, np.ones(8), vz, 1.0, dz, cz)
                ok = chk_m["ok"]
            if ok:
                lo = mid
                t_m = factor(Pz, sv, vz, cz)
                best = (t_m, (Pz / b[None, :]) / b[:, None], tau_m, b, solver_m, status_m,
                        recheck(Pz, tau_m, ldi_z, mid, np.ones(8), vz, t_m, dz, cz))
                cert_rate = mid
            else:
                hi = mid
        t, P, tau, b, solver, status, chk = best
    elapsed = time.perf_counter() - t0
    assumptions = box_assumptions(b, vehicle, gains, thrust_max=thrust_max, thrust_min=thrust_min,
                                  moment_max=moment_max, split=split, ref=ref, plant=pp, centre=centre)
    detail = (f"quadratic V on an interval LDI over a box; {len(statuses)} SDPs in {rounds} "
              "box-shape rounds, best re-checked with numpy")
    if plant is None:
        return RoaCertificate("certified", P=P, tau=tau, rate=cert_rate, region_factor=float(t), box_halfwidths=b,
                              assumptions=assumptions, recheck=chk, solver=solver, solver_status=status,
                              solve_time=elapsed, detail=detail)
    cert = RoaCertificate("certified", P=P, tau=tau, rate=cert_rate, region_factor=float(t), box_halfwidths=b,
                          assumptions=assumptions, recheck=chk, solver=solver, solver_status=status,
                          solve_time=elapsed, centre=centre)
    vert = recheck_vertices(cert, vehicle, gains, plant, split=split, ref=ref, thrust_max=thrust_max,
                            thrust_min=thrust_min, moment_max=moment_max)
    over_range = {"box": plant.as_dict(), "centre": centre.tolist(),
                  "disturbance": {"lo": (dist.min(axis=0)).tolist(), "hi": (dist.max(axis=0)).tolist()},
                  "claim": "for every plant of the box: the set {(e - c)^T P (e - c) <= 1} is invariant, holds the "
                           "plant's one equilibrium, and |e - e*|_P decays like exp(-rate t)",
                  "vertex_recheck": {k: v for k, v in vert.items() if k != "vertices"},
                  "vertices": vert["vertices"]}
    if not vert["ok"]:
        return RoaCertificate("inconclusive", solve_time=time.perf_counter() - t0, over_range=over_range,
                              detail=f"the certificate over the box of plants was REJECTED: the re-check of vertex "
                                     f"plant {vert['why']}")
    detail = (f"quadratic V on an interval LDI over a box, with the plant parameters as intervals over the box of "
              f"plants (contraction about each plant's own equilibrium, set centred at the middle plant's equilibrium "
              f"e_z = {centre[1]:.4g} m; max d^T P d / rate^2 = {1.0 - chk['invariance_margin']:.3g} < 1 at F(centre)); "
              f"{len(statuses)} SDPs, best re-checked with numpy and at each of {vert['count']} vertex plants on its own")
    return dataclasses.replace(cert, over_range=over_range, detail=detail, solve_time=time.perf_counter() - t0)


def _range_centre(plant, vehicle: Vehicle, gains: Gains, split: str) -> np.ndarray:
    """The hover equilibrium error of the box's middle plant (the certificate's centre; a guess
    that the proof does not rely on): zero when it has none."""
    from .robust import hover_offset

    mid = 0.5 * (plant.lo + plant.hi)
    veh, kf = plant.vehicle(mid, vehicle)
    eq = hover_offset(veh, vehicle, gains, split=split, thrust_gain=kf)
    c = np.zeros(8)
    if np.isfinite(eq.offset):
        c[:4] = eq.state[:4]
    return c


def plant_vertices(plant) -> np.ndarray:
    """The vertices (2^k, 5) of a box of plants over its k uncertain parameters.

    Parameters
    ----------
    plant : PlantRange
        The box of plants.

    Returns
    -------
    (2^k, 5) array
        One row per vertex, columns in the order of ``PLANT_PARAMETERS`` (m_Q [kg], m_L [kg],
        l [m], J_Q [kg m^2], k_f); a parameter without uncertainty keeps its single value.
    """
    from ..params import PLANT_PARAMETERS

    axes = [(plant.lo[i], plant.hi[i]) if k in plant.uncertain else (plant.lo[i],)
            for i, k in enumerate(PLANT_PARAMETERS)]
    return np.array(list(itertools.product(*axes)), float)


def recheck_vertices(cert: RoaCertificate, vehicle: Vehicle, gains: Gains, plant, *, split: str,
                     ref: Nominal = HOVER, thrust_max: float | None = None, thrust_min: float | None = None,
                     moment_max: float | None = None) -> dict:
    """Re-check a certificate over a box of plants at each vertex plant on its own (module
    docstring, e): the vertex's own Jacobian enclosure (point parameters, the certificate's box
    and sector) re-centred on the certificate's (A_c, R^v = |A_c^v - A_c| + R^v, rounded up),
    the LMI re-checked by eigenvalues with the certificate's P and tau on it; the vertex's own
    F(c) against the invariance bound; its own box assumptions. ``ok`` only if every vertex
    passes; ``why`` names the first that does not.

    Parameters
    ----------
    cert : RoaCertificate
        A certificate over the box of plants (with ``P``, ``tau``, ``box_halfwidths`` and
        ``centre``).
    vehicle : Vehicle
        The controller's model.
    gains : Gains
        The cascade's gains.
    plant : PlantRange
        The box of plants the certificate was searched over.
    split : str
        ``"paper"`` or ``"mass_weighted"``.
    ref : Nominal
        The nominal (default ``HOVER``).
    thrust_max, thrust_min : float, optional
        Thrust limits [N] each vertex's box assumptions must respect.
    moment_max : float, optional
        Moment limit [N m].

    Returns
    -------
    dict
        ``ok``, ``count`` (vertices checked), ``why`` and ``vertices``: one dict per vertex
        with ``parameters``, ``ok``, ``why`` and, when it has an enclosure, ``hull_inside``,
        ``lmi_margin``, ``invariance_margin`` and ``assumptions_ok``.
    """
    from ..params import PLANT_PARAMETERS

    b, c = np.asarray(cert.box_halfwidths, float), np.asarray(cert.centre, float)
    Pz = cert.P * b[None, :] * b[:, None]
    lam = float(cert.rate)
    pp = PlantParams.of_box(plant.lo, plant.hi, vehicle)
    xs = _box_variables(b, c, True)
    try:
        theta = pair_theta(hover_quantities(xs, vehicle, gains, _IntervalOps, split, ref, pp).v)
        box_ldi = interval_jacobian(b, vehicle, gains, split, ref, pp, c, theta=theta)
    except (ZeroDivisionError, ValueError) as exc:
        return {"ok": False, "count": 0, "vertices": [], "why": f"(box) has no enclosure: {exc}"}
    region_t = float(cert.region_factor)
    out = {"ok": True, "count": 0, "vertices": [], "why": ""}
    for p in plant_vertices(plant):
        name = ", ".join(f"{k}={p[i]:.4g}" for i, k in enumerate(PLANT_PARAMETERS) if k in plant.uncertain) \
            or "the single plant"
        ppv = PlantParams.of_box(p, p, vehicle)
        rec = {"parameters": dict(zip(PLANT_PARAMETERS, map(float, p)))}
        try:
            ldi_v = interval_jacobian(b, vehicle, gains, split, ref, ppv, c, theta=theta)
            dist_v = _dist_vertices(*disturbance(c, vehicle, gains, ppv, split=split, ref=ref))
        except (ZeroDivisionError, ValueError) as exc:
            rec.update(ok=False, why=f"no enclosure ({exc})")
            ldi_v = None
        if ldi_v is not None:
            recentred, inside = [], True
            # the box's LDI components of this vertex's J_Q' (r-major, two sector vertices each)
            k0 = 2 * int(p[3] != plant.lo[3]) if pp.inertia_vertices else 0
            comps = box_ldi[k0:k0 + 2]
            taus = list(cert.tau)[k0:k0 + 2]
            for (Ac, R), (Acv, Rv) in zip(comps, ldi_v):
                Rr = iv.round_up(np.abs(Acv - Ac) + Rv, 2)
                inside &= bool(np.all(Rr <= R))
                recentred.append((Ac, np.maximum(R, Rr)))
            chk = recheck(Pz, taus, scale_ldi(recentred, b), lam, np.ones(8), np.zeros((1, 8)), region_t,
                          dist_v / b[None, :], c / b)
            asm = box_assumptions(b, vehicle, gains, thrust_max=thrust_max, thrust_min=thrust_min,
                                  moment_max=moment_max, split=split, ref=ref, plant=ppv, centre=c)
            ok = bool(chk["ok"] and asm["ok"])
            why = [] if ok else ([f"LDI or invariance re-check failed (LMI margin {chk['lmi_margin']:.3g}, "
                                  f"invariance margin {chk.get('invariance_margin', float('nan')):.3g})"]
                                 if not chk["ok"] else []) + ([asm["why"]] if not asm["ok"] else [])
            rec.update(ok=ok, hull_inside=inside, lmi_margin=chk["lmi_margin"],
                       invariance_margin=chk.get("invariance_margin"), assumptions_ok=bool(asm["ok"]),
                       why="; ".join(why))
        out["vertices"].append(rec)
        out["count"] += 1
        if not rec["ok"] and out["ok"]:
            out.update(ok=False, why=f"{name}: {rec['why']}")
    return out


def _largest_valid_scale(shape, vehicle, gains, thrust_max, thrust_min, moment_max, split, ref, plant=None,
                         centre=None) -> float | None:
    """Largest s (bisection on a log scale) with the model assumptions valid on the box s * shape."""
    return largest_valid_scale(shape, lambda b: box_assumptions(
        b, vehicle, gains, thrust_max=thrust_max, thrust_min=thrust_min, moment_max=moment_max, split=split, ref=ref,
        plant=plant, centre=centre)["ok"])


#: :func:`_pruned_grid` skips a box whose region-factor bound, times this, is below the best
#: factor of the larger boxes (the re-check's rounding is ~1e-12 relative: far inside it).
GRID_BOUND_MARGIN = 1.01


def _pruned_grid(scales: np.ndarray, evaluate, commit, bound) -> list:
    """``[f(s) for s in scales]`` of :func:`_search_scale` (f = evaluate, then commit), without
    the SDPs that cannot change its outcome.

    The boxes are solved from the largest down; a box is skipped (its value -inf) when
    ``bound(s)`` x :data:`GRID_BOUND_MARGIN` is below the best value t of the larger boxes
    solved: every re-checked certificate on the box has a smaller t (the level set lies in the
    box, ``box_margin`` > 0, and holds t x the region's vertices, ``region_level`` <= 1, so
    t |v_k / b_k| < 1 on every axis: t < bound = 1 / max |v_k / b_k|). Such a box is then
    neither the grid's argmax nor the best certificate after the grid (a larger box with a
    larger t is committed after it). The candidates are committed in increasing s, as the
    plain grid commits them, so the certificate is the plain grid's (and ties resolve alike);
    only fewer SDPs are solved (the statuses of the skipped ones are not recorded).
    """
    out = [None] * len(scales)
    top = -np.inf
    for k in range(len(scales) - 1, -1, -1):
        if bound(scales[k]) * GRID_BOUND_MARGIN < top:
            out[k] = (-np.inf, None)
            continue
        out[k] = evaluate(scales[k])
        top = max(top, out[k][0])
    for t, cand in out:
        commit(t, cand)
    return [t for t, _ in out]


def _search_scale(f, s_max: float, n_grid: int, golden_steps: int = 5, grid=None) -> None:
    """Maximise f(s) over (0, s_max]: a log grid, then golden section around its best point;
    ``grid = (evaluate, commit, bound)`` prunes the grid's SDPs (:func:`_pruned_grid`)."""
    scales = s_max * np.logspace(-3.0, 0.0, n_grid)
    vals = [f(s) for s in scales] if grid is None else _pruned_grid(scales, *grid)
    i = int(np.argmax(vals))
    if not np.isfinite(vals[i]):
        return
    a = np.log(scales[max(i - 1, 0)])
    c = np.log(scales[min(i + 1, n_grid - 1)])
    gr = (np.sqrt(5) - 1) / 2
    x1, x2 = c - gr * (c - a), a + gr * (c - a)
    f1, f2 = f(np.exp(x1)), f(np.exp(x2))
    for _ in range(golden_steps):
        if f1 >= f2:
            c, x2, f2 = x2, x1, f1
            x1 = c - gr * (c - a)
            f1 = f(np.exp(x1))
        else:
            a, x1, f1 = x1, x2, f2
            x2 = a + gr * (c - a)
            f2 = f(np.exp(x2))


# The search's building blocks, public for the sampled loop's certificate (:mod:`.sampled_roa`),
# which poses another LMI on the same boxes, enclosures and search (hover, the nominal plant).

def load_ldi(ldi_z, centres, radii) -> float:
    """Set an SDP's LDI parameters: per sector vertex (Ac, R) of ``ldi_z`` the centre Ac, and per
    uncertain row i the scaled radius row rho_i R_i (rho_i = sum_j R_ij: the multiplier bound of
    the row's uncertainty, module docstring); returns the strictness ``eps`` of the LMIs,
    ``SDP_STRICT`` x max(1, max ||Ac||_2). Shared by this LDI and the sampled loop's functional.

    Parameters
    ----------
    ldi_z : list of (Ac, R)
        Centre and radius of the interval Jacobian per sector vertex (in the SDP's coordinates).
    centres : list of cvxpy.Parameter
        One Ac parameter per vertex.
    radii : list of list of cvxpy.Parameter
        Per vertex, one parameter per row of ``UNCERTAIN_ROWS``.

    Returns
    -------
    float
        The LMIs' strictness.
    """
    for (Acz, Rz), pa, pd in zip(ldi_z, centres, radii):
        pa.value = Acz
        rho = Rz.sum(axis=1)
        for j, i in enumerate(UNCERTAIN_ROWS):
            pd[j].value = rho[i] * Rz[i]
    return SDP_STRICT * max(1.0, max(np.linalg.norm(Acz, 2) for Acz, _ in ldi_z))


def box_shape(vehicle: Vehicle, gains: Gains, vertices: np.ndarray, split: str) -> np.ndarray | None:
    """The box shape of :func:`certify_hover`'s first round: the bounding box of the linear
    Lyapunov ellipsoid (A^T P + P A = -I at hover) through the region's vertices.

    Parameters
    ----------
    vehicle : Vehicle
        Plant and controller model.
    gains : Gains
        The cascade's gains.
    vertices : (k, 8) array
        Region vertices.
    split : str
        ``"paper"`` or ``"mass_weighted"``.

    Returns
    -------
    (8,) array or None
        Half-widths; None when the hover linearisation is not asymptotically stable.
    """
    return _box_shape(vehicle, gains, vertices, split)


def box_variables(b: np.ndarray, dual: bool) -> list:
    """Interval variables of the box |e| <= b (outward rounded).

    Parameters
    ----------
    b : (n,) array
        Half-widths.
    dual : bool
        Interval duals with unit gradients (:func:`.interval.variables`), else plain intervals.

    Returns
    -------
    list
        n variables.
    """
    return _box_variables(b, None, dual)


def largest_valid_scale(shape: np.ndarray, ok) -> float | None:
    """Largest s (bisection on a log scale, as :func:`certify_hover`) with ``ok(s * shape)``.

    Parameters
    ----------
    shape : (8,) array
        Box shape.
    ok : callable
        ``ok(b) -> bool``: the model assumptions hold on the box b.

    Returns
    -------
    float or None
        The scale; None when even the smallest box fails.
    """
    lo, hi = 1e-6, 1.0
    while ok(hi * shape) and hi < 1e4:
        lo, hi = hi, hi * 4.0
    if not ok(lo * shape):
        return None
    for _ in range(30):
        mid = np.sqrt(lo * hi)
        lo, hi = (mid, hi) if ok(mid * shape) else (lo, mid)
    return lo


def search_scale(f, s_max: float, n_grid: int, golden_steps: int) -> None:
    """Maximise f(s) over (0, s_max]: a log grid, then golden section (as :func:`certify_hover`).

    Parameters
    ----------
    f : callable
        ``f(s) -> float`` (-inf when there is no certificate at s); called for its side effects.
    s_max : float
        Largest scale.
    n_grid : int
        Log-grid points.
    golden_steps : int
        Golden-section steps.

    Returns
    -------
    None
    """
    _search_scale(f, s_max, n_grid, golden_steps)


def interval_ops(theta: iv.Interval | None = None):
    """The interval namespace of the closed loop (asin(sat(v)) as a sector), optionally with the
    sector fixed at ``theta``.

    Parameters
    ----------
    theta : Interval, optional
        A fixed sector value; None: derived from the argument's range.

    Returns
    -------
    namespace
        ``sin``, ``cos``, ``atan``, ``asin_sat`` for intervals and interval duals.
    """
    return _IntervalOps if theta is None else _IntervalOps.with_theta(theta)


def asin_sector(v) -> iv.Interval:
    """The sector [theta_lo, theta_hi] of asin(sat(v)) / v over v's range at hover (secant from 0).

    Parameters
    ----------
    v : Interval or IDual
        Enclosure of the asin argument of (29).

    Returns
    -------
    Interval
        The sector.
    """
    return _IntervalOps.theta_range(v, 0.0)
