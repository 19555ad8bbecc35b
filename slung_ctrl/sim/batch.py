"""Batched fixed-step closed-loop simulation of the planar cascade, with the hybrid cable.

Integrator
----------
Classical RK4 with a fixed step, vectorised over the batch (structure-of-arrays chunks of
``chunk_size`` runs, no Python loop over runs on the per-step path). The taut second-order
system q'' = a(q, q') is stepped in the Nystrom arrangement of classical RK4 (algebraically
the same method; it only skips the trivial position stages). The cascade is evaluated at every
stage from the state (a continuous-time controller), with the feedforward of the reference
evaluated once per stage time for the whole batch (or per run when the controller's model
is batched). The load-position mode (actuator limits included) runs the fused in-place
kernel of :mod:`.kernel`; the attitude modes run the readable cascade and model functions.

Accuracy: with a smooth closed loop RK4 at the default 1 ms step matches solve_ivp
(rtol 1e-10) to ~1e-10 over 10 s; where the asin argument of (29) enters or leaves
saturation, asin has a square-root cusp at |v| = 1 and the fixed step is only good to ~1e-6
(tests/sim/test_sim.py::test_rk4_matches_solve_ivp_on_large_taut_runs).

Hybrid cable (paper Sec. II-B, Def. 1), same semantics as :mod:`slung_ctrl.models.hybrid`
-----------------------------------------------------------------------------------------
* taut -> slack when the tension T(x, u) (``planar.tension`` with the controller's u) falls
  through 0 within a step (T > 0 at its start, T <= 0 at its end) or is <= 0 at the start;
* slack -> taut when ``planar.cable_gap`` rises through 0 (gap < 0 at the start of the step,
  >= 0 at its end, i.e. while separating); then ``planar.impact`` (restitution e) and
  ``planar.slack_to_taut``; if the taut chart then has T <= 0 the cable stays slack (graze),
  and with e > 0 the load rebounds and stays slack (not counted as a re-tension).

Event times are located by vectorised Illinois regula falsi on the length of a fractional
RK4 step from the start of the step (only the runs that crossed), the switch is applied, and
the step is finished in the new mode (several events per step are allowed). In the slack mode
the cascade acts on the taut-chart equivalent of the state (phi_L from the cable direction,
``planar.slack_to_taut``), which is also what ``result.x`` reports for slack runs.

Sampled controller (``timing``, a :class:`slung_ctrl.params.ControllerTiming`)
--------------------------------------------------------------------------------
The whole cascade is evaluated at t_k = t0 + k / rate_hz from the state at t_k (slack runs: its
taut-chart equivalent), and that command is applied at t_k + delay_s and held (zero-order) until
the next command is applied. Before the first command arrives the input is the reference's
nominal input at t0 (the controller was tracking the nominal before the run started). The RK4
step is h = period / ceil(period / dt), refined further (more steps per period) until delay_s is a
whole number of steps (to 1e-9 relative), so every sample and application instant is a step
boundary and the input is constant over each step; the horizon is rounded up to a whole number
of steps. The input is then constant across every located slack or impact event too (the events
see the held input). This path is the readable numpy one (never the fused kernel); a sample whose
command jumps so that the tension at t_k is <= 0 sends the cable slack at t_k.

Outcomes are values, not exceptions: a run whose state becomes non-finite or leaves the
divergence bounds is frozen at its last good state, flagged DIVERGED, and parked on the
nominal so it cannot disturb the batch.
"""

from __future__ import annotations

import enum
import os
from collections import deque
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..control import cascade as _cascade
from ..errors import ConfigError, ShapeError
from ..models import planar as _model
from .. import references as _references
from ..params import ControllerTiming, Gains, Vehicle
from . import kernel as _kernel

__all__ = ["Status", "BatchResult", "SimResult", "simulate_batch", "simulate", "simulate_loop", "DEFAULT_DT",
           "DEFAULT_RECORD_DT", "DEFAULT_CONVERGE_TOL", "DIVERGENCE_BOUNDS", "KERNELS", "KERNEL_ENV"]

#: [s] default RK4 step: the step of the solve_ivp accuracy test (tests/sim/test_sim.py).
DEFAULT_DT = 1e-3
#: [s] default spacing of the recorded (decimated) history.
DEFAULT_RECORD_DT = 0.01
#: [m] or [rad]: tracking error below which a run counts as converged (see BatchResult).
DEFAULT_CONVERGE_TOL = 1e-2
#: Divergence bounds: |load position error| [m], |load velocity| [m/s] (load-position mode
#: only) and |phidot_L|, |phidot_Q| [rad/s].
DIVERGENCE_BOUNDS = {"position": 100.0, "velocity": 100.0, "rate": 1000.0}
#: [s] event-time tolerance of the root finder.
EVENT_XTOL = 1e-12
MAX_EVENTS_PER_STEP = 16
_MAX_ROOT_ITER = 100
_DECAY_FLOOR = 1e-10
_MAX_RECORD_BYTES = 4e9
#: Kernels of the taut RK4 step (``simulate_batch(kernel=...)``).
KERNELS = ("auto", "numpy", "numba")
#: Environment variable that sets what ``kernel="auto"`` means ("numpy" or "numba").
KERNEL_ENV = "SLUNG_CTRL_KERNEL"
#: "auto" picks the compiled kernel from this many trajectory-steps (B * n_steps) on: below it
#: loading the cached machine code (~0.1 s, see analysis/bench/bench_kernel.py) costs more
#: than it saves.
AUTO_MIN_WORK = 200_000
#: Runs per chunk of the compiled kernel at least (its state is in registers, not in cache).
COMPILED_CHUNK = 65536
#: Steps per call of the compiled time loop (:func:`kernel_span.span`) at most, and at first:
#: a taut -> slack candidate in one block makes the chunk's other blocks redo the steps they
#: went further, so the spans start short and double while no run stops them.
SPAN_STEPS = 512
SPAN_MIN_STEPS = 16
#: Recorded samples (runs x times) per slice of the tracking-error pass over the history.
_ERROR_ROWS = 1 << 18
_CT_KEYS = ("cS0", "cS1", "cA0", "cA1", "cv", "cvd", "cM")
#: Relative tolerance for a latency to count as a whole number of RK4 steps (sampled controller).
_DELAY_STEP_RTOL = 1e-9
#: Largest factor by which the sampled controller's step is refined to put the latency on a step.
_MAX_STEP_REFINE = 1000


class Status(enum.IntFlag):
    """Per-run outcome flags (``BatchResult.status`` holds their bitwise OR, uint8)."""

    CONVERGED = 1
    DIVERGED = 2
    ASIN_SATURATED = 4       # |v| >= 1 in (29) at some step: condition (30) violated
    SLACK = 8                # the cable went slack at least once
    ACTUATOR_SATURATED = 16  # a thrust or moment limit was active at some step


# ------------------------------------------------------------------------------ results

@dataclass(frozen=True, slots=True, kw_only=True)
class SimResult:
    """One run of :func:`simulate` (the fields of :class:`BatchResult` without the batch axis).

    Attributes
    ----------
    t : (T,) array
        Recorded times [s].
    x, slack_history, error, x_ref : arrays
        The run's (T, 8) states, (T,) slack flags, (T,) tracking error and (T, 8) nominal, as in
        :class:`BatchResult`.
    x_final, xs_final : (8,), (10,) arrays
        Final state in the taut chart and in slack coordinates.
    slack_final : bool
        The cable is slack at the end.
    status : int
        Bitwise OR of :class:`Status` flags.
    converged, diverged, asin_saturated, slack, actuator_saturated : bool
        The :class:`Status` flags of ``status`` as booleans.
    asin_saturated_steps, actuator_saturated_steps : int
        Steps with |v| >= 1 in (29), or with an actuator limit active.
    slack_events, retaut_events : int
        Located taut -> slack and slack -> taut switches.
    first_slack_time, first_retaut_time : float
        Times of the first switches [s] (NaN if none).
    min_tension : float
        Smallest cable tension at the step starts while taut [N] (0 once the run went slack).
    max_swing : float
        Largest |phi_L| at the step starts [rad].
    time_to_converge : float
        First recorded time after which ``error`` stays <= the convergence tolerance [s]
        (NaN: never).
    decay_rate : float
        -slope of a least-squares fit of log ||[e, edot]|| over time [1/s] (NaN with < 3
        samples above 1e-10).
    diverged_time : float
        Time the run was frozen [s] (NaN if it did not diverge).
    mode : str
        Flight mode.
    dt : float
        RK4 step [s] actually used.
    """

    t: np.ndarray
    x: np.ndarray
    slack_history: np.ndarray
    error: np.ndarray
    x_ref: np.ndarray
    x_final: np.ndarray
    xs_final: np.ndarray
    slack_final: bool
    status: int
    converged: bool
    diverged: bool
    asin_saturated: bool
    slack: bool
    actuator_saturated: bool
    asin_saturated_steps: int
    actuator_saturated_steps: int
    slack_events: int
    retaut_events: int
    first_slack_time: float
    first_retaut_time: float
    min_tension: float
    max_swing: float
    time_to_converge: float
    decay_rate: float
    diverged_time: float
    mode: str
    dt: float


