"""Loop shapes of a SISO loop L = N/D: disk margins and sensitivity peaks, exactly.

Definitions (Seiler, Packard and Gahinet, "An Introduction to Disk Margins", IEEE CSM 2020):

* S = 1/(1 + L), T = L/(1 + L) (here T is the complementary sensitivity at the break point,
  not a tier's command response); Ms = ||S||_inf, Mt = ||T||_inf.
* The disk margin with skew sigma is alpha = 1 / ||S + (sigma - 1)/2||_inf (balanced, sigma = 0:
  ||(S - T)/2||_inf). The loop stays stable for every complex gain factor in the disk whose
  real-axis intercepts are gamma_min = (1 - alpha (1 - sigma)/2) / (1 + alpha (1 + sigma)/2) and
  gamma_max = (1 + alpha (1 - sigma)/2) / (1 - alpha (1 + sigma)/2); the disk-based gain margin
  is min(1/gamma_min, gamma_max) and the phase margin arccos((1 + gamma_min gamma_max) /
  (gamma_min + gamma_max)).

python-control's ``disk_margins`` evaluates these on a frequency grid, so its worst case can only
miss the peak. Here the peak of |P(jw)/Q(jw)| is found exactly: |P|^2 and |Q|^2 are polynomials
in w, and the peak sits at w = 0, w -> inf or a positive real root of (|P|^2)' |Q|^2 - |P|^2 (|Q|^2)'.
:func:`disk_margin` then evaluates python-control on a grid that contains that frequency, so
the two agree to rounding.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .linear import abs_sq_coeffs

def _num(v: float):
    """A JSON number, or the string 'inf' for an infinite margin."""
    return str(v) if np.isinf(v) else float(v)


__all__ = ["peak_gain", "DiskMargin", "disk_margin", "LoopShape", "loop_shape"]

_ROOT_IMAG_TOL = 1e-7  # relative imaginary part below which a root of the critical-point polynomial is real


def peak_gain(num, den) -> tuple[float, float]:
    """sup over w >= 0 of |num(jw) / den(jw)| and the frequency where it is reached [rad/s].

    Parameters
    ----------
    num, den : array_like
        Polynomial coefficients, highest power first; ``den`` has no root on the imaginary axis
        (a stable closed loop).

    Returns
    -------
    (peak, w) : (float, float)
        w = inf when the supremum is the high-frequency limit.
    """
    p, q = abs_sq_coeffs(num), abs_sq_coeffs(den)
    crit = np.polysub(np.polymul(np.polyder(p), q), np.polymul(p, np.polyder(q)))
    crit = np.trim_zeros(crit, "f")
    ws = [0.0]
    if crit.size > 1:
        r = np.roots(crit)
        keep = (np.abs(r.imag) <= _ROOT_IMAG_TOL * np.maximum(1.0, np.abs(r))) & (r.real > 0.0)
        ws.extend(np.unique(r[keep].real).tolist())
    ws = np.asarray(ws)
    mags = np.abs(np.polyval(num, 1j * ws) / np.polyval(den, 1j * ws))
    i = int(np.argmax(mags))
    peak, w = float(mags[i]), float(ws[i])
    # the high-frequency limit: ratio of leading coefficients when the degrees match
    n = np.trim_zeros(np.atleast_1d(np.asarray(num, float)), "f")
    d = np.trim_zeros(np.atleast_1d(np.asarray(den, float)), "f")
    if n.size == d.size and abs(n[0] / d[0]) > peak:
        return float(abs(n[0] / d[0])), np.inf
    return peak, w


@dataclass(frozen=True, slots=True)
class DiskMargin:
    """Disk margin alpha, its gain interval [gamma_min, gamma_max], the disk-based gain margin
    [dB] and phase margin [deg], and the frequency of the worst case [rad/s].

    Attributes
    ----------
    skew : float
        sigma (0: balanced).
    alpha : float
        The disk margin.
    gamma_min, gamma_max : float
        The gain interval's real-axis intercepts.
    gain_db : float
        Disk-based gain margin [dB].
    phase_deg : float
        Disk-based phase margin [deg].
    w : float
        Frequency of the worst case [rad/s].
    """

    skew: float
    alpha: float
    gamma_min: float
    gamma_max: float
    gain_db: float
    phase_deg: float
    w: float

    def to_dict(self) -> dict:
        """The fields as JSON-ready numbers.

        Returns
        -------
        dict
            One key per field.
        """
        return {"skew": _num(self.skew), "alpha": _num(self.alpha), "gamma_min": _num(self.gamma_min),
                "gamma_max": _num(self.gamma_max), "gain_db": _num(self.gain_db), "phase_deg": _num(self.phase_deg),
                "w": _num(self.w)}


def _disk_figures(alpha: float, skew: float) -> tuple[float, float, float, float]:
    """gamma_min, gamma_max, gain margin [dB], phase margin [deg] of a disk (python-control's formulas)."""
    gmin = (1.0 - 0.5 * alpha * (1.0 - skew)) / (1.0 + 0.5 * alpha * (1.0 + skew))
    lo = 1.0 - 0.5 * alpha * (1.0 + skew)
    gmax = np.inf if lo <= 0.0 else (1.0 + 0.5 * alpha * (1.0 - skew)) / lo
    gm = min(1.0 / gmin if gmin > 0.0 else np.inf, gmax)
    gain_db = float(20.0 * np.log10(gm)) if np.isfinite(gm) else np.inf
    if np.isinf(gmax):
        phase = 90.0
    else:
        c = (1.0 + gmin * gmax) / (gmin + gmax)
        phase = np.inf if abs(c) >= 1.0 else float(np.degrees(np.arccos(c)))
    return float(gmin), float(gmax), gain_db, phase


def disk_margin(L_num, L_den, *, skew: float = 0.0, backend: str = "exact") -> DiskMargin:
    """Disk margin of the loop L = L_num / L_den (closed loop assumed stable).

    Parameters
    ----------
    L_num, L_den : array_like
        Loop numerator and denominator, highest power first.
    skew : float
        sigma of the disk: 0 balanced, 1 the S-based disk, -1 the T-based one.
    backend : {"exact", "control"}
        "exact": alpha from :func:`peak_gain`; "control": python-control's ``disk_margins`` on a
        log grid that also holds the exact worst frequency (so both give the same numbers).

    Returns
    -------
    DiskMargin
    """
    N = np.atleast_1d(np.asarray(L_num, float))
    D = np.atleast_1d(np.asarray(L_den, float))
    # S + (sigma - 1)/2 = ((1 + sigma)/2 D + (sigma - 1)/2 N) / (D + N)
    n = max(N.size, D.size)
    Np, Dp = np.pad(N, (n - N.size, 0)), np.pad(D, (n - D.size, 0))
    peak, w = peak_gain(0.5 * (1.0 + skew) * Dp + 0.5 * (skew - 1.0) * Np, Dp + Np)
    if backend == "exact":
        alpha = 1.0 / peak if peak > 0.0 else np.inf
        return DiskMargin(float(skew), float(alpha), *_disk_figures(alpha, skew), w)
    if backend != "control":
        raise ValueError(f"`backend` must be 'exact' or 'control', got {backend!r}.")
    import control as ct

    grid = np.logspace(-3, 5, 2001)
    if np.isfinite(w) and w > 0.0:
        grid = np.unique(np.concatenate([grid, [w]]))
    alpha, gain_db, phase = ct.disk_margins(ct.tf(N, D), grid, skew=skew)
    gmin, gmax, _, _ = _disk_figures(float(alpha), skew)
    return DiskMargin(float(skew), float(alpha), gmin, gmax, float(gain_db), float(phase), w)


@dataclass(frozen=True, slots=True)
class LoopShape:
    """Balanced disk margin and the sensitivity peaks Ms = ||S||_inf, Mt = ||T||_inf of one loop,
    with the frequencies [rad/s] where the peaks sit.

    Attributes
    ----------
    disk : DiskMargin
        Balanced disk margin.
    ms, ms_w : float
        ||S||_inf and its frequency [rad/s].
    mt, mt_w : float
        ||T||_inf and its frequency [rad/s].
    """

    disk: DiskMargin
    ms: float
    ms_w: float
    mt: float
    mt_w: float

    def to_dict(self) -> dict:
        """The fields as JSON-ready numbers.

        Returns
        -------
        dict
            ``disk`` (a dict), ``ms``, ``ms_w``, ``mt``, ``mt_w``.
        """
        return {"disk": self.disk.to_dict(), "ms": _num(self.ms), "ms_w": _num(self.ms_w), "mt": _num(self.mt),
                "mt_w": _num(self.mt_w)}


def loop_shape(L_num, L_den, *, backend: str = "exact") -> LoopShape:
    """Disk margin (balanced) and sensitivity peaks of L = L_num / L_den; see the module docstring.

    Parameters
    ----------
    L_num, L_den : 1-D arrays
        L(s), highest power first.
    backend : str
        ``"exact"`` (default) or ``"control"``, as :func:`disk_margin`.

    Returns
    -------
    LoopShape
        Disk margin and peaks.
    """
    N = np.atleast_1d(np.asarray(L_num, float))
    D = np.atleast_1d(np.asarray(L_den, float))
    n = max(N.size, D.size)
    Np, Dp = np.pad(N, (n - N.size, 0)), np.pad(D, (n - D.size, 0))
    ms, ms_w = peak_gain(Dp, Dp + Np)
    mt, mt_w = peak_gain(Np, Dp + Np)
    return LoopShape(disk_margin(N, D, backend=backend), ms, ms_w, mt, mt_w)
