"""The region certificate of the sampled, delayed cascade (#12 item 3, :mod:`slung_ctrl.verify.sampled_roa`)."""

from pathlib import Path

import numpy as np
import pytest

from slung_ctrl import config
from slung_ctrl.control import cascade
from slung_ctrl.models import planar
from slung_ctrl.params import ControllerTiming
from slung_ctrl.verify import checks, roa, sampled_roa
from slung_ctrl.verify.closed_loop import hover_closed_loop_array
from slung_ctrl.verify.linear import hover_state_matrix

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
IDENTITY_TOL = 1e-10      # two evaluations of the same closed loop
RATE_TOL = 1e-5           # the exact discretisation's rate at 1 MHz against the continuous one [1/s]
V_REL_TOL = 1e-6          # the simulator's integration allowance on the envelope (as montecarlo)
SEARCH = {"n_grid": 3, "rounds": 1, "golden_steps": 1}   # a small search: 4 SDPs


@pytest.fixture(scope="module")
def example():
    cfg = config.load(EXAMPLES / "hummingbird-certified.yaml")
    return cfg, checks.build_closed_loop(cfg)


def _certify(cfg, loop, timing):
    req = cfg.requirements
    return sampled_roa.certify_sampled(loop.vehicle, loop.gains, req.region, req.decay_rate, timing,
                                       thrust_max=loop.thrust_max, thrust_min=loop.thrust_min,
                                       moment_max=loop.moment_max, split=loop.split, **SEARCH)


@pytest.fixture(scope="module")
def cert500(example):
    cfg, loop = example
    return _certify(cfg, loop, ControllerTiming(rate_hz=500.0, delay_s=0.003))


def test_held_closed_loop_is_the_simulators(example):
    """G(e, e_d) is the plant at e under the cascade's command at e_d (models.planar.rhs under
    control.cascade), and G(e, e) is the continuous closed loop."""
    cfg, loop = example
    rng = np.random.default_rng(0)
    E, Ed = 0.05 * rng.standard_normal((50, 8)), 0.05 * rng.standard_normal((50, 8))
    G = sampled_roa.sampled_closed_loop_array(E, Ed, loop.vehicle, loop.gains, loop.split)
    flag = loop.reference.feedforward(np.zeros(50), loop.vehicle)
    x_ref = flag.state[0]
    u, _ = cascade.control(x_ref[None, :] + Ed, cascade.Feedforward.from_flag(flag), loop.gains, loop.vehicle,
                           split=loop.split)
    xdot = planar.rhs(x_ref[None, :] + E, u, loop.vehicle)
    assert np.max(np.abs(G - xdot)) < IDENTITY_TOL
    assert np.max(np.abs(sampled_roa.sampled_closed_loop_array(E, E, loop.vehicle, loop.gains, loop.split)
                         - hover_closed_loop_array(E, loop.vehicle, loop.gains, loop.split))) < IDENTITY_TOL


def test_exact_discretisation_tends_to_the_continuous_rate(example):
    _, loop = example
    cont = -np.max(np.linalg.eigvals(hover_state_matrix(loop.vehicle, loop.gains, loop.split)).real)
    fast = sampled_roa.linear_sampled_radius(loop.vehicle, loop.gains, ControllerTiming(rate_hz=1e6), loop.split)
    assert abs(fast["rate"] - cont) < RATE_TOL
    slow = sampled_roa.linear_sampled_radius(loop.vehicle, loop.gains, ControllerTiming(rate_hz=100, delay_s=0.01),
                                             loop.split)
    assert slow["spectral_radius"] > 1.0     # the sampled linearisation is unstable at 100 Hz, 10 ms


def test_500hz_3ms_certifies_a_small_region_and_simulation_decays(example, cert500):
    """(a) Certified, re-checked, with the delay bound it used; states from the certified box,
    simulated with the sampled simulator, stay under the certified envelope and decay."""
    cfg, loop = example
    c = cert500
    assert c.certified and c.recheck["ok"], c.detail
    assert c.timing["h_min_s"] == pytest.approx(0.003) and c.timing["h_max_s"] == pytest.approx(0.005)
    assert c.method == "sampled_lkf" and "500 Hz" in c.detail
    assert 0.0 < c.region_factor < 1.0          # a small region: the example's 6 mm box is not all of it
    assert c.recheck["lmi_margin"] > sampled_roa.RECHECK_LMI_MARGIN
    assert np.all(np.linalg.eigvalsh(c.P - c.lyapunov_P) >= -1e-9 * np.linalg.norm(c.P))   # P0 >= P
    # the corners of the certified box t x region (angle rates zero), and two points on the set's boundary
    from slung_ctrl.verify.roa import region_vertices
    from slung_ctrl.verify.montecarlo import sample_ellipsoid

    E0 = np.concatenate([c.region_factor * region_vertices(cfg.requirements.region)[::4],
                         sample_ellipsoid(c.P, 4, np.random.default_rng(1), boundary=True)])
    assert np.all(np.einsum("ki,ij,kj->k", E0, c.P, E0) <= 1.0)
    from slung_ctrl.sim import simulate_loop

    timed = checks.build_closed_loop(config.loads(
        (EXAMPLES / "hummingbird-certified.yaml").read_text().replace(
            "controller: {split: mass_weighted}", "controller: {split: mass_weighted, rate_hz: 500, delay_s: 0.003}"),
        "g.yaml"))
    assert timed.timing == ControllerTiming(rate_hz=500.0, delay_s=0.003)
    x_ref = timed.reference.feedforward(np.array([0.0]), timed.vehicle).state[0]
    res = simulate_loop(timed, x_ref[None, :] + E0, 10.0, 1e-3, record_dt=0.01)
    D = res.x - (res.x_ref if res.x_ref.ndim == 3 else res.x_ref[None])
    V = np.einsum("bti,ij,btj->bt", D, c.lyapunov_P, D)
    V0 = np.einsum("bi,ij,bj->b", E0, c.P, E0)
    env = V0[:, None] * np.exp(-2.0 * c.rate * (res.t - res.t[0] - c.lag))[None, :]
    assert not np.any(res.diverged)
    assert np.all(V <= env * (1.0 + V_REL_TOL) + 1e-15)
    assert np.all(V[:, -1] < 1e-3 * V0)