@dataclass(frozen=True, slots=True, kw_only=True)
class BatchResult:
    """Outcome of :func:`simulate_batch` (B runs, T recorded samples).

    Attributes
    ----------
    t : (T,) array
        Recorded times [s] (every ``record_dt``, the final time included).
    x : (B, T, 8) array
        Recorded states in the taut chart (slack runs: phi_L and phidot_L from the cable
        direction, ``planar.slack_to_taut``); a diverged run repeats its frozen state.
    slack_history : (B, T) bool array
        Cable slack at the recorded times.
    error : (B, T) array
        Tracking error of the flight mode: |x_L - x_L^d| [m] (load position), |e_L| or
        |phi_Q - phi_Q^d| [rad] (attitude modes).
    x_ref : (T, 8) or (B, T, 8) array
        Nominal state at the recorded times (NaN where the mode does not define it).
    x_final, xs_final : (B, 8), (B, 10) arrays
        Final state, in the taut chart and in slack coordinates (``taut_to_slack`` for taut
        runs, so nothing is lost for slack ones).
    slack_final : (B,) bool array
    status : (B,) uint8 array
        Bitwise OR of :class:`Status` flags.
    asin_saturated_steps, actuator_saturated_steps : (B,) int arrays
        Steps at whose start |v| >= 1 in (29), or an actuator limit was active.
    slack_events, retaut_events : (B,) int arrays
        Located taut -> slack and slack -> taut switches.
    first_slack_time, first_retaut_time : (B,) arrays
        Located times of the first switches [s] (NaN if none).
    min_tension : (B,) array
        Smallest cable tension at the step starts while taut [N] (0 once a run went slack).
    max_swing : (B,) array
        Largest |phi_L| at the step starts [rad].
    time_to_converge : (B,) array
        First recorded time after which ``error`` stays <= ``converge_tol`` [s] (NaN: never).
    decay_rate : (B,) array
        -slope of a least-squares fit of log ||[e, edot]|| over time [1/s] (position and
        velocity errors, or angle and rate errors); NaN with < 3 samples above 1e-10.
    diverged_time : (B,) array
        Time a run was frozen [s] (NaN if it did not diverge).
    mode : str
        Flight mode.
    dt : float
        RK4 step [s] actually used (horizon / n_steps).
    n_steps : int
        Number of RK4 steps taken.
    converge_tol, settle_time : float
        Run i is CONVERGED if it did not diverge and error <= converge_tol from
        time_to_converge <= t_end - settle_time on.
    kernel : str
        Taut-step kernel actually used: "numpy" (the reference :mod:`.kernel`) or "numba"
        (the compiled :mod:`.kernel_numba`).
    """

    t: np.ndarray
    x: np.ndarray
    slack_history: np.ndarray
    error: np.ndarray
    x_ref: np.ndarray
    x_final: np.ndarray
    xs_final: np.ndarray
    slack_final: np.ndarray
    status: np.ndarray
    asin_saturated_steps: np.ndarray
    actuator_saturated_steps: np.ndarray
    slack_events: np.ndarray
    retaut_events: np.ndarray
    first_slack_time: np.ndarray
    first_retaut_time: np.ndarray
    min_tension: np.ndarray
    max_swing: np.ndarray
    time_to_converge: np.ndarray
    decay_rate: np.ndarray
    diverged_time: np.ndarray
    mode: str
    dt: float
    n_steps: int
    converge_tol: float
    settle_time: float
    kernel: str = "numpy"

    def _flag(self, s: Status) -> np.ndarray:
        return (self.status & np.uint8(s)) != 0

    @property
    def converged(self) -> np.ndarray:
        """(B,) bool: Status.CONVERGED."""
        return self._flag(Status.CONVERGED)

    @property
    def diverged(self) -> np.ndarray:
        """(B,) bool: Status.DIVERGED."""
        return self._flag(Status.DIVERGED)

    @property
    def asin_saturated(self) -> np.ndarray:
        """(B,) bool: Status.ASIN_SATURATED (condition (30) violated at some step)."""
        return self._flag(Status.ASIN_SATURATED)

    @property
    def slack(self) -> np.ndarray:
        """(B,) bool: Status.SLACK (the cable went slack at least once)."""
        return self._flag(Status.SLACK)

    @property
    def actuator_saturated(self) -> np.ndarray:
        """(B,) bool: Status.ACTUATOR_SATURATED."""
        return self._flag(Status.ACTUATOR_SATURATED)

    @property
    def batch_size(self) -> int:
        """B, the number of runs.
        """
        return int(self.status.shape[0])

    def run(self, i: int) -> SimResult:
        """Run ``i`` as a :class:`SimResult`.

        Parameters
        ----------
        i : int
            Run index in [0, B).

        Returns
        -------
        SimResult
            The run's fields, without the batch axis.
        """
        xr = self.x_ref if self.x_ref.ndim == 2 else self.x_ref[i]
        return SimResult(
            t=self.t, x=self.x[i], slack_history=self.slack_history[i], error=self.error[i], x_ref=xr,
            x_final=self.x_final[i], xs_final=self.xs_final[i], slack_final=bool(self.slack_final[i]),
            status=int(self.status[i]), converged=bool(self.converged[i]), diverged=bool(self.diverged[i]),
            asin_saturated=bool(self.asin_saturated[i]), slack=bool(self.slack[i]),
            actuator_saturated=bool(self.actuator_saturated[i]),
            asin_saturated_steps=int(self.asin_saturated_steps[i]),
            actuator_saturated_steps=int(self.actuator_saturated_steps[i]),
            slack_events=int(self.slack_events[i]), retaut_events=int(self.retaut_events[i]),
            first_slack_time=float(self.first_slack_time[i]), first_retaut_time=float(self.first_retaut_time[i]),
            min_tension=float(self.min_tension[i]), max_swing=float(self.max_swing[i]),
            time_to_converge=float(self.time_to_converge[i]), decay_rate=float(self.decay_rate[i]),
            diverged_time=float(self.diverged_time[i]), mode=self.mode, dt=self.dt)


# ------------------------------------------------------------------------ input checks

_VFIELDS = ("quad_mass", "load_mass", "cable_length", "gravity", "quad_inertia")


def _vehicle_batch(vehicle: Vehicle, name: str) -> int | None:
    if not isinstance(vehicle, Vehicle):
        raise ConfigError(f"`{name}` must be a slung_ctrl.Vehicle, got {type(vehicle).__name__}.")
    J = vehicle.quad_inertia
    if isinstance(J, np.ndarray) and J.shape == (3, 3):
        vehicle = replace(vehicle, quad_inertia=vehicle.planar_inertia)
    sizes = {np.size(getattr(vehicle, f)) for f in _VFIELDS if np.ndim(getattr(vehicle, f)) > 0}
    if len(sizes) > 1:
        raise ConfigError(f"`{name}` batched fields must all have the same length, got lengths {sorted(sizes)}.")
    return sizes.pop() if sizes else None


def _planar_vehicle(vehicle: Vehicle) -> Vehicle:
    J = vehicle.quad_inertia
    if isinstance(J, np.ndarray) and J.shape == (3, 3):
        return replace(vehicle, quad_inertia=vehicle.planar_inertia)
    return vehicle


def _gains_batch(gains: Gains) -> int | None:
    sizes = {np.size(k) for pair in (gains.quad_attitude, gains.load_attitude, gains.load_position)
             for k in pair if np.ndim(k) > 0}
    if len(sizes) > 1:
        raise ConfigError(f"`gains` batched entries must all have the same length, got lengths {sorted(sizes)}.")
    return sizes.pop() if sizes else None


def _take_vehicle(vehicle: Vehicle, idx: Any) -> Vehicle:
    kw = {}
    for f in _VFIELDS:
        v = getattr(vehicle, f)
        kw[f] = np.asarray(v)[idx] if np.ndim(v) > 0 else v
    return Vehicle(**kw)


def _take_gains(gains: Gains, idx: Any) -> Gains:
    def take(pair):
        return tuple(np.asarray(k)[idx] if np.ndim(k) > 0 else k for k in pair)
    return Gains(quad_attitude=take(gains.quad_attitude), load_attitude=take(gains.load_attitude),
                 load_position=take(gains.load_position))


def _positive(name: str, value: object) -> float:
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ConfigError(f"`{name}` must be a finite number > 0, got {value!r}.") from None
    if not (np.isfinite(v) and v > 0.0):
        raise ConfigError(f"`{name}` must be a finite number > 0, got {value!r}.")
    return v


# ------------------------------------------------------------------------- simulation

@dataclass
class _Diag:
    tp: np.ndarray
    sat_v: np.ndarray
    sat_f: np.ndarray


@dataclass(frozen=True, slots=True, kw_only=True)
class _Setup:
    """Validated, shared configuration of one simulate_batch call (built once, read by every chunk).

    Parameters
    ----------
    plant, ctrl : Vehicle
        The simulated plant and the controller's model (either may hold (B,) batched fields).
    gains : Gains
        Cascade gains (scalar or (B,) batched).
    reference : object
        The :mod:`slung_ctrl.references` reference; ``mode`` is its ``mode``.
    limits : ActuatorLimits or None
    split : str
        Tier-3 split of the controller.
    x0 : (B, 8) ndarray
        Initial states.
    h : float
        RK4 step [s]; ``n_steps`` steps, ``n_stages = 2 n_steps + 1`` half-step stages from ``t0``.
    restitution : float
        Coefficient of the re-taut impact.
    fused, compiled : bool
        The fused load-position kernel; the compiled (numba) kernel ``nb``.
    bounds : dict
        Divergence bounds.
    rec_steps : ndarray of int
        Recorded steps.
    ctrl_batched, gains_batched, plant_batched : bool
        Which inputs carry a batch axis.
    timing : ControllerTiming or None
        The sampled controller (``sample_steps`` per sample, ``delay_steps`` of latency).
    check_every, block_stages : int
        Steps between divergence checks; stages of nominal computed per block.
    ff_list, ff_all : callable, Feedforward or None
        The nominal shared by the batch (controller not batched): per stage, and all stages.
    consts, ctable : list, ndarray or None
        Fused kernel: per-stage constants, and their table for the compiled kernel.
    nominal_xl, nominal_state : ndarray or None
        Compiled kernel with shared stage constants: the nominal load position (stages, 2) and
        state (stages, 8, NaN as 0) per stage, for the divergence checks of :mod:`.kernel_span`.
    """

    plant: Vehicle
    ctrl: Vehicle
    gains: Gains
    reference: Any
    limits: Any
    split: str
    x0: np.ndarray
    h: float
    n_steps: int
    n_stages: int
    t0: float
    restitution: float
    mode: str
    fused: bool
    compiled: bool
    nb: Any
    bounds: dict
    rec_steps: np.ndarray
    ctrl_batched: bool
    gains_batched: bool
    plant_batched: bool
    timing: Any
    sample_steps: int
    delay_steps: int
    check_every: int
    block_stages: int
    ff_list: Any = None
    ff_all: Any = None
    consts: list | None = None
    ctable: np.ndarray | None = None
    nominal_xl: np.ndarray | None = None
    nominal_state: np.ndarray | None = None


