"""The three-tier cascade (paper Sec. IV): feedforward exactness, each tier's error dynamics,
saturation, the tier-3 split (errata P3-0, P3-5) and input checks."""

import numpy as np
import pytest

from slung_ctrl import ConfigError, Gains, ShapeError, Vehicle, references as R
from slung_ctrl.control import cascade as C
from slung_ctrl.models import planar as P

FF_ATOL = 1e-9          # zero error on the nominal returns the flat feedforward
IDENTITY_ATOL = 1e-10   # closed-loop identities (26), (47) evaluated through planar.rhs
LIN_STEP = 1e-6         # central-difference step of the closed-loop Jacobian
SEPARATED_RTOL = 0.10   # singular-perturbation error of the reduced outer loop (time scales 1:50:500)

GAINS = Gains(quad_attitude=(900.0, 60.0), load_attitude=(5.5, 1.25), load_position=(0.36, 0.33))


def _random_states(rng, n, vehicle):
    x = np.zeros((n, 8))
    x[:, 0:2] = rng.normal(0.0, 0.5, (n, 2))
    x[:, 2] = rng.uniform(-0.6, 0.6, n)
    x[:, 3] = x[:, 2] + rng.uniform(-0.5, 0.5, n)
    x[:, 4:8] = rng.normal(0.0, 0.8, (n, 4))
    return x


def test_zero_error_returns_flat_feedforward(vehicle):
    ref = R.sinusoid(amplitude=(0.5, 0.2), frequency_hz=0.45, center=(0.3, 1.0), phase=(0.0, 0.4))
    t = np.linspace(0.0, 4.0, 41)
    fl = ref.feedforward(t, vehicle)
    ff = C.nominal(ref, t, vehicle)
    for split in C.SPLITS:
        u, d = C.control(fl.state, ff, GAINS, vehicle, split=split)
        np.testing.assert_allclose(u, fl.input, rtol=0, atol=FF_ATOL)
        np.testing.assert_allclose(d.phi_q_c, fl.phi_Q[:, 0], rtol=0, atol=FF_ATOL)
        np.testing.assert_allclose(d.phi_l_d, fl.phi_L[:, 0], rtol=0, atol=FF_ATOL)
        assert not d.asin_saturated.any()


def test_tier1_error_dynamics_are_eq26(rng, vehicle):
    """(25) in (20): eddot_Q = -k_p^Q e_Q - k_d^Q edot_Q exactly."""
    x = _random_states(rng, 50, vehicle)
    phi_d = rng.normal(size=(50, 3))
    M, e, edot = C.quad_attitude_tier(x[:, 3], x[:, 7], phi_d[:, 0], phi_d[:, 1], phi_d[:, 2],
                                      (900.0, 60.0), vehicle.planar_inertia)
    u = np.stack([np.full(50, 6.0), M], axis=-1)
    eddot = P.rhs(x, u, vehicle)[:, P.DPHI_Q] - phi_d[:, 2]
    np.testing.assert_allclose(eddot, -900.0 * e - 60.0 * edot, rtol=0, atol=IDENTITY_ATOL * 1e3)


def test_tier2_gives_eq47_with_the_corrected_model(rng, vehicle):
    """(29) with phi_Q = phi_Q^c in the corrected (19): eddot_L = (f/(m_Q l))(-k_p e - k_d edot)."""
    n = 200
    x = _random_states(rng, n, vehicle)
    x[:, 2] = rng.uniform(-1.0, 1.0, n)
    f = rng.uniform(2.0, 9.0, n)
    phi_ld = x[:, 2] + rng.uniform(-0.05, 0.05, n)
    dphi_ld, ddphi_ld = x[:, 6] + rng.uniform(-0.05, 0.05, n), rng.uniform(-1.0, 1.0, n)
    kp, kd = 5.5, 1.25
    phi_qc, v, sat, e, edot = C.load_attitude_tier(x[:, 2], x[:, 6], phi_ld, dphi_ld, ddphi_ld, f, (kp, kd),
                                                   vehicle.quad_mass, vehicle.cable_length)
    ok = ~sat
    assert ok.sum() > n // 2
    x[:, 3] = phi_qc
    eddot = P.rhs(x, np.stack([f, np.zeros(n)], -1), vehicle)[:, P.DPHI_L] - ddphi_ld
    kappa = f / (vehicle.quad_mass * vehicle.cable_length)
    np.testing.assert_allclose(eddot[ok], (kappa * (-kp * e - kd * edot))[ok], rtol=0, atol=IDENTITY_ATOL)


