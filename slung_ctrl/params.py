"""Physical parameters (SI units), validated at construction.

The vehicle is the paper's quadrotor with a cable-suspended point-mass load
(Sreenath, Michael & Kumar, ICRA 2013, Sec. II): m_Q, m_L, l (printed both as
L and l), J_Q and g.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import ConfigError, ShapeError

__all__ = ["Vehicle", "PlantRange", "Gains", "Region", "MassError", "DiskMarginRequirement", "Requirements",
           "ControllerTiming", "HUMMINGBIRD"]


def _check_positive(name: str, value: object) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"`{name}` must be finite, got {value!r}.")
    if not np.all(arr > 0.0):
        raise ConfigError(f"`{name}` must be > 0, got {value!r}.")
    return arr


@dataclass(frozen=True, slots=True, kw_only=True)
class Vehicle:
    """Quadrotor with a cable-suspended point-mass load (paper Sec. II).

    A scalar field may instead hold an array of shape ``(B,)`` for parameter
    uncertainty in Monte Carlo; the model kernels broadcast it against the batch.

    Parameters
    ----------
    quad_mass : float
        m_Q [kg], mass of the quadrotor.
    load_mass : float
        m_L [kg], mass of the suspended load.
    cable_length : float
        l [m], length of the taut cable (L in the paper's 3D section).
    quad_inertia : float or (3, 3) array
        J_Q [kg m^2]: a scalar for the planar model (inertia about the roll
        axis), or the symmetric positive-definite body inertia for 3D. A scalar
        is taken as the isotropic matrix ``J_Q * I`` by the 3D model.
    gravity : float
        g [m/s^2], default 9.81.
    """

    quad_mass: float
    load_mass: float
    cable_length: float
    quad_inertia: float | np.ndarray
    gravity: float = 9.81

    def __post_init__(self) -> None:
        for name in ("quad_mass", "load_mass", "cable_length", "gravity"):
            arr = _check_positive(name, getattr(self, name))
            if arr.ndim > 1:
                raise ShapeError(f"`{name}` must be a scalar or a 1-D batch, got shape {arr.shape}.")
            object.__setattr__(self, name, float(arr) if arr.ndim == 0 else arr)
        J = np.asarray(self.quad_inertia, dtype=float)
        if J.ndim == 0 or J.ndim == 1:
            _check_positive("quad_inertia", J)
            object.__setattr__(self, "quad_inertia", float(J) if J.ndim == 0 else J)
        elif J.shape == (3, 3):
            if not np.all(np.isfinite(J)):
                raise ConfigError(f"`quad_inertia` must be finite, got {J.tolist()!r}.")
            if not np.allclose(J, J.T, rtol=1e-12, atol=1e-15):
                raise ConfigError(f"`quad_inertia` must be symmetric, got {J.tolist()!r}.")
            if np.linalg.eigvalsh(J).min() <= 0.0:
                raise ConfigError(f"`quad_inertia` must be positive definite, got {J.tolist()!r}.")
            J = J.copy()
            J.setflags(write=False)
            object.__setattr__(self, "quad_inertia", J)
        else:
            raise ShapeError(
                f"`quad_inertia` must be a scalar, a 1-D batch or a 3x3 matrix, got shape {J.shape}."
            )

    @property
    def total_mass(self) -> float | np.ndarray:
        """m = m_Q + m_L [kg]."""
        return self.quad_mass + self.load_mass

    @property
    def reduced_mass(self) -> float | np.ndarray:
        """mu = m_Q m_L / (m_Q + m_L) [kg], the mass of the relative (cable) motion."""
        return self.quad_mass * self.load_mass / (self.quad_mass + self.load_mass)

    @property
    def planar_inertia(self) -> float | np.ndarray:
        """J_Q for the planar model: the scalar, or J[0, 0] (roll axis) of a 3x3 matrix."""
        J = self.quad_inertia
        if isinstance(J, np.ndarray) and J.shape == (3, 3):
            return float(J[0, 0])
        return J

    @property
    def inertia_matrix(self) -> np.ndarray:
        """J_Q as a 3x3 matrix for the 3D model (a scalar J becomes J * I)."""
        J = self.quad_inertia
        if isinstance(J, np.ndarray) and J.shape == (3, 3):
            return J
        if isinstance(J, np.ndarray):
            raise ConfigError("a batched scalar `quad_inertia` has no 3x3 matrix form; pass a 3x3 matrix.")
        return J * np.eye(3)

    @property
    def hover_thrust(self) -> float | np.ndarray:
        """f at hover, (m_Q + m_L) g [N]."""
        return self.total_mass * self.gravity


#: The uncertain plant parameters of :class:`PlantRange`, in their order.
PLANT_PARAMETERS = ("quad_mass", "load_mass", "cable_length", "quad_inertia", "thrust_gain")


@dataclass(frozen=True, slots=True, kw_only=True)
class PlantRange:
    """The box of plants a gain set must hold for; the controller keeps its nominal model.

    Each field is the closed interval ``(lo, hi)`` (0 < lo <= hi, finite) of one parameter of
    the true plant: m_Q, m_L, l, the planar J_Q, and the thrust-gain factor k_f (the plant
    receives k_f f for the commanded f). A parameter without uncertainty is the single point of
    its nominal value (k_f: 1). A range may be one point and need not contain the nominal.

    Parameters
    ----------
    quad_mass, load_mass, cable_length, quad_inertia, thrust_gain : (float, float)
    """

    quad_mass: tuple[float, float]
    load_mass: tuple[float, float]
    cable_length: tuple[float, float]
    quad_inertia: tuple[float, float]
    thrust_gain: tuple[float, float] = (1.0, 1.0)

    def __post_init__(self) -> None:
        for name in PLANT_PARAMETERS:
            v = getattr(self, name)
            try:
                lo, hi = (float(x) for x in v)
            except (TypeError, ValueError):
                raise ConfigError(f"`vehicle.{name}.range` must be [lo, hi], got {v!r}.") from None
            if not (np.isfinite(lo) and np.isfinite(hi) and 0.0 < lo <= hi):
                raise ConfigError(f"`vehicle.{name}.range` must be finite with 0 < lo <= hi, got {v!r}.")
            object.__setattr__(self, name, (lo, hi))

    @classmethod
    def exact(cls, vehicle: Vehicle) -> "PlantRange":
        """The single plant equal to ``vehicle`` (scalar planar fields), k_f = 1.

        Parameters
        ----------
        vehicle : Vehicle
            The nominal plant; its scalar m_Q [kg], m_L [kg], l [m] and planar J_Q [kg m^2] become
            one-point ranges.

        Returns
        -------
        PlantRange
            Every range a single point, thrust gain k_f = (1, 1).
        """
        return cls(**{k: (float(getattr(vehicle, a)),) * 2 for k, a in
                      (("quad_mass", "quad_mass"), ("load_mass", "load_mass"),
                       ("cable_length", "cable_length"), ("quad_inertia", "planar_inertia"))})

    @property
    def lo(self) -> np.ndarray:
        """(5,) lower ends, in the order of PLANT_PARAMETERS."""
        return np.array([getattr(self, k)[0] for k in PLANT_PARAMETERS])

    @property
    def hi(self) -> np.ndarray:
        """(5,) upper ends, in the order of PLANT_PARAMETERS."""
        return np.array([getattr(self, k)[1] for k in PLANT_PARAMETERS])

    @property
    def uncertain(self) -> tuple[str, ...]:
        """The parameters whose range has lo < hi."""
        return tuple(k for k in PLANT_PARAMETERS if getattr(self, k)[0] < getattr(self, k)[1])

    def vehicle(self, point, nominal: Vehicle) -> tuple[Vehicle, float | np.ndarray]:
        """The plant at ``point`` ((5,) or (B, 5), order PLANT_PARAMETERS): its Vehicle (gravity
        of ``nominal``; (B,) fields for a batch) and its thrust gain k_f.

        Parameters
        ----------
        point : array_like, shape (5,) or (B, 5)
            Values of (m_Q [kg], m_L [kg], l [m], J_Q [kg m^2], k_f [-]) in the order of
            ``PLANT_PARAMETERS``; a 2-D array is a batch of B plants.
        nominal : Vehicle
            Supplies the gravity g [m/s^2] of the returned plant.

        Returns
        -------
        vehicle : Vehicle
            The plant at ``point``; its mass, length and inertia fields are (B,) arrays for a batch.
        thrust_gain : float or ndarray, shape (B,)
            k_f, the factor the plant applies to the commanded thrust.
        """
        p = np.asarray(point, dtype=float)
        cols = [p[..., i] if p.ndim > 1 else float(p[i]) for i in range(5)]
        veh = Vehicle(quad_mass=cols[0], load_mass=cols[1], cable_length=cols[2], quad_inertia=cols[3],
                      gravity=nominal.gravity)
        return veh, cols[4]

    def as_dict(self) -> dict:
        """The ranges as ``{parameter: [lo, hi]}`` in the order of ``PLANT_PARAMETERS`` (for JSON).

        Returns
        -------
        dict of str to list of float
            Parameter name to its ``[lo, hi]``.
        """
        return {k: list(getattr(self, k)) for k in PLANT_PARAMETERS}


# Hummingbird-like vehicle of the paper's Sec. V: 1 m cable and a 90 g load (Fig. 5 caption);
# m_Q = 0.5 kg and J_Q = 2.3e-3 kg m^2 are the values of the issue tracker's example gains file.
HUMMINGBIRD = Vehicle(quad_mass=0.5, load_mass=0.09, cable_length=1.0, quad_inertia=0.0023)


def _check_pair(name: str, value: object) -> tuple:
    try:
        kp, kd = value  # type: ignore[misc]
    except (TypeError, ValueError):
        raise ConfigError(f"`{name}` must be a pair (kp, kd), got {value!r}.") from None
    out = []
    for sym, k in (("kp", kp), ("kd", kd)):
        try:
            arr = np.asarray(k, dtype=float)
        except (TypeError, ValueError):
            raise ConfigError(f"`{name}.{sym}` must be a finite number, got {k!r}.") from None
        if not np.all(np.isfinite(arr)) or arr.ndim > 1:
            raise ConfigError(f"`{name}.{sym}` must be a finite number, got {k!r}.")
        out.append(float(arr) if arr.ndim == 0 else arr)
    return tuple(out)


@dataclass(frozen=True, slots=True, kw_only=True)
class Gains:
    """Gains of the paper's three-tier planar cascade (Sec. IV, Fig. 2).

    Parameters
    ----------
    quad_attitude : (k_p^Q, k_d^Q)
        Tier 1, quadrotor attitude, eq. (25): M = J_Q(-k_p^Q e_Q - k_d^Q edot_Q + phiddot_Q^d)
        [1/s^2, 1/s].
    load_attitude : (k_p^L, k_d^L)
        Tier 2, load attitude, eq. (29): phi_Q^c = phi_L + asin(-k_p^L e_L - k_d^L edot_L
        + phiddot_L^d m_Q l / f) [dimensionless, s]; the closed loop is
        eddot_L = (f / (m_Q l)) (-k_p^L e_L - k_d^L edot_L), (47).
    load_position : (k_p^x, k_d^x)
        Tier 3, load position, eq. (37): A = -k_p^x e_x - k_d^x edot_x + m_L(xddot_L^d + g e3)
        [N/m, N s/m].

    Gains must be finite; their sign is not checked here: a non-positive gain is a failed
    verification check, not malformed input.
    """

    quad_attitude: tuple
    load_attitude: tuple
    load_position: tuple

    def __post_init__(self) -> None:
        for name in ("quad_attitude", "load_attitude", "load_position"):
            object.__setattr__(self, name, _check_pair(name, getattr(self, name)))

    def as_dict(self) -> dict:
        """{'quad_attitude': {'kp':..., 'kd':...}, ...} with plain floats.

        Returns
        -------
        dict of str to dict
            Tier name (``quad_attitude``, ``load_attitude``, ``load_position``) to
            ``{"kp": ..., "kd": ...}``; scalars become floats, batched gains lists.
        """
        return {n: {"kp": float(np.asarray(k[0]).squeeze()) if np.ndim(k[0]) == 0 else np.asarray(k[0]).tolist(),
                    "kd": float(np.asarray(k[1]).squeeze()) if np.ndim(k[1]) == 0 else np.asarray(k[1]).tolist()}
                for n, k in (("quad_attitude", self.quad_attitude), ("load_attitude", self.load_attitude),
                             ("load_position", self.load_position))}


@dataclass(frozen=True, slots=True, kw_only=True)
class Region:
    """Initial deviations from the reference's starting state that must be certified.

    Parameters
    ----------
    load_position : float
        Load position error per axis [m].
    load_velocity : float
        Load velocity error per axis [m/s].
    load_angle : float
        Load angle error e_L [rad].
    quad_angle : float
        Quadrotor angle error e_Q [rad]. Angle rates start at zero.
    """

    load_position: float = 0.1
    load_velocity: float = 0.1
    load_angle: float = 0.1
    quad_angle: float = 0.1

    def __post_init__(self) -> None:
        for name in ("load_position", "load_velocity", "load_angle", "quad_angle"):
            v = float(getattr(self, name))
            if not np.isfinite(v) or v < 0.0:
                raise ConfigError(f"`region.{name}` must be a finite number >= 0, got {v!r}.")
            object.__setattr__(self, name, v)

    def as_dict(self) -> dict:
        """The region's half-widths by name (for JSON).

        Returns
        -------
        dict of str to float
            ``load_position`` [m], ``load_velocity`` [m/s], ``load_angle`` [rad], ``quad_angle`` [rad].
        """
        return {"load_position": self.load_position, "load_velocity": self.load_velocity,
                "load_angle": self.load_angle, "quad_angle": self.quad_angle}


@dataclass(frozen=True, slots=True, kw_only=True)
class MassError:
    """Robustness to a load-mass error: the steady load offset it causes must stay small.

    The controller's model has m_L; the real load is m_L (1 + load_fraction). At hover the
    cascade then settles with the load displaced vertically by dm_L g / k_p^x, for both tier-3
    splits: the thrust f = (A + B) . R e3 carries the extra weight through the position
    feedback alone (there is no integral action). The gate requires it below ``max_offset``.

    Parameters
    ----------
    load_fraction : float
        Relative load-mass error |dm_L| / m_L (> 0).
    max_offset : float
        Largest accepted steady load offset [m] (> 0).
    """

    load_fraction: float = 0.1
    max_offset: float = 0.1

    def __post_init__(self) -> None:
        for name in ("load_fraction", "max_offset"):
            v = float(getattr(self, name))
            if not (np.isfinite(v) and v > 0.0):
                raise ConfigError(f"`requirements.mass_error.{name}` must be a finite number > 0, got {v!r}.")
            object.__setattr__(self, name, v)

    def as_dict(self) -> dict:
        """The requirement's fields by name (for JSON).

        Returns
        -------
        dict of str to float
            ``load_fraction`` [-] and ``max_offset`` [m].
        """
        return {"load_fraction": self.load_fraction, "max_offset": self.max_offset}


@dataclass(frozen=True, slots=True, kw_only=True)
class DiskMarginRequirement:
    """Minimum balanced disk margin of every tier's loop, as its gain and phase figures.

    The balanced disk (skew 0, Seiler, Packard and Gahinet, IEEE CSM 2020) of size alpha
    guarantees stability for every simultaneous gain factor in [(1 - a/2)/(1 + a/2),
    (1 + a/2)/(1 - a/2)] and phase change within +-2 atan(a/2): both figures grow with alpha,
    so either one alone is a bound on alpha. Giving both (``{gain_db: 6, phase_deg: 35}``)
    gates each figure in its own unit, which is how the numbers are read; the phase figure is
    the stricter one for the usual pairs (alpha = 0.63 for 35 deg, 0.67 for 6 dB).

    Parameters
    ----------
    gain_db : float, optional
        Minimum disk-based gain margin [dB] (> 0).
    phase_deg : float, optional
        Minimum disk-based phase margin [deg] (in (0, 90]).
    """

    gain_db: float | None = None
    phase_deg: float | None = None

    def __post_init__(self) -> None:
        if self.gain_db is None and self.phase_deg is None:
            raise ConfigError("`requirements.disk_margin` needs gain_db or phase_deg (or both).")
        for name, hi in (("gain_db", np.inf), ("phase_deg", 90.0)):
            v = getattr(self, name)
            if v is None:
                continue
            v = float(v)
            if not (np.isfinite(v) and 0.0 < v <= hi):
                raise ConfigError(f"`requirements.disk_margin.{name}` must be a finite number in (0, {hi:g}], "
                                  f"got {v!r}.")
            object.__setattr__(self, name, v)

    def as_dict(self) -> dict:
        """The requirement's fields by name (for JSON).

        Returns
        -------
        dict of str to float
            ``gain_db`` [dB] and ``phase_deg`` [deg].
        """
        return {"gain_db": self.gain_db, "phase_deg": self.phase_deg}


@dataclass(frozen=True, slots=True, kw_only=True)
class Requirements:
    """What makes the verification gate pass (defaults as documented in the README).

    Parameters
    ----------
    phase_margin_deg : float
        Minimum phase margin of every tier's loop [deg].
    gain_margin_db : float
        Minimum gain margin of every tier's loop [dB].
    tier_separation : float
        Minimum closed-loop bandwidth ratio between consecutive tiers (inner / outer).
    decay_rate : float
        Minimum certified exponential decay rate [1/s].
    region : Region
        Initial errors that must lie inside the certified region of attraction.
    mass_error : MassError or None
        Required robustness to a load-mass error; default ``MassError()`` (a 10 % heavier load
        may move the hovering load by at most 0.1 m). None: the offset is reported, not required.
    disk_margin : DiskMarginRequirement, optional
        Minimum balanced disk margin of every tier (None: reported, not required).
    sensitivity_peak : float, optional
        Largest accepted Ms = ||1/(1 + L)||_inf of every tier (> 1; None: reported, not required).
    delay_margin : float, optional
        Minimum delay margin [s] (phase margin / crossover) of every tier (> 0; None: reported).
    """

    phase_margin_deg: float = 45.0
    gain_margin_db: float = 6.0
    tier_separation: float = 3.0
    decay_rate: float = 0.05
    region: Region = field(default_factory=Region)
    mass_error: MassError | None = field(default_factory=MassError)
    disk_margin: DiskMarginRequirement | None = None
    sensitivity_peak: float | None = None
    delay_margin: float | None = None

    def __post_init__(self) -> None:
        if self.mass_error is not None and not isinstance(self.mass_error, MassError):
            raise ConfigError(f"`requirements.mass_error` must be a MassError, got {type(self.mass_error).__name__}.")
        if self.disk_margin is not None and not isinstance(self.disk_margin, DiskMarginRequirement):
            raise ConfigError("`requirements.disk_margin` must be a DiskMarginRequirement, got "
                              f"{type(self.disk_margin).__name__}.")
        for name, lo in (("sensitivity_peak", 1.0), ("delay_margin", 0.0)):
            v = getattr(self, name)
            if v is None:
                continue
            v = float(v)
            if not (np.isfinite(v) and v > lo):
                raise ConfigError(f"`requirements.{name}` must be a finite number > {lo:g}, got {v!r}.")
            object.__setattr__(self, name, v)
        for name in ("phase_margin_deg", "gain_margin_db", "tier_separation", "decay_rate"):
            v = float(getattr(self, name))
            if not np.isfinite(v):
                raise ConfigError(f"`requirements.{name}` must be finite, got {v!r}.")
            object.__setattr__(self, name, v)
        if self.tier_separation < 1.0:
            raise ConfigError(f"`requirements.tier_separation` must be >= 1, got {self.tier_separation!r}.")
        if self.decay_rate < 0.0:
            raise ConfigError(f"`requirements.decay_rate` must be >= 0, got {self.decay_rate!r}.")


#: Pade order of the hold and latency in the linear analysis when the config gives none.
DEFAULT_PADE_ORDER = 4


@dataclass(frozen=True, slots=True, kw_only=True)
class ControllerTiming:
    """A sampled controller: the whole cascade is one discrete controller.

    Every tier is computed from the state sampled at t_k = k / rate_hz; the commands (f, M)
    reach the plant at t_k + delay_s and are held (zero-order) until the next command arrives.
    The linear analysis models this as H(s) = ZOH(s) e^{-s delay} with both exponentials by
    [n/n] Pade approximants of order ``pade_order`` (:mod:`slung_ctrl.verify.sampled`).

    Parameters
    ----------
    rate_hz : float
        Update rate [Hz] (> 0).
    delay_s : float
        Latency [s] from the sample to the applied command (>= 0).
    pade_order : int
        Order n of the [n/n] Pade approximants (1..8).
    """

    rate_hz: float
    delay_s: float = 0.0
    pade_order: int = DEFAULT_PADE_ORDER

    def __post_init__(self) -> None:
        if isinstance(self.rate_hz, bool) or not (np.isfinite(float(self.rate_hz)) and float(self.rate_hz) > 0.0):
            raise ConfigError(f"`controller.rate_hz` must be a finite number > 0, got {self.rate_hz!r}.")
        if isinstance(self.delay_s, bool) or not (np.isfinite(float(self.delay_s)) and float(self.delay_s) >= 0.0):
            raise ConfigError(f"`controller.delay_s` must be a finite number >= 0, got {self.delay_s!r}.")
        if isinstance(self.pade_order, bool) or int(self.pade_order) != self.pade_order \
                or not 1 <= int(self.pade_order) <= 8:
            raise ConfigError(f"`controller.pade_order` must be an integer in 1..8, got {self.pade_order!r}.")
        object.__setattr__(self, "rate_hz", float(self.rate_hz))
        object.__setattr__(self, "delay_s", float(self.delay_s))
        object.__setattr__(self, "pade_order", int(self.pade_order))

    @property
    def period(self) -> float:
        """Sample period T = 1 / rate_hz [s]."""
        return 1.0 / self.rate_hz

    @property
    def effective_delay(self) -> float:
        """Latency plus the hold's mean delay T/2 [s] (the phase cost at low frequency)."""
        return self.delay_s + 0.5 * self.period

    def to_dict(self) -> dict:
        """The timing by name (for JSON), including the derived effective delay.

        Returns
        -------
        dict
            ``rate_hz`` [Hz], ``delay_s`` [s], ``pade_order`` and ``effective_delay_s`` [s]
            (``effective_delay``).
        """
        return {"rate_hz": self.rate_hz, "delay_s": self.delay_s, "pade_order": self.pade_order,
                "effective_delay_s": self.effective_delay}
