"""The 3D geometric cascade (slung_ctrl.control.spatial) and the closed-loop 3D flight of a
hybrid plan (slung_ctrl.hybrid.tracking_3d).

Oracles: the 3D flatness (zero error returns the flat input), the planar cascade of the paper
(in the vertical plane of models.spatial.from_planar the 3D law must equal it), closed forms
(the chordal errors restrict to sin e, the yaw loop s^2 + k_d^Q s + k_p^Q), the planar
linearisation at hover (the 3D spectrum is the planar one, its horizontal part once more and the
yaw pair), and the 3D model and 3D hybrid integrator (convergence, the window passage).
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from slung_ctrl import HUMMINGBIRD, ConfigError, Gains, ShapeError, Vehicle, config
from slung_ctrl.control import cascade as C
from slung_ctrl.control import spatial as CS
from slung_ctrl.control.cascade import ActuatorLimits
from slung_ctrl.flatness import planar as fp
from slung_ctrl.flatness import spatial as fs
from slung_ctrl.models import planar as P
from slung_ctrl.models import spatial as S

ROOT = Path(__file__).resolve().parents[2]
EXACT = 1e-9            # [N, N m] identities: nominal input, planar restriction
LIN_TOL = 1e-5          # eigenvalues of central-difference Jacobians (h = 1e-6), relative to max(1, |lambda|)
SHRINK = 0.1            # perturbed hover: the state error shrinks by 10x ...
SHRINK_BY = 8.0         # ... within this time [s]
OFFSET = 0.02           # [m] initial load offset of the closed-loop window passage
SLACK_TIMING = 5e-3     # [s] simulated vs planned switch times (closed loop)
TRACK = 0.1             # [m] closed-loop load deviation from the plan, throughout
GAINS = Gains(quad_attitude=(900.0, 60.0), load_attitude=(5.5, 1.25), load_position=(0.36, 0.33))
ANISO = Vehicle(quad_mass=0.5, load_mass=0.09, cable_length=1.0, quad_inertia=np.diag([0.0023, 0.0031, 0.0052]))


def _sin_jet(t, amp, w, ph, n=7):
    """amp sin(w t + ph) and its derivatives 0..n-1, shape t.shape + (n,)."""
    k = np.arange(n)
    return amp * w ** k * np.sin(w * t[..., None] + ph + k * np.pi / 2)


def _flat3(rng, t, planar=False):
    """A smooth 3D load path (..., 7, 3) (in the (y, z) plane if ``planar``) and a yaw jet (..., 3)."""
    amp, w, ph = rng.uniform(0.1, 0.4, 3), rng.uniform(0.6, 1.6, 3), rng.uniform(0, 2 * np.pi, 3)
    flat = np.stack([_sin_jet(t, amp[i], w[i], ph[i]) for i in range(3)], axis=-1)
    flat[..., 0, 2] += 1.0
    yaw = _sin_jet(t, 0.6, 0.7, rng.uniform(0, 6), 3)
    if planar:
        flat[..., 0] = 0.0
        yaw = np.zeros_like(yaw)
    return flat, yaw


def _hover_ff3(vehicle):
    flat = np.zeros((7, 3))
    flat[0, 2] = 1.0
    return CS.Feedforward3D.from_flag(fs.flag(flat, np.zeros(3), vehicle))


# ------------------------------------------------------------------------------ local chart at hover

def _chart(xi):
    """Taut state (24,) from minimal coordinates near hover: x_L, v_L, (p_x, p_y), (omega_x, omega_y),
    eta (R = exp(hat(asin|eta| eta/|eta|)), so the skew part of R is hat(eta)), Omega (16,)."""
    x = np.zeros(S.N_X)
    x[S.IX_L], x[S.IV_L] = xi[0:3], xi[3:6]
    a, b = xi[6:8]
    p = np.array([a, b, -np.sqrt(1.0 - a * a - b * b)])
    w = np.array([xi[8], xi[9], -(xi[8] * a + xi[9] * b) / p[2]])        # omega . p = 0
    eta = xi[10:13]
    s = np.linalg.norm(eta)
    R = np.eye(3)
    if s > 0.0:
        K = S.hat(eta / s)
        R = R + s * K + (1.0 - np.sqrt(1.0 - s * s)) * K @ K
    x[S.IP], x[S.IOMEGA_L], x[S.IR], x[S.IOMEGA_Q] = p, w, R.reshape(9), xi[13:16]
    return x


def _coords(x):
    """Inverse of _chart; linear in x, so d/dt _coords(x) = _coords(xdot) (without the z offset)."""
    R = x[..., S.IR].reshape(x.shape[:-1] + (3, 3))
    skew = 0.5 * np.stack([R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]], -1)
    return np.concatenate([x[..., 0:6], x[..., 6:8], x[..., 9:11], skew, x[..., 21:24]], axis=-1)


def _jacobian(F, x0, h=1e-6):
    return np.stack([(F(x0 + h * e) - F(x0 - h * e)) / (2 * h) for e in np.eye(x0.size)], axis=-1)


def _match(expected, actual, tol):
    """Greedy nearest matching of two eigenvalue multisets; the largest relative mismatch."""
    left, worst = list(actual), 0.0
    for lam in expected:
        j = int(np.argmin([abs(lam - a) for a in left]))
        worst = max(worst, abs(lam - left.pop(j)) / max(1.0, abs(lam)))
    assert not left
    return worst


# ------------------------------------------------------------------------------ tiers

@pytest.mark.parametrize("split", C.SPLITS)
@pytest.mark.parametrize("errors", CS.ERRORS)
@pytest.mark.parametrize("vehicle", [HUMMINGBIRD, ANISO], ids=["isotropic", "anisotropic"])
def test_nominal_returns_flat_input(rng, split, errors, vehicle):
    """Zero error on an out-of-plane flat trajectory with a turning yaw: u = the flat input."""
    t = np.linspace(0.0, 4.0, 9)
    flat, yaw = _flat3(rng, t)
    fl = fs.flag(flat, yaw, vehicle)
    u, d = CS.control3d(fl.state, CS.Feedforward3D.from_flag(fl), GAINS, vehicle, split=split, errors=errors)
    scale = np.maximum(1.0, np.abs(fl.input))
    assert np.max(np.abs(u - fl.input) / scale) < EXACT
    np.testing.assert_allclose(d.R_c, fl.R, atol=EXACT)
    np.testing.assert_allclose(d.p_d, fl.p[..., 0, :], atol=EXACT)
    assert np.max(np.abs(d.e_R)) < EXACT and np.max(np.abs(d.e_p)) < EXACT and not np.any(d.w_saturated)


@pytest.mark.parametrize("split", C.SPLITS)
@pytest.mark.parametrize("vehicle", [HUMMINGBIRD, ANISO], ids=["isotropic", "anisotropic"])
def test_in_plane_equals_planar_cascade(rng, split, vehicle):
    """In the (y, z) plane (roll about x, yaw 0) the 3D law is the planar cascade (25), (29),
    (35)-(38): f and M_1 equal the planar [f, M], M_2 = M_3 = 0, for perturbed states."""
    t = np.linspace(0.0, 4.0, 32)
    flat, yaw = _flat3(rng, t, planar=True)
    fl3 = fs.flag(flat, yaw, vehicle)
    fl2 = fp.flag(flat[..., 1:], vehicle)
    np.testing.assert_allclose(S.from_planar(fl2.state), fl3.state, atol=1e-12)
    xp = fl2.state + rng.normal(scale=[0.1, 0.1, 0.15, 0.15, 0.2, 0.2, 0.3, 0.3], size=fl2.state.shape)
    for limits in (None, ActuatorLimits(thrust_max=5.5, moment_max=0.05)):
        up, dp = C.control(xp, C.Feedforward.from_flag(fl2), GAINS, vehicle, split=split, limits=limits)
        u3, d3 = CS.control3d(S.from_planar(xp), CS.Feedforward3D.from_flag(fl3), GAINS, vehicle, split=split,
                              limits=limits)
        assert np.max(np.abs(u3[..., :2] - up)) < EXACT
        assert np.max(np.abs(u3[..., 2:])) < EXACT
        np.testing.assert_allclose(d3.e_R[..., 0], dp.e_q, atol=EXACT)
        np.testing.assert_allclose(d3.e_p[..., 0], dp.e_l, atol=EXACT)
        np.testing.assert_allclose(d3.w_norm, np.abs(dp.asin_arg), atol=EXACT)
        np.testing.assert_array_equal(d3.w_saturated, dp.asin_saturated)
    assert np.any(dp.thrust_saturated) and np.any(dp.moment_saturated)   # the limits were exercised


def test_chordal_errors_restrict_to_sine_form(rng, vehicle):
    """errors="chordal" (Lee's vee(R_c^T R - R^T R_c)/2 and p_d x p) gives, in the plane,
    M = J(-k_p^Q sin e_Q - k_d^Q edot_Q + phiddot_Q^d) with phi_Q^c = phi_L + asin(-k_p^L sin e_L - ...):
    (25) and (29) only to O(e^3), which is why "geodesic" is the default."""
    t = np.linspace(0.0, 4.0, 16)
    flat, yaw = _flat3(rng, t, planar=True)
    fl2 = fp.flag(flat[..., 1:], vehicle)
    ff2 = C.Feedforward.from_flag(fl2)
    xp = fl2.state + rng.normal(scale=[0.05, 0.05, 0.05, 0.1, 0.05, 0.05, 0.05, 0.3], size=fl2.state.shape)
    _, dp = C.control(xp, ff2, GAINS, vehicle, split="paper")
    f = dp.thrust_cmd
    (kpq, kdq), (kpl, kdl) = GAINS.quad_attitude, GAINS.load_attitude
    v = -kpl * np.sin(dp.e_l) - kdl * dp.edot_l + ff2.phi_l[..., 2] * vehicle.quad_mass * vehicle.cable_length / f
    phi_c = xp[..., P.PHI_L] + np.arcsin(v)
    M = vehicle.planar_inertia * (-kpq * np.sin(xp[..., P.PHI_Q] - phi_c) - kdq * dp.edot_q + ff2.phi_q[..., 2])
    u3, _ = CS.control3d(S.from_planar(xp), CS.Feedforward3D.from_flag(fs.flag(flat, yaw, vehicle)), GAINS, vehicle,
                         errors="chordal", split="paper")
    assert np.all(np.abs(v) < 1.0)
    assert np.max(np.abs(u3[..., 0] - f)) < EXACT and np.max(np.abs(u3[..., 1] - M)) < EXACT
    u_geo, _ = CS.control3d(S.from_planar(xp), CS.Feedforward3D.from_flag(fs.flag(flat, yaw, vehicle)), GAINS,
                            vehicle, split="paper")
    assert np.max(np.abs(u_geo[..., 1] - M)) > 1e-4                      # the two laws do differ


def test_tier2_gives_the_commanded_load_angular_acceleration(rng, vehicle):
    """At R e3 = b3_c the model (8) gives omegadot = (f / (m_Q L)) w for the (unsaturated) w
    of tier 2: the 3D form of (47); checked against models.spatial.rhs."""
    n = 64
    p = rng.normal(size=(n, 3))
    p /= np.linalg.norm(p, axis=-1, keepdims=True)
    p[:, 2] = -np.abs(p[:, 2]) - 0.5
    p /= np.linalg.norm(p, axis=-1, keepdims=True)
    om = np.cross(p, rng.normal(scale=0.15, size=(n, 3)))                 # omega . p = 0
    p_d = p + rng.normal(scale=0.04, size=(n, 3))
    p_d /= np.linalg.norm(p_d, axis=-1, keepdims=True)
    om_d, dom_d = rng.normal(scale=0.15, size=(n, 3)), rng.normal(scale=0.5, size=(n, 3))
    f = rng.uniform(4.0, 8.0, n)
    b3, w_norm, sat, e_p, e_om = CS.load_attitude_tier3d(p, om, p_d, om_d, dom_d, f, GAINS.load_attitude,
                                                         vehicle.quad_mass, vehicle.cable_length)
    ok = ~sat                                       # the identity holds where |w| < 1
    assert ok.sum() >= n // 2
    kp, kd = GAINS.load_attitude
    Pi = np.eye(3) - p[:, :, None] * p[:, None, :]
    w = np.einsum("nij,nj->ni", Pi, -kp * e_p - kd * e_om
                  + (vehicle.quad_mass * vehicle.cable_length / f)[:, None] * np.einsum("nij,nj->ni", Pi, dom_d))
    np.testing.assert_allclose(np.linalg.norm(b3, axis=-1), 1.0, atol=1e-14)
    R = CS.attitude_command(b3, np.zeros(n))
    x = np.zeros((n, S.N_X))
    x[:, S.IP], x[:, S.IOMEGA_L], x[:, S.IR] = p, om, R.reshape(n, 9)
    xdot = S.rhs(x, np.concatenate([f[:, None], np.zeros((n, 3))], axis=-1), vehicle)
    expect = (f / (vehicle.quad_mass * vehicle.cable_length))[:, None] * w
    np.testing.assert_allclose(xdot[ok, S.IOMEGA_L], expect[ok], atol=1e-12)
    # the geodesic error is the angle between p_d and p, about p_d x p
    ang = np.arccos(np.clip(np.sum(p * p_d, axis=-1), -1, 1))
    np.testing.assert_allclose(np.linalg.norm(e_p, axis=-1), ang, atol=1e-12)


def test_attitude_command_is_a_rotation_with_the_planned_heading(rng):
    b3 = rng.normal(size=(50, 3))
    b3[:, 2] = np.abs(b3[:, 2]) + 0.3
    b3 /= np.linalg.norm(b3, axis=-1, keepdims=True)
    psi = rng.uniform(-np.pi, np.pi, 50)
    R = CS.attitude_command(b3, psi)
    np.testing.assert_allclose(np.swapaxes(R, -1, -2) @ R, np.broadcast_to(np.eye(3), R.shape), atol=1e-14)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-14)
    np.testing.assert_allclose(R[..., :, 2], b3, atol=1e-15)
    # b2 is normal to the heading [cos psi, sin psi, 0], and b1 leans towards it
    np.testing.assert_allclose(R[:, 0, 1] * np.cos(psi) + R[:, 1, 1] * np.sin(psi), 0.0, atol=1e-14)
    assert np.all(R[:, 0, 0] * np.cos(psi) + R[:, 1, 0] * np.sin(psi) > 0.0)


def test_batched_equals_looped(rng, vehicle):
    t = np.linspace(0.0, 3.0, 6)
    flat, yaw = _flat3(rng, t)
    fl = fs.flag(flat, yaw, vehicle)
    ff = CS.Feedforward3D.from_flag(fl)
    x = np.stack([_chart(np.concatenate([fl.state[i, :6], fl.state[i, 6:8] + 0.05, [0.1, -0.2],
                                         [0.05, -0.03, 0.02], [0.1, 0.2, -0.1]])) for i in range(t.size)])
    u, _ = CS.control3d(x, ff, GAINS, vehicle, split="mass_weighted")
    looped = np.stack([CS.control3d(x[i], ff.take(i), GAINS, vehicle, split="mass_weighted")[0] for i in range(t.size)])
    np.testing.assert_allclose(u, looped, rtol=0, atol=1e-12)


def test_moment_limit_keeps_the_direction(rng, vehicle):
    ff = _hover_ff3(vehicle)
    x = np.stack([_chart(np.concatenate([[0, 0, 1.0], np.zeros(3), [0.1, -0.1], [0, 0], d, np.zeros(3)]))
                  for d in rng.normal(scale=0.2, size=(8, 3))])
    lim = ActuatorLimits(thrust_max=5.0, moment_max=0.02)
    u, d = CS.control3d(x, ff, GAINS, vehicle, limits=lim, split="paper")
    assert np.all(np.linalg.norm(u[:, 1:], axis=-1) <= lim.moment_max * (1 + 1e-12)) and np.all(d.moment_saturated)
    norms = np.linalg.norm(u[:, 1:], axis=-1) * np.linalg.norm(d.moment_cmd, axis=-1)
    cos = np.sum(u[:, 1:] * d.moment_cmd, -1) / norms
    np.testing.assert_allclose(cos, 1.0, atol=1e-12)
    assert np.all(u[:, 0] <= lim.thrust_max)


# ------------------------------------------------------------------------------ closed loop at hover

@pytest.mark.parametrize("split", C.SPLITS)
def test_hover_linearisation_is_hurwitz_and_decouples_into_planar_loops(split):
    """examples/fail-mass-error.yaml (the certified gains before the offset gate, stable with
    both splits): the 3D closed loop linearised at hover (16 minimal
    coordinates) is Hurwitz, and its spectrum is the planar cascade's (8), the planar horizontal
    part once more (the (x, z) plane) and the yaw pair s^2 + k_d^Q s + k_p^Q (measured: slowest
    Re = -0.1017 1/s, the vertical loop m s^2 + k_d^x s + k_p^x)."""
    cfg = config.load(ROOT / "examples" / "fail-mass-error.yaml")
    V, G = cfg.vehicle, cfg.gains
    ff3 = _hover_ff3(V)
    xi0 = _coords(ff3.state)

    def F3(xi):
        x = _chart(xi)
        return _coords(S.rhs(x, CS.control3d(x, ff3, G, V, split=split)[0], V))

    assert np.max(np.abs(F3(xi0))) < 1e-12                             # hover is an equilibrium
    lam3 = np.linalg.eigvals(_jacobian(F3, xi0))
    flat2 = np.zeros((7, 2))
    flat2[0, 1] = 1.0
    ff2 = C.Feedforward.from_flag(fp.flag(flat2, V))
    lam2 = np.linalg.eigvals(_jacobian(lambda x: P.rhs(x, C.control(x, ff2, G, V, split=split)[0], V), ff2.state))
    kpx, kdx = G.load_position
    vertical = np.roots([V.total_mass, kdx, kpx])
    horizontal = list(lam2)
    for lam in vertical:                                               # remove the vertical pair once
        horizontal.pop(int(np.argmin(np.abs(np.array(horizontal) - lam))))
    kpq, kdq = G.quad_attitude
    expected = list(lam2) + horizontal + list(np.roots([1.0, kdq, kpq]))
    assert _match(expected, lam3, LIN_TOL) < LIN_TOL
    assert np.max(lam3.real) < -0.1


def test_perturbed_hover_starts_converge(rng):
    """examples/hummingbird-mass-weighted.yaml, 16 hover starts with 0.1 m, 0.1 m/s, 0.1 rad cable
    and 0.1 rad attitude errors in random directions, flown by the 3D model (RK4, 10 ms): every
    state error is 10x smaller by 8 s (measured 0.0999 -> 0.0065), and |p| = 1, omega . p = 0,
    R in SO(3) hold."""
    cfg = config.load(ROOT / "examples" / "hummingbird-mass-weighted.yaml")
    V, G = cfg.vehicle, cfg.gains
    ff3 = _hover_ff3(V)
    xi0 = _coords(ff3.state)
    starts = []
    for _ in range(16):
        xi = xi0.copy()
        for sl in (slice(0, 3), slice(3, 6), slice(6, 8), slice(10, 13)):
            d = rng.normal(size=sl.stop - sl.start)
            xi[sl] += 0.1 * d / np.linalg.norm(d)
        starts.append(_chart(xi))
    x0 = np.array(starts)
    dt = 1e-2
    t = np.arange(0.0, SHRINK_BY + 0.5 * dt, dt)
    traj = S.integrate(x0, lambda tt, x: CS.control3d(x, ff3, G, V, split=cfg.split)[0], t, V)
    err = np.max(np.abs(traj - ff3.state), axis=-1)                    # (16, T)
    assert np.all(err[:, -1] < SHRINK * err[:, 0])
    xe = traj[:, -1]
    p = xe[:, S.IP]
    R = xe[:, S.IR].reshape(-1, 3, 3)
    np.testing.assert_allclose(np.linalg.norm(p, axis=-1), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.sum(p * xe[:, S.IOMEGA_L], -1), 0.0, atol=1e-10)
    np.testing.assert_allclose(np.swapaxes(R, -1, -2) @ R, np.broadcast_to(np.eye(3), R.shape), atol=1e-12)


# ------------------------------------------------------------------------------ bad input

def test_bad_input_raises_config_error(vehicle):
    ff = _hover_ff3(vehicle)
    x = ff.state
    with pytest.raises(ShapeError, match="`x`"):
        CS.control3d(x[:8], ff, GAINS, vehicle, split="paper")
    with pytest.raises(ConfigError, match="`ff`"):
        CS.control3d(x, C.Feedforward.from_flag(fp.flag(np.zeros((7, 2)) + [0, 1], vehicle)), GAINS, vehicle, split="paper")
    with pytest.raises(ConfigError, match="`gains`"):
        CS.control3d(x, ff, (1.0, 2.0), vehicle, split="paper")
    with pytest.raises(ConfigError, match="`split`"):
        CS.control3d(x, ff, GAINS, vehicle, split="even")
    with pytest.raises(ConfigError, match="`errors`"):
        CS.control3d(x, ff, GAINS, vehicle, errors="euler", split="paper")
    with pytest.raises(ConfigError, match="`limits`"):
        CS.control3d(x, ff, GAINS, vehicle, limits=5.0, split="paper")
    with pytest.raises(ConfigError, match="`flag`"):
        CS.Feedforward3D.from_flag(ff)
    with pytest.raises(ShapeError, match="Feedforward3D.R"):
        CS.Feedforward3D(**{**{n: getattr(ff, n) for n in ff.__dataclass_fields__}, "R": np.eye(2)})


# ------------------------------------------------------------------------------ 3D hybrid flight

def test_quad_position_law_in_plane_equals_the_planar_law(rng, vehicle):
    """hybrid.tracking_3d.quad_position_law in the (y, z) plane: the planar x_Q law of
    hybrid.tracking.fly_plan, f = F_d . R e3, phi_c = atan2(-F_d,x, F_d,z), (25) on phi_c."""
    from slung_ctrl.hybrid.tracking import SLACK_PD
    from slung_ctrl.hybrid.tracking_3d import quad_position_law

    n = 20
    xsp = np.column_stack([rng.normal(size=(n, 8)) * 0.3, rng.normal(scale=0.2, size=n), rng.normal(size=n)])
    xq_d, vq_d = rng.normal(size=(n, 2)) * 0.3, rng.normal(size=(n, 2)) * 0.3
    ph_d = rng.normal(scale=0.2, size=(n, 3))
    f_d = rng.uniform(4, 8, n)
    kp, kd = SLACK_PD
    Fd = f_d[:, None] * np.column_stack([-np.sin(ph_d[:, 0]), np.cos(ph_d[:, 0])]) + vehicle.quad_mass * (
        -kp * (xsp[:, [P.S_XQ, P.S_ZQ]] - xq_d) - kd * (xsp[:, [P.S_VXQ, P.S_VZQ]] - vq_d))
    phi = xsp[:, P.S_PHI_Q]
    f = np.maximum(-Fd[:, 0] * np.sin(phi) + Fd[:, 1] * np.cos(phi), 0.0)
    kpq, kdq = GAINS.quad_attitude
    M = vehicle.planar_inertia * (ph_d[:, 2] - kpq * C.wrap_angle(phi - np.arctan2(-Fd[:, 0], Fd[:, 1]))
                                  - kdq * (xsp[:, P.S_DPHI_Q] - ph_d[:, 1]))
    yz = lambda a: np.column_stack([np.zeros(len(a)), a])                  # noqa: E731
    e1 = lambda a: np.column_stack([a, np.zeros((len(a), 2))])            # noqa: E731
    Rd = S._rot_x(ph_d[:, 0]).reshape(n, 3, 3)
    u = quad_position_law(S.from_planar_slack(xsp), yz(xq_d), yz(vq_d), f_d, Rd, e1(ph_d[:, 1]), e1(ph_d[:, 2]),
                          np.zeros(n), GAINS.quad_attitude, SLACK_PD, vehicle)
    assert np.max(np.abs(u[:, 0] - f)) < EXACT and np.max(np.abs(u[:, 1] - M)) < EXACT
    assert np.max(np.abs(u[:, 2:])) < EXACT


@pytest.fixture(scope="module")
def window_plan():
    """The 3D window passage of analysis/window_passage_3d.py (planned as the script does)."""
    path = ROOT / "analysis" / "window_passage_3d.py"
    spec = importlib.util.spec_from_file_location(path.stem, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.make_plan()


def _offset_start(plan):
    x0 = plan.initial_state().copy()
    x0[S.IX_L.start] += OFFSET                                         # along the flight direction
    return x0


def _check_flight(plan, sim):
    (p1, p2), = plan.slack_intervals()
    assert [e.kind for e in sim.events] == ["slack", "taut"]
    assert abs(sim.events[0].t - p1) < SLACK_TIMING and abs(sim.events[1].t - p2) < SLACK_TIMING
    dev = np.linalg.norm(sim.xs[:, S.IS_X_L] - plan.sample(sim.t).x_L, axis=1)
    assert dev.max() < TRACK
    return dev


def test_fly_plan_3d_through_the_window_fast(window_plan):
    """Through release, slack phase and catch (to 3.6 s, 2 ms steps) from a 2 cm load offset:
    one slack interval, both switches within 5 ms of the plan's (measured 0.8 / 3.5 ms), the load
    within 0.1 m of the plan (measured max 2.0 cm: the initial offset, 0.66 cm at 3.6 s)."""
    from slung_ctrl.hybrid.tracking_3d import fly_plan_3d

    sim, _ = fly_plan_3d(window_plan, GAINS, 2e-3, x0=_offset_start(window_plan), t_end=3.6, split="paper")
    dev = _check_flight(window_plan, sim)
    assert dev[-1] < 0.5 * OFFSET


@pytest.mark.slow
def test_fly_plan_3d_through_the_window_full(window_plan):
    """The whole 9.2 s window passage at 1 ms from a 2 cm load offset: switches within 5 ms
    (measured 0.8 / 3.5 ms), the load within 0.1 m of the plan throughout (measured max 3.4 cm at
    4.0 s, after the catch) and the offset smaller at the end (measured 1.5 mm)."""
    from slung_ctrl.hybrid.tracking_3d import fly_plan_3d, tension_along_3d

    sim, u_fn = fly_plan_3d(window_plan, GAINS, 1e-3, x0=_offset_start(window_plan), split="paper")
    dev = _check_flight(window_plan, sim)
    assert dev[-1] < 0.25 * OFFSET
    T = tension_along_3d(sim, u_fn, window_plan.vehicle)
    assert np.all(T[sim.mode == "taut"] > 0.0) and np.all(T[sim.mode == "slack"] == 0.0)


def test_fly_plan_3d_bad_input(window_plan):
    from slung_ctrl.hybrid.tracking_3d import fly_plan_3d

    with pytest.raises(ConfigError, match="`plan`"):
        fly_plan_3d(object(), GAINS, split="paper")
    with pytest.raises(ConfigError, match="`dt`"):
        fly_plan_3d(window_plan, GAINS, -1.0, split="paper")
    with pytest.raises(ConfigError, match="`t_end`"):
        fly_plan_3d(window_plan, GAINS, t_end=100.0, split="paper")
