"""The nonlinear closed-loop error dynamics at a hover reference, written once over a
numeric namespace so the same expression serves floats/arrays (numpy) and interval
enclosures (:mod:`slung_ctrl.verify.interval`).

State: e = x - x^d with x in the order of :mod:`slung_ctrl.models.planar` and x^d the hover
state (x_L^d, z_L^d, 0, 0, 0, 0, 0, 0); every nominal derivative is zero at hover, so the
cascade of :mod:`slung_ctrl.control` reduces to the static law below.

    A = -k_p^x e_x - k_d^x e_v + m_L g e3           (37), printed split (erratum P3-5 option)
    B = m_Q g e3                                      (38), first line (erratum P3-0)
    phi_L^d = atan(-A_1 / A_2)   (A_2 > 0)            (36)
    f = (A + B) . R e3                                (35)
    v = -k_p^L (phi_L - phi_L^d) - k_d^L phidot_L;  phi_Q^c = phi_L + asin(sat(v))   (29)
    M / J_Q = -k_p^Q (phi_Q - phi_Q^c) - k_d^Q phidot_Q                              (25)

and the corrected planar model (18)-(20) (errata M1, M2). ``tests/test_closed_loop.py``
checks that this equals ``models.planar.rhs`` under ``control.cascade`` to 1e-12.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from ..control.cascade import check_split
from ..params import Gains, Vehicle

__all__ = ["NUMPY_OPS", "Nominal", "HOVER", "HoverQuantities", "PlantParams", "hover_closed_loop", "hover_closed_loop_array",
           "hover_quantities"]

# asin_sat(v, v0) = asin(sat(v)): the controller saturates the asin argument of (29) to [-1, 1];
# v0 (the argument on the nominal) matters only to the interval form (a sector about v0).
NUMPY_OPS = SimpleNamespace(sin=np.sin, cos=np.cos, atan=np.arctan,
                            asin_sat=lambda v, v0=0.0: np.arcsin(np.clip(v, -1.0, 1.0)))


@dataclass(frozen=True, slots=True)
class Nominal:
    """Nominal (flat) quantities of the reference that the error dynamics depend on.

    Each field is a float (one time), an array (times) or an interval enclosing the whole
    reference (:mod:`.interval`), so that one certificate covers every time. Hover: all zero.

    Attributes
    ----------
    a_l, a_q : pairs
        xddot_L^d and xddot_Q^d [m/s^2].
    phl, phq : float, array or Interval
        phi_L and phi_Q on the nominal [rad].
    dphl, dphq, ddphl, ddphq : float, array or Interval
        Their first [rad/s] and second [rad/s^2] derivatives.
    """

    a_l: tuple = (0.0, 0.0)
    a_q: tuple = (0.0, 0.0)
    phl: object = 0.0
    phq: object = 0.0
    dphl: object = 0.0
    dphq: object = 0.0
    ddphl: object = 0.0
    ddphq: object = 0.0

    @property
    def is_hover(self) -> bool:
        """True when every field is the float 0 (the hover nominal).
        """
        vals = (*self.a_l, *self.a_q, self.phl, self.phq, self.dphl, self.dphq, self.ddphl, self.ddphq)
        return all(isinstance(v, (int, float)) and v == 0.0 for v in vals)

    @staticmethod
    def at(flag, k: int) -> "Nominal":
        """The nominal of a sampled PlanarFlag at sample k (floats).

        Parameters
        ----------
        flag : PlanarFlag
            A nominal sampled at times (T,).
        k : int
            Sample index.

        Returns
        -------
        Nominal
            Float fields.
        """
        return Nominal(a_l=tuple(map(float, flag.x_L[k, 2])), a_q=tuple(map(float, flag.x_Q[k, 2])),
                       phl=float(flag.phi_L[k, 0]), phq=float(flag.phi_Q[k, 0]),
                       dphl=float(flag.phi_L[k, 1]), dphq=float(flag.phi_Q[k, 1]),
                       ddphl=float(flag.phi_L[k, 2]), ddphq=float(flag.phi_Q[k, 2]))

    @staticmethod
    def enclosing(flag, dt: float) -> "Nominal":
        """Intervals enclosing a reference sampled every dt [s] (``flatness.planar.flag``).

        Each hull of samples is widened by max|next derivative| dt / 2 (the most a quantity can
        move between samples), using the flag's exact higher derivatives; phiddot_Q^d has no
        higher derivative in the flag and is widened by twice its largest sample-to-sample step.

        Parameters
        ----------
        flag : PlanarFlag
            The nominal sampled every ``dt``, with derivatives up to at least 3.
        dt : float
            Sample spacing [s].

        Returns
        -------
        Nominal
            Interval fields (:class:`slung_ctrl.verify.interval.Interval`).
        """
        from . import interval as iv

        def hull(x, dx):
            x = np.asarray(x, float)
            pad = 0.5 * dt * float(np.max(np.abs(dx))) if dx is not None else 2.0 * float(np.max(np.abs(np.diff(x))))
            return iv.Interval(float(x.min()) - pad, float(x.max()) + pad)

        return Nominal(a_l=(hull(flag.x_L[:, 2, 0], flag.x_L[:, 3, 0]), hull(flag.x_L[:, 2, 1], flag.x_L[:, 3, 1])),
                       a_q=(hull(flag.x_Q[:, 2, 0], flag.x_Q[:, 3, 0]), hull(flag.x_Q[:, 2, 1], flag.x_Q[:, 3, 1])),
                       phl=hull(flag.phi_L[:, 0], flag.phi_L[:, 1]), phq=hull(flag.phi_Q[:, 0], flag.phi_Q[:, 1]),
                       dphl=hull(flag.phi_L[:, 1], flag.phi_L[:, 2]), dphq=hull(flag.phi_Q[:, 1], flag.phi_Q[:, 2]),
                       ddphl=hull(flag.phi_L[:, 2], flag.phi_L[:, 3]), ddphq=hull(flag.phi_Q[:, 2], None))


HOVER = Nominal()


@dataclass(frozen=True, slots=True, kw_only=True)
class HoverQuantities:
    """Controller internals along an error state (:func:`hover_quantities`); each field has the
    type of the error components (float, array or interval).

    Parameters
    ----------
    A1, A2 : number
        The load-position command A of (37) (horizontal, vertical) [N].
    f : number
        Thrust (35) [N].
    v : number
        The asin argument of (29).
    w : number
        asin(sat(v)) [rad].
    tension : number
        Cable tension T [N].
    cos_d, d : number
        d = phi_Q - phi_L [rad] and its cosine.
    phl, phq, dphl : number
        phi_L, phi_Q [rad] and phidot_L [rad/s] of the state (nominal plus error).
    """

    A1: object
    A2: object
    f: object
    v: object
    w: object
    tension: object
    cos_d: object
    d: object
    phl: object
    phq: object
    dphl: object

    def map(self, fn) -> "HoverQuantities":
        """The record with ``fn`` applied to every field (e.g. the value part of a dual number).

        Parameters
        ----------
        fn : callable
            Applied to each field's value.

        Returns
        -------
        HoverQuantities
            A new record of ``fn(field)``.
        """
        return HoverQuantities(**{name: fn(getattr(self, name)) for name in self.__dataclass_fields__})


@dataclass(frozen=True, slots=True)
class PlantParams:
    """The true plant's parameters as the closed loop uses them, when they differ from the
    controller's model (``vehicle``): each a float (one plant) or an interval enclosing a box of
    plants (:mod:`.interval`), so that one enclosure covers every plant of the box.

    They enter in the combinations below, each computed once with outward rounding so that the
    box's enclosure has no dependency overestimation (each parameter occurs once per field).
    Primes mark the plant's parameters, unprimed ones the controller's.

    Attributes
    ----------
    thrust_gain : float or Interval
        k_f (the plant receives k_f f).
    load_share : float or Interval
        m_L' / (m_Q' + m_L').
    inv_mass : float or Interval
        1 / (m_Q' + m_L') [1/kg].
    mql : float or Interval
        m_Q' l' [kg m].
    inv_mql : float or Interval
        1 / (m_Q' l') [1/(kg m)].
    inertia_ratio : float or Interval
        J_Q / J_Q' (controller's over the plant's).
    inertia_vertices : tuple of Interval
        The two point enclosures J_Q / J_Q'_lo and J_Q / J_Q'_hi when J_Q' is
        uncertain, else empty. The Jacobian is linear in J_Q / J_Q' (it scales row 7 only), so
        an LDI may take these two vertices instead of the interval (a polytope, not a box: a
        gain error of the whole attitude row is not an arbitrary entrywise perturbation).
    """

    thrust_gain: object
    load_share: object
    inv_mass: object
    mql: object
    inv_mql: object
    inertia_ratio: object
    inertia_vertices: tuple = ()

    @staticmethod
    def of_box(lo, hi, controller: Vehicle) -> "PlantParams":
        """Intervals over the box [lo, hi] ((5,) each, order
        :data:`slung_ctrl.params.PLANT_PARAMETERS`); a point when lo == hi (still intervals,
        outward rounded).

        Parameters
        ----------
        lo, hi : (5,) array
            Corners of the box of plants: m_Q' [kg], m_L' [kg], l' [m], J_Q' [kg m^2], k_f.
        controller : Vehicle
            The controller's model (its J_Q enters ``inertia_ratio``).

        Returns
        -------
        PlantParams
            Interval fields; ``inertia_vertices`` set when lo[3] < hi[3].
        """
        from . import interval as iv

        mq, ml, l, J, kf = (iv.Interval(float(a), float(b)) for a, b in zip(lo, hi))
        m = mq + ml
        mql = mq * l
        Jc = iv.Interval(float(controller.planar_inertia))
        verts = () if not float(lo[3]) < float(hi[3]) else \
            (Jc / iv.Interval(float(lo[3])), Jc / iv.Interval(float(hi[3])))
        return PlantParams(thrust_gain=kf, load_share=(1.0 + mq / ml).reciprocal(), inv_mass=m.reciprocal(),
                           mql=mql, inv_mql=mql.reciprocal(), inertia_ratio=Jc / J, inertia_vertices=verts)

    @staticmethod
    def of_point(p, controller: Vehicle) -> "PlantParams":
        """Floats for one plant ``p`` ((5,), order PLANT_PARAMETERS): the numpy closed loop.

        Parameters
        ----------
        p : (5,) array
            m_Q' [kg], m_L' [kg], l' [m], J_Q' [kg m^2], k_f of the plant.
        controller : Vehicle
            The controller's model (its J_Q enters ``inertia_ratio``).

        Returns
        -------
        PlantParams
            Float fields, no ``inertia_vertices``.
        """
        mq, ml, l, J, kf = (float(x) for x in p)
        return PlantParams(thrust_gain=kf, load_share=ml / (mq + ml), inv_mass=1.0 / (mq + ml), mql=mq * l,
                           inv_mql=1.0 / (mq * l), inertia_ratio=float(controller.planar_inertia) / J)


def sector_w(v, ops, ref: Nominal):
    """w = asin(sat(v)) of (29) about the nominal (its offset sin(phi_Q* - phi_L*), 0 at hover):
    the only controller internal that depends on the asin's sector, so :func:`.roa.interval_jacobian`
    re-evaluates it alone per sector vertex with its own ``ops``.

    Parameters
    ----------
    v : value
        The load-attitude command v of (29) (float, array or an ``ops`` value).
    ops : Ops
        The arithmetic (floats, intervals, duals).
    ref : Nominal
        The nominal.

    Returns
    -------
    value
        ``ops.asin_sat(v, offset)``.
    """
    return ops.asin_sat(v, 0.0 if ref.is_hover else ops.sin(ref.phq - ref.phl))


def hover_quantities(e, vehicle: Vehicle, gains: Gains, ops, split: str,
                     ref: Nominal = HOVER, plant: PlantParams | None = None) -> HoverQuantities:
    """Controller internals along the error state ``e`` (a sequence of 8 components) about the
    nominal ``ref`` (hover by default).

    Returns A_1, A_2, f (the commanded thrust), v (the asin argument), w = asin(sat(v)),
    d = phi_Q - phi_L, cos d and the tension T (of ``plant`` when given, else of ``vehicle``).

    Parameters
    ----------
    e : sequence of 8
        Error state [e_x, e_z, e_L, e_Q, edot_x, edot_z, edot_L, edot_Q] (floats, arrays or
        intervals, whatever ``ops`` works on).
    vehicle : Vehicle
        The controller's model (and the plant when ``plant`` is None).
    gains : Gains
        The cascade's gains.
    ops : namespace
        ``sin``, ``cos``, ``atan``, ``asin_sat`` for the type of ``e`` (e.g. ``NUMPY_OPS``).
    split : str
        ``"paper"`` or ``"mass_weighted"`` tier-3 law.
    ref : Nominal
        The nominal (default ``HOVER``).
    plant : PlantParams or None
        The true plant when it differs from ``vehicle`` (floats: one plant; intervals: a box of
        plants); None: the plant is ``vehicle``.

    Returns
    -------
    HoverQuantities
        ``A1``, ``A2`` [N] (A of (37)), ``f`` [N], ``v`` (29), ``w`` [rad], ``tension`` T [N],
        ``cos_d``, ``d`` = phi_Q - phi_L [rad], ``phl``, ``phq`` [rad], ``dphl`` [rad/s].
    """
    mq, ml, l, g = vehicle.quad_mass, vehicle.load_mass, vehicle.cable_length, vehicle.gravity
    m = mq + ml
    kpL, kdL = gains.load_attitude
    kpx, kdx = gains.load_position
    ex, ez, el, eq, vx, vz, del_, deq = e
    phl, phq, dphl = ref.phl + el, ref.phq + eq, ref.dphl + del_
    fb1 = -kpx * ex - kdx * vx
    fb2 = -kpx * ez - kdx * vz
    if check_split(split) == "paper":
        A1, A2 = fb1 + ml * ref.a_l[0], fb2 + ml * (ref.a_l[1] + g)
        B1, B2 = mq * ref.a_q[0], mq * (ref.a_q[1] + g)
    else:  # mass-weighted split of erratum P3-5: A + B unchanged
        A1, A2 = (ml / m) * fb1 + ml * ref.a_l[0], (ml / m) * fb2 + ml * (ref.a_l[1] + g)
        B1, B2 = (mq / m) * fb1 + mq * ref.a_q[0], (mq / m) * fb2 + mq * (ref.a_q[1] + g)
    phld = ops.atan(-A1 / A2)
    f = -(A1 + B1) * ops.sin(phq) + (A2 + B2) * ops.cos(phq)
    v = -kpL * (phl - phld) - kdL * del_
    if not ref.is_hover:
        v = v + ref.ddphl * (mq * l) / f
    w = sector_w(v, ops, ref)
    d = phq - phl
    cd = ops.cos(d)
    if plant is None:
        T = (ml / m) * (f * cd + (mq * l) * dphl * dphl)
    else:
        T = plant.load_share * (plant.thrust_gain * f * cd + plant.mql * dphl * dphl)
    return HoverQuantities(A1=A1, A2=A2, f=f, v=v, w=w, tension=T, cos_d=cd, d=d, phl=phl, phq=phq, dphl=dphl)


def hover_closed_loop(e, vehicle: Vehicle, gains: Gains, ops, split: str,
                      ref: Nominal = HOVER, plant: PlantParams | None = None,
                      quantities: HoverQuantities | None = None) -> list:
    """Time derivative of the error state e = x - x^d(t), a list of 8 components (same type as
    ``e``): the closed loop minus the nominal's own derivative (zero at e = 0).

    ``plant``: the true plant when it differs from the controller's model ``vehicle`` (which
    the cascade keeps); then the applied thrust is k_f f, (18)-(20) use the plant's masses,
    length and inertia (M = J_Q u from the controller's J_Q, so phiddot_Q = (J_Q / J_Q') u) and
    the error dynamics need not vanish at e = 0 (the equilibrium moves: :mod:`.robust`).

    Parameters
    ----------
    e : sequence of 8
        Error state (floats, arrays or intervals).
    vehicle : Vehicle
        The controller's model (and the plant when ``plant`` is None).
    gains : Gains
        The cascade's gains.
    ops : namespace
        Elementary functions for the type of ``e`` (see :func:`hover_quantities`).
    split : str
        ``"paper"`` or ``"mass_weighted"``.
    ref : Nominal
        The nominal (default ``HOVER``).
    plant : PlantParams or None
        The true plant when it differs from ``vehicle`` (floats: one plant; intervals: a box of
        plants); None: the plant is ``vehicle``.
    quantities : HoverQuantities, optional
        :func:`hover_quantities` of the same arguments, when the caller has it already (so that
        it is not evaluated twice); None: computed here.

    Returns
    -------
    list of 8
        edot, same type as ``e``.
    """
    mq, ml, l, g = vehicle.quad_mass, vehicle.load_mass, vehicle.cable_length, vehicle.gravity
    m = mq + ml
    kpQ, kdQ = gains.quad_attitude
    ex, ez, el, eq, vx, vz, del_, deq = e
    q = hover_quantities(e, vehicle, gains, ops, split, ref, plant) if quantities is None else quantities
    f, w, d, phl, phq, dphl = q.f, q.w, q.d, q.phl, q.phq, q.dphl
    ddphq = -kpQ * (phq - (phl + w)) - kdQ * deq
    if plant is None:
        a_p = -(f * q.cos_d + (mq * l) * dphl * dphl) / m
        rows = [vx, vz, del_, deq, a_p * ops.sin(phl), -a_p * ops.cos(phl) - g, f * ops.sin(d) / (mq * l), ddphq]
    else:
        fp = plant.thrust_gain * f
        a_p = -(fp * q.cos_d + plant.mql * dphl * dphl) * plant.inv_mass
        r = plant.inertia_ratio
        # M / J_Q' - phiddot_Q^d = r (ddphq + phiddot_Q^d) - phiddot_Q^d
        row7 = r * ddphq if ref.is_hover else r * ddphq + (r - 1.0) * ref.ddphq
        rows = [vx, vz, del_, deq, a_p * ops.sin(phl), -a_p * ops.cos(phl) - g, fp * ops.sin(d) * plant.inv_mql,
                row7]
    if not ref.is_hover:
        # minus the nominal accelerations; (25) feeds phiddot_Q^d forward, so row 7 has none left
        rows[4] = rows[4] - ref.a_l[0]
        rows[5] = rows[5] - ref.a_l[1]
        rows[6] = rows[6] - ref.ddphl
    return rows


def hover_closed_loop_array(E: np.ndarray, vehicle: Vehicle, gains: Gains, split: str,
                            ref: Nominal = HOVER, plant: PlantParams | None = None) -> np.ndarray:
    """Vectorised numpy form: E (..., 8) -> Edot (..., 8) (``plant``: floats, one plant).

    Parameters
    ----------
    E : (..., 8) array
        Error states.
    vehicle : Vehicle
        The controller's model (and the plant when ``plant`` is None).
    gains : Gains
        The cascade's gains.
    split : str
        ``"paper"`` or ``"mass_weighted"``.
    ref : Nominal
        The nominal (default ``HOVER``).
    plant : PlantParams or None
        One true plant (float fields, :meth:`PlantParams.of_point`); None: the plant is ``vehicle``.

    Returns
    -------
    (..., 8) array
        Edot.
    """
    E = np.asarray(E, float)
    out = hover_closed_loop([E[..., i] for i in range(8)], vehicle, gains, NUMPY_OPS, split, ref, plant)
    return np.stack(np.broadcast_arrays(*out), axis=-1)
