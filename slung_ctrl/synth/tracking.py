"""Chirp tracking (paper Fig. 7, continued past resonance), its structural limit, and a tracking objective.

Structural limit of the load-attitude law (29)
----------------------------------------------
On the flat nominal the asin argument of (29) is exactly sin(phi_Q - phi_L) (errors zero,
v = phiddot_L^d m_Q l / f, and (19) corrected (erratum M2) m_Q l phiddot_L = f sin(phi_Q - phi_L)).
asin returns angles in [-90, 90] deg, so once the nominal needs |phi_Q - phi_L| >= 90 deg (thrust
perpendicular to the cable, then beyond) no gain can make (29) produce it.
:func:`structural_limit` is the lowest frequency of a load sinusoid of the given amplitude at
which max_t |phi_Q - phi_L| reaches 90 deg (bisection on the planar flatness map; a slow chirp
passes through the same states at its instantaneous frequency).

Tracking measures (:func:`chirp_metrics`)
-----------------------------------------
On a linear chirp f0 -> f1 from the nominal state plus a horizontal load error (Fig. 7 run A),
per gain set (all gain sets of a batch in one :func:`slung_ctrl.sim.simulate_batch` call, gains
as ``(B,)`` arrays): the highest instantaneous frequency up to which the load error stays below
``tolerance`` (from the first time it is below it), the peak load swing up to then, and the RMS
error over the sweep up to a common frequency. Optionally the plant differs from the controller's
model (Fig. 7 runs B, C: mass errors).

Tracking objective (:func:`optimise_tracking`)
----------------------------------------------
A second objective, for analysis: maximise the tracked frequency (capped at the structural
limit, beyond which no gain helps), then minimise the RMS error over a perturbation set (model
match + initial error, a heavier load), subject to the *linear* margins of the gate
(:func:`slung_ctrl.synth.search.linear_margins`, score >= 0). The region certificate is not a
constraint: the resulting gains are verified separately and need not pass the gate. Each
iteration polls the 2d compass directions in one batched simulation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .. import references
from ..errors import FlatnessError
from ..params import Gains, Vehicle
from .settings import TrackingSpec

__all__ = ["asin_argument", "max_relative_angle", "structural_limit", "ChirpMetrics", "chirp_metrics",
           "optimise_tracking", "TrackingResult", "stack_gains"]

LIMIT_XTOL = 1e-6        # [Hz] bisection tolerance of the structural limit
PERIOD_SAMPLES = 4001    # samples per period of the nominal


def _flag(vehicle: Vehicle, amplitude, frequency_hz: float, t: np.ndarray):
    from ..flatness import planar as flat

    ref = references.sinusoid(amplitude=amplitude, frequency_hz=frequency_hz)
    return flat.flag(ref.flat(t), vehicle, t=t)


def asin_argument(vehicle: Vehicle, amplitude, frequency_hz: float, t: np.ndarray) -> np.ndarray:
    """sin(phi_Q - phi_L) of the flat nominal of x_L = amplitude sin(2 pi f t), shape (T,).

    Equal to the asin argument of (29) on the nominal, phiddot_L m_Q l / f (erratum M2).

    Parameters
    ----------
    vehicle : Vehicle
        The plant (scalar fields).
    amplitude : float or (a_x, a_z)
        Load amplitude [m].
    frequency_hz : float
        f [Hz].
    t : (T,) array
        Times [s].

    Returns
    -------
    (T,) array
        sin(phi_Q - phi_L).
    """
    fl = _flag(vehicle, amplitude, frequency_hz, np.asarray(t, float))
    return np.sin(fl.phi_Q[:, 0] - fl.phi_L[:, 0])


def max_relative_angle(vehicle: Vehicle, amplitude, frequency_hz: float) -> float:
    """max over one period of |phi_Q - phi_L| [rad] of the flat nominal (wrapped to (-pi, pi]).

    Parameters
    ----------
    vehicle : Vehicle
        The plant.
    amplitude : float or (a_x, a_z)
        Load amplitude [m].
    frequency_hz : float
        f [Hz] (> 0).

    Returns
    -------
    float
        The angle [rad].
    """
    t = np.linspace(0.0, 1.0 / frequency_hz, PERIOD_SAMPLES)
    fl = _flag(vehicle, amplitude, frequency_hz, t)
    d = np.remainder(fl.phi_Q[:, 0] - fl.phi_L[:, 0] + np.pi, 2 * np.pi) - np.pi
    return float(np.max(np.abs(d)))


def structural_limit(vehicle: Vehicle, amplitude, f_lo: float = 0.05, f_hi: float = 2.0) -> float:
    """Lowest frequency [Hz] at which the nominal needs |phi_Q - phi_L| = 90 deg (asin argument 1).

    Bisection on [f_lo, f_hi]; returns inf when even f_hi stays below 90 deg. The nominal
    angle grows with frequency over this range for the amplitudes of Fig. 7 (checked at the
    ends of the bracket, not assumed elsewhere).

    Parameters
    ----------
    vehicle : Vehicle
        The plant.
    amplitude : float or (a_x, a_z)
        Load amplitude [m].
    f_lo, f_hi : float
        The bracket [Hz] (default 0.05, 2.0).

    Returns
    -------
    float
        The frequency [Hz], or inf.
    """
    def over(f):
        try:
            return max_relative_angle(vehicle, amplitude, f) >= np.pi / 2
        except FlatnessError:      # the nominal would need a slack cable
            return True
    if over(f_lo):
        return f_lo
    if not over(f_hi):
        return math.inf
    lo, hi = f_lo, f_hi
    while hi - lo > LIMIT_XTOL:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if over(mid) else (mid, hi)
    return 0.5 * (lo + hi)


@dataclass(frozen=True, slots=True)
class ChirpMetrics:
    """Tracking measures of B gain sets on one chirp (arrays of shape (B,)).

    Attributes
    ----------
    f_tracked : highest instantaneous frequency [Hz] up to which |x_L - x_L^d| < tolerance
        (from the first time it is); f1 if never lost.
    peak_swing_deg : largest |phi_L| [deg] up to the loss of tracking.
    rms_error : RMS of |x_L - x_L^d| [m] over the sweep up to ``rms_until_hz``.
    max_error : largest error [m] over the same window (after the first time below tolerance).
    rms_until_hz : the common window's end [Hz].
    spec : TrackingSpec
        The chirp and tolerance measured against.
    """

    f_tracked: np.ndarray
    peak_swing_deg: np.ndarray
    rms_error: np.ndarray
    max_error: np.ndarray
    rms_until_hz: float
    spec: TrackingSpec = field(default_factory=TrackingSpec)


def stack_gains(gains_list) -> Gains:
    """B gain sets as one Gains with (B,) entries (for a batched simulation).

    Parameters
    ----------
    gains_list : sequence of Gains
        B scalar gain sets.

    Returns
    -------
    Gains
        Every entry a (B,) array.
    """
    k = np.array([[float(np.asarray(v)) for pair in (g.quad_attitude, g.load_attitude, g.load_position) for v in pair]
                  for g in gains_list])
    return Gains(quad_attitude=(k[:, 0], k[:, 1]), load_attitude=(k[:, 2], k[:, 3]), load_position=(k[:, 4], k[:, 5]))


def chirp_metrics(vehicle: Vehicle, gains_list, spec: TrackingSpec, *, split: str, limits=None,
                  plant: Vehicle | None = None, rms_until_hz: float | None = None) -> ChirpMetrics:
    """Simulate each gain set on the chirp of ``spec`` and measure the tracking (see the module docstring).

    Parameters
    ----------
    vehicle : Vehicle
        The controller's model (and the plant unless ``plant``).
    gains_list : sequence of Gains
    spec : TrackingSpec
    split : "paper" or "mass_weighted"
        The tier-3 law (required: the spec's, :attr:`slung_ctrl.control.Cascade.split`).
    limits : ActuatorLimits, optional
        The actuator limits (the spec's :attr:`slung_ctrl.control.Cascade.limits`).
    plant : Vehicle, optional
        A different plant (mass errors).
    rms_until_hz : float, optional
        End of the RMS window [Hz] (default f1).

    Returns
    -------
    ChirpMetrics
        (B,) arrays, one entry per gain set.
    """
    from ..models import planar
    from ..sim import simulate_batch

    gains_list = list(gains_list)
    B = len(gains_list)
    ref = references.chirp(amplitude=spec.amplitude, f0_hz=spec.f0_hz, f1_hz=spec.f1_hz, duration=spec.duration)
    x0 = np.repeat(ref.feedforward([0.0], vehicle).state, B, axis=0)
    x0[:, planar.XL] += spec.initial_error
    res = simulate_batch(vehicle if plant is None else plant, stack_gains(gains_list), ref, x0, spec.duration, spec.dt,
                         controller_vehicle=vehicle, limits=limits, split=split, record_dt=max(spec.dt, 0.01))
    t, err = res.t, np.asarray(res.error)
    freq = ref.frequency(t)
    until = spec.f1_hz if rms_until_hz is None else float(rms_until_hz)
    f_tr, swing, rms, emax = (np.empty(B) for _ in range(4))
    for i in range(B):
        e = np.where(np.isfinite(err[i]), err[i], np.inf)
        below = np.nonzero(e < spec.tolerance)[0]
        k0 = below[0] if below.size else len(t)
        bad = np.nonzero(e[k0:] >= spec.tolerance)[0]
        k1 = k0 + bad[0] if bad.size else len(t)
        f_tr[i] = freq[k1 - 1] if k1 > k0 else np.nan
        swing[i] = np.degrees(np.max(np.abs(res.x[i, :max(k1, 1), planar.PHI_L])))
        win = (freq <= until)
        rms[i] = float(np.sqrt(np.mean(np.minimum(e[win], 1e3) ** 2)))
        emax[i] = float(np.max(e[k0:][win[k0:]])) if k0 < len(t) else np.inf
    return ChirpMetrics(f_tr, swing, rms, emax, until, spec)


@dataclass(frozen=True, slots=True)
class TrackingResult:
    """Outcome of :func:`optimise_tracking`: the gains, their measures and the work done.

    Attributes
    ----------
    gains : Gains
        The tracking-oriented gains.
    start : Gains
        The starting gains.
    f_tracked, rms : float
        Their tracked frequency [Hz] (capped) and RMS error [m], averaged over the plants.
    start_f_tracked, start_rms : float
        The same for the start.
    linear_score : float
        The gate's linear score of ``gains`` (>= 0: the linear checks pass).
    simulations : int
        Chirp simulations run.
    history : tuple
        (f_tracked, rms) of the start and of each improvement.
    """

    gains: Gains
    start: Gains
    f_tracked: float
    rms: float
    start_f_tracked: float
    start_rms: float
    linear_score: float
    simulations: int
    history: tuple = ()


def optimise_tracking(config, settings, *, plants=None, iterations: int = 6, step: float = 0.125,
                      progress=None) -> TrackingResult:
    """Tracking-oriented gains (see the module docstring); deterministic (no randomness at all).

    Parameters
    ----------
    config : VerifyConfig
        Vehicle, requirements and starting gains.
    settings : SynthesisSettings
        Bounds, weights, the bandwidth cap and ``tracking`` (the chirp).
    plants : sequence of Vehicle, optional
        The perturbation set (default: the model itself and a 10 % heavier load, Fig. 7 runs A and C).
    iterations : int
        Compass iterations (one batched simulation per plant each).
    step : float
        First compass step, a fraction of each log-bound range (halved when no poll improves).
    progress : callable, optional
        ``progress("synth: tracking", fraction)`` at each iteration and at the end.

    Returns
    -------
    TrackingResult
        The best gains found and the measures.
    """
    import dataclasses

    from .search import Problem
    from .vector import gains_to_vector

    veh = config.vehicle
    spec = settings.tracking
    if plants is None:
        plants = [veh, dataclasses.replace(veh, load_mass=1.1 * veh.load_mass)]
    limit = structural_limit(veh, spec.amplitude)
    cap = min(limit, spec.f1_hz)
    prob = Problem(config, dataclasses.replace(settings, budget_linear=10 ** 6, budget_roa=0))
    d = int(prob.free.sum())
    sims = 0

    def measure(ks):
        nonlocal sims
        gl = [prob.linear(k).gains for k in ks]
        ms = [chirp_metrics(veh, gl, spec, split=prob.loop.split, limits=prob.loop.limits, plant=p, rms_until_hz=cap)
              for p in plants]
        sims += len(plants)
        f = np.minimum(ms[0].f_tracked, cap)
        rms = np.mean([m.rms_error for m in ms], axis=0)
        return f, rms

    def key(f, rms):
        # primary: tracked frequency (to 1 mHz, the chirp's resolution), then lower RMS
        return (np.round(np.nan_to_num(f, nan=0.0), 3), -rms)

    k0 = prob.from_unit(prob.to_unit(np.log(gains_to_vector(config.gains, log=False))))
    f0, r0 = measure([k0])
    best_k, best = k0, key(f0[0], r0[0])
    start = (float(f0[0]), float(r0[0]))
    u = prob.to_unit(np.log(best_k))
    history = [(float(f0[0]), float(r0[0]))]
    for it in range(iterations):
        if progress:
            progress("synth: tracking", it / iterations)
        polls = []
        for i in range(d):
            for sgn in (1.0, -1.0):
                v = u.copy()
                v[i] = np.clip(v[i] + sgn * step, 0.0, 1.0)
                k = prob.from_unit(v)
                if prob.linear(k).score >= 0.0:          # the gate's linear checks (and the bandwidth cap)
                    polls.append((v, k))
        if not polls:
            step *= 0.5
            continue
        f, rms = measure([k for _, k in polls])
        keys = [key(a, b) for a, b in zip(f, rms)]
        j = max(range(len(keys)), key=lambda i: keys[i])
        if keys[j] > best:
            best, (u, best_k) = keys[j], polls[j]
            history.append((float(f[j]), float(rms[j])))
        else:
            step *= 0.5
    if progress:
        progress("synth: tracking", 1.0)
    g = prob.linear(best_k).gains
    return TrackingResult(g, config.gains, float(best[0]), float(-best[1]), start[0], start[1],
                          float(prob.linear(best_k).score), sims, tuple(history))
