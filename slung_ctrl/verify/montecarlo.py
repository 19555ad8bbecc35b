"""Monte-Carlo confirmation of a certified region of attraction (batched simulation).

Inside the certified set {e^T P e <= 1} every run must converge at no less than the
certified rate: V(e(t)) <= V(e(0)) exp(-2 lambda t) along the whole recorded history, with the
cable taut throughout (the certificate is for the taut model) and no divergence. A single
violation is a soundness alarm: the check fails and reports the initial condition.

Beyond the set, shells of the scaled ellipsoid (1.25x, 1.5x, 2x, ...) and rays along each
error axis probe the empirical region: a run recovers when it does not diverge and V has
decayed at the certified rate by the end of the horizon. The conservatism ratio per axis is
the empirical extent (largest tested multiple along the axis from which every tested smaller
one recovered) over the certified extent 1/sqrt(P_kk). Everything is seeded: same seed, same samples, same numbers.
"""

from __future__ import annotations

import numpy as np

from .roa import STATE_NAMES, RoaCertificate

__all__ = ["sample_ellipsoid", "inside_check", "inside_range_check", "probe_beyond", "AXIS_CAPS", "SHELLS",
           "plant_batch"]

SHELLS = (1.25, 1.5, 2.0, 3.0, 4.0, 6.0)
RAY_MULTIPLES = (1.0, 1.25, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0, 16.0, 24.0, 32.0, 48.0, 64.0, 96.0, 128.0, 192.0,
                 256.0, 384.0, 512.0, 768.0, 1024.0)
# largest initial error probed along each axis (physical sanity: angles below pi/2 etc.)
AXIS_CAPS = np.array([5.0, 5.0, 1.5, 1.5, 5.0, 5.0, 20.0, 50.0])
V_REL_TOL = 1e-6    # integration error allowance on the exponential envelope (relative)
V_ABS_TOL = 1e-12   # and absolute, for runs that have converged to rounding level
#: Significant digits of ``max_final_V`` in the report: at the end of the horizon the runs have
#: converged to the integration noise floor (V ~ 1e-15, below V_ABS_TOL), where the numpy and
#: the compiled kernel differ in the 10th digit (their sin/cos/atan2/asin differ by ulps); with
#: 3 digits the report is the same bytes with either kernel (unless a value sits within ~1e-9
#: relative of a rounding boundary).
MAX_V_DIGITS = 3


def sample_ellipsoid(P: np.ndarray, n: int, rng: np.random.Generator, *, boundary: bool = False) -> np.ndarray:
    """n points uniform in {e^T P e <= 1} (or on its boundary, V = 1 - 1e-9), shape (n, 8)."""
    d = P.shape[0]
    y = rng.standard_normal((n, d))
    y /= np.linalg.norm(y, axis=1, keepdims=True)
    r = np.full(n, 1.0 - 1e-9) if boundary else rng.random(n) ** (1.0 / d)
    C = np.linalg.cholesky(np.linalg.inv(P))  # e = C y maps the unit ball onto the ellipsoid
    return (y * r[:, None]) @ C.T


def _simulate(loop, E0, horizon, dt, record_dt):
    from ..sim import simulate_loop

    x_ref0 = loop.reference.feedforward(np.array([0.0]), loop.vehicle).state[0]
    return simulate_loop(loop, x_ref0[None, :] + E0, horizon, dt, record_dt=record_dt)