class _Chunk:
    """Runs [lo, hi) of the batch, simulated over the whole horizon."""

    def __init__(self, S: _Setup, lo: int, hi: int) -> None:
        self.S, self.lo, self.hi = S, lo, hi
        n = self.n = hi - lo
        sl = slice(lo, hi)
        self.plant = _take_vehicle(S.plant, sl) if S.plant_batched else S.plant
        self.ctrl = _take_vehicle(S.ctrl, sl) if S.ctrl_batched else S.ctrl
        self.gains = _take_gains(S.gains, sl) if S.gains_batched else S.gains
        self.per_run_ff = S.ctrl_batched
        self.per_run_consts = S.ctrl_batched or S.gains_batched
        if S.timing is not None:      # held input: the readable path with the command as state
            self.kernel = _HeldInput(n, self.plant)
        elif S.fused:
            self.kernel = _kernel.FusedLoadPosition(n, self.plant, self.ctrl, self.gains, S.limits)
            if S.compiled:
                self.P = S.nb.pack_params(self.kernel, n)
                pl = self.plant
                self.SP = np.stack([np.broadcast_to(np.asarray(v, dtype=float), (n,)) for v in
                                    (pl.quad_mass, pl.cable_length, pl.gravity, pl.planar_inertia)])
                self.TS = np.ascontiguousarray(np.broadcast_to(np.asarray(pl.load_mass / pl.total_mass, dtype=float),
                                                               (n,)))
        else:
            self.kernel = _kernel.Generic(n, self.plant, self.ctrl, self.gains, S.limits, S.split)
        # shared stage constants: the compiled multi-step kernel, and the compiled slack step
        self.multi = S.compiled and S.fused and not self.per_run_consts
        self._block = (None, None, None)
        self._c3_cache: dict = {}
        # a hover's shared nominal does not depend on t: one record (bit for bit) for every time,
        # so that the event path's stage constants (_c3) are computed once
        self.ff_fixed = (S.ff_list(0) if not self.per_run_ff and isinstance(S.reference, _references.Hover)
                         else None)

    # ---------------------------------------------------------------- feedforward access
    def _block_for(self, j: int) -> tuple:
        start, ff, consts = self._block
        S = self.S
        if start is None or not (start <= j < start + S.block_stages):
            start = (j // S.block_stages) * S.block_stages
            stop = min(start + S.block_stages + 1, S.n_stages)
            ctrl = self.ctrl
            if self.per_run_ff:
                times = S.t0 + 0.5 * S.h * np.arange(start, stop)
                ff = _cascade.nominal(S.reference, times, ctrl)        # (stages, n)
            else:
                # shared nominal, given a run axis so it broadcasts with per-run gains
                ff = _expand(S.ff_all.take(np.arange(start, stop)))   # (stages, 1)
            consts = None
            if S.fused:
                cd = _kernel.stage_constants(ff, self.gains, ctrl, S.split)
                consts = {k: np.broadcast_to(v, (stop - start, self.n)) for k, v in cd.items()}
                if S.compiled:   # (stages, 7, n) table of the compiled kernel
                    consts["table"] = np.ascontiguousarray(np.stack([consts[k] for k in _CT_KEYS], axis=1))
            self._block = (start, ff, consts)
        return self._block

    def consts(self, j: int) -> Any:
        """Kernel argument at stage index j (constants for the fused kernel, else a Feedforward)."""
        S = self.S
        if not self.per_run_consts:
            return S.consts[j] if S.fused else S.ff_list(j)
        start, ff, consts = self._block_for(j)
        if S.fused:
            return _kernel.pack_constants(consts, j - start)
        return ff.take(j - start)

    def ctable(self, j: int) -> tuple:
        """(table, row) of the compiled kernel's stage constants at stage index j (and j + 1)."""
        if not self.per_run_consts:
            return self.S.ctable, j
        start, _, consts = self._block_for(j)
        return consts["table"], j - start

    def ff_at(self, j: int) -> _cascade.Feedforward:
        """Feedforward at stage index j: shared (scalar record) or per run (n,)."""
        S = self.S
        if self.ff_fixed is not None:
            return self.ff_fixed
        if not self.per_run_ff:
            return S.ff_list(j)
        start, ff, _ = self._block_for(j)
        return ff.take(j - start)

    def ff_times(self, t: np.ndarray, cols: np.ndarray) -> _cascade.Feedforward:
        """Feedforward at per-run times t (m,) for the chunk columns cols (event path)."""
        S = self.S
        if self.ff_fixed is not None:
            return self.ff_fixed
        # On the stage grid t0 + j h/2 (every full step of the slack runs) reuse the
        # precomputed nominal; only located fractional steps need fresh evaluations.
        jf = (t - S.t0) / (0.5 * S.h)
        j = np.rint(jf)
        if t.size and np.all(j == j[0]) and abs(jf[0] - j[0]) < 1e-9 and 0 <= j[0] < S.n_stages:
            jj = int(j[0])
            if not self.per_run_ff:
                return S.ff_list(jj)
            start, ff, _ = self._block_for(jj)
            return ff.take(jj - start).take(cols)
        if self.per_run_ff:
            return _cascade.nominal(S.reference, t, _take_vehicle(self.ctrl, cols), elementwise=True)
        return _cascade.nominal(S.reference, t, self.ctrl)

    # -------------------------------------------------------------------- event path
    def _sub(self, cols: np.ndarray) -> tuple:
        plant = _take_vehicle(self.plant, cols) if self.S.plant_batched else self.plant
        ctrl = _take_vehicle(self.ctrl, cols) if self.S.ctrl_batched else self.ctrl
        gains = _take_gains(self.gains, cols) if self.S.gains_batched else self.gains
        if self.S.timing is not None:   # the held command of these runs (constant over the step)
            return plant, ctrl, gains, self.kernel.u[cols].copy()
        return plant, ctrl, gains

    def _ff_grid(self, tt: float, m: int, cols: np.ndarray) -> _cascade.Feedforward:
        """:meth:`ff_times` at the time tt of every one of m runs (the scalar test of its
        stage-grid shortcut when the nominal is shared, without building the arrays)."""
        S = self.S
        if not self.per_run_ff:
            jf = (tt - S.t0) / (0.5 * S.h)
            jr = np.rint(jf)
            if abs(jf - jr) < 1e-9 and 0 <= jr < S.n_stages:
                return S.ff_list(int(jr))
        return self.ff_times(np.full(m, tt), cols)

    def ff3(self, t: np.ndarray, h: np.ndarray, cols: np.ndarray) -> tuple:
        """Feedforward at t, t + h/2 and t + h (per run) from one nominal evaluation."""
        m, S = t.size, self.S
        if self.ff_fixed is not None:
            return self.ff_fixed, self.ff_fixed, self.ff_fixed
        if m and np.all(t == t[0]) and np.all(h == h[0]):
            j = np.array([t[0], t[0] + 0.5 * h[0], t[0] + h[0]]) - S.t0
            j /= 0.5 * S.h
            if np.all(np.abs(j - np.rint(j)) < 1e-9):  # a full step on the stage grid
                return tuple(self._ff_grid(S.t0 + 0.5 * S.h * jj, m, cols) for jj in np.rint(j))
        ff = self.ff_times(np.concatenate([t, t + 0.5 * h, t + h]), np.concatenate([cols, cols, cols]))
        if ff.shape == ():  # every time within 1e-9 of one grid stage (h ~ 0)
            return ff, ff, ff
        return ff.take(np.arange(m)), ff.take(np.arange(m, 2 * m)), ff.take(np.arange(2 * m, 3 * m))

    def _u(self, x: np.ndarray, ff: _cascade.Feedforward, sub: tuple) -> tuple:
        if len(sub) == 4:               # sampled controller: the held command, not a function of x
            return np.broadcast_to(sub[3], np.shape(x)[:-1] + (2,)), None
        plant, ctrl, gains = sub
        return _cascade.control(x, ff, gains, ctrl, limits=self.S.limits, split=self.S.split)

    def _f_taut(self, x, ff, sub):
        u, _ = self._u(x, ff, sub)
        return _model.rhs(x, u, sub[0])

    def _f_slack(self, xs, ff, sub):
        u, _ = self._u(_model.slack_to_taut(xs, sub[0]), ff, sub)
        return _model.rhs_slack(xs, u, sub[0])

    def _step_mode(self, slack: bool, x, h, ff3, sub, cols=None):
        """One RK4 step of per-run length h (m,) with the stage feedforward ff3 (chunk
        columns ``cols``: slack runs take the compiled step when the kernel is compiled)."""
        if cols is not None and self.multi:
            return (self._slack_compiled(x, h, ff3, cols) if slack else self._taut_compiled(x, h, ff3, cols))[0]
        f = self._f_slack if slack else self._f_taut
        hh = h[:, None]
        k1 = f(x, ff3[0], sub)
        k2 = f(x + 0.5 * hh * k1, ff3[1], sub)
        k3 = f(x + 0.5 * hh * k2, ff3[1], sub)
        k4 = f(x + hh * k3, ff3[2], sub)
        return x + (hh / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)

    def _c3(self, ff3, m):
        """(3, 7, m) stage constants of the compiled event-path steps at the feedforward ff3;
        those of a shared (scalar) record are kept (the stage grid's records are reused)."""
        C3 = np.empty((3, len(_CT_KEYS), m))
        for j, ff in enumerate(ff3):
            hit = self._c3_cache.get(id(ff))
            if hit is not None and hit[0] is ff:
                C3[j] = hit[1][:, None]
                continue
            cd = _kernel.stage_constants(ff, self.gains, self.ctrl, self.S.split)
            for r, key in enumerate(_CT_KEYS):
                C3[j, r] = cd[key]
            if ff.shape == ():
                if len(self._c3_cache) > 64:
                    self._c3_cache.clear()
                self._c3_cache[id(ff)] = (ff, C3[j, :, 0].copy())
        return C3

    def _taut_compiled(self, x, h, ff3, cols):
        """:meth:`_step_mode` of taut runs and the guard -T at both ends (:meth:`_guard`) by
        :func:`kernel_span.taut_step` (the readable functions' operations, to rounding).
        Returns (new states (m, 8), guard at the start (m,), at the end (m,))."""
        from . import kernel_span
        m = x.shape[0]
        out, G = np.empty((m, _model.N_X)), np.empty((m, 2))
        kernel_span.taut_step(np.ascontiguousarray(x, dtype=float),
                              np.ascontiguousarray(np.broadcast_to(h, (m,)), dtype=float), self._c3(ff3, m),
                              np.ascontiguousarray(cols, dtype=np.int64), self.P, self.TS, self.S.limits is not None,
                              out, G)
        return out, G[:, 0], G[:, 1]

    def _slack_compiled(self, x, h, ff3, cols):
        """:meth:`_step_mode` of slack runs and the guard (the cable gap, :meth:`_guard`) at both
        ends by :func:`kernel_numba.slack_step` (the same operations as the readable functions,
        to rounding; the gap's the same bits). Returns (new states (m, 10), guard at the start
        (m,), at the end (m,))."""
        S, m = self.S, x.shape[0]
        C3 = self._c3(ff3, m)
        out, G = np.empty((m, _model.N_XS)), np.empty((m, 2))
        hv = h if np.shape(h) == (m,) else np.broadcast_to(h, (m,))
        S.nb.slack_step(np.ascontiguousarray(x, dtype=float), np.ascontiguousarray(hv, dtype=float),
                        C3, np.ascontiguousarray(cols, dtype=np.int64), self.P, self.SP, S.limits is not None, out, G)
        return out, G[:, 0], G[:, 1]

    def _guard(self, slack: bool, x, ff, sub):
        """phi >= 0 once the guard has crossed: -T (taut) or the cable gap (slack)."""
        if slack:
            return _model.cable_gap(x, sub[0])
        u, _ = self._u(x, ff, sub)
        return -_model.tension(x, u, sub[0])

    def _locate(self, slack: bool, x, t, h, phi0, phi1, cols):
        """Illinois regula falsi for s in (0, h] with phi(s) = guard(step(x, t, s)) = 0.

        Returns the bracket end on the crossed side (phi >= 0), within EVENT_XTOL of the root.
        """
        lo, hi = np.zeros_like(h), h.copy()
        flo, fhi = phi0.copy(), phi1.copy()
        side = np.zeros(h.shape, dtype=np.int8)
        active = np.ones(h.shape, dtype=bool)
        for _ in range(_MAX_ROOT_ITER):
            active &= (hi - lo) > EVENT_XTOL
            if not np.any(active):
                break
            a = np.nonzero(active)[0]
            den = fhi[a] - flo[a]
            s = hi[a] - fhi[a] * (hi[a] - lo[a]) / np.where(den != 0.0, den, 1.0)
            # a secant point outside the bracket (or no progress) falls back to bisection
            s = np.where((s > lo[a]) & (s < hi[a]), s, 0.5 * (lo[a] + hi[a]))
            sub = self._sub(cols[a])
            ff3 = self.ff3(t[a], s, cols[a])
            if self.multi:                     # the compiled step gives the guard too
                fs = (self._slack_compiled if slack else self._taut_compiled)(x[a], s, ff3, cols[a])[2]
            else:
                fs = self._guard(slack, self._step_mode(slack, x[a], s, ff3, sub, cols[a]), ff3[2], sub)
            up = fs >= 0.0
            ia, ib = a[up], a[~up]
            hi[ia], fhi[ia] = s[up], fs[up]
            flo[ia[side[ia] == 1]] *= 0.5          # Illinois: the same end moved twice
            side[ia] = 1
            lo[ib], flo[ib] = s[~up], fs[~up]
            fhi[ib[side[ib] == -1]] *= 0.5
            side[ib] = -1
            active[a[fs == 0.0]] = False
        return hi

    def advance(self, cols: np.ndarray, x: np.ndarray, xs: np.ndarray, slack: np.ndarray,
                t_a: np.ndarray, t_b: float, st: dict) -> tuple:
        """Advance runs ``cols`` from per-run times t_a to t_b through located events.

        x (m, 8) holds the taut states, xs (m, 10) the slack ones, by ``slack`` (m,).
        Returns the updated (x, xs, slack); slack states also get their taut chart in x.
        """
        S = self.S
        if self.multi and slack.all() and np.all((t_b - t_a) > EVENT_XTOL):
            # every run slack (the step of the slack runs): one compiled step; without an
            # event, the loop below would do just this (the same bits, its bookkeeping saved)
            h = t_b - t_a
            y1, g0, g1 = self._slack_compiled(xs, h, self.ff3(t_a, h, cols), cols)
            if not np.any((g0 < 0.0) & (g1 >= 0.0)):
                return _model.slack_to_taut(y1, self._sub(cols)[0]), y1, slack.copy()
        x, xs, slack, t_a = x.copy(), xs.copy(), slack.copy(), t_a.astype(float).copy()
        todo = np.ones(cols.size, dtype=bool)
        for _ in range(MAX_EVENTS_PER_STEP + 1):
            todo &= (t_b - t_a) > EVENT_XTOL
            if not np.any(todo):
                break
            for mode_slack in (False, True):
                r = np.nonzero(todo & (slack == mode_slack))[0]
                if r.size == 0:
                    continue
                c = cols[r]
                sub = self._sub(c)
                y = xs[r] if mode_slack else x[r]
                h = t_b - t_a[r]
                ff3 = self.ff3(t_a[r], h, c)
                if self.multi:
                    y1, g0, g1 = (self._slack_compiled if mode_slack else self._taut_compiled)(y, h, ff3, c)
                else:
                    y1 = self._step_mode(mode_slack, y, h, ff3, sub, c)
                    g0 = self._guard(mode_slack, y, ff3[0], sub)
                    g1 = self._guard(mode_slack, y1, ff3[2], sub)
                crossed = (g0 < 0.0) & (g1 >= 0.0)
                done = r[~crossed]
                if mode_slack:
                    xs[done] = y1[~crossed]
                else:
                    x[done] = y1[~crossed]
                t_a[done] = t_b
                todo[done] = False
                if not np.any(crossed):
                    continue
                rc = r[crossed]
                cc = c[crossed]
                subc = self._sub(cc)
                yc, hc = y[crossed], h[crossed]
                s = self._locate(mode_slack, yc, t_a[rc], hc, g0[crossed], g1[crossed], cc)
                ff3 = self.ff3(t_a[rc], s, cc)
                y_ev = self._step_mode(mode_slack, yc, s, ff3, subc, cc)
                t_ev = t_a[rc] + s
                t_a[rc] = t_ev
                glob = cc + self.lo
                if not mode_slack:
                    xs[rc] = _model.taut_to_slack(y_ev, subc[0])
                    slack[rc] = True
                    st["slack_events"][glob] += 1
                    first = np.isnan(st["first_slack_time"][glob])
                    st["first_slack_time"][glob[first]] = t_ev[first]
                else:
                    after = _model.impact(y_ev, subc[0], S.restitution)
                    xs[rc] = after
                    if S.restitution > 0.0:
                        continue  # the load rebounds inwards: still slack
                    xt = _model.slack_to_taut(after, subc[0])
                    u, _ = self._u(xt, ff3[2], subc)
                    holds = _model.tension(xt, u, subc[0]) > 0.0
                    rt = rc[holds]
                    x[rt] = xt[holds]
                    slack[rt] = False
                    st["retaut_events"][glob[holds]] += 1
                    first = np.isnan(st["first_retaut_time"][glob[holds]])
                    st["first_retaut_time"][glob[holds][first]] = t_ev[holds][first]
        if np.any(todo):  # chattering beyond MAX_EVENTS_PER_STEP: give up on these runs
            st["zeno"][cols[todo] + self.lo] = True
        sr = np.nonzero(slack)[0]
        if sr.size:
            x[sr] = _model.slack_to_taut(xs[sr], self._sub(cols[sr])[0])
        return x, xs, slack

    # --------------------------------------------------------------------- main loop
    def run(self, out: dict) -> None:
        S, n, lo, hi = self.S, self.n, self.lo, self.hi
        h, N = S.h, S.n_steps
        kern = self.kernel
        if S.compiled:      # (15, n) buffers of the compiled kernel: state, a1, tp, flags
            Wa, Wb, Kw = np.zeros((15, n)), np.zeros((15, n)), np.zeros((3, 4, n))
            nb_step = S.nb.step_per_run if self.per_run_consts else S.nb.step
            # shared stage constants: the multi-step kernel (the time loop compiled, up to the
            # next step where this loop has work: a check, a record, the end or an event)
            multi = not self.per_run_consts
            W0 = np.empty((15, n))
            Wa[:8] = S.x0[lo:hi].T
            Xa, Xb = Wa[:8], Wb[:8]
            W_of = {id(Xa): Wa, id(Xb): Wb}
        else:
            Xa = np.ascontiguousarray(S.x0[lo:hi].T)        # (8, n)
            Xb = np.empty_like(Xa)
        A, Bf, C = (np.empty((4, n)) for _ in range(3))
        Qs, Vs, QhV = (np.empty((4, n)) for _ in range(3))
        diag = _Diag(tp=np.empty(n), sat_v=np.zeros(n, dtype=bool), sat_f=np.zeros(n, dtype=bool))
        CNT = np.zeros((2, n), dtype=np.int64)         # rows: n_asin, n_act (kernel_span.span's layout)
        FL = np.empty((2, n))                           # rows: tp_min, swing
        n_asin, n_act, tp_min, swing = CNT[0], CNT[1], FL[0], FL[1]
        tp_min.fill(np.inf)
        swing.fill(0.0)
        absbuf = np.empty(n)
        slack = np.zeros(n, dtype=bool)
        xs_store = np.zeros((n, _model.N_XS))
        exempt = np.zeros(0, dtype=np.intp)             # runs the event path handled last step
        frozen = np.zeros(n, dtype=bool)
        x_frozen = np.zeros((n, _model.N_X))
        snap = {}                                       # counters at the freeze
        NS, nfrz = np.zeros((4, n)), np.zeros(n, dtype=bool)   # the same, of runs frozen in kernel_span
        last_good = Xa.copy()
        st = out["events"]
        rec_pos = 0
        rec_steps = S.rec_steps
        tp_scale = np.asarray(self.plant.load_mass / self.plant.total_mass)
        X, Xprev = Xa, Xb
        halves = {id(Xa): (Xa[:4], Xa[4:]), id(Xb): (Xb[:4], Xb[4:])}   # fixed views: the kernel caches rows
        nb, lim = S.nb, S.limits is not None
        if S.compiled and multi:
            from . import kernel_span as _kspan
            bnd = np.array([S.bounds["position"], S.bounds["velocity"], S.bounds["rate"]], dtype=float)
            dtime, zeno = out["diverged_time"][lo:hi], out["events"]["zeno"][lo:hi]
            span = SPAN_MIN_STEPS
        pending: deque = deque()                        # sampled controller: (apply step, u, sat_v, sat_f)
        if S.timing is not None:                        # before the first command: the nominal input
            ff0 = self.ff_at(0)
            kern.u[:, 0] = np.broadcast_to(np.asarray(ff0.thrust, float), (n,))
            kern.u[:, 1] = np.broadcast_to(np.asarray(ff0.moment, float), (n,))
        k = -1
        while k < N:
            k += 1
            tk = S.t0 + k * h
            Q, V = halves[id(X)]
            if not S.compiled:
                kern.accel(Q, V, self.consts(2 * k), A, diag)
            else:
                # the compiled step leaves the first stage at the new state in W[8:15]; only
                # the runs the event path moved (or the start) need it evaluated here
                W = W_of[id(X)]
                if k == 0 or exempt.size:
                    tab, row = self.ctable(2 * k)
                    nb.accel_cols(W, tab, row, self.P, lim, np.arange(n) if k == 0 else exempt)
                A = W[8:12]
                np.copyto(diag.tp, W[12])
                np.not_equal(W[13], 0.0, out=diag.sat_v)
                np.not_equal(W[14], 0.0, out=diag.sat_f)
            tp = diag.tp
            if exempt.size:
                tp[exempt] = np.inf
            # ---- taut -> slack over the previous step (or at the start)
            if np.fmin.reduce(tp) <= 0.0:
                cand = np.nonzero((tp <= 0.0) & ~slack & ~frozen)[0]
                if cand.size:
                    x_c = X[:, cand].T.copy()
                    if k == 0:
                        sub = self._sub(cand)
                        xs_store[cand] = _model.taut_to_slack(x_c, sub[0])
                        slack[cand] = True
                        g = cand + lo
                        st["slack_events"][g] += 1
                        st["first_slack_time"][g] = tk
                        X[:, cand] = _model.slack_to_taut(xs_store[cand], sub[0]).T
                    else:
                        xp = Xprev[:, cand].T.copy()
                        xn, xsn, sn = self.advance(cand, xp, xs_store[cand], np.zeros(cand.size, bool),
                                                   np.full(cand.size, tk - h), tk, st)
                        X[:, cand] = xn.T
                        xs_store[cand] = xsn
                        slack[cand] = sn
                    # their state at t_k changed: first stage (and diagnostics) again; the
                    # slack ones are stepped by the event path, their kernel columns are unused
                    self._restage(cand, X, A, diag, k)
                    tp[cand[slack[cand]]] = np.inf
            # ---- sampled controller: sample at t_k, apply the command due now (held over the step)
            if S.timing is not None and self._sample_and_apply(k, X, pending):
                kern.accel(Q, V, None, A, diag)
                if exempt.size:
                    diag.tp[exempt] = np.inf
                diag.tp[slack] = np.inf
                tp = diag.tp
                cand = np.nonzero((tp <= 0.0) & ~slack & ~frozen)[0]
                if cand.size:           # the new command takes the tension to <= 0: slack at t_k
                    sub = self._sub(cand)
                    xs_store[cand] = _model.taut_to_slack(X[:, cand].T.copy(), sub[0])
                    slack[cand] = True
                    g = cand + lo
                    st["slack_events"][g] += 1
                    first = np.isnan(st["first_slack_time"][g])
                    st["first_slack_time"][g[first]] = tk
                    X[:, cand] = _model.slack_to_taut(xs_store[cand], sub[0]).T
                    self._restage(cand, X, A, diag, k)
                    tp[cand] = np.inf
            # ---- per-step statistics (step starts)
            np.add(n_asin, diag.sat_v, out=n_asin)
            if S.limits is not None:
                np.add(n_act, diag.sat_f, out=n_act)
            np.fmin(tp_min, tp, out=tp_min)
            np.abs(Q[2], out=absbuf)
            np.fmax(swing, absbuf, out=swing)
            # ---- divergence check, recording
            is_rec = rec_pos < rec_steps.size and rec_steps[rec_pos] == k
            if is_rec or k % S.check_every == 0 or k == N:
                self._check(k, X, last_good, frozen, x_frozen, snap, slack, xs_store,
                            (n_asin, n_act, tp_min, swing), out, A, diag)
            if is_rec:
                self._record(rec_pos, k, X, frozen, x_frozen, slack, out)
                rec_pos += 1
            if k == N:
                break
            # ---- RK4 (Nystrom arrangement) over the chunk, in place:
            # A = a1 (+ a2 + a3), Bf = a2 (+ a3), C = a3 then a4; no other temporaries.
            jm, je = 2 * k + 1, 2 * k + 2
            if S.compiled and multi:
                # steps k -> k + g, ping-pong between W and Xprev's buffer, with the
                # statistics, checks and records of the step starts k+1 .. k+g-1 compiled too
                # (kernel_span.span); more than one only while no run is slack, in spans that
                # double from SPAN_MIN_STEPS after a start, an event or a slack stretch
                if slack.any():
                    k1, span = k + 1, SPAN_MIN_STEPS
                else:
                    k1 = min(N, k + span)
                g = int(_kspan.span(W, W_of[id(Xprev)], W0, S.ctable, 2 * k, k1 - k, self.P, h, lim, k, S.t0,
                                    S.nominal_xl, S.nominal_state, bnd, S.check_every, rec_steps, rec_pos,
                                    out["x"][lo:hi], CNT, FL, frozen, x_frozen, last_good, dtime, zeno, NS, nfrz))
                if g > 1:
                    rec_pos = int(np.searchsorted(rec_steps, k + g))
                span = min(2 * span, SPAN_STEPS) if g == k1 - k else SPAN_MIN_STEPS
                k += g - 1
                tk = S.t0 + k * h
                if g % 2 == 0:                  # the new state is back in W (swapped back below)
                    X, Xprev = Xprev, X
            elif S.compiled:
                tab, row = self.ctable(jm)
                nb_step(W, W_of[id(Xprev)], Kw, tab, row, row + 1, self.P, h, lim)
            else:
                cm, ce = self.consts(jm), self.consts(je)
                mul, add = np.multiply, np.add
                mul(V, 0.5 * h, out=Qs)
                add(Qs, Q, out=Qs)                       # Q + h/2 V
                mul(A, 0.5 * h, out=Vs)
                add(Vs, V, out=Vs)                       # V + h/2 a1
                kern.accel(Qs, Vs, cm, Bf)               # a2
                mul(A, 0.25 * h * h, out=Vs)
                add(Qs, Vs, out=Qs)                      # Q + h/2 V + h^2/4 a1
                mul(Bf, 0.5 * h, out=Vs)
                add(Vs, V, out=Vs)                       # V + h/2 a2
                add(A, Bf, out=A)                        # a1 + a2
                kern.accel(Qs, Vs, cm, C)                # a3
                mul(V, h, out=QhV)
                add(QhV, Q, out=QhV)                     # Q + h V
                mul(Bf, 0.5 * h * h, out=Qs)
                add(Qs, QhV, out=Qs)                     # Q + h V + h^2/2 a2
                mul(C, h, out=Vs)
                add(Vs, V, out=Vs)                       # V + h a3
                add(A, C, out=A)                         # a1 + a2 + a3
                add(Bf, C, out=Bf)                       # a2 + a3
                kern.accel(Qs, Vs, ce, C)                # a4
                Qn, Vn = halves[id(Xprev)]
                mul(A, h * h / 6.0, out=Qn)
                add(Qn, QhV, out=Qn)                     # Q + h V + h^2/6 (a1 + a2 + a3)
                add(Bf, A, out=Bf)
                add(Bf, C, out=Bf)
                mul(Bf, h / 6.0, out=Vn)
                add(Vn, V, out=Vn)                       # V + h/6 (a1 + 2 a2 + 2 a3 + a4)
            X, Xprev = Xprev, X
            # ---- slack runs: the event path over [t_k, t_k+1]
            sr = np.nonzero(slack)[0]
            exempt = sr
            if sr.size:
                xn, xsn, sn = self.advance(sr, Xprev[:, sr].T.copy(), xs_store[sr], np.ones(sr.size, bool),
                                           np.full(sr.size, tk), tk + h, st)
                X[:, sr] = xn.T
                xs_store[sr] = xsn
                slack[sr] = sn
        # ---- final state and counters
        Xf = X.T.copy()
        Xf[frozen] = x_frozen[frozen]
        out["x_final"][lo:hi] = Xf
        xsf = _model.taut_to_slack(Xf, self.plant)
        xsf[slack & ~frozen] = xs_store[slack & ~frozen]
        out["xs_final"][lo:hi] = xsf
        out["slack_final"][lo:hi] = slack & ~frozen
        for r, (key, arr) in enumerate((("n_asin", n_asin), ("n_act", n_act), ("tp_min", tp_min), ("swing", swing))):
            arr = arr.copy()
            if key in snap:
                idx, vals = snap[key]
                arr[idx] = vals
            arr[nfrz] = NS[r][nfrz]
            out[key][lo:hi] = arr
        self._errors(out)
        out["tension_min"][lo:hi] = np.where(np.isfinite(out["tp_min"][lo:hi]),
                                             out["tp_min"][lo:hi] * tp_scale, np.nan)

    def _sample_and_apply(self, k: int, X: np.ndarray, pending: deque) -> bool:
        """Sampled controller at step k: evaluate the cascade on the state at t_k when k is a
        sample step (queued for step k + delay steps), and load the command due at step k into
        the held input. True when the held input changed."""
        S, kern = self.S, self.kernel
        if k % S.sample_steps == 0:
            u, d = _cascade.control(X.T, self.ff_at(2 * k), self.gains, self.ctrl, limits=S.limits, split=S.split)
            pending.append((k + S.delay_steps, np.array(u, dtype=float), np.array(d.asin_saturated, bool),
                            np.array(d.thrust_saturated | d.moment_saturated, bool)))
        changed = False
        while pending and pending[0][0] == k:
            _, u, sv, sf = pending.popleft()
            kern.u[...] = u
            kern.sat_v[...] = sv
            kern.sat_f[...] = sf
            changed = True
        return changed

    def _restage(self, cols, X, a1, diag, k):
        """First-stage accelerations for runs whose state was replaced (generic path)."""
        if self.S.timing is not None:
            self.kernel.restage(cols, X, a1, diag)
            return
        sub = self._sub(cols)
        ff = self.ff_times(np.full(cols.size, self.S.t0 + k * self.S.h), cols)
        x = X[:, cols].T
        u, d = _cascade.control(x, ff, sub[2], sub[1], limits=self.S.limits, split=self.S.split)
        a1[:, cols] = _model.rhs(x, u, sub[0])[:, 4:].T
        diag.tp[cols] = _model.tension(x, u, sub[0]) / np.asarray(sub[0].load_mass / sub[0].total_mass)
        diag.sat_v[cols] = d.asin_saturated
        diag.sat_f[cols] = d.thrust_saturated | d.moment_saturated

    def _check(self, k, X, last_good, frozen, x_frozen, snap, slack, xs_store, counters, out, a1, diag):
        S, lo = self.S, self.lo
        ff = self.ff_at(2 * k)
        fin = np.all(np.isfinite(X), axis=0)
        bad = ~fin | (np.abs(X[_model.DPHI_L]) > S.bounds["rate"]) | (np.abs(X[_model.DPHI_Q]) > S.bounds["rate"])
        if S.mode == "load_position":
            ex = X[_model.XL] - ff.x_l[..., 0]
            ez = X[_model.ZL] - ff.x_l[..., 1]
            bad |= (np.abs(ex) > S.bounds["position"]) | (np.abs(ez) > S.bounds["position"])
            bad |= (np.abs(X[_model.VXL]) > S.bounds["velocity"]) | (np.abs(X[_model.VZL]) > S.bounds["velocity"])
        zeno = out["events"]["zeno"][lo:self.hi]
        bad |= zeno
        new = np.nonzero(bad & ~frozen)[0]
        if new.size:
            good_now = fin[new] & ~zeno[new]
            x_frozen[new] = np.where(good_now[:, None], X[:, new].T, last_good[:, new].T)
            frozen[new] = True
            out["diverged_time"][lo + new] = S.t0 + k * S.h
            for key, arr in zip(("n_asin", "n_act", "tp_min", "swing"), counters):
                idx, vals = snap.get(key, (np.zeros(0, np.intp), np.zeros(0, arr.dtype)))
                snap[key] = (np.concatenate([idx, new]), np.concatenate([vals, arr[new]]))
            # park on the nominal (zeros where the mode leaves it undefined)
            state = np.nan_to_num(np.broadcast_to(np.asarray(ff.state), (self.n, _model.N_X))[new], nan=0.0)
            X[:, new] = state.T
            slack[new] = False
            self._restage(new, X, a1, diag, k)
        last_good[...] = X

    def _record(self, r, k, X, frozen, x_frozen, slack, out):
        lo, hi = self.lo, self.hi
        x = X.T.copy()
        x[frozen] = x_frozen[frozen]
        out["x"][lo:hi, r] = x
        out["slack_hist"][lo:hi, r] = slack & ~frozen
        if self.per_run_ff:      # (the shared nominal is in x_ref already: simulate_batch)
            ff = self.ff_at(2 * k)
            out["x_ref"][lo:hi, r] = np.broadcast_to(np.asarray(ff.state), (self.n, _model.N_X))

    def _errors(self, out):
        """Tracking errors of the chunk's recorded history, all records at once (error: of
        the flight mode, derr: the norm of [e, edot] of the decay-rate fit)."""
        T = out["x"].shape[1]
        step = max(1, _ERROR_ROWS // T)                 # runs per slice (bounded temporaries)
        for a in range(self.lo, self.hi, step):
            self._errors_of(out, a, min(a + step, self.hi))

    def _errors_of(self, out, lo, hi):
        """:meth:`_errors` of the runs [lo, hi)."""
        S = self.S
        x = out["x"][lo:hi]                                             # (m, T, 8)
        st = out["x_ref"][lo:hi] if self.per_run_ff else out["x_ref"][None]
        if S.mode == "load_position":
            e = x[..., 0:2] - st[..., 0:2]
            ev = x[..., 4:6] - st[..., 4:6]
            err = np.hypot(e[..., 0], e[..., 1])
            derr = np.sqrt(np.sum(e * e + ev * ev, axis=-1))
        elif S.mode == "quad_attitude":
            e = x[..., _model.PHI_Q] - st[..., _model.PHI_Q]
            ev = x[..., _model.DPHI_Q] - st[..., _model.DPHI_Q]
            err, derr = np.abs(e), np.hypot(e, ev)
        else:
            e = _cascade.wrap_angle(x[..., _model.PHI_L] - st[..., _model.PHI_L])
            ev = x[..., _model.DPHI_L] - st[..., _model.DPHI_L]
            err, derr = np.abs(e), np.hypot(e, ev)
        out["error"][lo:hi] = err
        out["derr"][lo:hi] = derr


class _HeldInput:
    """Kernel of the sampled controller: the plant under the held command ``u`` (n, 2), with
    the saturation flags of the evaluation that produced it (:meth:`_Chunk._sample_and_apply`)."""

    def __init__(self, n: int, plant: Any) -> None:
        self.n, self.plant = n, plant
        self.X = np.empty((n, _model.N_X))
        self.u = np.zeros((n, 2))
        self.sat_v = np.zeros(n, dtype=bool)
        self.sat_f = np.zeros(n, dtype=bool)
        self._scale = np.asarray(plant.load_mass / plant.total_mass)

    def accel(self, Q: np.ndarray, V: np.ndarray, ff: Any, out: np.ndarray, diag: Any = None) -> None:
        """As :meth:`kernel.Generic.accel` with the held input (``ff`` unused)."""
        X = self.X
        X[:, :4] = Q.T
        X[:, 4:] = V.T
        out[...] = _model.rhs(X, self.u, self.plant)[:, 4:].T
        if diag is not None:
            diag.sat_v[...] = self.sat_v
            diag.sat_f[...] = self.sat_f
            diag.tp[...] = _model.tension(X, self.u, self.plant) / self._scale

    def restage(self, cols: np.ndarray, X: np.ndarray, a1: np.ndarray, diag: Any) -> None:
        plant = _take_vehicle(self.plant, cols) if np.ndim(self.plant.load_mass) else self.plant
        x, u = X[:, cols].T, self.u[cols]
        a1[:, cols] = _model.rhs(x, u, plant)[:, 4:].T
        diag.tp[cols] = _model.tension(x, u, plant) / np.asarray(plant.load_mass / plant.total_mass)
        diag.sat_v[cols] = self.sat_v[cols]
        diag.sat_f[cols] = self.sat_f[cols]


def _sampled_step(timing: ControllerTiming, dt: float) -> tuple[float, int, int]:
    """RK4 step h [s], steps per sample period and latency steps of a sampled controller
    (module docstring): h = period / p with p >= ceil(period / dt) the smallest such that the
    latency is a whole number of steps."""
    period = timing.period
    p0 = max(1, int(np.ceil(period / dt - 1e-9)))
    for p in range(p0, p0 * _MAX_STEP_REFINE + 1):
        h = period / p
        d = timing.delay_s / h
        if abs(d - round(d)) <= _DELAY_STEP_RTOL * max(1.0, d):
            return h, p, int(round(d))
    raise ConfigError(f"`timing.delay_s`={timing.delay_s!r} s is not a whole number of steps of period/p for any p "
                      f"up to {p0 * _MAX_STEP_REFINE} (period {period!r} s); give a latency commensurate with the "
                      "sample period.")


def _expand(ff: _cascade.Feedforward) -> _cascade.Feedforward:
    """Insert a run axis after the time axis of every field of a (stages,) Feedforward."""
    kw = {f: (getattr(ff, f) if f == "mode" else np.asarray(getattr(ff, f))[:, None])
          for f in ("mode", "x_l", "v_l", "a_l", "a_q", "phi_l", "phi_q", "thrust", "moment", "state")}
    return _cascade.Feedforward(**kw)


def simulate_batch(vehicle: Vehicle, gains: Gains, reference: Any, x0: np.ndarray, horizon: float,
                   dt: float = DEFAULT_DT, *, controller_vehicle: Vehicle | None = None,
                   limits: _cascade.ActuatorLimits | None = None, split: str,
                   record_dt: float | None = None, t0: float = 0.0, restitution: float = 0.0,
                   converge_tol: float = DEFAULT_CONVERGE_TOL, settle_time: float | None = None,
                   divergence_bounds: dict | None = None, chunk_size: int = 4096,
                   threads: int | None = None, kernel: str = "auto", timing: ControllerTiming | None = None) -> BatchResult:
    """Simulate B closed-loop runs of the cascade on the planar hybrid model.

    Parameters
    ----------
    vehicle : Vehicle
        The plant; fields may be ``(B,)`` arrays (parameter uncertainty).
    gains : Gains
        Cascade gains; entries may be ``(B,)`` arrays (one gain set per run).
    reference : a :mod:`slung_ctrl.references` object
        Selects the flight mode (``reference.mode``).
    x0 : (B, 8) array
        Initial taut states, absolute, in the order of :mod:`slung_ctrl.models.planar`.
        A state whose tension is <= 0 switches to slack at once.
    horizon : float
        Simulated time [s], > 0.
    dt : float
        RK4 step [s]; reduced to horizon / ceil(horizon / dt) so the steps span the horizon.
    controller_vehicle : Vehicle, optional
        The controller's model (default: ``vehicle``, i.e. model-matched; give the nominal
        vehicle to study parameter uncertainty).
    limits : ActuatorLimits, optional
        Thrust and moment limits (off by default).
    split : "paper" or "mass_weighted"
        Tier-3 split of (37)-(38) (see :mod:`slung_ctrl.control.cascade`).
    record_dt : float, optional
        Spacing of the recorded history [s] (default 0.01 s, at least dt).
    t0 : float
        Start time [s] of the reference.
    restitution : float
        Coefficient of restitution e in [0, 1] of the cable jerk at re-tension.
    converge_tol : float
        Error threshold [m] or [rad] for CONVERGED and ``time_to_converge``.
    settle_time : float, optional
        A converged run stays within ``converge_tol`` at least over the last ``settle_time``
        seconds (default 10 % of the horizon).
    divergence_bounds : dict, optional
        Overrides of :data:`DIVERGENCE_BOUNDS`.
    chunk_size : int
        Runs per vectorised chunk of the numpy kernel (memory/cache trade-off); the compiled
        kernel uses chunks of at least :data:`COMPILED_CHUNK` runs.
    threads : int, optional
        numpy kernel: chunks simulated in parallel threads (numpy releases the GIL in its
        kernels; default 1); compiled kernel: numba threads over the runs of a chunk (default
        and at most NUMBA_NUM_THREADS, fewer for small batches), whose results do not depend
        on it. The compiled kernel synchronises its threads at the end of each compiled span
        (up to :data:`SPAN_STEPS` steps, with the checks and records in it) and at every step
        while some run is slack (the event path is Python's); its idle threads
        sleep (OMP_WAIT_POLICY=PASSIVE, :mod:`.kernel_numba`), so other processes on the cores
        cost it little; set NUMBA_NUM_THREADS=1 in processes that run one per core.
    kernel : "auto", "numpy" or "numba"
        Taut RK4 step of the load-position mode: the reference numpy kernel
        (:mod:`.kernel`) or the compiled one (:mod:`.kernel_numba`, needs numba: the
        ``fast`` extra), which agree to rounding. "auto" takes the compiled one when numba
        is installed, the mode is load-position and the batch has at least
        :data:`AUTO_MIN_WORK` trajectory-steps; the environment variable
        ``SLUNG_CTRL_KERNEL`` (numpy or numba) overrides what "auto" picks. The attitude
        modes always run the numpy path. ``result.kernel`` says which one ran.
    timing : ControllerTiming, optional
        A sampled controller (module docstring): commands computed every 1/rate_hz, applied
        delay_s late and held; ``dt`` is then refined so samples and applications fall on steps
        (``BatchResult.dt``), and the horizon rounded up to whole steps. None: continuous.

    Returns
    -------
    BatchResult

    Raises
    ------
    ConfigError
        Malformed arguments (one sentence naming the argument).
    ShapeError
        ``x0`` is not of shape (B, 8).
    FlatnessError
        The reference's nominal has tension <= 0 somewhere on the horizon.
    """
    if not isinstance(vehicle, Vehicle):
        raise ConfigError(f"`vehicle` must be a slung_ctrl.Vehicle, got {type(vehicle).__name__}.")
    plant = _planar_vehicle(vehicle)
    ctrl = plant if controller_vehicle is None else controller_vehicle
    if not isinstance(ctrl, Vehicle):
        raise ConfigError(f"`controller_vehicle` must be a slung_ctrl.Vehicle, got {type(ctrl).__name__}.")
    ctrl = _planar_vehicle(ctrl)
    gains = _cascade.check_gains(gains)
    _cascade.check_reference(reference)
    limits = _cascade.check_limits(limits)
    split = _cascade.check_split(split)
    try:
        x0a = np.array(x0, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(f"`x0` must be a numeric (B, 8) array, got {type(x0).__name__}.") from None
    if x0a.ndim != 2 or x0a.shape[1] != _model.N_X or x0a.shape[0] < 1:
        raise ShapeError(f"`x0` must have shape (B, {_model.N_X}) with B >= 1, got shape {x0a.shape}.")
    if not np.all(np.isfinite(x0a)):
        raise ConfigError("`x0` must be finite, got non-finite entries in rows "
                          f"{np.nonzero(~np.all(np.isfinite(x0a), axis=1))[0][:5].tolist()}.")
    B = x0a.shape[0]
    horizon = _positive("horizon", horizon)
    dt = _positive("dt", dt)
    try:
        t0 = float(t0)
    except (TypeError, ValueError):
        raise ConfigError(f"`t0` must be a finite number of seconds, got {t0!r}.") from None
    if not np.isfinite(t0):
        raise ConfigError(f"`t0` must be a finite number of seconds, got {t0!r}.")
    e = float(restitution) if isinstance(restitution, (int, float, np.floating)) else np.nan
    if not 0.0 <= e <= 1.0:
        raise ConfigError(f"`restitution` must lie in [0, 1], got {restitution!r}.")
    converge_tol = _positive("converge_tol", converge_tol)
    settle = 0.1 * horizon if settle_time is None else float(settle_time)
    if not (np.isfinite(settle) and 0.0 <= settle <= horizon):
        raise ConfigError(f"`settle_time` must lie in [0, horizon={horizon}] s, got {settle_time!r}.")
    bounds = dict(DIVERGENCE_BOUNDS)
    if divergence_bounds is not None:
        unknown = set(divergence_bounds) - set(bounds)
        if unknown:
            raise ConfigError(f"`divergence_bounds` keys must be in {sorted(bounds)}, got {sorted(unknown)}.")
        bounds.update({k: _positive(f"divergence_bounds[{k!r}]", v) for k, v in divergence_bounds.items()})
    if isinstance(chunk_size, bool) or not isinstance(chunk_size, (int, np.integer)) or chunk_size < 1:
        raise ConfigError(f"`chunk_size` must be an integer >= 1, got {chunk_size!r}.")
    if threads is not None and (isinstance(threads, bool) or not isinstance(threads, (int, np.integer))
                                or threads < 1):
        raise ConfigError(f"`threads` must be an integer >= 1 or None, got {threads!r}.")
    for name, size in (("vehicle", _vehicle_batch(plant, "vehicle")),
                       ("controller_vehicle", _vehicle_batch(ctrl, "controller_vehicle")),
                       ("gains", _gains_batch(gains))):
        if size is not None and size != B:
            raise ConfigError(f"`{name}` batched fields must have length B = {B} (the rows of x0), got {size}.")

    if timing is not None and not isinstance(timing, ControllerTiming):
        raise ConfigError(f"`timing` must be a slung_ctrl.params.ControllerTiming or None, got {type(timing).__name__}.")
    if timing is None:
        n_steps = max(1, int(np.ceil(horizon / dt - 1e-9)))
        h = horizon / n_steps
        sample_steps = delay_steps = 0
    else:
        h, sample_steps, delay_steps = _sampled_step(timing, dt)
        n_steps = max(1, int(np.ceil(horizon / h - 1e-9)))
        horizon = n_steps * h
    # the held input lives only in the numpy path (_HeldInput): a timing never runs compiled
    if timing is not None and kernel == "numba":
        _no_compiled("a sampled controller (`timing`) runs the numpy path only")
    nb = None if timing is not None else _select_kernel(kernel, reference.mode, B * n_steps)
    compiled = nb is not None
    if compiled:
        chunk_size = max(chunk_size, COMPILED_CHUNK)
    rdt = DEFAULT_RECORD_DT if record_dt is None else _positive("record_dt", record_dt)
    every = max(1, int(round(rdt / h)))
    rec_steps = np.arange(0, n_steps + 1, every)
    if rec_steps[-1] != n_steps:
        rec_steps = np.append(rec_steps, n_steps)
    T = rec_steps.size
    if B * T * (_model.N_X + 3) * 8 > _MAX_RECORD_BYTES:
        raise ConfigError(f"`record_dt`={rdt} s records {T} samples of {B} runs (more than "
                          f"{_MAX_RECORD_BYTES / 1e9:.0f} GB); raise `record_dt`.")

    mode = reference.mode
    ctrl_batched = _vehicle_batch(ctrl, "controller_vehicle") is not None
    gains_batched = _gains_batch(gains) is not None
    plant_batched = _vehicle_batch(plant, "vehicle") is not None
    # a set `timing` runs the numpy path (the held input lives only in _HeldInput; see above)
    fused = mode == "load_position" and timing is None
    n_stages = 2 * n_steps + 1
    shared: dict = {}            # the nominal shared by the batch and the fused stage constants
    if not ctrl_batched:
        times = t0 + 0.5 * h * np.arange(n_stages)
        ff_all = _cascade.nominal(reference, times, ctrl)      # shared by the batch
        cache: dict = {}

        def ff_list(j: int, _ff=ff_all, _c=cache) -> _cascade.Feedforward:
            r = _c.get(j)
            if r is None:
                if len(_c) > 64:
                    _c.clear()
                r = _c[j] = _ff.take(j)
            return r

        shared.update(ff_list=ff_list, ff_all=ff_all)
        if fused and not gains_batched:
            cd = {k: np.broadcast_to(v, (n_stages,)) for k, v in
                  _kernel.stage_constants(ff_all, gains, ctrl, split).items()}
            cS = np.ascontiguousarray(np.stack([cd["cS0"], cd["cS1"]], axis=1)[:, :, None])   # (stages, 2, 1)
            cA = np.ascontiguousarray(np.stack([cd["cA0"], cd["cA1"]], axis=1)[:, :, None])
            shared["consts"] = list(zip(cS, cA, cd["cv"].tolist(), cd["cvd"].tolist(), cd["cM"].tolist()))
            if compiled:
                shared["ctable"] = np.ascontiguousarray(np.stack([cd[k] for k in _CT_KEYS], axis=1)[:, :, None])
                shared["nominal_xl"] = np.ascontiguousarray(np.broadcast_to(ff_all.x_l, (n_stages, 2)), dtype=float)
                shared["nominal_state"] = np.ascontiguousarray(
                    np.nan_to_num(np.broadcast_to(ff_all.state, (n_stages, _model.N_X)), nan=0.0), dtype=float)
    S = _Setup(plant=plant, ctrl=ctrl, gains=gains, reference=reference, limits=limits, split=split,
               x0=x0a, h=h, n_steps=n_steps, n_stages=n_stages, t0=t0, restitution=e, mode=mode,
               fused=fused, compiled=compiled, nb=nb, bounds=bounds, rec_steps=rec_steps, ctrl_batched=ctrl_batched,
               gains_batched=gains_batched, plant_batched=plant_batched, timing=timing,
               sample_steps=sample_steps, delay_steps=delay_steps,
               check_every=max(1, min(every, 20)),
               block_stages=max(2, int(2e6 // max(1, min(B, chunk_size)))), **shared)

    out = {
        "x": np.empty((B, T, _model.N_X)),
        "slack_hist": np.zeros((B, T), dtype=bool),
        "error": np.empty((B, T)),
        "derr": np.empty((B, T)),
        "x_ref": np.empty((B, T, _model.N_X)) if ctrl_batched else np.empty((T, _model.N_X)),
        "x_final": np.empty((B, _model.N_X)),
        "xs_final": np.empty((B, _model.N_XS)),
        "slack_final": np.zeros(B, dtype=bool),
        "n_asin": np.zeros(B, dtype=np.int64),
        "n_act": np.zeros(B, dtype=np.int64),
        "tp_min": np.empty(B),
        "swing": np.empty(B),
        "tension_min": np.empty(B),
        "diverged_time": np.full(B, np.nan),
        "events": {"slack_events": np.zeros(B, dtype=np.int64), "retaut_events": np.zeros(B, dtype=np.int64),
                   "first_slack_time": np.full(B, np.nan), "first_retaut_time": np.full(B, np.nan),
                   "zeno": np.zeros(B, dtype=bool)},
    }
    if not ctrl_batched:     # the shared nominal at the recorded steps (what _Chunk._record wrote)
        out["x_ref"][...] = np.broadcast_to(ff_all.state, (n_stages, _model.N_X))[2 * rec_steps]
    # balanced chunks of at most chunk_size runs, a multiple of `threads` of them
    n_chunks = -(-B // chunk_size)
    if threads is None:
        if compiled:    # numba is importable: the compiled kernel was chosen
            import numba
            threads = numba.config.NUMBA_NUM_THREADS
        else:           # the numpy kernel runs one thread (numba may not be installed)
            threads = 1
    nt = 1 if compiled else threads              # (the compiled kernel threads within a chunk)
    n_chunks = min(B, -(-n_chunks // nt) * nt)
    size = -(-B // n_chunks)
    bounds_list = [(lo, min(lo + size, B)) for lo in range(0, B, size)]
    with np.errstate(all="ignore"):
        chunks = [_Chunk(S, lo, hi) for lo, hi in bounds_list]
        if compiled:
            import numba
            before = numba.get_num_threads()
            # no more threads than work items (a thread wake-up per step costs more than a
            # few runs)
            numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS,
                                             -(-max(c.n for c in chunks) // (2 * nb.BLOCK)))))
            try:
                for c in chunks:
                    c.run(out)
            finally:
                numba.set_num_threads(before)
        elif threads > 1 and len(chunks) > 1:
            with ThreadPoolExecutor(max_workers=threads) as pool:
                list(pool.map(lambda c: c.run(out), chunks))
        else:
            for c in chunks:
                c.run(out)
    return _finish(out, S, rec_steps, converge_tol, settle, horizon)


def _numba_kernel() -> Any:
    """The compiled kernel module, or None when numba is not installed."""
    try:
        from . import kernel_numba
    except ImportError:
        return None
    return kernel_numba


def _select_kernel(kernel: Any, mode: str, work: int) -> Any:
    """The compiled kernel module to use, or None for the numpy kernel."""
    if kernel not in KERNELS:
        raise ConfigError(f"`kernel` must be one of {list(KERNELS)}, got {kernel!r}.")
    if kernel == "auto":
        env = os.environ.get(KERNEL_ENV, "").strip().lower()
        if env not in ("", "numpy", "numba"):
            raise ConfigError(f"environment variable {KERNEL_ENV} must be 'numpy' or 'numba', got {env!r}.")
        if env == "numpy" or mode != "load_position":
            return None
        if env == "":
            return _numba_kernel() if work >= AUTO_MIN_WORK else None
        kernel = "numba"
    if kernel == "numpy":
        return None
    if mode != "load_position":
        _no_compiled(f"the {mode!r} mode has no compiled kernel")
    nb = _numba_kernel()
    if nb is None:
        _no_compiled("numba is not installed (pip install 'slung-ctrl[fast]')")
    return nb


def _no_compiled(why: str) -> None:
    raise ConfigError(f"`kernel`='numba' (or {KERNEL_ENV}=numba) cannot be used: {why}.")


def _finish(out: dict, S: _Setup, rec_steps: np.ndarray, tol: float, settle: float, horizon: float) -> BatchResult:
    t = S.t0 + rec_steps * S.h
    err, derr = out["error"], out["derr"]
    ev = out["events"]
    diverged = ~np.isnan(out["diverged_time"])
    # time to converge: first recorded time after which the error stays <= tol
    above = ~(err <= tol)
    T = t.size
    last_above = np.where(above.any(axis=1), T - 1 - np.argmax(above[:, ::-1], axis=1), -1)
    ttc = np.where(last_above + 1 < T, t[np.minimum(last_above + 1, T - 1)], np.nan)
    ttc = np.where(diverged, np.nan, ttc)
    converged = ~diverged & (ttc <= t[-1] - settle + 1e-12)
    # decay rate: least squares of log ||[e, edot]|| against t over the samples above the floor
    with np.errstate(all="ignore"):
        ok = np.isfinite(derr) & (derr > _DECAY_FLOOR)
        y = np.where(ok, np.log(np.where(ok, derr, 1.0)), 0.0)
        w = ok.astype(float)
        nw = w.sum(axis=1)
        tm = (w * t).sum(axis=1) / nw
        ym = (w * y).sum(axis=1) / nw
        dtm = t[None, :] - tm[:, None]
        slope = (w * dtm * (y - ym[:, None])).sum(axis=1) / (w * dtm * dtm).sum(axis=1)
    decay = np.where((nw >= 3) & ~diverged, -slope, np.nan)
    status = np.zeros(err.shape[0], dtype=np.uint8)
    status |= np.where(converged, Status.CONVERGED, 0).astype(np.uint8)
    status |= np.where(diverged, Status.DIVERGED, 0).astype(np.uint8)
    status |= np.where(out["n_asin"] > 0, Status.ASIN_SATURATED, 0).astype(np.uint8)
    status |= np.where(ev["slack_events"] > 0, Status.SLACK, 0).astype(np.uint8)
    status |= np.where(out["n_act"] > 0, Status.ACTUATOR_SATURATED, 0).astype(np.uint8)
    tension_min = np.where(ev["slack_events"] > 0, np.minimum(out["tension_min"], 0.0), out["tension_min"])
    ro = lambda a: _readonly(a)  # noqa: E731
    return BatchResult(
        t=ro(t), x=ro(out["x"]), slack_history=ro(out["slack_hist"]), error=ro(err), x_ref=ro(out["x_ref"]),
        x_final=ro(out["x_final"]), xs_final=ro(out["xs_final"]), slack_final=ro(out["slack_final"]),
        status=ro(status), asin_saturated_steps=ro(out["n_asin"]), actuator_saturated_steps=ro(out["n_act"]),
        slack_events=ro(ev["slack_events"]), retaut_events=ro(ev["retaut_events"]),
        first_slack_time=ro(ev["first_slack_time"]), first_retaut_time=ro(ev["first_retaut_time"]),
        min_tension=ro(tension_min), max_swing=ro(out["swing"]), time_to_converge=ro(ttc),
        decay_rate=ro(decay), diverged_time=ro(out["diverged_time"]), mode=S.mode, dt=S.h,
        n_steps=S.n_steps, converge_tol=tol, settle_time=settle, kernel="numba" if S.compiled else "numpy")


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.asarray(a)
    a.setflags(write=False)
    return a


def simulate(vehicle: Vehicle, gains: Gains, reference: Any, x0: np.ndarray, horizon: float,
             dt: float = DEFAULT_DT, **kw: Any) -> SimResult:
    """One closed-loop run: :func:`simulate_batch` with B = 1.

    Parameters
    ----------
    vehicle : Vehicle
        The plant (unbatched).
    gains : Gains
        The cascade's gains (unbatched).
    reference : a :mod:`slung_ctrl.references` object
        The flight mode and nominal motion.
    x0 : (8,) array
        Initial taut state.
    horizon : float
        Simulated time [s].
    dt : float
        RK4 step [s] (default ``DEFAULT_DT``).
    **kw
        The keyword options of :func:`simulate_batch` (``split`` is required).

    Returns
    -------
    SimResult
        The run.

    Raises
    ------
    ConfigError
        ``x0`` is not numeric, or as :func:`simulate_batch`.
    ShapeError
        ``x0`` is not of shape (8,).
    """
    try:
        x = np.array(x0, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(f"`x0` must be a numeric (8,) array, got {type(x0).__name__}.") from None
    if x.shape != (_model.N_X,):
        raise ShapeError(f"`x0` must have shape ({_model.N_X},), got shape {x.shape}.")
    return simulate_batch(vehicle, gains, reference, x[None], horizon, dt, **kw).run(0)


def simulate_loop(loop: _cascade.Cascade, x0: np.ndarray, horizon: float, dt: float = DEFAULT_DT,
                  **kw: Any) -> BatchResult:
    """:func:`simulate_batch` of a closed-loop spec: the plant and the controller's model are
    ``loop.vehicle``, with ``loop.gains``, ``loop.reference``, ``loop.split``, ``loop.limits``
    and ``loop.timing`` (a sampled controller); ``kw`` are the other options of
    :func:`simulate_batch` (not those).

    Parameters
    ----------
    loop : Cascade
        The closed-loop spec.
    x0 : (B, 8) array
        Initial taut states.
    horizon : float
        Simulated time [s].
    dt : float
        RK4 step [s] (default ``DEFAULT_DT``).
    **kw
        Other options of :func:`simulate_batch`; ``limits``, ``split``, ``controller_vehicle``
        and ``timing`` are refused (they come from ``loop``).

    Returns
    -------
    BatchResult
        The B runs.

    Raises
    ------
    ConfigError
        ``loop`` is not a Cascade or ``kw`` repeats one of its fields.
    """
    if not isinstance(loop, _cascade.Cascade):
        raise ConfigError(f"`loop` must be a slung_ctrl.control.Cascade, got {type(loop).__name__}.")
    clash = sorted({"limits", "split", "controller_vehicle", "timing"} & set(kw))
    if clash:
        raise ConfigError(f"`{clash[0]}` comes from the closed-loop spec `loop`; do not pass it to simulate_loop.")
    return simulate_batch(loop.vehicle, loop.gains, loop.reference, x0, horizon, dt, limits=loop.limits,
                          split=loop.split, timing=loop.timing, **kw)