def test_100hz_10ms_is_not_certified(example):
    """(b) Where the attitude tier fails its phase margin and the simulator oscillates: no
    certificate, and the LMI alone has no solution on a small box either."""
    cfg, loop = example
    timing = ControllerTiming(rate_hz=100.0, delay_s=0.010)
    c = _certify(cfg, loop, timing)
    assert c.status == "not_certified" and not c.certified
    assert c.timing["linearisation"]["spectral_radius"] > 1.0
    # bypass the necessary condition: the SDP of the functional on a small box
    from slung_ctrl.verify.roa import box_shape, region_vertices

    verts = region_vertices(cfg.requirements.region)
    b = 1e-2 * box_shape(loop.vehicle, loop.gains, verts, loop.split)
    ldi = sampled_roa.sampled_jacobian(b, loop.vehicle, loop.gains, loop.split)
    bb = np.concatenate([b, b])
    ldi_z = [((Ac * bb[None, :]) / b[:, None], (R * bb[None, :]) / b[:, None]) for Ac, R in ldi]
    sdp = sampled_roa._SampledSdp(timing.delay_s, timing.delay_s + timing.period, timing.period)
    mats, taus, _, status = sdp.solve(ldi_z, cfg.requirements.decay_rate, verts / b)
    ok = mats is not None and sampled_roa.recheck_sampled(mats, taus, ldi_z, cfg.requirements.decay_rate,
                                                          timing.delay_s, timing.delay_s + timing.period,
                                                          timing.period, verts / b)["ok"]
    assert not ok, status


def test_the_continuous_certificate_is_never_reported_as_the_sampled_one(example):
    """(c) Under a sampled controller the gate's region record is the sampled certificate's (its
    method and delay bound); where that certificate does not apply (a moving reference) the
    continuous certificate's rows are inconclusive, never a pass."""
    cfg, loop = example
    text = (EXAMPLES / "hummingbird-certified.yaml").read_text()
    timed = config.loads(text.replace("controller: {split: mass_weighted}",
                                      "controller: {split: mass_weighted, rate_hz: 100, delay_s: 0.01}"), "g.yaml")
    tl = checks.build_closed_loop(timed)
    cert, rows, region = checks._roa_checks(timed, tl, None, quick=True)
    assert region["timing"]["h_max_s"] == pytest.approx(0.02) and "sampled loop" in region["sampled_controller"]
    assert cert.status == "not_certified"           # the continuous certificate of these gains holds, but not here
    assert all(r.status != "pass" for r in rows if r.id.startswith("roa."))
    cont = checks.certify(loop, cfg.requirements.region, cfg.requirements.decay_rate, **checks.roa_settings(True))
    assert cont.certified                            # (the continuous loop's certificate exists)
    # a moving reference under a sampled controller: the sampled certificate does not apply
    from slung_ctrl.flatness import planar as flat

    moving = config.loads(text.replace("controller: {split: mass_weighted}",
                                       "controller: {split: mass_weighted, rate_hz: 1000, delay_s: 0}")
                          .replace("reference: {kind: hover}",
                                   "reference: {kind: sinusoid, amplitude: [0.002, 0.0], frequency_hz: 0.05}"),
                          "g.yaml")
    ml = checks.build_closed_loop(moving)
    t = np.linspace(0.0, moving.simulation.horizon, int(round(moving.simulation.horizon / checks.REFERENCE_DT)) + 1)
    fl = flat.flag(ml.reference.flat(t), moving.vehicle, t=t)
    _, rows, region = checks._roa_checks(moving, ml, fl, quick=True)
    assert "continuous-time loop only" in region["sampled_controller"] and "timing" not in region
    assert rows and all(r.status == "inconclusive" for r in rows if r.id.startswith("roa."))


def test_recheck_rejects_a_tampered_functional(example, cert500):
    """The numpy re-check can fail: the SDP's solution on the certified box passes it, and the
    same matrices fail it when the decay rate is raised beyond what the sampled linearisation
    allows, or when the Jensen weight R1 (which pays for the held input's lag) is dropped."""
    cfg, loop = example
    c = cert500
    hm, T = 0.003, 1.0 / 500.0
    hM = hm + T
    b = np.asarray(c.box_halfwidths, float)
    bb = np.concatenate([b, b])
    ldi_z = [((Ac * bb[None, :]) / b[:, None], (R * bb[None, :]) / b[:, None])
             for Ac, R in sampled_roa.sampled_jacobian(b, loop.vehicle, loop.gains, loop.split)]
    vz = roa.region_vertices(cfg.requirements.region) / b
    mats, taus, _, status = sampled_roa._SampledSdp(hm, hM, T).solve(ldi_z, c.rate, vz)
    assert mats is not None, status
    ok = sampled_roa.recheck_sampled(mats, taus, ldi_z, c.rate, hm, hM, T, vz)
    assert ok["ok"], ok
    fast = c.timing["linearisation"]["rate"] * 10.0
    assert not sampled_roa.recheck_sampled(mats, taus, ldi_z, fast, hm, hM, T, vz)["ok"]
    no_r1 = {**mats, "R1": np.zeros((8, 8))}
    assert not sampled_roa.recheck_sampled(no_r1, taus, ldi_z, c.rate, hm, hM, T, vz)["ok"]