def inside_check(cert: RoaCertificate, loop, *, samples: int, horizon: float, seed: int, dt: float = 2e-3,
                 record_dt: float = 0.05) -> dict:
    """Simulate ``samples`` initial errors in the certified set (half interior, half boundary)
    under the closed-loop spec ``loop`` (a :class:`slung_ctrl.control.Cascade`: its vehicle,
    gains, reference, split and actuator limits)."""
    rng = np.random.default_rng(seed)
    n_b = samples // 2
    E0 = np.concatenate([sample_ellipsoid(cert.P, samples - n_b, rng),
                         sample_ellipsoid(cert.P, n_b, rng, boundary=True)])
    res = _simulate(loop, E0, horizon, dt, record_dt)
    E = res.x - (res.x_ref if res.x_ref.ndim == 3 else res.x_ref[None])
    E[..., 2] = np.angle(np.exp(1j * E[..., 2]))  # load angle error modulo 2 pi
    V = np.einsum("bti,ij,btj->bt", E, cert.P, E)
    envelope = V[:, :1] * np.exp(-2.0 * cert.rate * (res.t - res.t[0]))[None, :]
    rate_ok = np.all(V <= envelope * (1.0 + V_REL_TOL) + V_ABS_TOL, axis=1)
    taut = ~res.slack_history.any(axis=1)
    ok = rate_ok & taut & ~res.diverged
    bad = np.flatnonzero(~ok)
    worst = np.max(np.log(np.maximum(V, 1e-300) / np.maximum(envelope, 1e-300)), axis=1)
    out = {
        "samples": int(samples), "interior": int(samples - n_b), "boundary": int(n_b),
        "failures": int(bad.size), "rate": float(cert.rate), "horizon": float(horizon), "dt": float(res.dt),
        "seed": int(seed), "kernel": res.kernel,
        "worst_log_ratio": float(worst.max()) if worst.size else float("nan"),
        "max_final_V": float(f"{V[:, -1].max():.{MAX_V_DIGITS}g}"),
        "failed_initial_errors": [dict(zip(STATE_NAMES, map(float, E0[i]))) for i in bad[:5]],
        "failure_kinds": {"rate": int((~rate_ok).sum()), "slack": int((~taut).sum()),
                          "diverged": int(res.diverged.sum())},
    }
    return out


def plant_batch(plant_range, points: np.ndarray, nominal):
    """The (B,)-field Vehicle of the box points (B, 5) with each thrust gain k_f folded into the
    masses: k_f f on (m_Q, m_L) is the same motion as f on (m_Q / k_f, m_L / k_f) (every term of
    the planar model but J_Q phiddot_Q = M is homogeneous in the masses and f)."""
    from dataclasses import replace

    veh, kf = plant_range.vehicle(points, nominal)
    return replace(veh, quad_mass=veh.quad_mass / kf, load_mass=veh.load_mass / kf)


def inside_range_check(cert: RoaCertificate, loop, *, samples: int, horizon: float, seed: int, hover: bool,
                       dt: float = 2e-3, record_dt: float = 0.05) -> dict:
    """Monte Carlo over the box ``loop.plant``: initial errors in the (nominal) certified set,
    as :func:`inside_check`, each with plant parameters drawn uniformly from the box (the
    controller keeps ``loop.vehicle``). A run passes when it stays taut, does not diverge and,
    at a hover reference, ends closer (max-norm of the state) to its own plant's equilibrium
    than it started: the error settles on the mismatched plant's offset, the closed form
    z_L* - z^d = -(m' / k_f - m) g / k_p^x with x_L, the angles and the rates zero (both splits,
    :mod:`.robust`), so the nominal V-decay test does not apply."""
    from ..sim import simulate_batch

    rng = np.random.default_rng(seed + 7)
    n_b = samples // 2
    E0 = np.concatenate([sample_ellipsoid(cert.P, samples - n_b, rng),
                         sample_ellipsoid(cert.P, n_b, rng, boundary=True)])
    pr = loop.plant
    lo, hi = pr.lo, pr.hi
    pts = lo + (hi - lo) * rng.random((samples, lo.size))
    plant = plant_batch(pr, pts, loop.vehicle)
    x_ref0 = loop.reference.feedforward(np.array([0.0]), loop.vehicle).state[0]
    res = simulate_batch(plant, loop.gains, loop.reference, x_ref0[None, :] + E0, horizon, dt,
                         controller_vehicle=loop.vehicle, limits=loop.limits, split=loop.split, record_dt=record_dt)
    taut = ~res.slack_history.any(axis=1)
    ok = taut & ~res.diverged
    settled = np.ones(samples, bool)
    if hover:
        kp = float(loop.gains.load_position[0])
        X_eq = np.broadcast_to(x_ref0, (samples, 8)).copy()
        X_eq[:, 1] -= (plant.total_mass - loop.vehicle.total_mass) * loop.vehicle.gravity / kp
        d0 = np.abs(x_ref0[None, :] + E0 - X_eq).max(axis=1)
        d1 = np.abs(res.x_final - X_eq).max(axis=1)
        settled = d1 < d0
        ok &= settled
    bad = np.flatnonzero(~ok)
    from ..params import PLANT_PARAMETERS

    return {"samples": int(samples), "failures": int(bad.size), "horizon": float(horizon), "dt": float(res.dt),
            "seed": int(seed),
            "failure_kinds": {"slack": int((~taut).sum()), "diverged": int(res.diverged.sum()),
                              "not_settled": int((~settled).sum())},
            "failed": [{"initial_error": dict(zip(STATE_NAMES, map(float, E0[i]))),
                        "parameters": dict(zip(PLANT_PARAMETERS, map(float, pts[i])))} for i in bad[:5]]}


