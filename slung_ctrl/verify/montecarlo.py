"""Monte-Carlo confirmation of a certified region of attraction (batched simulation).

Inside the certified set {e^T P e <= 1} every run must converge at no less than the
certified rate: V(e(t)) <= V(e(0)) exp(-2 lambda t) along the whole recorded history, with the
cable taut throughout (the certificate is for the taut model) and no divergence. A single
violation is a soundness alarm: the check fails and reports the initial condition.

Beyond the set, shells of the scaled ellipsoid (1.25x, 1.5x, 2x, ...) and rays along each
error axis probe the empirical region: a run recovers when it does not diverge and V has
decayed at the certified rate by the end of the horizon. The conservatism ratio per axis is
the empirical extent (largest tested multiple along the axis from which every tested smaller
one recovered) over the certified extent 1/sqrt(P_kk).

Everything is seeded, by sample block (:mod:`slung_ctrl.parallel`): the runs of each stage
(inside, range, probe) are cut into blocks of ``BLOCK_SIZE`` runs, block ``i`` draws its own
samples from child ``i`` of the stage's ``SeedSequence``, and every executor (serial or a Dask
cluster) simulates exactly these blocks. Same seed, same samples, same numbers, same JSON
bytes, whatever the number of workers.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from ..parallel import BLOCK_SIZE, Executor, SampleBlock, SerialExecutor, sample_blocks
from .roa import STATE_NAMES, RoaCertificate

__all__ = ["sample_ellipsoid", "inside_check", "inside_range_check", "probe_beyond", "probe_runs", "AXIS_CAPS",
           "SHELLS", "plant_batch", "warm_up"]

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
#: :func:`warm_up`'s runs: errors along e_L (rad) and edot_z (m/s), most of which make the cable
#: go slack, so that the compiled event path is loaded as well as the taut time loop.
WARM_UP_ERRORS = np.array([[0.0, 0.0, a, 0.0, 0.0, v, 0.0, 0.0]
                           for a, v in zip(np.linspace(-1.0, 1.0, 8), np.linspace(-4.0, 4.0, 8))])
WARM_UP_HORIZON = 0.5   # [s]


def sample_ellipsoid(P: np.ndarray, n: int, rng: np.random.Generator, *, boundary: bool = False) -> np.ndarray:
    """n points uniform in {e^T P e <= 1} (or on its boundary, V = 1 - 1e-9), shape (n, 8).

    Parameters
    ----------
    P : (d, d) array
        Positive definite.
    n : int
        Number of points.
    rng : numpy.random.Generator
        Random source.
    boundary : bool
        Sample the boundary instead of the interior (default False).

    Returns
    -------
    (n, d) array
        The points.
    """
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


def warm_up(loop, dt: float = 2e-3) -> None:
    """Load the compiled kernel (numba's import and its on-disk machine code, ~0.5 s) by
    simulating :data:`WARM_UP_ERRORS` for :data:`WARM_UP_HORIZON` under ``loop``: what a process
    does before it is given the certified set to sample (the forked Monte Carlo of
    :func:`slung_ctrl.verify.checks.run`). Nothing it computes is kept, and it changes no
    result: the runs after it take the same kernel and give the same bits.

    Where the compiled kernel does not apply (numba missing, the sampled controller) it does
    nothing; the Monte Carlo itself then chooses its kernel, as it would have without it.

    Parameters
    ----------
    loop : Cascade
        The closed-loop spec the Monte Carlo will simulate.
    dt : float
        RK4 step [s] (default 2e-3; the machine code does not depend on it).
    """
    from ..errors import ConfigError
    from ..sim import simulate_loop

    x_ref0 = loop.reference.feedforward(np.array([0.0]), loop.vehicle).state[0]
    try:
        simulate_loop(loop, x_ref0[None, :] + WARM_UP_ERRORS, WARM_UP_HORIZON, dt, record_dt=0.05, kernel="numba")
    except (ConfigError, ImportError):   # no compiled kernel here: the Monte Carlo takes numpy's
        pass


@dataclass(frozen=True, slots=True, kw_only=True)
class _InsideJob:
    """What every block of :func:`inside_check` shares (sent with each task)."""
    P: np.ndarray
    rate: float
    loop: Any
    interior: int           # runs 0 .. interior-1 of the stage start inside, the rest on the boundary
    horizon: float
    dt: float
    record_dt: float
    centre: np.ndarray      # (8,) centre of the certified set (a certificate over a box of plants), else 0
    P_track: np.ndarray | None = None   # the sampled loop's certificate: the P of e(t)^T P e(t) (P is P0)
    lag: float = 0.0                    # and its latency [s]


def _initial_errors(P: np.ndarray, block: SampleBlock, interior: int, rng: np.random.Generator) -> np.ndarray:
    """The block's initial errors: its runs below ``interior`` uniform in the set, the others on its boundary."""
    k = max(0, min(block.stop, interior) - block.start)
    return np.concatenate([sample_ellipsoid(P, k, rng), sample_ellipsoid(P, block.size - k, rng, boundary=True)])


def _v_decay(D: np.ndarray, P: np.ndarray, rate: float, t: np.ndarray, P0: np.ndarray | None = None,
             lag: float = 0.0):
    """The certified V-decay test along recorded histories: D (B, T, 8) the state minus the
    point the certificate is about (load angle taken modulo 2 pi here, in place), V = D^T P D,
    its envelope V(0) exp(-2 rate t), and whether each run stays under it (with the integration
    allowances V_REL_TOL, V_ABS_TOL). One test for the nominal and the box-of-plants checks.
    The sampled loop's certificate (:mod:`.sampled_roa`): the envelope starts from
    D(0)^T P0 D(0) and decays from t = lag (the latency)."""
    D[..., 2] = np.angle(np.exp(1j * D[..., 2]))
    V = np.einsum("bti,ij,btj->bt", D, P, D)
    if P0 is None:
        envelope = V[:, :1] * np.exp(-2.0 * rate * (t - t[0]))[None, :]
    else:
        V0 = np.einsum("bi,ij,bj->b", D[:, 0], P0, D[:, 0])[:, None]
        envelope = V0 * np.exp(-2.0 * rate * (t - t[0] - lag))[None, :]
    return V, envelope, np.all(V <= envelope * (1.0 + V_REL_TOL) + V_ABS_TOL, axis=1)


def _inside_block(job: _InsideJob, block: SampleBlock) -> dict:
    """One block of :func:`inside_check`: per-run outcomes (arrays of the block's size)."""
    E0 = _initial_errors(job.P, block, job.interior, block.rng()) + job.centre[None, :]
    res = _simulate(job.loop, E0, job.horizon, job.dt, job.record_dt)
    D = res.x - (res.x_ref if res.x_ref.ndim == 3 else res.x_ref[None])
    if job.P_track is None:
        V, envelope, rate_ok = _v_decay(D, job.P, job.rate, res.t)
    else:
        V, envelope, rate_ok = _v_decay(D, job.P_track, job.rate, res.t, P0=job.P, lag=job.lag)
    return {"E0": E0, "rate_ok": rate_ok,
            "taut": ~res.slack_history.any(axis=1), "diverged": np.asarray(res.diverged, bool),
            "worst": np.max(np.log(np.maximum(V, 1e-300) / np.maximum(envelope, 1e-300)), axis=1),
            "V_final": V[:, -1], "dt": float(res.dt), "kernel": res.kernel}


def _run_blocks(fn, job, blocks, executor, on_done, what: str) -> dict:
    """``fn(job, block)`` of every block through ``executor``; the per-run arrays concatenated
    in block order, and the scalars of the blocks (``dt``, ``kernel``) as sorted unique lists."""
    ex = SerialExecutor() if executor is None else executor
    parts = ex.map(functools.partial(fn, job), blocks, labels=[b.label(what) for b in blocks],
                   on_done=None if on_done is None else (lambda i, r: on_done(blocks[i].size)))
    out = {}
    for key in parts[0]:
        vals = [p[key] for p in parts]
        out[key] = np.concatenate(vals) if isinstance(vals[0], np.ndarray) else sorted(set(vals))
    return out


def _kernel_name(kernels: list) -> str:
    """The kernel of the runs: one name, or the names joined by "+" when blocks differ."""
    return "+".join(kernels)


def inside_check(cert: RoaCertificate, loop, *, samples: int, horizon: float, seed: int, dt: float = 2e-3,
                 record_dt: float = 0.05, executor: Executor | None = None,
                 on_done: Callable[[int], None] | None = None, block_size: int = BLOCK_SIZE) -> dict:
    """Simulate ``samples`` initial errors in the certified set (the first ``samples -
    samples // 2`` inside, the others on its boundary) under the closed-loop spec ``loop`` (a
    :class:`slung_ctrl.control.Cascade`: its vehicle, gains, reference, split and actuator limits).

    The runs are simulated in the sample blocks of :func:`slung_ctrl.parallel.sample_blocks`
    (stream "inside"), each from its own seed, through ``executor`` (serial by default): the
    numbers do not depend on the executor (they do on ``block_size``, which is why it is a
    constant). ``on_done(runs)`` is called as each block ends.

    Parameters
    ----------
    cert : RoaCertificate
        The certified set (about its centre, if any) and rate lambda.
    loop : Cascade
        The closed-loop spec.
    samples : int
        Number of runs (>= 1).
    horizon : float
        Simulated time [s].
    seed : int
        Random seed of the sample blocks.
    dt : float
        RK4 step [s] (default 2e-3).
    record_dt : float
        Recording interval [s] (default 0.05).
    executor : Executor, optional
        Where the blocks run (:mod:`slung_ctrl.parallel`); default a :class:`SerialExecutor`.
        The numbers do not depend on it.
    on_done : callable, optional
        ``on_done(runs)``, called as each block ends with its number of runs (for a progress bar).
    block_size : int
        Runs per sample block (default ``BLOCK_SIZE``); the random draws depend on it.

    Returns
    -------
    dict
        ``samples``, ``interior``, ``boundary``, ``failures`` (runs that left the V-decay
        envelope, went slack or diverged), ``rate``, ``horizon``, ``dt``, ``seed``, ``kernel``,
        ``blocks``, ``block_size``, ``worst_log_ratio``, ``max_final_V`` (``MAX_V_DIGITS``
        significant digits), ``failed_initial_errors`` (up to 5) and ``failure_kinds``.

    Raises
    ------
    ValueError
        ``samples`` < 1.
    """
    _positive_samples(samples)
    blocks = sample_blocks(samples, seed, "inside", size=block_size)
    n_b = samples // 2
    job = _InsideJob(P=np.asarray(cert.P, float), rate=float(cert.rate), loop=loop, interior=samples - n_b,
                     horizon=float(horizon), dt=float(dt), record_dt=float(record_dt), centre=_centre(cert),
                     P_track=getattr(cert, "lyapunov_P", None), lag=float(getattr(cert, "lag", 0.0)))
    r = _run_blocks(_inside_block, job, blocks, executor, on_done, "Monte-Carlo (inside)")
    E0, rate_ok, taut = r["E0"], r["rate_ok"], r["taut"]
    ok = rate_ok & taut & ~r["diverged"]
    bad = np.flatnonzero(~ok)
    worst = r["worst"]
    out = {
        "samples": int(samples), "interior": int(samples - n_b), "boundary": int(n_b),
        "failures": int(bad.size), "rate": float(cert.rate), "horizon": float(horizon), "dt": float(r["dt"][0]),
        "seed": int(seed), "kernel": _kernel_name(r["kernel"]), "blocks": len(blocks), "block_size": int(block_size),
        "worst_log_ratio": float(worst.max()) if worst.size else float("nan"),
        "max_final_V": float(f"{r['V_final'].max():.{MAX_V_DIGITS}g}"),
        "failed_initial_errors": [dict(zip(STATE_NAMES, map(float, E0[i]))) for i in bad[:5]],
        "failure_kinds": {"rate": int((~rate_ok).sum()), "slack": int((~taut).sum()),
                          "diverged": int(r["diverged"].sum())},
    }
    return out


def _centre(cert) -> np.ndarray:
    """The centre of the certified set (a certificate over a box of plants), else 0. Inside
    the set of such a certificate the nominal plant (when in the box) converges to e = 0, its
    own equilibrium, at the certified rate: the V-decay test about 0 applies to it."""
    c = getattr(cert, "centre", None)
    return np.zeros(8) if c is None else np.asarray(c, float)


def plant_batch(plant_range, points: np.ndarray, nominal):
    """The (B,)-field Vehicle of the box points (B, 5) with each thrust gain k_f folded into the
    masses: k_f f on (m_Q, m_L) is the same motion as f on (m_Q / k_f, m_L / k_f) (every term of
    the planar model but J_Q phiddot_Q = M is homogeneous in the masses and f).

    Parameters
    ----------
    plant_range : PlantRange
        The box of plants.
    points : (B, 5) array
        Points of the box.
    nominal : Vehicle
        Supplies gravity.

    Returns
    -------
    Vehicle
        (B,) fields.
    """
    from dataclasses import replace

    veh, kf = plant_range.vehicle(points, nominal)
    return replace(veh, quad_mass=veh.quad_mass / kf, load_mass=veh.load_mass / kf)


@dataclass(frozen=True, slots=True, kw_only=True)
class _RangeJob:
    """What every block of :func:`inside_range_check` shares."""
    P: np.ndarray
    loop: Any
    interior: int
    horizon: float
    dt: float
    record_dt: float
    hover: bool
    rate: float
    centre: np.ndarray      # (8,) centre of the certified set, else 0
    over_range: bool        # the certificate holds over the box: check the rate about each plant's equilibrium


def _range_block(job: _RangeJob, block: SampleBlock) -> dict:
    """One block of :func:`inside_range_check`: initial errors, plant points and per-run outcomes."""
    from ..sim import simulate_batch

    loop = job.loop
    rng = block.rng()
    E0 = _initial_errors(job.P, block, job.interior, rng) + job.centre[None, :]
    pr = loop.plant
    lo, hi = pr.lo, pr.hi
    pts = lo + (hi - lo) * rng.random((block.size, lo.size))
    plant = plant_batch(pr, pts, loop.vehicle)
    x_ref0 = loop.reference.feedforward(np.array([0.0]), loop.vehicle).state[0]
    res = simulate_batch(plant, loop.gains, loop.reference, x_ref0[None, :] + E0, job.horizon, job.dt,
                         controller_vehicle=loop.vehicle, limits=loop.limits, split=loop.split,
                         record_dt=job.record_dt)
    settled = np.ones(block.size, bool)
    rate_ok = np.ones(block.size, bool)
    if job.hover:
        kp = float(loop.gains.load_position[0])
        X_eq = np.broadcast_to(x_ref0, (block.size, 8)).copy()
        X_eq[:, 1] -= (plant.total_mass - loop.vehicle.total_mass) * loop.vehicle.gravity / kp
        d0 = np.abs(x_ref0[None, :] + E0 - X_eq).max(axis=1)
        d1 = np.abs(res.x_final - X_eq).max(axis=1)
        settled = d1 < d0
        if job.over_range:
            # the certificate over the box: |x - x*_p|_P decays at the certified rate about each
            # plant's own equilibrium x*_p, along the whole recorded history
            rate_ok = _v_decay(res.x - X_eq[:, None, :], job.P, job.rate, res.t)[2]
    return {"E0": E0, "pts": pts, "taut": ~res.slack_history.any(axis=1), "diverged": np.asarray(res.diverged, bool),
            "settled": settled, "rate_ok": rate_ok, "dt": float(res.dt)}


def inside_range_check(cert: RoaCertificate, loop, *, samples: int, horizon: float, seed: int, hover: bool,
                       dt: float = 2e-3, record_dt: float = 0.05, executor: Executor | None = None,
                       on_done: Callable[[int], None] | None = None, block_size: int = BLOCK_SIZE) -> dict:
    """Monte Carlo over the box ``loop.plant``: initial errors in the (nominal) certified set,
    as :func:`inside_check`, each with plant parameters drawn uniformly from the box (the
    controller keeps ``loop.vehicle``). A run passes when it stays taut, does not diverge and,
    at a hover reference, ends closer (max-norm of the state) to its own plant's equilibrium
    than it started: the error settles on the mismatched plant's offset, the closed form
    z_L* - z^d = -(m' / k_f - m) g / k_p^x with x_L, the angles and the rates zero (both splits,
    :mod:`.robust`), so the nominal V-decay test does not apply. Sample blocks of stream
    "range" (each block draws its errors, then its plant points); ``executor``, ``on_done``,
    ``block_size`` as :func:`inside_check`.

    Parameters
    ----------
    cert : RoaCertificate
        The certified set: the nominal one, or one over the box of plants (with ``centre`` and
        ``over_range``, when each run must also decay at the rate about its own equilibrium).
    loop : Cascade
        The closed-loop spec with a ``plant`` range.
    samples : int
        Number of runs (>= 1).
    horizon : float
        Simulated time [s].
    seed : int
        Random seed of the sample blocks.
    hover : bool
        The reference is hover (enables the settling test).
    dt : float
        RK4 step [s] (default 2e-3).
    record_dt : float
        Recording interval [s] (default 0.05).
    executor : Executor, optional
        Where the blocks run (:mod:`slung_ctrl.parallel`); default a :class:`SerialExecutor`.
        The numbers do not depend on it.
    on_done : callable, optional
        ``on_done(runs)``, called as each block ends with its number of runs (for a progress bar).
    block_size : int
        Runs per sample block (default ``BLOCK_SIZE``); the random draws depend on it.

    Returns
    -------
    dict
        ``samples``, ``failures``, ``horizon``, ``dt``, ``seed``, ``blocks``, ``failure_kinds``
        (``slack``, ``diverged``, ``not_settled``, ``rate``), ``rate_about_own_equilibrium`` and
        ``failed`` (up to 5 initial errors with their plant parameters).

    Raises
    ------
    ValueError
        ``samples`` < 1.
    """
    _positive_samples(samples)
    blocks = sample_blocks(samples, seed, "range", size=block_size)
    over_range = bool(getattr(cert, "over_range", None))
    job = _RangeJob(P=np.asarray(cert.P, float), loop=loop, interior=samples - samples // 2, horizon=float(horizon),
                    dt=float(dt), record_dt=float(record_dt), hover=bool(hover), rate=float(cert.rate),
                    centre=_centre(cert), over_range=over_range)
    r = _run_blocks(_range_block, job, blocks, executor, on_done, "Monte-Carlo (range)")
    taut, settled, rate_ok = r["taut"], r["settled"], r["rate_ok"]
    ok = taut & ~r["diverged"] & settled & rate_ok
    bad = np.flatnonzero(~ok)
    E0, pts = r["E0"], r["pts"]
    from ..params import PLANT_PARAMETERS

    return {"samples": int(samples), "failures": int(bad.size), "horizon": float(horizon), "dt": float(r["dt"][0]),
            "seed": int(seed), "blocks": len(blocks),
            "failure_kinds": {"slack": int((~taut).sum()), "diverged": int(r["diverged"].sum()),
                              "not_settled": int((~settled).sum()), "rate": int((~rate_ok).sum())},
            "rate_about_own_equilibrium": bool(hover and over_range),
            "failed": [{"initial_error": dict(zip(STATE_NAMES, map(float, E0[i]))),
                        "parameters": dict(zip(PLANT_PARAMETERS, map(float, pts[i])))} for i in bad[:5]]}


@dataclass(frozen=True, slots=True, kw_only=True)
class _ProbeJob:
    """What every block of :func:`probe_beyond` shares: the shells' scales per run, the rays."""
    P: np.ndarray
    rate: float
    loop: Any
    scales: np.ndarray      # (n_shell,) scale of each shell run, in run order
    rays: np.ndarray        # (n_ray, 8) the deterministic ray starts (runs n_shell ...)
    horizon: float
    dt: float


def _probe_starts(job: _ProbeJob, block: SampleBlock) -> np.ndarray:
    """The block's initial errors: its shell runs (random boundary points, scaled), then its rays."""
    n_shell = job.scales.size
    a, b = min(block.start, n_shell), min(block.stop, n_shell)
    shell = job.scales[a:b, None] * sample_ellipsoid(job.P, b - a, block.rng(), boundary=True)
    return np.concatenate([shell, job.rays[max(block.start - n_shell, 0):max(block.stop - n_shell, 0)]])


def _probe_block(job: _ProbeJob, block: SampleBlock) -> dict:
    """One block of :func:`probe_beyond`: whether each run recovers."""
    E0 = _probe_starts(job, block)
    res = _simulate(job.loop, E0, job.horizon, job.dt, 0.1)
    # "recovers": no divergence, and V has decayed at the certified rate by the end of the run
    # (as inside the certified set, but judged at the end only); an absolute error threshold
    # would be set by the horizon of the slow vertical loop rather than by stability
    E_end = res.x_final - (res.x_ref[-1] if res.x_ref.ndim == 2 else res.x_ref[:, -1])
    E_end[:, 2] = np.angle(np.exp(1j * E_end[:, 2]))
    V0 = np.einsum("bi,ij,bj->b", E0, job.P, E0)
    V1 = np.einsum("bi,ij,bj->b", E_end, job.P, E_end)
    return {"conv": ~res.diverged & (V1 <= V0 * np.exp(-2.0 * job.rate * (res.t[-1] - res.t[0])))}


def _probe_job(cert: RoaCertificate, loop, horizon: float, dt: float, shell_samples: int, shells: tuple) -> _ProbeJob:
    axis_ext = cert.axis_extent()
    rays = []
    for k in range(8):
        for mult in RAY_MULTIPLES:
            c = min(mult * axis_ext[k], AXIS_CAPS[k])
            for sign in (1.0, -1.0):
                e = np.zeros(8)
                e[k] = sign * c
                rays.append(e)
    return _ProbeJob(P=np.asarray(cert.P, float), rate=float(cert.rate), loop=loop,
                     scales=np.repeat(np.asarray(shells, float), int(shell_samples)), rays=np.array(rays),
                     horizon=float(horizon), dt=float(dt))


def probe_runs(shell_samples: int = 100, shells: tuple = SHELLS) -> int:
    """Runs of :func:`probe_beyond`: the shells' and two per ray multiple and axis.

    Parameters
    ----------
    shell_samples : int
        Samples per shell (default 100).
    shells : tuple of float
        Scales of the certified set (default ``SHELLS``).

    Returns
    -------
    int
        ``len(shells) * shell_samples + 2 * 8 * len(RAY_MULTIPLES)`` (for a progress total).
    """
    return len(shells) * int(shell_samples) + 8 * len(RAY_MULTIPLES) * 2


def probe_beyond(cert: RoaCertificate, loop, *, horizon: float, seed: int, shell_samples: int = 200,
                 dt: float = 2e-3, shells: tuple = SHELLS, executor: Executor | None = None,
                 on_done: Callable[[int], None] | None = None, block_size: int = BLOCK_SIZE) -> dict:
    """Shells of the scaled certified set and rays along each axis; conservatism per axis
    (closed-loop spec ``loop`` as in :func:`inside_check`). The shell runs come first (``shell_samples``
    per shell, boundary points of the set scaled by the shell), then the rays; sample blocks of
    stream "probe"; ``executor``, ``on_done``, ``block_size`` as :func:`inside_check`.

    Parameters
    ----------
    cert : RoaCertificate
        The certified set.
    loop : Cascade
        The closed-loop spec.
    horizon : float
        Simulated time [s].
    seed : int
        Random seed of the sample blocks.
    shell_samples : int
        Samples per shell (default 200).
    dt : float
        RK4 step [s] (default 2e-3).
    shells : tuple of float
        Scales of the certified set to probe (default ``SHELLS``).
    executor : Executor, optional
        Where the blocks run (:mod:`slung_ctrl.parallel`); default a :class:`SerialExecutor`.
        The numbers do not depend on it.
    on_done : callable, optional
        ``on_done(runs)``, called as each block ends with its number of runs (for a progress bar).
    block_size : int
        Runs per sample block (default ``BLOCK_SIZE``); the random draws depend on it.

    Returns
    -------
    dict
        ``shells`` (per scale: ``scale``, ``samples``, ``converged_fraction``),
        ``empirical_axis_extent``, ``empirical_extent_capped``, ``certified_axis_extent``,
        ``conservatism`` (empirical over certified extent per axis) and ``samples``.
    """
    axis_ext = cert.axis_extent()
    job = _probe_job(cert, loop, horizon, dt, shell_samples, shells)
    n = probe_runs(shell_samples, shells)
    blocks = sample_blocks(n, seed, "probe", size=block_size)
    conv = _run_blocks(_probe_block, job, blocks, executor, on_done, "Monte-Carlo (probe)")["conv"]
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
        "samples": int(n),
    }


def _positive_samples(samples: int) -> None:
    if int(samples) < 1:
        raise ValueError(f"`samples` must be >= 1 run, got {samples!r}.")