def test_tier2_saturates_instead_of_nan(vehicle):
    """|v| > 1 violates (30): v is clipped, flagged, and phi_Q^c = phi_L +- pi/2; f = 0 is safe too."""
    phi_qc, v, sat, _, _ = C.load_attitude_tier(np.array([0.2, 0.2, 0.2]), np.zeros(3), np.array([-1.0, 1.4, 0.2]),
                                                np.zeros(3), np.array([0.0, 0.0, 3.0]), np.array([5.0, 5.0, 0.0]),
                                                (5.5, 1.25), vehicle.quad_mass, vehicle.cable_length)
    assert np.all(np.isfinite(phi_qc)) and sat.tolist() == [True, True, True]
    np.testing.assert_allclose(phi_qc, 0.2 + np.array([-1.0, 1.0, 1.0]) * np.pi / 2, atol=1e-15)
    assert v[0] < -1.0 and v[1] > 1.0


def test_printed_second_line_of_eq38_is_wrong(vehicle):
    """Erratum P3-0: only m_Q xddot_Q^d + m_Q g e3 (first line) makes A + B the flat thrust vector."""
    ref = R.sinusoid(amplitude=(0.5, 0.0), frequency_hz=0.45)
    t = np.linspace(0.0, 2.0, 21)
    fl = ref.feedforward(t, vehicle)
    ge3 = np.array([0.0, vehicle.gravity])
    mq, ml, l = vehicle.quad_mass, vehicle.load_mass, vehicle.cable_length
    A = ml * (fl.x_L[:, 2] + ge3)                                       # (37) at zero error
    B_first = mq * (fl.x_Q[:, 2] + ge3)
    B_printed = ml * fl.x_L[:, 2] - mq * l * fl.p[:, 2] + mq * ge3      # (38) second line as printed
    np.testing.assert_allclose(A + B_first, fl.force[:, 0], rtol=0, atol=1e-12)
    gap = np.max(np.abs(A + B_printed - fl.force[:, 0]))
    np.testing.assert_allclose(gap, (mq - ml) * np.max(np.abs(fl.x_L[:, 2, 0])), rtol=1e-9)
    assert gap > 1.0   # newtons on this trajectory


def _closed_loop_eigs(vehicle, gains, split):
    ff = C.nominal(R.hover(), [0.0], vehicle).take(0)

    def f(x):
        u, _ = C.control(x, ff, gains, vehicle, split=split)
        return P.rhs(x, u, vehicle)

    J = np.empty((8, 8))
    for i in range(8):
        d = np.zeros(8)
        d[i] = LIN_STEP
        J[:, i] = (f(d) - f(-d)) / (2 * LIN_STEP)
    return np.linalg.eigvals(J), J


def test_tier3_split_sets_the_outer_loop_masses(vehicle):
    """Printed split: horizontal m_L e'' = -k_p e - k_d e', vertical m e''; mass-weighted: m for both."""
    kappa = vehicle.hover_thrust / (vehicle.quad_mass * vehicle.cable_length)
    wm, wi = 100.0, 1000.0                       # strongly separated middle and inner loops
    gains = Gains(quad_attitude=(wi ** 2, 2 * wi), load_attitude=(wm ** 2 / kappa, 2 * wm / kappa),
                  load_position=(0.36, 0.33))
    m, ml = vehicle.total_mass, vehicle.load_mass
    s_m = np.roots([m, 0.33, 0.36])
    s_ml = np.roots([ml, 0.33, 0.36])

    def near(eigs, s, rtol):
        return all(np.min(np.abs(eigs - si)) <= rtol * abs(si) for si in s)

    ev_paper, J = _closed_loop_eigs(vehicle, gains, "paper")
    # the vertical channel is exactly m e'' = -k_p e - k_d e' (both splits give the same f)
    Jz = J[np.ix_([P.ZL, P.VZL], [P.ZL, P.VZL])]
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(Jz)), np.sort_complex(s_m), rtol=1e-6)
    slow = ev_paper[np.abs(ev_paper) < 10.0]
    assert slow.size == 4
    assert near(slow, s_m, 1e-6) and near(slow, s_ml, SEPARATED_RTOL)
    ev_mw, _ = _closed_loop_eigs(vehicle, gains, "mass_weighted")
    slow_mw = ev_mw[np.abs(ev_mw) < 10.0]
    horizontal_mw = slow_mw[np.argsort([np.min(np.abs(s_m - e)) for e in slow_mw])][2:]
    assert near(horizontal_mw, s_m, 0.03) and not near(horizontal_mw, s_ml, 0.5)