def probe_beyond(cert: RoaCertificate, loop, *, horizon: float, seed: int, shell_samples: int = 200,
                 dt: float = 2e-3, shells: tuple = SHELLS) -> dict:
    """Shells of the scaled certified set and rays along each axis; conservatism per axis
    (closed-loop spec ``loop`` as in :func:`inside_check`)."""
    rng = np.random.default_rng(seed + 1)
    blocks, labels = [], []
    for s in shells:
        blocks.append(s * sample_ellipsoid(cert.P, shell_samples, rng, boundary=True))
        labels += [("shell", s)] * shell_samples
    axis_ext = cert.axis_extent()
    rays = []
    for k in range(8):
        for mult in RAY_MULTIPLES:
            c = min(mult * axis_ext[k], AXIS_CAPS[k])
            for sign in (1.0, -1.0):
                e = np.zeros(8)
                e[k] = sign * c
                rays.append(e)
                labels.append(("ray", k, mult, c))
    E0 = np.concatenate(blocks + [np.array(rays)])
    res = _simulate(loop, E0, horizon, dt, 0.1)
    # "recovers": no divergence, and V has decayed at the certified rate by the end of the run
    # (as inside the certified set, but judged at the end only); an absolute error threshold
    # would be set by the horizon of the slow vertical loop rather than by stability
    E_end = res.x_final - (res.x_ref[-1] if res.x_ref.ndim == 2 else res.x_ref[:, -1])
    E_end[:, 2] = np.angle(np.exp(1j * E_end[:, 2]))
    V0 = np.einsum("bi,ij,bj->b", E0, cert.P, E0)
    V1 = np.einsum("bi,ij,bj->b", E_end, cert.P, E_end)
    conv = ~res.diverged & (V1 <= V0 * np.exp(-2.0 * cert.rate * (res.t[-1] - res.t[0])))
    out_shells = []
    i = 0
    for s in shells:
        cs = conv[i:i + shell_samples]
        out_shells.append({"scale": float(s), "samples": int(shell_samples), "converged_fraction": float(cs.mean())})
        i += shell_samples
    emp = np.zeros(8)
    ray_conv = conv[i:].reshape(8, len(RAY_MULTIPLES), 2).all(axis=2)
    ray_c = np.array([[min(m * axis_ext[k], AXIS_CAPS[k]) for m in RAY_MULTIPLES] for k in range(8)])
    capped = np.zeros(8, bool)
    for k in range(8):
        good = np.cumprod(ray_conv[k]).astype(bool)  # every smaller multiple converged too
        emp[k] = ray_c[k][good].max() if good.any() else 0.0
        capped[k] = bool(good.all())
    return {
        "shells": out_shells,
        "empirical_axis_extent": dict(zip(STATE_NAMES, map(float, emp))),
        "empirical_extent_capped": dict(zip(STATE_NAMES, map(bool, capped))),
        "certified_axis_extent": dict(zip(STATE_NAMES, map(float, axis_ext))),
        "conservatism": dict(zip(STATE_NAMES, map(float, emp / axis_ext))),
        "samples": int(E0.shape[0]),
    }
