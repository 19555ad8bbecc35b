"""Reference trajectories for the planar cascade (paper Sec. IV-V).

Two kinds of reference, each a frozen record:

* **flat references** (``mode == "load_position"``): the load position x_L = [x, z] [m] and
  its derivatives 0..6, the flat output of Lemma 1. ``flat(t)`` returns ``(T, 7, 2)``;
  ``feedforward(t, vehicle)`` maps it through :func:`slung_ctrl.flatness.planar.flag` to the
  nominal state and input (Remark 2: the moment needs x_L^(6)). Every derivative is exact:
  closed forms for :func:`hover` and :func:`sinusoid`, the truncated-Taylor jet recursion of
  :mod:`slung_ctrl.flatness.jets` for :func:`chirp`, the polynomial itself for
  :func:`from_trajectory` and :func:`step`. Never finite differences.
* **attitude references** (``mode == "quad_attitude"`` or ``"load_attitude"``): an angle
  phi^d(t) [rad] with derivatives 0..4 (``angle(t)`` ``(T, 5)``) and a constant thrust, for
  the paper's quadrotor-attitude (Prop. 1) and load-attitude (Prop. 2) flight modes.

``max_order`` is the number of exact derivatives a reference supplies; the load-position
cascade needs 6 (:func:`slung_ctrl.control.cascade.check_reference` rejects fewer).

Chirp phase (:func:`chirp`), with D the sweep duration::

    linear:       theta(t) = 2 pi (f0 t + (f1 - f0) t^2 / (2 D)),   f(t) = f0 + (f1 - f0) t / D
    exponential:  theta(t) = 2 pi f0 D / ln(k) (k^(t/D) - 1),  k = f1/f0,  f(t) = f0 k^(t/D)

so the instantaneous frequency theta'(t) / (2 pi) runs from f0 at t = 0 to f1 at t = D; past D
the same formula continues (the frequency keeps changing), before 0 likewise.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from math import pi
from typing import Any

import numpy as np

from .errors import ConfigError, ShapeError, TrajectoryError
from .params import Vehicle

__all__ = [
    "FLAT_DERIVATIVES", "FlatReference", "Hover", "Sinusoid", "Chirp", "FromTrajectory",
    "AttitudeReference", "hover", "sinusoid", "chirp", "from_trajectory", "step",
    "quad_attitude", "load_attitude", "as_times",
]

#: Derivatives 0..6 of the load position make up the flat flag (Remark 2).
FLAT_DERIVATIVES = 6
#: Derivatives 0..4 of an attitude reference are returned by ``angle(t)``.
ANGLE_DERIVATIVES = 4


# --------------------------------------------------------------------------- input checks

def as_times(t: object, name: str = "t") -> np.ndarray:
    """Times as a finite float64 1-D array ``(T,)`` (a scalar becomes ``(1,)``).

    Parameters
    ----------
    t : array_like
        Times [s], a scalar or a 1-D array.
    name : str
        Argument name for the error message (default ``"t"``).

    Returns
    -------
    (T,) array
        The times.

    Raises
    ------
    ConfigError
        Non-numeric, more than 1-D, or non-finite times.
    """
    try:
        tt = np.atleast_1d(np.asarray(t, dtype=float))
    except (TypeError, ValueError):
        raise ConfigError(f"`{name}` must be numeric times in s, got {t!r}.") from None
    if tt.ndim != 1:
        raise ShapeError(f"`{name}` must be a 1-D array of times (T,), got shape {tt.shape}.")
    if not np.all(np.isfinite(tt)):
        raise ConfigError(f"`{name}` must be finite, got {tt[~np.isfinite(tt)][0]!r}.")
    return tt


def _pair(name: str, value: object) -> tuple[float, float]:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(f"`{name}` must be a pair (x, z) of finite numbers, got {value!r}.") from None
    if arr.ndim == 0:
        arr = np.full(2, float(arr))
    if arr.shape != (2,) or not np.all(np.isfinite(arr)):
        raise ConfigError(f"`{name}` must be a pair (x, z) of finite numbers, got {value!r}.")
    return float(arr[0]), float(arr[1])


def _scalar(name: str, value: object, *, positive: bool = False, nonnegative: bool = False) -> float:
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ConfigError(f"`{name}` must be a finite number, got {value!r}.") from None
    if not np.isfinite(v):
        raise ConfigError(f"`{name}` must be a finite number, got {value!r}.")
    if positive and not v > 0.0:
        raise ConfigError(f"`{name}` must be > 0, got {value!r}.")
    if nonnegative and not v >= 0.0:
        raise ConfigError(f"`{name}` must be >= 0, got {value!r}.")
    return v


# ------------------------------------------------------------------------ flat references

class FlatReference:
    """Base of the load-position references: ``flat(t)``, ``max_order``, ``feedforward``.

    Subclasses are frozen dataclasses implementing ``_flat(t) -> (T, 7, 2)``.
    """

    __slots__ = ()
    mode = "load_position"

    def flat(self, t: object) -> np.ndarray:
        """Load position x_L = [x, z] and its derivatives 0..6 at times t.

        Parameters
        ----------
        t : (T,) array
            Times [s].

        Returns
        -------
        (T, 7, 2) array
            ``out[:, k]`` is d^k x_L / dt^k [m / s^k].
        """
        return self._flat(as_times(t))

    def feedforward(self, t: object, vehicle: Vehicle):
        """The flat nominal at times t: :func:`slung_ctrl.flatness.planar.flag` of ``flat(t)``.

        Parameters
        ----------
        t : array_like
            Times [s] (scalar or (T,)).
        vehicle : Vehicle
            The controller's nominal plant.

        Returns
        -------
        PlanarFlag
            Batch shape (T,); raises FlatnessError where the nominal tension would be <= 0.
        """
        from .flatness import planar as _flatness  # flatness sits above this module's imports

        tt = as_times(t)
        return _flatness.flag(self._flat(tt), vehicle, t=tt)

    def _flat(self, t: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError


@dataclass(frozen=True, slots=True)
class Hover(FlatReference):
    """Constant load position (all derivatives zero).

    Attributes
    ----------
    position : (x, z)
        Load position x_L [m].
    max_order : int
        Exact derivatives supplied (6).
    """

    position: tuple[float, float]
    max_order: int = FLAT_DERIVATIVES

    def _flat(self, t: np.ndarray) -> np.ndarray:
        out = np.zeros((t.size, FLAT_DERIVATIVES + 1, 2))
        out[:, 0, :] = self.position
        return out


@dataclass(frozen=True, slots=True)
class Sinusoid(FlatReference):
    """x_L,i(t) = center_i + amplitude_i sin(2 pi f t + phase_i), i in {x, z}.

    Derivatives in closed form: d^k/dt^k sin(w t + p) = w^k sin(w t + p + k pi / 2).

    Attributes
    ----------
    amplitude : (a_x, a_z)
        Amplitudes [m].
    frequency_hz : float
        f [Hz].
    center : (x, z)
        Mean position [m].
    phase : (p_x, p_z)
        Phases [rad].
    max_order : int
        Exact derivatives supplied (6).
    """

    amplitude: tuple[float, float]
    frequency_hz: float
    center: tuple[float, float]
    phase: tuple[float, float]
    max_order: int = FLAT_DERIVATIVES

    def _flat(self, t: np.ndarray) -> np.ndarray:
        w = 2.0 * pi * self.frequency_hz
        k = np.arange(FLAT_DERIVATIVES + 1)
        arg = w * t[:, None, None] + np.asarray(self.phase)[None, None, :] + (k * (pi / 2))[None, :, None]
        out = np.asarray(self.amplitude) * (w ** k)[None, :, None] * np.sin(arg)
        out[:, 0, :] += self.center
        return out


@dataclass(frozen=True, slots=True)
class Chirp(FlatReference):
    """x_L,i(t) = center_i + amplitude_i sin(theta(t) + phase_i) with a swept frequency.

    theta(t) is given in the module docstring (linear or exponential sweep from f0 at t = 0
    to f1 at t = D); the derivatives of sin(theta) come from the exact jet recursion
    s' = c theta', c' = -s theta' (:func:`slung_ctrl.flatness.jets.sin_cos`).

    Attributes
    ----------
    amplitude : (a_x, a_z)
        Amplitudes [m].
    f0_hz, f1_hz : float
        Frequency at t = 0 and at t = duration [Hz].
    duration : float
        D, the sweep time [s].
    center : (x, z)
        Mean position [m].
    phase : (p_x, p_z)
        Phases [rad].
    sweep : str
        ``"linear"`` or ``"exponential"`` phase law theta(t).
    max_order : int
        Exact derivatives supplied (6).
    """

    amplitude: tuple[float, float]
    f0_hz: float
    f1_hz: float
    duration: float
    center: tuple[float, float]
    phase: tuple[float, float]
    sweep: str = "linear"
    max_order: int = FLAT_DERIVATIVES

    def phase_jet(self, t: object) -> np.ndarray:
        """theta(t) and its derivatives 0..6, ``(T, 7)`` [rad / s^k].

        Parameters
        ----------
        t : array_like
            Times [s].

        Returns
        -------
        (T, 7) array
            theta and its time derivatives 0..6.
        """
        t = as_times(t)
        K = FLAT_DERIVATIVES
        th = np.zeros((t.size, K + 1))
        f0, f1, D = self.f0_hz, self.f1_hz, self.duration
        if self.sweep == "linear" or f1 == f0:
            rate = (f1 - f0) / D
            th[:, 0] = 2.0 * pi * (f0 * t + 0.5 * rate * t * t)
            th[:, 1] = 2.0 * pi * (f0 + rate * t)
            th[:, 2] = 2.0 * pi * rate
        else:
            lam = np.log(f1 / f0) / D               # d/dt ln f(t)
            grow = np.exp(lam * t)                  # k^(t/D)
            th[:, 0] = 2.0 * pi * f0 * np.expm1(lam * t) / lam
            for n in range(1, K + 1):
                th[:, n] = 2.0 * pi * f0 * lam ** (n - 1) * grow
        return th

    def frequency(self, t: object) -> np.ndarray:
        """Instantaneous frequency theta'(t) / (2 pi) [Hz], ``(T,)``.

        Parameters
        ----------
        t : array_like
            Times [s].

        Returns
        -------
        (T,) array
            The frequency [Hz].
        """
        return self.phase_jet(t)[:, 1] / (2.0 * pi)

    def _flat(self, t: np.ndarray) -> np.ndarray:
        from .flatness import jets

        th = self.phase_jet(t)
        out = np.empty((t.size, FLAT_DERIVATIVES + 1, 2))
        for i in range(2):
            u = th.copy()
            u[:, 0] += self.phase[i]
            s, _ = jets.sin_cos(u)
            out[:, :, i] = self.amplitude[i] * s
        out[:, 0, :] += self.center
        return out


@dataclass(frozen=True, slots=True)
class FromTrajectory(FlatReference):
    """A planned trajectory (e.g. :func:`slung_ctrl.trajectory.minimum_derivative`).

    Inside [0, duration] the flat flag is ``traj.flat(t)``; outside it the end point is held
    with zero derivatives (continuous for rest-to-rest plans; the derivatives above the
    plan's boundary conditions jump there).

    Attributes
    ----------
    traj : trajectory object
        The plan, with ``flat(t)`` and ``duration``.
    max_order : int
        Exact derivatives the plan supplies.
    duration : float
        End of the plan [s].
    start, end : (2,) arrays
        Load positions [m] held before t = 0 and after ``duration``.
    """

    traj: Any
    max_order: int
    duration: float
    start: np.ndarray = field(repr=False)
    end: np.ndarray = field(repr=False)

    def _flat(self, t: np.ndarray) -> np.ndarray:
        out = np.zeros((t.size, FLAT_DERIVATIVES + 1, 2))
        inside = (t >= 0.0) & (t <= self.duration)
        if np.any(inside):
            out[inside] = np.asarray(self.traj.flat(t[inside]))[:, : FLAT_DERIVATIVES + 1, :]
        out[t < 0.0, 0, :] = self.start
        out[t > self.duration, 0, :] = self.end
        return out


def hover(position: object = (0.0, 0.0)) -> Hover:
    """Hold the load at ``position`` = (x, z) [m].

    Parameters
    ----------
    position : (x, z)
        Load position [m] (default the origin).

    Returns
    -------
    Hover
        The reference.
    """
    return Hover(_pair("position", position))


def sinusoid(amplitude: object = (0.5, 0.0), frequency_hz: object = 0.45, center: object = (0.0, 0.0),
             phase: object = 0.0) -> Sinusoid:
    """Sinusoidal load trajectory (paper Fig. 4).

    Parameters
    ----------
    amplitude : (a_x, a_z)
        Amplitudes [m] (a scalar applies to both axes).
    frequency_hz : float
        f > 0 [Hz].
    center : (x, z)
        Mean position [m].
    phase : float or (p_x, p_z)
        Phase [rad] of each axis.

    Returns
    -------
    Sinusoid
        The reference.
    """
    return Sinusoid(_pair("amplitude", amplitude), _scalar("frequency_hz", frequency_hz, positive=True),
                    _pair("center", center), _pair("phase", phase))


def chirp(amplitude: object = (0.5, 0.25), f0_hz: object = 0.2, f1_hz: object = 0.5, duration: object = 60.0,
          center: object = (0.0, 0.0), sweep: str = "linear", phase: object = 0.0) -> Chirp:
    """Fixed-amplitude sinusoid with a slowly swept frequency (paper Figs. 7-9).

    Parameters
    ----------
    amplitude : (a_x, a_z)
        Amplitudes [m].
    f0_hz, f1_hz : float
        Frequency at t = 0 and at t = duration [Hz], both > 0.
    duration : float
        D > 0 [s], the sweep time.
    center : (x, z)
        Mean position [m].
    sweep : "linear" or "exponential"
        The phase law theta(t) of the module docstring.
    phase : float or (p_x, p_z)
        Phase offset [rad] of each axis.

    Returns
    -------
    Chirp
        The reference.
    """
    if sweep not in ("linear", "exponential"):
        raise ConfigError(f"`sweep` must be 'linear' or 'exponential', got {sweep!r}.")
    return Chirp(_pair("amplitude", amplitude), _scalar("f0_hz", f0_hz, positive=True),
                 _scalar("f1_hz", f1_hz, positive=True), _scalar("duration", duration, positive=True),
                 _pair("center", center), _pair("phase", phase), sweep)


def from_trajectory(traj: Any, max_order: int | None = None) -> FromTrajectory:
    """Wrap a planned trajectory with ``traj.flat(t) -> (T, 7, 2)`` and ``traj.duration``.

    Parameters
    ----------
    traj : trajectory object
        E.g. the result of :func:`slung_ctrl.trajectory.minimum_derivative` on 2-D waypoints.
    max_order : int, optional
        Derivatives the plan supplies; by default ``min(6, traj.degree)`` when the plan has a
        ``degree`` (a degree-n polynomial has n non-trivial derivatives), else 6.

    Returns
    -------
    FromTrajectory
        The reference.

    Raises
    ------
    ConfigError
        ``traj`` lacks ``flat``/``duration``, or ``max_order`` is not a non-negative integer.
    """
    if not callable(getattr(traj, "flat", None)) or not hasattr(traj, "duration"):
        raise ConfigError(f"`traj` must have a flat(t) method and a duration, got {type(traj).__name__}.")
    duration = _scalar("traj.duration", traj.duration, positive=True)
    if max_order is None:
        degree = getattr(traj, "degree", None)
        max_order = FLAT_DERIVATIVES if degree is None else min(FLAT_DERIVATIVES, int(degree))
    if isinstance(max_order, bool) or not isinstance(max_order, (int, np.integer)) or max_order < 0:
        raise ConfigError(f"`max_order` must be a non-negative integer, got {max_order!r}.")
    ends = np.asarray(traj.flat(np.array([0.0, duration])), dtype=float)
    if ends.ndim != 3 or ends.shape[1] < FLAT_DERIVATIVES + 1 or ends.shape[2] != 2:
        raise ShapeError(f"`traj.flat(t)` must return (T, 7, 2) for a planar load path, got shape {ends.shape}.")
    return FromTrajectory(traj, int(max_order), duration, ends[0, 0].copy(), ends[1, 0].copy())


def step(start: object, end: object, duration: object, *, order: int = 6) -> FromTrajectory:
    """Rest-to-rest point-to-point move of the load (paper Fig. 6).

    A single-segment minimum-derivative polynomial, (44) with k = ``order`` (6: the paper's
    choice), rest-to-rest (derivatives 1..k-1 zero at both ends); before t = 0 and after
    ``duration`` the end points are held.

    Parameters
    ----------
    start, end : (x, z)
        Load positions [m].
    duration : float
        Move time > 0 [s].
    order : int
        k of (44); k >= 4 gives the 6 derivatives the cascade needs.

    Returns
    -------
    FromTrajectory
        The move as a reference.
    """
    from .trajectory import minimum_derivative

    a, b = _pair("start", start), _pair("end", end)
    D = _scalar("duration", duration, positive=True)
    try:
        traj = minimum_derivative(np.array([a, b]), np.array([D]), order=order)
    except TrajectoryError as exc:
        raise ConfigError(f"`step` could not plan the move: {exc}") from None
    return from_trajectory(traj)


# -------------------------------------------------------------------- attitude references

@dataclass(frozen=True, slots=True)
class AttitudeReference:
    """phi^d(t) = offset + amplitude sin(2 pi f t + phase) [rad] and a constant thrust.

    Attributes
    ----------
    mode : "quad_attitude" or "load_attitude"
        Which angle is tracked: phi_Q (Prop. 1) or phi_L (Prop. 2).
    offset : float
        Mean angle [rad].
    amplitude : float
        Amplitude [rad].
    frequency_hz : float
        f [Hz].
    phase : float
        Phase [rad].
    thrust : float or None
        f [N]; None means the vehicle's hover thrust (m_Q + m_L) g.
    max_order : int
        Exact derivatives supplied (4).
    """

    mode: str
    offset: float
    amplitude: float
    frequency_hz: float
    phase: float
    thrust: float | None
    max_order: int = ANGLE_DERIVATIVES

    def angle(self, t: object) -> np.ndarray:
        """phi^d and its derivatives 0..4 at times t, ``(T, 5)`` [rad / s^k].

        Parameters
        ----------
        t : array_like
            Times [s].

        Returns
        -------
        (T, 5) array
            phi^d and its derivatives [rad / s^k].
        """
        t = as_times(t)
        w = 2.0 * pi * self.frequency_hz
        k = np.arange(ANGLE_DERIVATIVES + 1)
        out = self.amplitude * w ** k[None, :] * np.sin(w * t[:, None] + self.phase + k[None, :] * (pi / 2))
        out[:, 0] += self.offset
        return out

    def thrust_value(self, vehicle: Vehicle) -> float | np.ndarray:
        """The thrust command f [N].

        Parameters
        ----------
        vehicle : Vehicle
            Supplies the hover thrust (m_Q + m_L) g when ``thrust`` is None.

        Returns
        -------
        float or ndarray
            f [N].
        """
        return vehicle.hover_thrust if self.thrust is None else self.thrust


def _attitude(mode: str, angle: object, amplitude: object, frequency_hz: object, phase: object,
              thrust: object) -> AttitudeReference:
    f = None if thrust is None else _scalar("thrust", thrust, positive=True)
    return AttitudeReference(mode, _scalar("angle", angle), _scalar("amplitude", amplitude),
                             _scalar("frequency_hz", frequency_hz, nonnegative=True), _scalar("phase", phase), f)


def quad_attitude(angle: object = 0.0, amplitude: object = 0.0, frequency_hz: object = 0.0, phase: object = 0.0,
                  thrust: object = None) -> AttitudeReference:
    """Quadrotor-attitude flight mode (Prop. 1): phi_Q^d(t) = angle + amplitude sin(2 pi f t + phase).

    ``thrust`` [N] is applied open loop (None: hover thrust).

    Parameters
    ----------
    angle : float
        Offset of phi_Q^d [rad].
    amplitude : float
        Amplitude [rad].
    frequency_hz : float
        f [Hz] (>= 0).
    phase : float
        Phase [rad].
    thrust : float or None
        Open-loop thrust f [N] (> 0); None: hover thrust.

    Returns
    -------
    AttitudeReference
        The reference (``mode == "quad_attitude"``).
    """
    return _attitude("quad_attitude", angle, amplitude, frequency_hz, phase, thrust)


def load_attitude(angle: object = 0.0, amplitude: object = 0.0, frequency_hz: object = 0.0, phase: object = 0.0,
                  thrust: object = None) -> AttitudeReference:
    """Load-attitude flight mode (Prop. 2): phi_L^d(t) = angle + amplitude sin(2 pi f t + phase).

    ``thrust`` [N] is applied open loop (None: hover thrust).

    Parameters
    ----------
    angle : float
        Offset of phi_L^d [rad].
    amplitude : float
        Amplitude [rad].
    frequency_hz : float
        f [Hz] (>= 0).
    phase : float
        Phase [rad].
    thrust : float or None
        Open-loop thrust f [N] (> 0); None: hover thrust.

    Returns
    -------
    AttitudeReference
        The reference (``mode == "load_attitude"``).
    """
    return _attitude("load_attitude", angle, amplitude, frequency_hz, phase, thrust)