def test_splits_share_thrust_but_not_the_load_angle(rng, vehicle):
    x = _random_states(rng, 20, vehicle)
    ff = C.nominal(R.sinusoid((0.3, 0.1), 0.3), np.linspace(0, 1, 20), vehicle)
    u_p, d_p = C.control(x, ff, GAINS, vehicle, split="paper")
    u_m, d_m = C.control(x, ff, GAINS, vehicle, split="mass_weighted")
    np.testing.assert_allclose(d_p.A + d_p.B, d_m.A + d_m.B, rtol=0, atol=1e-12)
    np.testing.assert_allclose(d_p.thrust_cmd, d_m.thrust_cmd, rtol=0, atol=1e-12)
    assert np.max(np.abs(d_p.phi_l_d - d_m.phi_l_d)) > 0.01


def test_actuator_limits_clip_and_flag(rng, vehicle):
    x = _random_states(rng, 30, vehicle)
    ff = C.nominal(R.hover(), np.zeros(30), vehicle)
    lim = C.ActuatorLimits(thrust_max=5.0, moment_max=0.05)
    u, d = C.control(x, ff, GAINS, vehicle, limits=lim, split="paper")
    assert np.all((u[:, 0] >= 0.0) & (u[:, 0] <= 5.0)) and np.all(np.abs(u[:, 1]) <= 0.05)
    np.testing.assert_array_equal(d.thrust_saturated, (d.thrust_cmd < 0.0) | (d.thrust_cmd > 5.0))
    np.testing.assert_array_equal(d.moment_saturated, np.abs(d.moment_cmd) > 0.05)
    assert d.thrust_saturated.any() and d.moment_saturated.any()


def test_load_attitude_mode_feedforward(vehicle):
    """At zero error the load-attitude mode returns the nominal phi_Q = phi_L^d + asin(phiddot m_Q l / f)."""
    ref = R.load_attitude(angle=0.1, amplitude=0.3, frequency_hz=0.4)
    t = np.linspace(0.0, 2.0, 9)
    ff = C.nominal(ref, t, vehicle)
    x = np.nan_to_num(ff.state)
    u, d = C.control(x, ff, GAINS, vehicle, split="paper")
    ang = ref.angle(t)
    want = ang[:, 0] + np.arcsin(ang[:, 2] * vehicle.quad_mass * vehicle.cable_length / vehicle.hover_thrust)
    np.testing.assert_allclose(d.phi_q_c, want, atol=1e-12)
    np.testing.assert_allclose(u[:, 1], ff.moment, atol=1e-12)
    np.testing.assert_allclose(u[:, 0], vehicle.hover_thrust, rtol=1e-15)
    # and the load's acceleration is the reference's
    np.testing.assert_allclose(P.rhs(x, u, vehicle)[:, P.DPHI_L], ang[:, 2], atol=1e-12)


def test_batched_vehicle_equals_loop(rng):
    vb = Vehicle(quad_mass=np.array([0.5, 0.6, 0.45]), load_mass=np.array([0.09, 0.1, 0.05]),
                 cable_length=np.array([1.0, 0.8, 1.2]), quad_inertia=np.array([0.0023, 0.003, 0.002]))
    x = _random_states(rng, 3, vb)
    ref = R.sinusoid((0.3, 0.1), 0.3)
    ff = C.nominal(ref, np.array([0.4, 0.4, 0.4]), vb, elementwise=True)
    u, _ = C.control(x, ff, GAINS, vb, split="paper")
    for i in range(3):
        vi = Vehicle(quad_mass=vb.quad_mass[i], load_mass=vb.load_mass[i], cable_length=vb.cable_length[i],
                     quad_inertia=vb.quad_inertia[i])
        ui, _ = C.control(x[i], C.nominal(ref, [0.4], vi).take(0), GAINS, vi, split="paper")
        np.testing.assert_allclose(u[i], ui, rtol=1e-13, atol=1e-13)


def test_bad_input_is_a_config_error(vehicle):
    with pytest.raises(ConfigError, match="load_position.kp"):
        Gains(quad_attitude=(1.0, 1.0), load_attitude=(1.0, 1.0), load_position=(np.nan, 1.0))
    none = dict(thrust_max=None, thrust_min=None, moment_max=None, timing=None, plant=None)
    with pytest.raises(ConfigError, match="`gains`"):
        C.Cascade(gains=(1, 2), vehicle=vehicle, reference=R.hover(), split="paper", **none)
    with pytest.raises(ConfigError, match="`reference`"):
        C.Cascade(gains=GAINS, vehicle=vehicle, reference=object(), split="paper", **none)
    with pytest.raises(ConfigError, match="`split`"):
        C.Cascade(gains=GAINS, vehicle=vehicle, reference=R.hover(), split="even", **none)
    with pytest.raises(TypeError, match="split"):      # no default: the record names its model variant
        C.Cascade(gains=GAINS, vehicle=vehicle, reference=R.hover(), **none)
    with pytest.raises(ConfigError, match="`thrust_min`"):
        C.Cascade(gains=GAINS, vehicle=vehicle, reference=R.hover(), split="paper", thrust_max=5.0,
                  thrust_min=6.0, moment_max=None, timing=None, plant=None)
    with pytest.raises(ConfigError, match="`moment_max`"):
        C.Cascade(gains=GAINS, vehicle=vehicle, reference=R.hover(), split="paper", thrust_max=None,
                  thrust_min=None, moment_max=-1.0, timing=None, plant=None)
    with pytest.raises(ConfigError, match="thrust_max"):
        C.ActuatorLimits(thrust_max=0.0)
    with pytest.raises(ShapeError, match="`x`"):
        C.control(np.zeros(7), C.nominal(R.hover(), [0.0], vehicle).take(0), GAINS, vehicle, split="paper")
    with pytest.raises(ConfigError, match="`reference`"):
        C.nominal(R.load_attitude(amplitude=1.0, frequency_hz=3.0), [0.0, 0.1], vehicle)


@pytest.mark.parametrize("split", C.SPLITS)
def test_cascade_update_contract(rng, vehicle, split):
    ref = R.sinusoid((0.3, 0.1), 0.3)
    ctl = C.Cascade(gains=GAINS, vehicle=vehicle, reference=ref, split=split, thrust_max=6.5, thrust_min=None,
                    moment_max=0.05, timing=None, plant=None)
    fl = ref.feedforward([0.7], vehicle)
    u, d = ctl.update(0.7, fl.state[0])
    np.testing.assert_allclose(u, fl.input[0], atol=FF_ATOL)
    assert ctl.mode == "load_position" and d.asin_arg.shape == ()
    # off the nominal: exactly control() with the record's split and limits
    x = _random_states(rng, 40, vehicle)
    ff = C.nominal(ref, [0.7], vehicle).take(0)
    u, d = ctl.update(0.7, x)
    want, _ = C.control(x, ff, GAINS, vehicle, limits=C.ActuatorLimits(thrust_max=6.5, moment_max=0.05), split=split)
    np.testing.assert_array_equal(u, want)
    assert d.moment_saturated.any()
    np.testing.assert_array_equal(d.thrust_saturated, (d.thrust_cmd < 0.0) | (d.thrust_cmd > 6.5))
    assert ctl.limits == C.ActuatorLimits(thrust_max=6.5, moment_max=0.05)
    assert C.Cascade(gains=GAINS, vehicle=vehicle, reference=ref, split=split, thrust_max=None, thrust_min=0.5,
                     moment_max=None, timing=None, plant=None).limits is None
    assert ctl.with_gains(GAINS) == ctl
